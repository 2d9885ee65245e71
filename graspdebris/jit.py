"""Compiled per-tick kernels: numba's ``njit`` for the control loop's float passes over the agents.

A control tick of the servicer's loop is some 80 small numpy and Python calls on arrays of a
few rows (docs/decisions.md#compiled-kernels); a kernel is one of those float passes written as
loops over plain arrays and compiled. Rules every kernel keeps (its unit test checks them on
random inputs, NaN and inf included):

* the same floating-point operations in the same order as the Python path it replaces, so the
  same bits (numba compiles without fast-math: no reassociation, no fused multiply-add unless a
  kernel asks for one: agent/actuator_kernels.py and sim/attitude_kernels.py write their small
  products as OpenBLAS's own small-matrix arithmetic, a chain of fused multiply-adds over k from
  0.0, and use it only where a check on the machine, once per process and agent count, finds it
  gives the BLAS calls' bits; elsewhere they call BLAS);
* a matrix product (``a @ b``) may be inside a kernel where numpy's operands are contiguous:
  numba calls BLAS (gemm, gemv, dot) from scipy's bundled OpenBLAS, numpy from its own, and the
  two builds give the same bits for these small shapes on the project's machine (0 differences
  in 35,000 random products); ``products_match`` checks it in each process, and a kernel with
  products is used only where it holds (``with_fma``, through which all of them are compiled). A
  strided operand is not the same: numpy then sums in its own loop, numba copies it and calls BLAS. ``einsum`` and ``linalg`` stay in numpy, outside the kernel (their summation order
  is numpy's, not a loop's);
* the Python path stays, as the reference the tests compare with and the path taken where
  numba is missing or ``GRASPDEBRIS_NO_JIT`` is set to anything but ``0`` or empty;
* a kernel reads no global imported from another module: numba freezes globals at compile
  time and its disk cache checks only the kernel's own file, so a constant changed elsewhere
  would keep its old value in the cached kernel; such constants come in as arguments
  (tests/unit/test_jit.py checks every kernel module).

The cache is written beside the module (``__pycache__``), else numba's user cache
(``NUMBA_CACHE_DIR`` or ``~/.cache/numba``); where neither is writable each process compiles
its kernels again (a few seconds).

``kernel(f)`` marks a function; ``compiled(k)`` gives the callable to use (numba's dispatcher,
compiled on its first call and cached on disk beside the module, or ``None`` without numba:
the caller keeps its Python path). numba is imported only when a kernel is first asked for.
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np

_numba = None  # the module once imported; False: not available or switched off


def enabled() -> bool:
    """numba is installed and ``GRASPDEBRIS_NO_JIT`` is not set (imports numba the first time)."""
    global _numba
    if _numba is None:
        if os.environ.get("GRASPDEBRIS_NO_JIT", "").strip() not in ("", "0"):
            _numba = False
        else:
            try:
                import numba
            except ImportError:
                _numba = False
            else:
                _numba = numba
    return _numba is not False


class Kernel:
    """A function to compile (``py_func``: the same function in Python, what the tests run).
    error_model "python": a float division by zero raises (the Python path's floats); "numpy":
    inf or NaN (a kernel that replaces operations on numpy arrays)."""

    def __init__(self, f: Callable, error_model: str = "python"):
        self.py_func = f
        self.error_model = error_model
        self._compiled = None
        self.__doc__, self.__name__ = f.__doc__, f.__name__

    def get(self) -> Callable | None:
        if not enabled():
            return None
        if self._compiled is None:
            try:  # cached beside the module (or in the user's cache where that is read-only)
                self._compiled = _numba.njit(cache=True, nogil=True, error_model=self.error_model)(self.py_func)
            except RuntimeError:  # no cache location at all: compiled in each process
                self._compiled = _numba.njit(nogil=True, error_model=self.error_model)(self.py_func)
        return self._compiled


def kernel(f: Callable | None = None, *, error_model: str = "python"):
    """``@kernel`` or ``@kernel(error_model="numpy")``: the function as a :class:`Kernel`."""
    if f is None:
        return lambda g: Kernel(g, error_model)
    return Kernel(f, error_model)


def compiled(k: Kernel) -> Callable | None:
    """The compiled kernel, or None (no numba, or GRASPDEBRIS_NO_JIT): use the Python path."""
    return k.get()


_fma_intrinsic = None  # numba's fused multiply-add, once made (with_fma)


def with_fma(namespace: dict, k: Kernel):
    """``compiled(k)`` for a kernel with matrix products that calls its module's ``_fma(a, b, c)``:
    that global (a stand-in that raises, in Python) becomes numba's fused multiply-add (llvm.fma:
    a * b + c rounded once) first, made once per process; None where ``compiled`` gives None or
    where ``products_match`` does not hold (the caller then takes its path without the kernel).
    namespace: the kernel module's ``globals()`` (numba reads the kernel's globals from there)."""
    global _fma_intrinsic
    if not enabled() or not products_match():
        return None
    if _fma_intrinsic is None:
        from numba import types
        from numba.extending import intrinsic

        @intrinsic
        def fma(typingctx, a, b, c):
            sig = types.float64(types.float64, types.float64, types.float64)
            return sig, lambda context, builder, signature, args: builder.fma(*args)

        _fma_intrinsic = fma
    namespace["_fma"] = _fma_intrinsic
    return compiled(k)


def awkward_floats(rng, shape, nonfinite: bool):
    """Random floats for the machine checks of the kernels that copy a library's summation order
    (many magnitudes, 3% zeros, 3% negative zeros; with ``nonfinite`` 1% inf and 1% NaN)."""
    x = rng.standard_normal(shape) * np.exp(rng.uniform(-6.0, 6.0, shape))
    u = rng.random(shape)
    x[u < 0.03] = 0.0
    x[(u >= 0.03) & (u < 0.06)] = -0.0
    if nonfinite:
        x[(u >= 0.06) & (u < 0.07)] = np.inf
        x[(u >= 0.07) & (u < 0.08)] = np.nan
    return x


def same_bits(a, b) -> bool:
    """a and b hold the same floats bit for bit (NaN where the other has NaN, any payload)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        return False
    na, nb = np.isnan(a), np.isnan(b)
    return bool(np.array_equal(na, nb) and np.array_equal(a[~na].view(np.int64), b[~nb].view(np.int64)))


