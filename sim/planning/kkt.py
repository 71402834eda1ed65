"""The small constrained least-squares solver under the whole-body IK."""

from __future__ import annotations

import functools

import numpy as np
from scipy.linalg.lapack import dposv as _dposv

from planecal.sim.vec import norm


def clamped(e: np.ndarray, max_m: float, max_rad: float) -> np.ndarray:
    """Scale the linear and angular parts of a twist down to the given norms."""
    e = e.copy()
    n = norm(e[:3])
    if n > max_m:
        e[:3] *= max_m / n
    n = norm(e[3:])
    if n > max_rad:
        e[3:] *= max_rad / n
    return e


def bounded_kkt(
    H: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """Minimise 0.5 v'Hv - g'v  s.t.  A v = b,  lo <= v <= hi.

    Violated bounds are fixed at the bound and the rest re-solved (a few passes, the KKT matrix
    keeps its size: a fixed variable's row and column become the identity); the equality rows
    get a tiny regularisation so that a clamped leg makes them a stiff penalty, not a singular
    system.
    """
    n, m = H.shape[0], A.shape[0]
    K = np.empty((n + m, n + m))
    K[:n, :n], K[:n, n:], K[n:, :n] = H, A.T, A
    K[n:, n:] = _regularisation(m)
    rhs = np.concatenate((g, b))
    v = np.linalg.solve(K, rhs)[:n]
    fixed = np.zeros(n, dtype=bool)
    lo_tol, hi_tol = lo - 1e-12, hi + 1e-12
    for _ in range(8):
        bad = ~fixed & ((v < lo_tol) | (v > hi_tol))
        if not bad.any():
            break
        idx = np.flatnonzero(bad)
        val = np.clip(v[idx], lo[idx], hi[idx])
        rhs -= K[:, idx] @ val
        K[:, idx] = 0.0
        K[idx, :] = 0.0
        K[idx, idx] = 1.0
        rhs[idx] = val
        fixed |= bad
        v = np.linalg.solve(K, rhs)[:n]
    return v


def diagonal_kkt(
    h: np.ndarray, g: np.ndarray, A: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """`bounded_kkt` for a diagonal ``H = diag(h)`` (the sole projection's: damping and the
    posture pull only), by the Schur complement: ``(A H^-1 A' + 1e-10 I) mu = A H^-1 g - b``, a
    (m, m) system instead of the (n + m, n + m) one, with the same regularisation and the same
    passes over the violated bounds; the same solution to rounding (~1e-16 relative)."""
    AHi = A / h
    S = AHi @ A.T
    S.reshape(-1)[:: S.shape[0] + 1] += 1e-10
    v = (g - A.T @ _spd_solve(S, AHi @ g - b)) / h
    lo_tol, hi_tol = lo - 1e-12, hi + 1e-12
    bad = (v < lo_tol) | (v > hi_tol)
    if not bad.any():
        return v
    free = np.ones(h.shape[0], dtype=bool)
    v_fixed = np.zeros(h.shape[0])
    for _ in range(8):
        v_fixed[bad] = np.clip(v[bad], lo[bad], hi[bad])
        free &= ~bad
        Af, hf, gf = A[:, free], h[free], g[free]
        AHi = Af / hf
        S = AHi @ Af.T
        S.reshape(-1)[:: S.shape[0] + 1] += 1e-10
        v = v_fixed.copy()
        v[free] = (gf - Af.T @ _spd_solve(S, AHi @ gf - (b - A @ v_fixed))) / hf
        bad = free & ((v < lo_tol) | (v > hi_tol))
        if not bad.any():
            break
    return v


def _spd_solve(S: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``S^-1 r`` for a symmetric positive definite ``S`` (LAPACK's Cholesky solve: a fifth of
    ``np.linalg.solve``'s ~12 us of call overhead on a 12 x 12 system)."""
    c, x, info = _dposv(S, r)
    if info != 0:
        raise np.linalg.LinAlgError(f"dposv: leading minor {info} not positive definite")
    return x


@functools.cache
def _regularisation(m: int) -> np.ndarray:
    """The (m, m) block ``-1e-10 I`` of the equality rows (built once per size; read-only)."""
    r = -1e-10 * np.eye(m)
    r.setflags(write=False)
    return r
