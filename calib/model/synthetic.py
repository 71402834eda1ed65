"""Synthetic contacts from a known model: the calibration's own round trip, no physics.

Each posture starts from a uniform in-limit joint draw and is projected onto the true contact
manifold ``f_true(q) = 0`` (3 equations, 15 joints) by damped Gauss-Newton, so that the true model
reads exactly zero, as a real 3-point contact would. Encoder noise is then added.

An elastic model's postures also carry an ankle wrench (`planecal.calib.model.elastic`): each
draw gets one from `synthetic_wrenches` and keeps it while its joints are projected.
"""

from __future__ import annotations

import numpy as np

from planecal.calib.model.kinematics import ChainModel
from planecal.core.errors import PlanecalError
from planecal.models import joint_limits


def contact_postures(
    true_model: ChainModel,
    theta_true: np.ndarray,
    n: int,
    seed: int | np.random.Generator = 0,
    tol: float = 1e-13,
    max_tries: int | None = None,
    plane: int | str = 0,
) -> np.ndarray:
    """``n`` in-limit chain postures (n, 15) [rad] where the true model measures 0 on ``plane``
    (an index into its `plane_names` or a name; default the table)."""
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    lim = joint_limits(true_model.model)
    lo = np.array([lim[j][0] for j in true_model.joint_names])
    hi = np.array([lim[j][1] for j in true_model.joint_names])
    nj = len(lo)
    out: list[np.ndarray] = []
    max_tries = max_tries or 20 * n
    tries = 0
    while len(out) < n and tries < max_tries:
        batch = int(1.5 * (n - len(out))) + 8
        Q = rng.uniform(lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo), size=(batch, len(lo)))
        if true_model.nq > nj:  # elastic: a load per posture, held while the joints move
            Q = np.hstack([Q, synthetic_wrenches(batch, rng)])
        if true_model.nq > nj + 6:  # loaded: joint torques too
            Q = np.hstack([Q, synthetic_torques(batch, true_model.nq - nj - 6, rng)])
        tries += batch
        Q = project_onto_contact(true_model, theta_true, Q, tol, plane=plane)
        y = true_model.measure(Q, theta_true, plane)
        out.extend(Q[np.abs(y).max(axis=1) < tol])
    if len(out) < n:
        raise PlanecalError(f"only {len(out)} of {n} synthetic contacts converged in {tries} tries")
    return np.array(out[:n])


def project_onto_contact(
    true_model: ChainModel,
    theta_true: np.ndarray,
    Q: np.ndarray,
    tol: float = 1e-13,
    iterations: int = 30,
    plane: int | str = 0,
) -> np.ndarray:
    """Postures moved onto ``f_true(q) = 0`` on ``plane`` from ``Q`` (joints only; an elastic
    posture keeps its wrench): damped Gauss-Newton with minimum-norm steps, projected on the
    limits. Rows that do not converge are returned as far as they got (check with
    ``measure``)."""
    lim = joint_limits(true_model.model)
    lo = np.array([lim[j][0] for j in true_model.joint_names])
    hi = np.array([lim[j][1] for j in true_model.joint_names])
    nj = len(lo)
    Q = np.array(Q, dtype=float)
    for _ in range(iterations):
        ev = true_model.evaluate(Q, theta_true, plane=plane)
        if np.abs(ev.y).max() < tol:
            break
        Jq = ev.jacobians()[0][:, :, :nj]
        JJt = np.einsum("nij,nkj->nik", Jq, Jq) + 1e-12 * np.eye(3)
        step = np.einsum("nji,nj->ni", Jq, np.linalg.solve(JJt, ev.y[..., None])[..., 0])
        Q[:, :nj] = np.clip(Q[:, :nj] - step, lo, hi)
    return Q


def synthetic_wrenches(n: int, seed: int | np.random.Generator = 0) -> np.ndarray:
    """(n, 6) ankle wrenches [N, N m] in the sole frame, of a standing TALOS's magnitudes:
    vertical force 250-650 N (its 90 kg between two feet, shifted by the reach), horizontal
    forces of 20 N and moments of 15 N m (std). Random, not in static equilibrium with the
    posture: the model takes the wrench as measured, so any load spread identifies."""
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    W = rng.normal(0.0, 1.0, size=(n, 6)) * np.array([20.0, 20.0, 0.0, 15.0, 15.0, 5.0])
    W[:, 2] = rng.uniform(250.0, 650.0, size=n)
    return W


def synthetic_torques(n: int, size: int = 15, seed: int | np.random.Generator = 0) -> np.ndarray:
    """(n, size) joint torques [N m] of a standing TALOS's magnitudes (std 30 N m, the spread of
    its leg and torso torques at the real logs' postures), random like `synthetic_wrenches`."""
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    return rng.normal(0.0, 30.0, size=(n, size))


def encoder_readings(
    Q: np.ndarray,
    sigma_rad: float,
    resolution_rad: float = 0.0,
    seed: int | np.random.Generator = 0,
) -> np.ndarray:
    """Joint angles as the encoders report them: Gaussian noise, then quantisation."""
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    Qm = np.asarray(Q, dtype=float) + rng.normal(0.0, sigma_rad, size=np.shape(Q))
    if resolution_rad > 0:
        Qm = np.round(Qm / resolution_rad) * resolution_rad
    return Qm
