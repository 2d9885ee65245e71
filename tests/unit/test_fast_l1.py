"""grasp.fast_l1 (metrics.epsilon_l1) equals the one-qhull epsilon (metrics.epsilon_l1_qhull)
to 1e-12 relative on every kind of formation, and 0 exactly where it is 0."""

import numpy as np
import pytest

from graspdebris.grasp.contacts import primitive_wrenches
from graspdebris.grasp.fast_l1 import L1Evaluator, fast_epsilon_l1
from graspdebris.grasp.metrics import epsilon_l1, epsilon_l1_qhull

REL = 1e-12


def _same(W, v):
    ref = epsilon_l1_qhull(W)
    if ref == 0.0:
        assert v == 0.0
    else:
        assert v > 0.0 and abs(v - ref) <= REL * ref
    return ref


def _random_formation(rng, n, kind):
    p = rng.normal(size=(n, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    nrm = p + 0.3 * rng.normal(size=(n, 3))
    if kind == "coplanar":
        p[:, 2] = 0.0
        nrm[:, 2] = 0.0
    elif kind == "duplicate":
        p[1], nrm[1] = p[0], nrm[0]
    elif kind == "sphere":
        nrm = p.copy()
    return p * rng.uniform(0.5, 2.0), nrm


@pytest.mark.parametrize("kind", ["random", "coplanar", "duplicate", "sphere"])
def test_equals_epsilon_l1_random(kind):
    rng = np.random.default_rng({"random": 1, "coplanar": 2, "duplicate": 3, "sphere": 4}[kind])
    closure = 0
    for t in range(60):
        n = int(rng.integers(2, 7))
        p, nrm = _random_formation(rng, n, kind)
        W = primitive_wrenches(p, nrm, [0.2, 0.5, 1.0][t % 3], [4, 6, 8][t % 3], 2.0)
        closure += _same(W, fast_epsilon_l1(W)) > 0
    if kind != "duplicate":
        assert closure >= 5  # both outcomes exercised


@pytest.mark.parametrize("model", ["soft", "frictionless"])
def test_other_contact_models(model):
    rng = np.random.default_rng(7)
    for _ in range(20):
        p, nrm = _random_formation(rng, int(rng.integers(3, 8)), "random")
        W = primitive_wrenches(p, nrm, 0.5, 8, 1.5, model, 0.05)
        _same(W, fast_epsilon_l1(W))


def test_symmetric_formations():
    # regular tetrahedron on the unit sphere, mu 0.5, 8 edges: 0.343027 (bench_planner's TETRA)
    t = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / np.sqrt(3.0)
    W = primitive_wrenches(t, t, 0.5, 8, 1.0)
    assert _same(W, fast_epsilon_l1(W)) == pytest.approx(0.343027, abs=1e-6)
    o = np.vstack([np.eye(3), -np.eye(3)])  # octahedron: many facets tied with the nearest
    W = primitive_wrenches(o, o, 0.5, 8, 1.0)
    _same(W, fast_epsilon_l1(W))


def test_degenerate_never_raises():
    p = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    W = primitive_wrenches(p, p, 0.5, 8, 1.0)  # 2 antipodal contacts: no torque about x
    assert fast_epsilon_l1(W) == 0.0 == epsilon_l1_qhull(W)
    W1 = primitive_wrenches(p[:1], p[:1], 0.5, 3, 1.0)  # 3 points: fewer than 7
    assert fast_epsilon_l1(W1) == 0.0
    Wd = np.concatenate([W, W], axis=0)  # duplicated contacts
    assert fast_epsilon_l1(Wd) == 0.0
    assert fast_epsilon_l1(np.zeros((4, 8, 6))) == 0.0
    # all wrenches in a half-space (every normal force along +z): rejected before any hull
    q = np.random.default_rng(0).normal(size=(4, 3))
    Wz = primitive_wrenches(q, np.tile([0.0, 0.0, -1.0], (4, 1)), 0.5, 8, 1.0)
    assert fast_epsilon_l1(Wz) == 0.0 == epsilon_l1_qhull(Wz)


def test_evaluator_shares_candidate_supports():
    rng = np.random.default_rng(11)
    pos = rng.normal(size=(40, 3))
    pos /= np.linalg.norm(pos, axis=1, keepdims=True)
    W_all = primitive_wrenches(pos, pos + 0.2 * rng.normal(size=(40, 3)), 0.5, 8, 1.0)
    ev = L1Evaluator(W_all)
    closure = 0
    for _ in range(80):
        idx = rng.choice(40, size=4, replace=False)
        v = ev(idx)
        assert v == fast_epsilon_l1(W_all[idx]) == epsilon_l1(W_all[idx])  # the same bits
        closure += _same(W_all[idx], v) > 0
    assert 5 <= closure <= 75  # both outcomes exercised
