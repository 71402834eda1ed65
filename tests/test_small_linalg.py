"""The selection's small-matrix shortcuts give numpy's bits, and the BLAS limit follows imports."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from planecal.calib.design.small_linalg import eigvals_real, inv, logabsdet


@pytest.mark.parametrize("n", [3, 6])
def test_the_shortcuts_have_the_bits_of_numpy(n):
    rng = np.random.default_rng(n)
    signs = np.r_[np.ones(n // 2), -np.ones(n - n // 2)]
    for _ in range(300):
        a = rng.normal(size=(n, n)) * 10.0 ** rng.integers(-6, 6)
        s = a @ a.T
        for m in (a, s, signs[:, None] * s):  # general, symmetric, the exchange's signed form
            assert np.array_equal(inv(m), np.linalg.inv(m))
            assert np.array_equal(eigvals_real(m), np.linalg.eigvals(m).real)
            assert logabsdet(m) == np.linalg.slogdet(m)[1]


def test_a_singular_or_non_finite_matrix_raises_as_numpy_does():
    with pytest.warns(RuntimeWarning), pytest.raises(np.linalg.LinAlgError):
        inv(np.zeros((3, 3)))
    with pytest.warns(RuntimeWarning), pytest.raises(np.linalg.LinAlgError):
        eigvals_real(np.full((6, 6), np.nan))
    assert logabsdet(np.zeros((3, 3))) == -np.inf


def test_the_blas_limit_reaches_a_blas_loaded_after_its_first_use():
    code = (
        "import numpy\n"
        "from planecal.core.blas import single_blas_thread\n"
        "with single_blas_thread(): pass\n"
        "import scipy.linalg\n"
        "from threadpoolctl import threadpool_info\n"
        "with single_blas_thread():\n"
        "    blas = [i for i in threadpool_info() if i['user_api'] == 'blas']\n"
        "print(len(blas), sorted({i['num_threads'] for i in blas}))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    n, threads = out.stdout.split(" ", 1)
    assert int(n) >= 1 and threads.strip() == "[1]"
