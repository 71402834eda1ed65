"""One BLAS thread for the posture-selection loops.

The selection algorithms multiply many small or skinny matrices (N_b ~ 114 columns). On the
2-core shared development machine, OpenBLAS's second thread made them 3-6x slower, not faster
(measured: ``A.T @ A`` for A 4500 x 114 took 17-28 ms with 2 threads and 3-7 ms with one), so
they run under ``threadpoolctl``'s limit. threadpoolctl is imported where a limit is taken, not
when planecal is imported: its import sets ``KMP_DUPLICATE_LIB_OK`` in the environment.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from threadpoolctl import ThreadpoolController

_CONTROLLERS: dict[int, ThreadpoolController] = {}


def _controller() -> ThreadpoolController:
    """The view threadpoolctl has of the loaded BLAS libraries (finding them walks every loaded
    shared library: 20-60 ms, as much as one chain's D-optimal weights), found again only after a
    module was imported since (an import can load another BLAS: scipy.linalg brings its own)."""
    from threadpoolctl import ThreadpoolController

    n = len(sys.modules)
    if n not in _CONTROLLERS:
        _CONTROLLERS.clear()
        _CONTROLLERS[n] = ThreadpoolController()
    return _CONTROLLERS[n]


def single_blas_thread():
    """Context manager limiting BLAS to one thread, where the work is launched."""
    return _controller().limit(limits=1, user_api="blas")
