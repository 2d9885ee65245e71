"""What the kernel tests share: bit-for-bit comparison, and whether a matrix product compiled in a
kernel gives numpy's bits on this machine (graspdebris/jit.py: numba's ``@`` calls the same
OpenBLAS routine numpy does for contiguous operands)."""

from __future__ import annotations

import functools

import numpy as np

from graspdebris.jit import compiled, kernel


@kernel
def _product(a, b):
    return a @ b


def same_bits(a, b) -> bool:
    """Bit for bit, apart from NaN payloads (NaN where the other has NaN)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        return False
    na, nb = np.isnan(a), np.isnan(b)
    return bool(np.array_equal(na, nb) and np.array_equal(a[~na].view(np.int64), b[~nb].view(np.int64)))


@functools.cache
def products_match() -> bool:
    """A compiled ``a @ b`` gives numpy's bits for the small contiguous shapes the kernels use
    (3 x 3, (n, 3) x (3, 3), (3, 3) x (3,), (6, 3n) x (3n,)) on 2,000 random draws each."""
    mm = compiled(_product)
    if mm is None:
        return True  # nothing compiled: the Python path's own bits
    rng = np.random.default_rng(20261225)
    for sa, sb in (((3, 3), (3, 3)), ((3,), (3, 3)), ((3, 3), (3,)), ((4, 3), (3, 3)), ((6, 12), (12,)), ((3,), (3,))):
        for _ in range(2000):
            a, b = rng.normal(size=sa), rng.normal(size=sb)
            if not same_bits(mm(a, b), a @ b):
                return False
    return True


def assert_same(compiled_value, python_value, products: bool = False) -> None:
    """Bit for bit; a kernel with matrix products (``products``) where this machine's compiled
    products are not numpy's (``products_match``): to the last few bits (rtol 1e-12)."""
    if not products or products_match():
        assert same_bits(compiled_value, python_value), (compiled_value, python_value)
    else:
        np.testing.assert_allclose(compiled_value, python_value, rtol=1e-12, atol=1e-300, equal_nan=True)
