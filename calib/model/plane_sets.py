"""Identifiability per plane set: what each plane added to the table makes identifiable.

A single plane measures the height, roll and pitch of the contact frame: the hand may slide on it
and turn about its normal unseen. A plane of another normal sees some of that (Zhuang, Motaghedi
and Roth 1999: three non-parallel planes are as good as point measurements). This module counts
it on TALOS for nested plane sets (the table, then each further plane in turn): base parameters
per chain and for both chains, how many of them are combinations of the robot's parameters once
the planes' own are free (``n_base_robot``), the parameters each added plane makes identifiable
on their own,
the hand-pose directions no contact on the set can see, and a finite-difference reference of the
base-parameter count that shares nothing with the analytic Jacobians but the measurement.
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from planecal.calib.model.identifiability import (
    DEFAULT_RANDOM_POSTURES,
    RANK_TOLERANCE,
    BaseParameters,
    analyse,
    null_directions,
    random_plane_contacts,
)
from planecal.calib.model.kinematics import ChainModel
from planecal.calib.model.plane_contact import PlaneContactModel, PlaneLabels, Postures, build_model
from planecal.core.errors import PlanecalError
from planecal.models import TABLE_PLANE, Bench, BenchPlane, joint_limits
from planecal.models.geometric_errors import ErrorSigmas, GeometricErrors
from planecal.models.parameters import is_further_plane_prefix

FD_STEP = 1e-6
"""Central-difference step [m or rad] of the finite-difference regressor: its truncation error
(~h^2) and round-off (~1e-16 / h) both stay near 1e-10 of the regressor's scale."""
FD_RANK_TOLERANCE = 1e-6
"""Relative singular value below which a finite-difference regressor direction counts as null.
On TALOS (left chain, table + a front board, 40 postures per plane) the analytic regressor's
relative singular values fall from 4.2e-3 at the rank to 1.5e-15 past it; finite differences
lift the null ones to 2.6e-11, far below this."""
IDENTIFIABLE_TOLERANCE = 1e-6
"""A parameter is identifiable on its own when the null space's component along it is below
this (unit null directions): its value follows from the measurements whatever the others."""


def finite_difference_regressor(
    model: PlaneContactModel,
    postures: Postures,
    planes: PlaneLabels | None = None,
    x: np.ndarray | None = None,
    step: float = FD_STEP,
) -> np.ndarray:
    """(3M, Np) central differences of the measurement in each parameter: the regressor from
    the measurement alone (no automatic differentiation)."""
    x0 = np.zeros(model.space.size) if x is None else np.asarray(x, dtype=float)
    cols = []
    for j in range(model.space.size):
        e = np.zeros_like(x0)
        e[j] = step
        hi = model.evaluate(postures, x0 + e, False, planes).y
        lo = model.evaluate(postures, x0 - e, False, planes).y
        cols.append(((hi - lo) / (2 * step)).ravel())
    return np.column_stack(cols)


def numerical_rank(J: np.ndarray, tolerance: float = FD_RANK_TOLERANCE) -> int:
    """Singular values of ``J`` above ``tolerance`` times the largest."""
    s = np.linalg.svd(J, compute_uv=False)
    return int(np.sum(s > tolerance * s[0]))


def identifiable_alone(N: np.ndarray, tolerance: float = IDENTIFIABLE_TOLERANCE) -> np.ndarray:
    """(Np,) True where a parameter is identifiable on its own, given the (d, Np) unit null
    directions ``N`` of the regressor (`null_directions`): its unit vector lies in the row space
    (no null direction has a component along it)."""
    if N.shape[0] == 0:
        return np.ones(N.shape[1], dtype=bool)
    return np.linalg.norm(N, axis=0) < tolerance


def pose_regressor(cm: ChainModel, Q: np.ndarray) -> np.ndarray:
    """(6N, ntheta) first-order change of the contact frame's pose in the foot frame with the
    chain parameters at postures Q: translation [m] then rotation vector [rad], foot frame."""
    q, th = ca.SX.sym("q", cm.nq), ca.SX.sym("theta", cm.ntheta)
    T = cm._fk(q, th)
    jac = ca.Function("pose_jacobian", [q, th], [T, ca.jacobian(ca.vec(T), th)])
    out = []
    for qk in np.asarray(Q, dtype=float):
        T0, dT = (np.array(v) for v in jac(qk, np.zeros(cm.ntheta)))
        dT = dT.reshape(4, 4, cm.ntheta, order="F")  # ca.vec is column-major
        W = np.einsum("ji,jkp->ikp", T0[:3, :3], dT[:3, :3])  # R0^T dR: skew in the hand frame
        w = np.stack([W[2, 1], W[0, 2], W[1, 0]])
        out.append(np.vstack([dT[:3, 3], T0[:3, :3] @ w]))
    return np.vstack(out)


