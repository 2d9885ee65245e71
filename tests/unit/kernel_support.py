"""What the kernel tests share: bit-for-bit comparison, and whether a matrix product compiled in a
kernel gives numpy's bits on this machine (graspdebris/jit.py ``products_match``: numba's ``@``
calls scipy's bundled OpenBLAS, numpy its own)."""

from __future__ import annotations

import numpy as np

from graspdebris.jit import same_bits  # noqa: F401 (the kernel tests' bit-for-bit comparison)


def products_match() -> bool:
    """graspdebris.jit.products_match (True where nothing is compiled: the Python path's own bits)."""
    from graspdebris.jit import enabled
    from graspdebris.jit import products_match as match

    return match() if enabled() else True


def assert_same(compiled_value, python_value, products: bool = False) -> None:
    """Bit for bit; a kernel with matrix products (``products``) where this machine's compiled
    products are not numpy's (``products_match``): to the last few bits (rtol 1e-12)."""
    if not products or products_match():
        assert same_bits(compiled_value, python_value), (compiled_value, python_value)
    else:
        np.testing.assert_allclose(compiled_value, python_value, rtol=1e-12, atol=1e-300, equal_nan=True)


def _products_off() -> bool:
    from graspdebris.jit import enabled
    from graspdebris.jit import products_match as match

    return enabled() and not match()


# the kernels with matrix products inside are off where this machine's compiled products are not
# numpy's (graspdebris/jit.py with_fma): their tests have nothing to run there
needs_products = __import__("pytest").mark.skipif(_products_off(), reason="compiled products differ from numpy's here: "
                                                  "the kernels with products are off (graspdebris/jit.py)")
