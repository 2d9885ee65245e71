"""graspdebris/jit.py: numba's kernels on by default, off with GRASPDEBRIS_NO_JIT=1 (the Python
paths then run: the actuators' float passes give the same tick)."""

from __future__ import annotations

import os
import subprocess
import sys

_PROBE = ("from graspdebris.jit import enabled; from graspdebris.agent.actuators import Actuators; "
          "from graspdebris.agent.model import AgentModel; import numpy as np; "
          "a = Actuators(AgentModel(wheel_torque=0.1, wheel_momentum=1.0), 2, 0.02); "
          "f, t, c = a(np.array([[0.1, 0.0, 5.0], [0.0, 0.1, 4.0]]), np.zeros((2, 3)), np.stack([np.eye(3)] * 2)); "
          "print(enabled(), a._wheels_k is not None, repr(f.tolist()), repr(a.propellant_used.tolist()))")


def _probe(no_jit: str | None) -> list[str]:
    env = {k: v for k, v in os.environ.items() if k != "GRASPDEBRIS_NO_JIT"}
    if no_jit is not None:
        env["GRASPDEBRIS_NO_JIT"] = no_jit
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, check=True)
    return out.stdout.split(" ", 2)


def test_kernels_on_by_default_and_off_with_the_switch():
    on, off, zero = _probe(None), _probe("1"), _probe("0")
    assert on[:2] == ["True", "True"] and zero[:2] == ["True", "True"]
    assert off[:2] == ["False", "False"]
    assert on[2] == off[2]  # the same applied forces and propellant from either path


def test_kernels_read_no_imported_globals():
    """A kernel's constants from another module come in as arguments (graspdebris/jit.py: numba
    freezes globals at compile time and its cache checks only the kernel's own file)."""
    import ast
    from pathlib import Path

    import graspdebris

    modules = sorted(Path(graspdebris.__file__).parent.rglob("*_kernels.py"))
    assert len(modules) >= 6
    for path in modules:
        tree = ast.parse(path.read_text())
        imported = set()
        for node in tree.body:
            if isinstance(node, ast.ImportFrom) and node.module != "__future__":
                imported |= {a.asname or a.name for a in node.names}
            elif isinstance(node, ast.Import):
                imported |= {(a.asname or a.name).split(".")[0] for a in node.names}
        imported -= {"np", "numpy", "math", "kernel", "compiled"}  # numba types them itself
        for fn in tree.body:
            if not isinstance(fn, ast.FunctionDef):
                continue
            decorated = any((isinstance(d, ast.Name) and d.id == "kernel")
                            or (isinstance(d, ast.Call) and getattr(d.func, "id", "") == "kernel")
                            for d in fn.decorator_list)
            if decorated:
                used = {n.id for n in ast.walk(fn) if isinstance(n, ast.Name)}
                assert not used & imported, f"{path.name}:{fn.name} reads {sorted(used & imported)}"


def test_compiled_products_give_numpys_bits_here():
    """The premise of the kernels with matrix products inside (graspdebris/jit.py): numba's ``@``
    (scipy's bundled OpenBLAS) gives numpy's bits (its own OpenBLAS) for the kernels' small
    contiguous shapes. Measured on the project's machine: 0 differences in 35,000 random products,
    and a strided operand differs (numpy then sums in its own loop). Where a machine's two BLAS
    differ ``products_match`` says so and the kernels with products are not used (``with_fma``
    gives None): the warning says the loop runs slower there, with the same results."""
    import warnings

    import numpy as np
    import pytest

    from graspdebris.jit import _product, compiled, products_match

    f = compiled(_product)
    if f is None:
        pytest.skip("numba missing or GRASPDEBRIS_NO_JIT")
    if not products_match():
        warnings.warn("compiled matrix products differ from numpy's in the last bits on this machine: the kernels "
                      "with products are off", stacklevel=1)
    a = np.arange(9.0).reshape(3, 3) / 7.0
    np.testing.assert_allclose(f(a, a), a @ a, rtol=1e-15)
    b = np.random.default_rng(3).normal(size=(4, 3, 3))[:, :, 2]  # strided: numpy's own loop, not BLAS
    np.testing.assert_allclose(f(b, a), b @ a, rtol=1e-13)


def test_without_matching_products_the_product_kernels_are_off():
    """GRASPDEBRIS_JIT_PRODUCTS=0 (what a machine whose two BLAS differ gets): every kernel with
    matrix products is refused (their callers take the paths without them), the others compile."""
    code = ("from graspdebris.jit import products_match, compiled; "
            "from graspdebris.agent.actuator_kernels import fused_tick; from graspdebris.agent.sensor_kernels import fused_seen_step; "
            "from graspdebris.sim.attitude_kernels import fused_attitude_pass; from graspdebris.sim.hold_kernels import fused_hold_tick; "
            "from graspdebris.sim.kinematics_kernels import fused_truth_read; from graspdebris.sim.collision_kernels import moves; "
            "print(products_match(), [f() is None for f in (fused_tick, fused_seen_step, fused_attitude_pass, fused_hold_tick, "
            "fused_truth_read)], compiled(moves) is None)")
    env = {k: v for k, v in os.environ.items() if k != "GRASPDEBRIS_NO_JIT"}
    off = subprocess.run([sys.executable, "-c", code], env={**env, "GRASPDEBRIS_JIT_PRODUCTS": "0"}, capture_output=True,
                         text=True, check=True).stdout.split()
    assert off == ["False", "[True,", "True,", "True,", "True,", "True]", "False"]


def test_kernels_with_products_are_compiled_only_through_with_fma():
    """A kernel with a matrix product inside (``@``, ``.dot``) must not run where the compiled
    products are not numpy's: the package compiles each such kernel only through
    ``with_fma(globals(), kernel)`` (which checks ``products_match``), never with ``compiled``."""
    import ast
    import pathlib

    root = pathlib.Path(__file__).resolve().parents[2] / "graspdebris"
    trees = {p: ast.parse(p.read_text()) for p in root.rglob("*.py")}
    with_products = set()
    for tree in trees.values():
        for f in ast.walk(tree):
            if isinstance(f, ast.FunctionDef) and any(
                    getattr(d, "id", None) == "kernel" or getattr(getattr(d, "func", None), "id", None) == "kernel"
                    for d in f.decorator_list):
                if any(isinstance(n, ast.BinOp) and isinstance(n.op, ast.MatMult) or
                       isinstance(n, ast.Attribute) and n.attr in ("dot", "matmul") for n in ast.walk(f)):
                    with_products.add(f.name)
    with_products.discard("_product")  # (jit.py's own: the products_match check itself)
    assert {"hold_tick", "servicer_tick", "attitude_pass", "seen_step", "truth_read"} <= with_products
    through, direct = set(), []
    for p, tree in trees.items():
        for c in ast.walk(tree):
            if isinstance(c, ast.Call) and getattr(c.func, "id", None) in ("with_fma", "compiled") and c.args:
                name = c.args[-1]
                name = getattr(name, "id", None) or getattr(name, "attr", None)
                if name in with_products:
                    (through.add(name) if c.func.id == "with_fma" else direct.append(f"{p.name}: compiled({name})"))
    assert not direct
    assert through == with_products
