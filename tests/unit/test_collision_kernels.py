"""The collision monitor's compiled move test (sim/collision_kernels.py) gives the Python path's bits,
and the mesh clearance query answers the same either way."""

import numpy as np
import pytest

from graspdebris.jit import compiled
from graspdebris.sim import collision_kernels as ck
from graspdebris.sim.collision import MeshClearance

from kernel_support import same_bits


def _python_moves(c, last, half, distance):
    d = c - last
    moved = np.sqrt((d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) + d[:, 2] * d[:, 2])
    return moved, distance - moved, bool((moved < half).all())


def test_moves_are_the_python_paths_bits():
    f = compiled(ck.moves)
    if f is None:
        pytest.skip("numba missing or GRASPDEBRIS_NO_JIT")
    rng = np.random.default_rng(7)
    for k in range(3000):
        n = int(rng.integers(0, 9))
        c = rng.normal(0.0, 10.0 ** rng.uniform(-3, 2), (n, 3))
        last = c + rng.normal(0.0, 10.0 ** rng.uniform(-9, -1), (n, 3))
        half = np.abs(rng.normal(0.0, 10.0 ** rng.uniform(-4, 0), n))
        distance = np.abs(rng.normal(0.0, 1.0, n))
        if k % 3 == 0 and n:
            for a in (c, last, half):
                a.reshape(-1)[rng.integers(a.size)] = rng.choice([np.nan, np.inf, -np.inf, -0.0])
        if k % 5 == 0:
            half[:] = -np.inf  # before the first query
        moved, lower = np.empty(n), np.empty(n)
        clear = f(c, last, half, distance, moved, lower)
        m_py, l_py, clear_py = _python_moves(c, last, half, distance)
        assert clear == clear_py
        assert same_bits(moved, m_py) and same_bits(lower, l_py)


def test_clearance_query_answers_the_same_compiled_or_not():
    """A unit cube, two bodies: far, then one moved near the surface (a fresh exact query)."""
    import trimesh

    box = trimesh.creation.box((1.0, 1.0, 1.0))
    a, b = MeshClearance(box.vertices, box.faces, 0.1, 2), MeshClearance(box.vertices, box.faces, 0.1, 2)
    b._moves = None  # the Python path
    path = [np.array([[2.0, 0, 0], [0, 0, 3.0]]), np.array([[2.0, 0, 0], [0, 0, 3.0]]),
            np.array([[1.9, 0, 0], [0, 0, 3.0]]), np.array([[0.55, 0, 0], [0, 0, 2.9]])]
    for c in path:
        da, db = a.query(c), b.query(c)
        assert same_bits(da, db)
    assert da[0] == pytest.approx(0.05) and a.queries == b.queries


def test_all_at_least_and_agent_pair_as_numpy_says():
    f, g = compiled(ck.all_at_least), compiled(ck.agent_pair)
    if f is None:
        pytest.skip("numba missing or GRASPDEBRIS_NO_JIT")
    rng = np.random.default_rng(8)
    for k in range(2000):
        v = rng.normal(0.2, 0.1, int(rng.integers(0, 6)))
        if k % 4 == 0 and v.size:
            v[rng.integers(v.size)] = rng.choice([np.nan, np.inf, -np.inf])
        assert f(v, 0.1) == bool((v >= 0.1).all())
        geom2agent = np.full(12, -1)
        geom2agent[rng.choice(12, 3, replace=False)] = np.arange(3)
        pairs = rng.integers(0, 12, (int(rng.integers(1, 6)), 2)).astype(np.int32)
        assert g(pairs, geom2agent) == bool(geom2agent[pairs].min(axis=1).max() >= 0)


def test_clear_says_what_query_would():
    """``clear`` is True exactly where ``query``'s answer is all >= radius without a fresh query."""
    import trimesh

    box = trimesh.creation.box((1.0, 1.0, 1.0))
    for moves in (True, False):
        m = MeshClearance(box.vertices, box.faces, 0.1, 2)
        if not moves:
            m._moves = None
        c = np.array([[2.0, 0, 0], [0, 0, 3.0]])
        assert not m.clear(c)  # no query yet
        m.query(c)
        assert m.clear(c) and m.clear(c + 0.2)  # margins 0.7 and 1.2: a 0.35 m move is safe
        assert not m.clear(c + np.array([[-1.2, 0, 0], [0, 0, 0]]))  # within half the margin no more