@kernel
def _product(a, b):  # pragma: no cover (compiled)
    return a @ b


_products = None  # products_match's answer, once per process


def products_match() -> bool:
    """A compiled ``a @ b`` gives numpy's bits on this machine, for the small contiguous shapes the
    kernels use (3 x 3, (n, 3) x (3, 3), (3, 3) x (3,), (6, 12) x (12,), (3,) x (3,); 300 random
    draws each, zeros, signed zeros, inf and NaN among them). numba's products call scipy's bundled
    OpenBLAS, numpy's its own (two builds, of different releases here: 0.3.30 and 0.3.31); where
    they sum differently the kernels with products are not used (``with_fma``). Checked once per
    process (about 70 ms); ``GRASPDEBRIS_JIT_PRODUCTS=0`` answers False (to test that path)."""
    global _products
    if _products is None:
        f = compiled(_product)
        if f is None or os.environ.get("GRASPDEBRIS_JIT_PRODUCTS", "").strip() == "0":
            _products = False
        else:
            rng = np.random.default_rng(20261225)
            with np.errstate(all="ignore"):
                _products = _products_agree(f, rng)
    return _products


def _products_agree(f, rng) -> bool:
    for sa, sb in (((3, 3), (3, 3)), ((3,), (3, 3)), ((3, 3), (3,)), ((4, 3), (3, 3)), ((7, 3), (3, 3)),
                   ((6, 12), (12,)), ((3,), (3,))):
        for d in range(300):
            a, b = awkward_floats(rng, sa, d % 4 == 0), awkward_floats(rng, sb, d % 4 == 0)
            if not same_bits(f(a, b), a @ b):
                return False
    return True