def unseen_pose_directions(
    model: PlaneContactModel, N: np.ndarray, n_per_chain: int = 40, seed: int = 0
) -> int:
    """How many independent parameter directions the plane set leaves unidentified (the (d, Np)
    null directions ``N`` of its regressor) but that move a hand's 6D pose in its foot frame,
    over random in-limit postures of each chain: what a 6D validation against the truth sees
    that no contact on these planes can."""
    if N.shape[0] == 0:
        return 0
    rng = np.random.default_rng(seed)
    lim = joint_limits(next(iter(model.chains.values())).model)
    blocks = []
    for side, cm in model.chains.items():
        lo, hi = np.array([lim[j] for j in cm.joint_names]).T
        Q = rng.uniform(lo, hi, size=(n_per_chain, cm.nq))
        P = np.zeros((6 * n_per_chain, model.space.size))
        P[:, model.space.chain_columns(side)] = pose_regressor(cm, Q)
        blocks.append(P)
    return numerical_rank(np.vstack(blocks) @ N.T, RANK_TOLERANCE)


def perfect_data_pose_floor(
    model: PlaneContactModel,
    base: BaseParameters,
    sigmas: ErrorSigmas | None = None,
    seeds: Sequence[int] = tuple(range(10)),
    n_per_chain: int = 40,
    truths: Sequence[np.ndarray] | None = None,
) -> dict:
    """The 6D hand-pose error a calibration on this plane set leaves with perfect data: for each
    seeded truth (`GeometricErrors.sample`), what the base parameters cannot carry back through
    the prior remap (``x - remap A x``), seen as the foot -> contact pose error at random
    in-limit postures (first order). The floor no number of contacts on these planes lowers.

    ``truths``: given error vectors (``model.space`` order) instead of the seeded draws (a
    campaign's truth, say).

    Returns:
        {"position_mm", "rotation_deg"}: median over ``seeds`` (or ``truths``) of the mean
        error norm, and ``*_range`` [min, max], ``seeds``.
    """
    sigmas = sigmas or ErrorSigmas()
    sigma = np.array([sigmas.sigma(n) for n in model.space.names])
    remap = base.with_prior_remap(sigma)
    rng = np.random.default_rng(seeds[0] if seeds else 0)
    lim = joint_limits(next(iter(model.chains.values())).model)
    blocks = []
    for side, cm in model.chains.items():
        lo, hi = np.array([lim[j] for j in cm.joint_names]).T
        P = np.zeros((6 * n_per_chain, model.space.size))
        P[:, model.space.chain_columns(side)] = pose_regressor(
            cm, rng.uniform(lo, hi, size=(n_per_chain, cm.nq))
        )
        blocks.append(P)
    pose = np.vstack(blocks)
    pos, rot = [], []
    further = model.plane_names[1:]
    drawn = truths is None
    if truths is None:
        truths = [
            GeometricErrors.sample(seed, sigmas, model.space.chains, planes=further).vector(
                model.space
            )
            for seed in seeds
        ]
    for x in truths:
        e = (pose @ (x - remap.to_full(remap.from_full(x)))).reshape(-1, 6)
        pos.append(1e3 * float(np.mean(np.linalg.norm(e[:, :3], axis=1))))
        rot.append(float(np.degrees(np.mean(np.linalg.norm(e[:, 3:], axis=1)))))
    return {
        "position_mm": round(float(np.median(pos)), 3),
        "position_mm_range": [round(min(pos), 3), round(max(pos), 3)],
        "rotation_deg": round(float(np.median(rot)), 4),
        "rotation_deg_range": [round(min(rot), 4), round(max(rot), 4)],
        "seeds": list(seeds) if drawn else [],
    }


def _is_plane_pose(name: str) -> bool:
    """A plane's own parameter (``<side>_plane[_<name>].*``), not the contact frame's."""
    prefix = name.split(".")[0]
    return prefix.endswith("_plane") or is_further_plane_prefix(prefix)


def _stacked(model: PlaneContactModel, per_chain: dict[str, np.ndarray]) -> np.ndarray:
    """The regressor of ``model``'s chains from each chain's own (its columns in its chain
    order): a chain's rows depend on its parameters alone, the shared torso ones included."""
    blocks = []
    for side in model.space.chains:
        J = np.zeros((per_chain[side].shape[0], model.space.size))
        J[:, model.space.chain_columns(side)] = per_chain[side]
        blocks.append(J)
    return np.vstack(blocks)


