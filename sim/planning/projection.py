"""The sole projection's iterations (`WholeBodyIK.project`) without the general step's overhead.

`WholeBodyIK.project` runs ``step(q, [], active, q0, posture_weight=1.0)`` until the step is
below `PROJECT_STEP_TOL_RAD`: no task, so the step's Hessian is diagonal (damping and the
posture pull) and its KKT system reduces to the (12, 12) Schur complement of the soles'
constraints (`diagonal_kkt`). The certificate projects every 50 ms waypoint of every route this
way (a third of its time before); the iterates agree with the general step's to ~1e-15 and the
certified verdicts are the same (`tests/test_certificate.py`). The general step stays the
reference (`WholeBodyIK(reference=True)`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from planecal.sim.planning.kkt import diagonal_kkt

if TYPE_CHECKING:
    from planecal.sim.planning.whole_body_ik import WholeBodyIK

PROJECT_STEP_TOL_RAD = 1e-11
"""`WholeBodyIK.project` stops once a step is this small (the soles are then held to ~1e-12)."""


def project_on_soles(
    ik: WholeBodyIK, q: np.ndarray, q0: np.ndarray, active: np.ndarray, iterations: int
) -> np.ndarray:
    """Gauss-Newton from ``q`` (base and legs ``active``) to both soles held, pulled to ``q0``:
    the iterates of ``ik.step(q, [], active, q0, posture_weight=1.0)`` within the IK's
    current bounds."""
    r = ik.robot
    model, data = r.model, r.data
    qa, joint, lower, upper, damp, _ = ik._active_data(active)
    w2 = joint.astype(float)  # the posture pull: weight 1 on the legs, none on the base
    h = damp + w2
    legs = qa[joint]
    cap = ik.options.max_step_rad
    v = np.zeros(r.nv)
    A = np.empty((12, len(active)))
    b = np.empty(12)
    for _ in range(iterations):
        r.forward(q, jacobians=True)
        for k, (fid, T) in enumerate(ik.feet):
            A[6 * k : 6 * k + 6] = pin.getFrameJacobian(model, data, fid, pin.LOCAL)[:, active]
            b[6 * k : 6 * k + 6] = pin.log6(data.oMf[fid].actInv(T)).vector
        lo, hi = lower.copy(), upper.copy()
        qj = q[legs]
        lo[joint] -= qj
        hi[joint] -= qj
        va = diagonal_kkt(
            h,
            w2 * pin.difference(model, q, q0)[active],
            A,
            b,
            np.minimum(lo, 0.0),
            np.maximum(hi, 0.0),
        )
        peak = np.abs(va[joint]).max()
        ik.last_scale = min(1.0, cap / peak) if peak > 0 else 1.0
        v[active] = va * ik.last_scale
        q = pin.integrate(model, q, v)
        if np.abs(v).max() < PROJECT_STEP_TOL_RAD:
            break
    return q
