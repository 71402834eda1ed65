"""DETMAX (Mitchell 1974): exchange search for the k-subset of largest det, from random starts.

From a k-point design, an excursion of length L adds, one at a time, the L candidates that
raise log det the most, then removes, one at a time, the L design points whose loss is least.
If the k-point design reached is better, it is kept and L goes back to 1; otherwise the
excursion failed and L grows by one. A run stops when an excursion of ``max_excursion`` fails.
Mitchell's failure set F serves to lengthen excursions past designs already known to fail;
with add-first excursions and greedy moves it amounts to this growing L, and it is what keeps
the search from cycling (the literal F rule revisits the same two designs forever when the
best removal undoes the best addition).

Adding or removing candidate j changes the information by ``+-G_j^T G_j`` (rank 3), so the log
det change is ``log det(I_3 +- H_j)`` with ``H_j = G_j M^-1 G_j^T`` (matrix determinant lemma),
and ``M^-1`` and every ``H_j`` are updated by Woodbury (Sherman-Morrison for a rank-3 term) in
O(N N_b) instead of refactorising. A start that does not identify every direction is handled by
a tiny ridge ``eps I`` that the updates carry along; the reported O1 is exact.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from planecal.calib.design.information import CandidateInformation
from planecal.calib.design.small_linalg import inv, logabsdet
from planecal.core.blas import single_blas_thread
from planecal.core.errors import PlanecalError

DEFAULT_RESTARTS = 10
DEFAULT_MAX_EXCURSION = 4
MAX_EXCURSIONS = 10_000
"""Safety stop of one run (never reached in the tests; a run takes a few hundred)."""
RIDGE = 1e-6
"""Ridge on M, relative to its mean diagonal: keeps the rank-3 updates well-conditioned when a
random start is singular, so that excursions can climb out of it; exact O1 is judged without
it."""


@dataclass(frozen=True)
class DetmaxRun:
    """One DETMAX run from one random start.

    Attributes:
        seed: seed of its random start.
        indices: (k,) the candidates chosen, sorted.
        o1: exact O1 of that subset.
        history: O1 of the current design after each improving excursion (start first).
        excursions: excursions tried.
        updates: rank-3 updates made (adds + removes).
    """

    seed: int
    indices: np.ndarray
    o1: float
    history: list[float] = field(default_factory=list)
    excursions: int = 0
    updates: int = 0


@dataclass(frozen=True)
class DetmaxResult:
    """Best of several DETMAX runs at the same k."""

    k: int
    runs: list[DetmaxRun]
    seconds: float

    @property
    def best(self) -> DetmaxRun:
        """The run of highest O1."""
        return max(self.runs, key=lambda r: r.o1)

    @property
    def o1_values(self) -> np.ndarray:
        """(restarts,) O1 of each run, in run order."""
        return np.array([r.o1 for r in self.runs])

    @property
    def spread(self) -> float:
        """Best minus worst O1 over the runs."""
        return float(self.o1_values.max() - self.o1_values.min())

    def to_json_dict(self) -> dict:
        """Report entry: best, worst and median O1, spread, time [s], the best subset."""
        v = self.o1_values
        return {
            "k": self.k,
            "best_O1": float(v.max()),
            "spread": self.spread,
            "worst_O1": float(v.min()),
            "median_O1": float(np.median(v)),
            "restarts": len(self.runs),
            "seconds": self.seconds,
            "mean_excursions": float(np.mean([r.excursions for r in self.runs])),
            "runs_O1": v.tolist(),
            "best_indices": self.best.indices.tolist(),
        }


class _Design:
    """A design (mask) with M^-1 and H_j = G_j M^-1 G_j^T for every candidate."""

    def __init__(self, G: np.ndarray, mask: np.ndarray, ridge: float, with_h: bool = True):
        self.G, self.mask = G, mask.copy()
        nb = G.shape[2]
        A = G[mask].reshape(-1, nb)
        self.Minv = np.linalg.inv(A.T @ A + ridge * np.eye(nb))
        self.logdet = -np.linalg.slogdet(self.Minv)[1]
        if with_h:
            self.complete()

    def complete(self) -> _Design:
        """Compute every H_j (N rank-3 products: `__init__` defers them with ``with_h=False``
        for a design that may only be judged by its log det)."""
        n, r, nb = self.G.shape
        X = (self.G.reshape(-1, nb) @ self.Minv).reshape(n, r, nb)
        self.H = np.einsum("nia,nja->nij", X, self.G)
        return self

    def copy(self) -> _Design:
        out = object.__new__(_Design)
        out.G, out.mask, out.Minv, out.H, out.logdet = (
            self.G,
            self.mask.copy(),
            self.Minv.copy(),
            self.H.copy(),
            self.logdet,
        )
        return out

    def best_add(self) -> int:
        gain = _logdet3(np.eye(3) + self.H)
        gain[self.mask] = -np.inf
        return int(np.argmax(gain))

    def best_remove(self) -> int:
        keep = _logdet3(np.eye(3) - self.H)
        keep[~self.mask] = -np.inf
        return int(np.argmax(keep))

    def update(self, j: int, sign: float, last: bool = False) -> None:
        """Add (sign +1) or remove (-1) candidate j: M <- M + sign G_j^T G_j. ``last``: only
        the mask and log det follow (the design is judged, then dropped or refactorised:
        `detmax_run`), not M^-1 nor the H_j, which cost N rank-3 products."""
        n, r, nb = self.G.shape
        U = self.G[j]
        MU = self.Minv @ U.T
        C = np.eye(3) + sign * (U @ MU)
        self.logdet += logabsdet(C)
        self.mask[j] = sign > 0
        if last:
            self.Minv = self.H = None  # type: ignore[assignment]  # stale: never read again
            return
        Ci = inv(C)
        P = (self.G.reshape(-1, nb) @ MU).reshape(n, r, 3)
        self.Minv -= sign * (MU @ Ci @ MU.T)
        self.H -= sign * ((P @ Ci) @ P.transpose(0, 2, 1))


def _logdet3(A: np.ndarray) -> np.ndarray:
    """Log det of (N, 3, 3) matrices, -inf where det <= 0 (closed form: faster than slogdet)."""
    det = (
        A[:, 0, 0] * (A[:, 1, 1] * A[:, 2, 2] - A[:, 1, 2] * A[:, 2, 1])
        - A[:, 0, 1] * (A[:, 1, 0] * A[:, 2, 2] - A[:, 1, 2] * A[:, 2, 0])
        + A[:, 0, 2] * (A[:, 1, 0] * A[:, 2, 1] - A[:, 1, 1] * A[:, 2, 0])
    )
    out = np.full(len(det), -np.inf)
    pos = det > 0
    out[pos] = np.log(det[pos])
    return out


def detmax_run(
    info: CandidateInformation,
    k: int,
    seed: int = 0,
    max_excursion: int = DEFAULT_MAX_EXCURSION,
    start=None,
) -> DetmaxRun:
    """One DETMAX search for a k-subset from a seeded uniformly random k-subset, or from the
    k candidates ``start`` (then ``seed`` is unused)."""
    G = np.ascontiguousarray(info.G)
    n = G.shape[0]
    mask = np.zeros(n, dtype=bool)
    if start is None:
        mask[np.random.default_rng(seed).choice(n, size=k, replace=False)] = True
    else:
        mask[np.asarray(start, dtype=int)] = True
        if mask.sum() != k:
            raise PlanecalError(
                f"a DETMAX start needs {k} distinct candidates; got {int(mask.sum())}"
            )
    ridge = RIDGE * float(np.einsum("nia,nia->", G, G)) / (n * info.n_base)
    cur = _Design(G, mask, ridge)
    history = [info.o1(np.flatnonzero(cur.mask))]
    limit, excursions, updates = 1, 0, 0
    while limit <= min(max_excursion, n - k) and excursions < MAX_EXCURSIONS:
        excursions += 1
        trial = cur.copy()
        for _ in range(limit):
            trial.update(trial.best_add(), +1.0)
        for i in range(limit):
            trial.update(trial.best_remove(), -1.0, last=i == limit - 1)
        updates += 2 * limit
        # The rank-3 updates pick the moves; a fresh factorisation judges them: near-singular
        # designs (a random start often is one) make the updated log-det drift without bound.
        fresh = _Design(G, trial.mask, ridge, with_h=False) if trial.logdet > cur.logdet else None
        if fresh is not None and fresh.logdet > cur.logdet + 1e-10 * max(1.0, abs(cur.logdet)):
            cur, limit = fresh.complete(), 1
            history.append(info.o1(np.flatnonzero(cur.mask)))
        else:
            limit += 1
    idx = np.flatnonzero(cur.mask)
    return DetmaxRun(seed, idx, info.o1(idx), history, excursions, updates)


def detmax(
    info: CandidateInformation,
    k: int,
    restarts: int = DEFAULT_RESTARTS,
    seed: int = 0,
    max_excursion: int = DEFAULT_MAX_EXCURSION,
    progress=None,
) -> DetmaxResult:
    """Best of ``restarts`` DETMAX runs at subset size k (run r uses seed ``seed + r``).

    Args:
        info: per-candidate information of the pool.
        k: subset size, ceil(N_b / 3) <= k <= N.
        restarts: independent random starts.
        seed: seed of the first start.
        max_excursion: longest excursion (points away from k) before a run stops.
        progress: optional callable, called with no argument after each run (tqdm update).
    """
    if not info.min_postures <= k <= info.n_candidates:
        raise PlanecalError(
            f"DETMAX subset size must be in {info.min_postures}.."
            f"{info.n_candidates} (ceil(N_b/3) to the pool size); got {k}"
        )
    if restarts < 1 or max_excursion < 1:
        raise PlanecalError(
            f"restarts and max_excursion must be >= 1; got {restarts}, {max_excursion}"
        )
    t0 = time.perf_counter()
    runs = []
    with single_blas_thread():
        for r in range(restarts):
            runs.append(detmax_run(info, k, seed + r, max_excursion))
            if progress:
                progress()
    return DetmaxResult(k, runs, time.perf_counter() - t0)