def _labels_for(model: PlaneContactModel, names: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {
        s: np.array([model.plane_names.index(n) for n in v], dtype=int) for s, v in names.items()
    }


def plane_set_report(
    bench: Bench | None = None,
    planes: Sequence[BenchPlane] = (),
    order: Sequence[str] | None = None,
    n_per_plane: int = DEFAULT_RANDOM_POSTURES,
    seed: int = 0,
    finite_differences: bool = True,
    sigmas: ErrorSigmas | None = None,
) -> dict:
    """Identifiability of nested plane sets: the table, then one more plane of ``order`` at a
    time, per chain and for both chains (torso shared).

    Args:
        bench: the table, gripper and feet (default: the default bench).
        planes: the bench's further planes.
        order: the planes in the order they are added, starting with "table" (default: the table
            then ``planes`` in their order).
        n_per_plane: random contact postures per chain and plane (`random_plane_contacts`).
        seed: seed of the posture draws.
        finite_differences: also count the base parameters from a finite-difference regressor.
        sigmas: the error model of `perfect_data_pose_floor` (default: `ErrorSigmas()`).

    Returns:
        {"postures_per_plane", "seed", "posture_kind", "planes": [...], "sets": [{"planes",
        "left" | "right" | "combined": {"n_params", "n_base", "n_base_robot", "n_base_joints_only",
        "n_base_finite_differences", "n_identifiable_alone", "newly_identifiable",
        "unseen_pose_directions", "perfect_data_pose6d", "base_parameters",
        "not_identifiable"}}]}
    """
    bench = bench or Bench()
    by_name = {p.name: p for p in planes}
    order = list(order) if order is not None else [TABLE_PLANE, *by_name]
    if not order or order[0] != TABLE_PLANE:
        raise PlanecalError(f"a plane set starts with {TABLE_PLANE!r}; got {order}")
    unknown = [n for n in order[1:] if n not in by_name]
    if unknown or len(set(order)) != len(order):
        raise PlanecalError(
            f"planes must be distinct names of the bench's planes; got {', '.join(order)}; "
            f"valid: {', '.join([TABLE_PLANE, *by_name])}"
        )
    full = build_model(bench, planes=[by_name[n] for n in order[1:]])
    postures, labels = random_plane_contacts(full, n_per_plane, seed)
    names = {s: np.array(full.plane_names)[labels[s]] for s in labels}
    out: dict = {
        "postures_per_plane": n_per_plane,
        "seed": seed,
        "posture_kind": "random in-limit joint draws projected onto each nominal (unbounded) plane",
        "planes": [_describe(bench, by_name.get(n)) for n in order],
        "sets": [],
    }
    before: dict[str, set[str]] = {}
    for k in range(1, len(order) + 1):
        model = build_model(bench, planes=[by_name[n] for n in order[1:k]])
        keep = {s: np.isin(names[s], order[:k]) for s in names}
        post = {s: postures[s][keep[s]] for s in postures}
        lab = _labels_for(model, {s: names[s][keep[s]] for s in names})
        entry: dict = {"planes": order[:k]}
        fd: dict[str, np.ndarray] = {}  # each chain's finite-difference regressor
        groups = [(s, (s,)) for s in model.chains] + [("combined", tuple(model.chains))]
        for label, sides in groups:
            m = PlaneContactModel({s: model.chains[s] for s in sides})
            P, L = {s: post[s] for s in sides}, {s: lab[s] for s in sides}
            J_x, _ = m.evaluate(P, planes=L).jacobians()
            b = analyse(m, P, planes=L)
            N = null_directions(J_x)
            alone = {m.space.names[i] for i in np.flatnonzero(identifiable_alone(N))}
            plane_cols = [i for i, n in enumerate(m.space.names) if _is_plane_pose(n)]
            r = {
                "n_params": m.space.size,
                "n_base": b.n_base,
                "n_base_joints_only": analyse(m, P, planes=L, joints_only=True).n_base,
                "n_base_robot": b.n_base - numerical_rank(J_x[:, plane_cols], RANK_TOLERANCE),
                "n_identifiable_alone": len(alone),
                "newly_identifiable": sorted(alone - before.get(label, set())) if k > 1 else [],
                "unseen_pose_directions": unseen_pose_directions(m, N, seed=seed),
                "perfect_data_pose6d": perfect_data_pose_floor(m, b, sigmas),
                "base_parameters": list(b.names),
                "not_identifiable": list(b.not_identifiable),
            }
            if finite_differences:
                if len(sides) == 1:
                    fd[label] = finite_difference_regressor(m, P, L)
                r["n_base_finite_differences"] = numerical_rank(_stacked(m, fd))
            before[label] = alone
            entry[label] = r
        out["sets"].append(entry)
    return out


def _describe(bench: Bench, plane: BenchPlane | None) -> dict:
    """Name, pose and outward normal of a plane (None: the table)."""
    if plane is None:
        T, size = bench.table.plane_in_world(), list(bench.table.size_xy_m)
        name = TABLE_PLANE
    else:
        T, size, name = plane.plane_in_world(), list(plane.size_m), plane.name
    return {
        "name": name,
        "center_m": [round(float(v), 6) for v in T[:3, 3]],
        "normal": [round(float(v), 6) + 0.0 for v in T[:3, 2]],
        "size_m": size,
    }
