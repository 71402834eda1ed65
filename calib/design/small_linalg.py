"""numpy's inverse and eigenvalues of one small matrix, without numpy's per-call checks.

The exchange loops of the selection invert and diagonalise thousands of 3x3 and 6x6 matrices,
where ``np.linalg``'s wrappers (argument checks, an ``errstate`` context, type dispatch) cost
more than LAPACK itself. These call the same LAPACK kernels numpy calls (its ``_umath_linalg``
ufuncs, with the signatures ``np.linalg`` picks for float64), so the results have the same bits;
a result that is not finite (a singular matrix, no convergence, a non-finite input) goes back
through ``np.linalg``, which raises its usual `numpy.linalg.LinAlgError` (after numpy's
floating-point warning of the first call: no ``errstate`` context here, it costs as much as the
3x3 inverse).
"""

from __future__ import annotations

import numpy as np
from numpy.linalg import _umath_linalg

__all__ = ["eigvals_real", "inv", "logabsdet"]


def inv(a: np.ndarray) -> np.ndarray:
    """``np.linalg.inv(a)`` for a float64 square matrix (same bits)."""
    out = _umath_linalg.inv(a, signature="d->d")
    if not np.isfinite(out).all():
        return np.linalg.inv(a)
    return out


def eigvals_real(a: np.ndarray) -> np.ndarray:
    """The real parts of ``np.linalg.eigvals(a)`` for a float64 square matrix (same bits)."""
    w = _umath_linalg.eigvals(a, signature="d->D")
    if not np.isfinite(w).all():
        return np.linalg.eigvals(a).real
    return w.real


def logabsdet(a: np.ndarray) -> float:
    """``np.linalg.slogdet(a)[1]`` for a float64 square matrix (same bits; no error to raise:
    a singular matrix gives -inf, as there)."""
    return float(_umath_linalg.slogdet(a, signature="d->dd")[1])
