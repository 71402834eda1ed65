"""D-optimal continuous weights over a candidate pool, with a Kiefer-Wolfowitz certificate.

Maximise ``log det M(w)``, ``M(w) = sum_i w_i I_i``, over the simplex (w >= 0, sum w = 1): the
relaxation of the paper's IROC weights. With the variance function ``d_i(w) = tr(M(w)^-1 I_i)``
(``sum_i w_i d_i = N_b`` for every w), the Kiefer-Wolfowitz theorem says w is optimal iff
``max_i d_i(w) = N_b``. For ANY w and any design xi (AM-GM on the eigenvalues of
``M(w)^-1/2 M(xi) M(w)^-1/2``):

    (det M(xi) / det M(w))^(1/N_b) <= tr(M(w)^-1 M(xi)) / N_b <= max_i d_i(w) / N_b

so the D-efficiency of w is at least ``N_b / max_i d_i(w) = 1 / (1 + gap)``, with the gap
``max_i d_i / N_b - 1``. A k-subset S is the design xi_S of weight 1/k on each of its points and
``det(sum_{i in S} I_i) = k^N_b det M(xi_S)``, so the 1/sqrt(k) of O1 cancels:

    O1(S) = det M(xi_S)^(1/(2 N_b)) <= det M(w)^(1/(2 N_b)) * sqrt(max_i d_i(w) / N_b)

for every k and every S: `DOptimalDesign.bound_o1` is that proven bound, valid whatever the
convergence, and within a factor sqrt(1 + gap) of the optimum's own O1.

The solver is a randomised exchange in the manner of REX (Harman, Filova & Richtarik 2020),
generalised to rank-3 information matrices: every iteration exchanges weight between pairs of
points drawn from the support and the gamma * N_b points of largest variance, each exchange
with the exact optimal step, then one leading best/worst exchange. An exchange changes M by a
rank-6 term, so ``M^-1`` is updated by Woodbury and the step solves a 1-D concave problem in the
six eigenvalues of that term.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl

from planecal.calib.design.information import CandidateInformation, check_identifiable
from planecal.calib.design.small_linalg import eigvals_real, inv
from planecal.core.blas import single_blas_thread
from planecal.core.errors import PlanecalError

DEFAULT_EFFICIENCY = 0.9999
_SIGNS = np.array([1.0, 1.0, 1.0, -1.0, -1.0, -1.0])


@dataclass(frozen=True)
class DOptimalDesign:
    """Continuous D-optimal weights and their certificate.

    Attributes:
        weights: (N,) design weights on the simplex.
        variance: (N,) ``d_i = tr(M^-1 I_i)`` at the weights.
        logdet: log det M(weights).
        n_base: N_b.
        iterations: exchange iterations run.
        converged: whether the efficiency target was certified.
        seconds: wall time of the solve [s].
    """

    weights: np.ndarray
    variance: np.ndarray
    logdet: float
    n_base: int
    iterations: int
    converged: bool
    seconds: float

    @property
    def max_variance(self) -> float:
        """Largest prediction variance ``max_i d_i`` over the pool (N_b at the optimum)."""
        return float(self.variance.max())

    @property
    def gap(self) -> float:
        """Kiefer-Wolfowitz gap ``max_i d_i / N_b - 1`` (0 at the optimum)."""
        return self.max_variance / self.n_base - 1.0

    @property
    def efficiency_bound(self) -> float:
        """Lower bound on the D-efficiency (det M(w) / det M*)^(1/N_b) = 1 / (1 + gap)."""
        return self.n_base / self.max_variance

    @property
    def o1(self) -> float:
        """O1 of the continuous design itself: det M(w)^(1/(2 N_b))."""
        return float(np.exp(self.logdet / (2 * self.n_base)))

    @property
    def bound_o1(self) -> float:
        """Proven upper bound on the O1 of every subset of the pool, of any size."""
        return self.o1 * float(np.sqrt(self.max_variance / self.n_base))

    @property
    def support(self) -> np.ndarray:
        """Indices of the candidates of non-zero weight."""
        return np.flatnonzero(self.weights > 0)

    def ranking(self) -> np.ndarray:
        """Candidates by decreasing weight; zero weights by decreasing variance d_i."""
        return np.lexsort((-self.variance, -self.weights))

    def to_json_dict(self) -> dict:
        """Report entry: certificate (efficiency bound, Kiefer-Wolfowitz gap), support, O1
        bounds, iterations and time [s]."""
        return {
            "efficiency_bound": self.efficiency_bound,
            "kw_gap": self.gap,
            "max_variance": self.max_variance,
            "n_base": self.n_base,
            "support_size": int(self.support.size),
            "o1_continuous": self.o1,
            "bound_O1": self.bound_o1,
            "iterations": self.iterations,
            "converged": self.converged,
            "seconds": self.seconds,
        }


def certificate(G: np.ndarray, weights: np.ndarray) -> tuple[float, np.ndarray]:
    """(log det M(w), d) for factors G (N, 3, N_b): the Kiefer-Wolfowitz check, by Cholesky."""
    return _certificate(G, _information(G, weights))


def _information(G: np.ndarray, w: np.ndarray) -> np.ndarray:
    """M(w) = sum_i w_i G_i^T G_i, as (sqrt(w) G)^T (sqrt(w) G)."""
    A = (G * np.sqrt(w)[:, None, None]).reshape(-1, G.shape[2])
    return A.T @ A


def _certificate(G: np.ndarray, M: np.ndarray) -> tuple[float, np.ndarray]:
    """`certificate` from M(w) already formed."""
    nb = G.shape[2]
    try:
        L = np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        return -np.inf, np.full(G.shape[0], np.inf)
    X = sl.solve_triangular(L, G.reshape(-1, nb).T, lower=True, check_finite=False)
    d = np.einsum("ij,ij->j", X, X).reshape(G.shape[0], -1).sum(axis=1)
    return float(2 * np.log(np.diag(L)).sum()), d


def d_optimal_weights(
    info: CandidateInformation,
    efficiency: float = DEFAULT_EFFICIENCY,
    gamma: float = 4.0,
    seed: int = 0,
    max_iterations: int = 2000,
) -> DOptimalDesign:
    """D-optimal weights over all candidates, stopped when the efficiency is certified.

    Args:
        info: per-candidate information of the pool (must identify every base parameter).
        efficiency: stop once the certified D-efficiency lower bound reaches this (0..1).
        gamma: each iteration also visits the gamma * N_b candidates of largest variance.
        seed: seed of the random exchange order.
        max_iterations: give up (``converged=False``, certificate still valid) after this.
    """
    if not 0.0 < efficiency < 1.0:
        raise PlanecalError(f"efficiency target must be in (0, 1); got {efficiency}")
    t0 = time.perf_counter()
    G = np.ascontiguousarray(info.G)
    n, _, nb = G.shape
    rng = np.random.default_rng(seed)
    w = np.full(n, 1.0 / n)
    n_lead = int(min(n, max(1, round(gamma * nb))))
    it, converged = 0, False
    with single_blas_thread():
        check_identifiable(info)
        while True:
            M = _information(G, w)  # one product for the check and the inverse
            logdet, d = _certificate(G, M)
            if nb / d.max() >= efficiency:
                converged = True
                break
            if it >= max_iterations:
                break
            it += 1
            Minv = np.linalg.inv(M)
            supp = np.flatnonzero(w > 0)
            lead = np.argpartition(d, n - n_lead)[n - n_lead :]
            pool = np.union1d(lead, supp)
            pairs = [(int(np.argmax(d)), int(supp[np.argmin(d[supp])]))]
            pairs += list(zip(rng.permutation(pool).tolist(), rng.permutation(pool).tolist()))
            for k, l in pairs:
                _exchange(G, w, Minv, k, l)
            w /= w.sum()
    return DOptimalDesign(w, d, logdet, nb, it, converged, time.perf_counter() - t0)


def _exchange(G: np.ndarray, w: np.ndarray, Minv: np.ndarray, k: int, l: int) -> None:
    """Move the optimal weight between candidates k and l; updates w and Minv in place."""
    wk, wl = w[k], w[l]
    if k == l or (wk == 0.0 and wl == 0.0):
        return
    U = G[[k, l]].reshape(6, -1)  # M(a) = M + a U^T diag(+1,+1,+1,-1,-1,-1) U
    MU = U @ Minv
    B = MU @ U.T
    slope = B[0, 0] + B[1, 1] + B[2, 2] - B[3, 3] - B[4, 4] - B[5, 5]  # d_k - d_l at a = 0
    if (wk == 0.0 and slope <= 0.0) or (wl == 0.0 and slope >= 0.0):
        return  # the only feasible direction does not increase log det
    lam = eigvals_real(_SIGNS[:, None] * B)  # log det M(a) - log det M = sum log(1 + a lam)
    a = optimal_step(lam.tolist(), -wk, wl)
    if a == 0.0:
        return
    C = B + np.diag(_SIGNS / a)  # Woodbury: M(a)^-1 = M^-1 - MU^T C^-1 MU
    Minv -= MU.T @ (inv(C) @ MU)
    wk, wl = wk + a, wl - a
    w[k] = wk if wk > 1e-15 else 0.0
    w[l] = wl if wl > 1e-15 else 0.0


def optimal_step(lam: list[float], lo: float, hi: float) -> float:
    """The argmax of the concave ``sum_j log(1 + a lam_j)`` over ``lo <= a <= hi`` (lo <= 0 <= hi).

    Safeguarded Newton on the decreasing derivative, in plain floats (six numbers: numpy's
    per-call overhead would dominate).
    """
    lam = [x for x in lam if x != 0.0]
    if not lam:
        return 0.0

    def slope(a):  # at an end where M(a) is singular: -inf (a > 0) or +inf (a < 0)
        total = 0.0
        for x in lam:
            den = 1.0 + a * x
            if den <= 0.0:
                return -np.inf if a > 0 else np.inf
            total += x / den
        return total

    if slope(hi) >= 0.0:
        return hi
    if slope(lo) <= 0.0:
        return lo
    a = 0.0
    for _ in range(100):
        g = h = 0.0
        for x in lam:
            t = x / (1.0 + a * x)
            g += t
            h += t * t
        if g > 0.0:
            lo = a
        else:
            hi = a
        step = a + g / h
        if not lo < step < hi:
            step = 0.5 * (lo + hi)
        if abs(step - a) <= 1e-15 * max(abs(a), 1e-300) or hi - lo <= 1e-17:
            return step
        a = step
    return a
