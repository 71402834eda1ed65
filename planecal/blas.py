"""One BLAS thread for the posture-selection loops.

The selection algorithms multiply many small or skinny matrices (N_b ~ 114 columns). On the
2-core shared development machine, OpenBLAS's second thread made them 3-6x slower, not faster
(measured: ``A.T @ A`` for A 4500 x 114 took 17-28 ms with 2 threads and 3-7 ms with one), so
they run under ``threadpoolctl``'s limit. Without threadpoolctl this is a no-op.
"""

from __future__ import annotations

import contextlib

try:
    from threadpoolctl import threadpool_limits
except ImportError:  # pragma: no cover - threadpoolctl is a declared dependency
    threadpool_limits = None


def single_blas_thread():
    """Context manager limiting BLAS to one thread (no-op without threadpoolctl)."""
    if threadpool_limits is None:
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")
