"""Static joint torques of a whole-body posture at the table: gravity, the hand's contact force
and the floor's reactions.

The joint-compliance model (`planecal.calib.model.loaded`) needs the torque each chain joint
carries at each logged posture. The logs hold angles only, so the torques come from one static
equilibrium of the whole robot, computed with Pinocchio's RNEA on the fixed-base (pelvis-rooted)
model at zero velocity and acceleration, with three external forces:

- the table's push on the hand: ``contact_force_n`` along the table's normal (out of the table),
  at the contact frame's origin (the controller holds a set normal force while recording);
- the floor's reactions on both soles, by the rule of `planecal.calib.model.loads` extended to
  that hand force: both soles flat on a level floor (gravity is -z of the chain's sole frame),
  the total load (the weight at the centre of mass and the hand force) carried by one resultant
  force whose centre of pressure is split between the soles by the lever rule, each sole taking
  the same force direction (no internal force between the feet).

With ``contact_force_n = 0`` the chain's ankle wrench equals `gravity_ankle_wrench`'s. The torque
is RNEA's: what the actuator applies to the child link (the link on the far side of the joint
from the pelvis). A joint whose transmission yields by ``tau / k`` then turns the link to
``q_motor - tau / k`` from what a motor-side encoder reads.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from planecal.core.errors import PlanecalError
from planecal.models import CHAIN_NAMES, get_chain

STANDARD_GRAVITY_M_S2 = 9.81
"""Gravity [m/s^2] (MuJoCo's and Pinocchio's default)."""


def static_loads(
    model: pin.Model,
    q: np.ndarray,
    side: str,
    contact_in_tool: np.ndarray,
    normal_in_foot: np.ndarray,
    contact_force_n: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Chain joint torques [N m] (15, chain order) and this sole's ankle wrench (6,).

    Args:
        model: the fixed-base robot (its configuration is its joint angles).
        q: (model.nq,) joint angles [rad] of the whole robot.
        side: the chain touching the table (its sole frame carries gravity, the wrench).
        contact_in_tool: 4x4 contact frame in the chain's tool frame (where the force acts).
        normal_in_foot: (3,) table normal in the chain's sole frame, out of the table (unit).
        contact_force_n: the normal force the table applies to the hand [N], >= 0.

    Returns:
        (tau, wrench): RNEA torque of each chain joint, foot -> hand order; the force [N] and
        moment [N m] about the sole origin, in the sole frame, that the floor applies to this
        leg (the layout of `planecal.calib.model.elastic`).
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (model.nq,) or not np.all(np.isfinite(q)):
        raise PlanecalError(
            f"a whole-body configuration has {model.nq} finite joint angles; got shape {q.shape}"
        )
    if not (np.isfinite(contact_force_n) and contact_force_n >= 0):
        raise PlanecalError(f"contact_force_n must be finite and >= 0; got {contact_force_n}")
    n = np.asarray(normal_in_foot, dtype=float)
    if n.shape != (3,) or not np.isclose(np.linalg.norm(n), 1.0, atol=1e-6):
        raise PlanecalError(f"normal_in_foot must be a unit 3-vector; got {normal_in_foot!r}")
    chain = get_chain(side)
    other = get_chain(next(s for s in CHAIN_NAMES if s != side))
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    com = pin.centerOfMass(model, data, q)
    T_bf = data.oMf[model.getFrameId(chain.foot_frame)]  # base <- this sole
    T_bo = data.oMf[model.getFrameId(other.foot_frame)]
    tool = model.getFrameId(chain.tool_frame)
    p_hand = (data.oMf[tool] * pin.SE3(np.asarray(contact_in_tool, dtype=float))).translation
    mass = float(sum(i.mass for i in model.inertias))
    # everything in this sole's frame (z up, gravity -z)
    g = np.array([0.0, 0.0, -STANDARD_GRAVITY_M_S2])
    c, h = T_bf.actInv(com), T_bf.actInv(p_hand)
    f_hand = contact_force_n * n
    f_load = mass * g + f_hand  # what the floor must balance
    m_load = np.cross(c, mass * g) + np.cross(h, f_hand)
    f = -f_load  # the floors' total reaction
    if f[2] <= 0:
        raise PlanecalError(f"a contact force of {contact_force_n} N lifts the robot off its feet")
    r = np.array([m_load[1] / f[2], -m_load[0] / f[2]])  # its centre of pressure (z = 0)
    free_mz = -m_load[2] - (r[0] * f[1] - r[1] * f[0])
    s = T_bf.actInv(T_bo.translation)[:2]
    t = float(np.clip(r @ s / max(s @ s, 1e-12), 0.0, 1.0))
    cop = r - t * s  # this sole's centre of pressure (its origin + the common offset)
    f_this, f_other = (1.0 - t) * f, t * f
    p_this = np.array([cop[0], cop[1], 0.0])
    p_other = np.array([cop[0] + s[0], cop[1] + s[1], 0.0])
    wrench = np.concatenate([f_this, np.cross(p_this, f_this) + [0, 0, (1.0 - t) * free_mz]])
    forces = [
        (p_hand, T_bf.rotation @ f_hand, np.zeros(3), chain.tool_frame),
        (
            T_bf.act(p_this),
            T_bf.rotation @ f_this,
            T_bf.rotation @ [0, 0, (1.0 - t) * free_mz],
            chain.foot_frame,
        ),
        (
            T_bf.act(p_other),
            T_bf.rotation @ f_other,
            T_bf.rotation @ [0, 0, t * free_mz],
            other.foot_frame,
        ),
    ]
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    for p, fb, mb, frame in forces:
        jid = model.frames[model.getFrameId(frame)].parentJoint
        oMj = data.oMi[jid]
        m_origin = mb + np.cross(p - oMj.translation, fb)  # about the joint origin, base axes
        fext[jid] += pin.Force(oMj.rotation.T @ fb, oMj.rotation.T @ m_origin)
    model = model.copy()
    model.gravity = pin.Motion(T_bf.rotation @ g, np.zeros(3))
    tau = pin.rnea(model, model.createData(), q, np.zeros(model.nv), np.zeros(model.nv), fext)
    idx = [model.joints[model.getJointId(j)].idx_v for j in chain.joints]
    return np.asarray(tau)[idx], wrench


def static_loads_batch(
    model: pin.Model,
    configurations: np.ndarray,
    side: str,
    contact_in_tool: np.ndarray,
    normal_in_foot: np.ndarray,
    contact_force_n: float,
) -> tuple[np.ndarray, np.ndarray]:
    """`static_loads` of each whole-body configuration (N, nq): (N, 15) torques, (N, 6) wrenches."""
    Qf = np.atleast_2d(np.asarray(configurations, dtype=float))
    out = [
        static_loads(model, q, side, contact_in_tool, normal_in_foot, contact_force_n) for q in Qf
    ]
    return np.array([o[0] for o in out]), np.array([o[1] for o in out])
