"""How fast a free motion may go: the centre of pressure its planned trajectory needs.

A min-jerk joint motion of duration T along a fixed path needs, at each instant, the feet's
wrench ``W_g(q) + W_in(q, q', q'') / T^2`` (gravity, then inertia: velocities scale as 1/T,
accelerations and Coriolis terms as 1/T^2). Its centre of pressure on the floor (the ZMP, angular
momentum included) therefore leaves the static one by a shift that falls as 1/T^2: the shortest
duration keeping that shift under a bound replaces a blunt cap on the body's joint speeds,
which slowed down every motion whether it moved the CoM or not.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from planecal.sim.planning.support import inward_normals

EDGE_MARGIN_M = 0.03
"""Distance [m] the planned centre of pressure keeps inside the support polygon ..."""
NEAR_EDGE_SHIFT_M = 0.003
"""... or, where the static one is nearer the edge than that, the most it may move outwards
[m]: far reaches of the candidate pool stand centimetres from the front edge of the feet, and
the true CoM and the servos' lag are millimetres off the plan (allowing half the static margin
there lost 7 more pool postures in 120 than the old 0.3 rad/s body cap)."""
MAX_DURATION_S = 8.0
"""Longest free motion [s] the bound may ask for (the contact's timeout is 20 s)."""
N_SAMPLES = 20
"""Intervals of the path at which the wrench is evaluated (min-jerk peaks at 21 % and 79 %)."""


def min_jerk(s: float) -> float:
    """Min-jerk time scaling of ``s`` in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s**2)


def floor_cop(wrench_world: pin.Force) -> np.ndarray:
    """(x, y) [m] on the floor z = 0 of a world wrench (moment about the world origin)."""
    f, n = wrench_world.linear, wrench_world.angular
    return np.array([-n[1] / f[2], n[0] / f[2]])


def feet_wrenches(
    model: pin.Model, data: pin.Data, path: list[np.ndarray]
) -> tuple[list[pin.Force], list[pin.Force]]:
    """Gravity and unit-duration inertial world wrenches that the feet apply along ``path``.

    Args:
        model: the floating-base planning model.
        data: a data of ``model``.
        path: configurations at equal steps of the normalised time of a unit-duration motion
            (the min-jerk timing already applied); the ends are at rest.
    """
    h = 1.0 / (len(path) - 1)
    zero = np.zeros(model.nv)
    gravity, inertia = [], []
    for k in range(1, len(path) - 1):
        q = path[k]
        back, ahead = pin.difference(model, path[k - 1], q), pin.difference(model, q, path[k + 1])
        v, a = (back + ahead) / (2 * h), (ahead - back) / h**2
        tau_g = pin.rnea(model, data, q, zero, zero)[:6].copy()
        tau = pin.rnea(model, data, q, v, a)[:6]
        base = pin.XYZQUATToSE3(q[:7])  # rnea leaves data.oMi alone
        gravity.append(base.act(pin.Force(tau_g)))
        inertia.append(base.act(pin.Force(tau - tau_g)))
    return gravity, inertia


def cop_limited_duration(
    model: pin.Model,
    data: pin.Data,
    path: list[np.ndarray],
    max_cop_shift_m: float,
    t_min_s: float,
    support: np.ndarray | None = None,
    edge_margin_m: float = EDGE_MARGIN_M,
) -> float:
    """Shortest duration [s] >= ``t_min_s`` for which the centre of pressure of the planned
    motion stays within ``max_cop_shift_m`` of the static one all along ``path`` and, given
    the ``support`` polygon (CCW, world), at least ``edge_margin_m`` inside it (at most
    `NEAR_EDGE_SHIFT_M` nearer the edge than the static one where that is nearer): a far
    reach whose static CoP is near an edge has less room for the shift. Bisection: the
    shift falls monotonically with the duration."""
    gravity, inertia = feet_wrenches(model, data, path)
    G = np.array([g.vector for g in gravity]).reshape(-1, 6)
    In = np.array([i.vector for i in inertia]).reshape(-1, 6)
    static = _floor_cops(G)
    if support is not None:
        corners = np.asarray(support, dtype=float)
        normals = inward_normals(corners)
        need = np.minimum(edge_margin_m, _margins(corners, normals, static) - NEAR_EDGE_SHIFT_M)

    def fits(T: float) -> bool:
        """All samples at once (`floor_cop`, `polygon_margin_m`: the same arithmetic)."""
        p = _floor_cops(G + In / T**2)
        d = p - static
        if np.any(np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) > max_cop_shift_m):
            return False
        return support is None or not np.any(_margins(corners, normals, p) < need)

    lo, hi = t_min_s, max(t_min_s, 1e-3)
    if fits(lo):
        return lo
    while not fits(hi) and hi < MAX_DURATION_S:
        lo, hi = hi, 2.0 * hi
    for _ in range(20):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if fits(mid) else (mid, hi)
    return min(hi, MAX_DURATION_S)


def _floor_cops(W: np.ndarray) -> np.ndarray:
    """(n, 2) `floor_cop` of (n, 6) world wrenches (linear, angular)."""
    return np.column_stack((-W[:, 4] / W[:, 2], W[:, 3] / W[:, 2]))


def _margins(corners: np.ndarray, normals: np.ndarray, P: np.ndarray) -> np.ndarray:
    """(n,) `polygon_margin_m` of (n, 2) points."""
    return np.min(np.sum(normals * (P[:, None, :] - corners), axis=2), axis=1)


def planned_path(
    model: pin.Model, project, q_start: np.ndarray, q_target: np.ndarray, n: int = N_SAMPLES
) -> list[np.ndarray]:
    """The min-jerk joint path from ``q_start`` to ``q_target`` at ``n`` + 1 equal time steps,
    each configuration projected on the held soles by ``project`` (q -> q)."""
    return [q_start] + [
        project(pin.interpolate(model, q_start, q_target, min_jerk(k / n))) for k in range(1, n + 1)
    ]
