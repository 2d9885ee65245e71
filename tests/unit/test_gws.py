"""Exact Linf machinery against the explicit Minkowski-sum hull (GraspIt!'s method).

Small cases only (2-4 contacts, few edges) so the explicit hull takes milliseconds.
"""

from __future__ import annotations

import numpy as np
import pytest

from graspdebris.grasp import gws as G
from graspdebris.grasp import metrics as M
from graspdebris.grasp.contacts import primitive_wrenches
from graspdebris.grasp.linf_volume import linf_volume

S3 = np.sqrt(3.0)
TET = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=float) / S3


def sphere_formation(rng, n, mu=0.5, m=4, min_eps=1e-3):
    """Random force-closure formation on the unit sphere (normals radial)."""
    while True:
        p = rng.normal(size=(n, 3))
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        W = primitive_wrenches(p, p, mu, m, 1.0)
        if M.epsilon_l1(W) > min_eps:
            return W


def explicit_hull(W):
    return G.safe_hull(G.linf_explicit_points(W))


@pytest.mark.parametrize("n, m, seed", [(3, 3, 0), (3, 5, 1), (4, 3, 3)])
def test_linf_epsilon_equals_explicit_hull(n, m, seed):
    rng = np.random.default_rng(seed)
    for _ in range(2):
        W = sphere_formation(rng, n, m=m)
        ref = M.epsilon_linf_explicit(W)
        assert ref > 0
        assert M.epsilon_linf(W) == pytest.approx(ref, rel=1e-9)


def test_linf_epsilon_tetrahedral_equals_explicit():
    """Symmetric case (many facets at the same distance), 4 contacts x 4 edges."""
    W = primitive_wrenches(TET, TET, 0.5, 4, 1.0)
    assert M.epsilon_linf(W) == pytest.approx(M.epsilon_linf_explicit(W), rel=1e-9)


def test_linf_polytope_certificate():
    """The returned value is bracketed: inner hull lower bound <= eps <= a support value."""
    rng = np.random.default_rng(5)
    W = sphere_formation(rng, 4, m=8)
    res = G.linf_polytope(W)
    assert res.exact
    lower = float(np.min(-res.hull.equations[:, -1]))
    assert lower <= res.distance <= lower * (1 + 1e-9)
    # no support value along any direction is below the distance
    U = rng.normal(size=(5000, 6))
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    h, _ = G.linf_support(W, U)
    assert h.min() >= res.distance * (1 - 1e-12)


@pytest.mark.parametrize("n, m, seed", [(3, 4, 0), (4, 3, 1), (3, 5, 2)])
def test_task_quality_linf_equals_explicit_facets(n, m, seed):
    """Li-Sastry on the Linf GWS (transformed expanding polytope) against the closed form
    over the explicit hull's facets."""
    rng = np.random.default_rng(seed)
    W = sphere_formation(rng, n, m=m)
    H = explicit_hull(W)
    Q = np.diag([1.0, 4.0, 0.5, 2.0, 1.0, 3.0])
    a = np.array([0.05, -0.1, 0.0, 0.02, 0.0, 0.01])
    ref = M.li_sastry_from_facets(H.equations[:, :-1], -H.equations[:, -1], Q, a)
    assert ref > 0
    assert M.task_quality_linf(W, Q, a) == pytest.approx(ref, rel=1e-9)


@pytest.mark.parametrize("n, m, seed", [(3, 3, 0), (3, 4, 1), (4, 3, 2), (3, 6, 3)])
def test_linf_volume_equals_explicit_hull(n, m, seed):
    rng = np.random.default_rng(seed)
    W = sphere_formation(rng, n, m=m)
    ref = float(explicit_hull(W).volume)
    assert linf_volume(W) == pytest.approx(ref, rel=1e-9)
    assert M.volume_linf(W) == pytest.approx(ref, rel=1e-9)


def test_linf_volume_null_beyond_four_contacts():
    rng = np.random.default_rng(0)
    W = sphere_formation(rng, 5, m=4)
    assert M.volume_linf(W) is None


def test_linf_volume_soft_contacts():
    """Soft fingers (4-D summands): exact while small, null when the enumeration is big."""
    W = primitive_wrenches(TET[:3], TET[:3], 0.5, 3, 1.0, model="soft", torsional_friction=0.1)
    ref = M.volume_linf_explicit(W)
    assert ref > 0
    assert M.volume_linf(W) == pytest.approx(ref, rel=1e-9)
    W8 = primitive_wrenches(TET, TET, 0.5, 8, 1.0, model="soft", torsional_friction=0.1)
    assert M.volume_linf(W8) is None  # 3e7 face tuples, 17^4 explicit points: not affordable


@pytest.mark.parametrize("n, m, seed", [(3, 4, 0), (4, 3, 1)])
def test_linf_ray_shoot_lp_equals_explicit_facets(n, m, seed):
    """Disturbance rejection on Linf (an LP per direction) against facet ray shoots on the
    explicit hull, with and without an offset wrench W0."""
    rng = np.random.default_rng(seed)
    W = sphere_formation(rng, n, m=m)
    H = explicit_hull(W)
    nrm, off = H.equations[:, :-1], -H.equations[:, -1]
    g = M.GWSFacets(W, "linf")
    for e in ([0, 1, 0], [0, -1, 0], [1, 0, 0], [0.3, -0.5, 0.8]):
        for w0 in (np.zeros(6), 0.05 * rng.normal(size=6)):
            for a in (np.zeros(3), np.array([0.2, -0.1, 0.3])):
                ray = -M.disturbance_wrench(e, a, 1.0)
                ref = M.ray_shoot_facets(nrm, off, -w0, ray)
                got = M.rejection_f(g, e, a, 1.0, w0)
                assert got == pytest.approx(ref, rel=1e-9, abs=1e-12)


# --- degenerate and hard sets -------------------------------------------------------------


def _degenerate_sets():
    rng = np.random.default_rng(1)
    out = {}
    # coplanar contacts around the equator with normals in the plane: no torque about z
    t = np.linspace(0, 2 * np.pi, 6, endpoint=False)
    eq = np.stack([np.cos(t), np.sin(t), 0 * t], axis=1)
    out["coplanar equator, frictionless"] = primitive_wrenches(eq, eq, 0.0, 1, 1.0)
    # rank deficient: all contacts on one line
    line = np.array([[0, 0, 1.0], [0, 0, -1.0], [0, 0, 1.0]])
    out["collinear"] = primitive_wrenches(line, line, 0.5, 8, 1.0)
    # duplicate contacts (the same point three times)
    p = np.array([[1.0, 0, 0]] * 3)
    out["duplicates"] = primitive_wrenches(p, p, 0.5, 8, 1.0)
    # all contacts on one hemisphere side: the origin on the boundary
    h = np.array([[1, 0, 0], [0.8, 0.6, 0], [0.8, -0.6, 0], [0.8, 0, 0.6]], dtype=float)
    out["one side"] = primitive_wrenches(h, h, 0.5, 8, 1.0)
    # a single contact; zero wrenches
    out["single"] = primitive_wrenches(p[:1], p[:1], 0.5, 8, 1.0)
    out["zeros"] = np.zeros((3, 4, 6))
    # two contacts span only 5 dimensions (no torque about their joining line); nearly
    # degenerate: tiny random 6-D noise on that rank-5 set
    two = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    W = primitive_wrenches(two, two, 0.5, 8, 1.0)
    out["two contacts (rank 5)"] = W
    out["rank 5 + 1e-13 noise"] = W + 1e-13 * rng.normal(size=W.shape)
    return out


DEGENERATE = _degenerate_sets()


@pytest.mark.parametrize("name", list(DEGENERATE))
def test_degenerate_sets_give_zero(name):
    W = DEGENERATE[name]
    assert M.epsilon_l1(W) == 0.0
    assert not M.force_closure(W)
    assert M.epsilon_linf(W) == 0.0
    assert M.task_quality_l1(W, np.eye(6), np.zeros(6)) == 0.0
    assert M.task_quality_linf(W, np.eye(6), np.zeros(6)) == 0.0
    if name != "one side":  # rank-deficient: no volume either (one side is full-dimensional)
        assert M.volume_l1(W) == pytest.approx(0.0, abs=1e-9)
        if W.shape[0] <= 4:
            assert M.volume_linf(W) == pytest.approx(0.0, abs=1e-9)
    g = M.GWSFacets(W, "linf")
    assert M.rejection_f(g, [0, 1, 0], np.zeros(3), 1.0) == 0.0


def test_expanding_polytope_outside_origin_gives_zero():
    """P away from the origin (a shifted box): distance 0, no exception."""
    V = np.array(np.meshgrid(*[[1.0, 2.0]] * 6)).reshape(6, -1).T  # box [1, 2]^6

    def support(U):
        i = np.argmax(U @ V.T, axis=1)
        return (U * V[i]).sum(axis=1), V[i]

    assert G.expanding_polytope(support, V, 2.0).distance == 0.0


def test_expanding_polytope_box_exact():
    """A box [-1, 2]^6 around the origin: distance 1 exactly (many tied facets)."""
    V = np.array(np.meshgrid(*[[-1.0, 2.0]] * 6)).reshape(6, -1).T

    def support(U):
        i = np.argmax(U @ V.T, axis=1)
        return (U * V[i]).sum(axis=1), V[i]

    res = G.expanding_polytope(support, V, 2.0)
    assert res.distance == pytest.approx(1.0, rel=1e-12)


def test_symmetric_cube_linf_positive():
    """Six face centres of a cube (symmetric, many tied facets): exact, no exception, and
    within the eps_L1 <= eps_Linf <= n eps_L1 bracket."""
    C = np.vstack([np.eye(3), -np.eye(3)])
    W = primitive_wrenches(C, C, 0.5, 4, S3)
    e1, einf = M.epsilon_l1(W), M.epsilon_linf(W)
    assert e1 <= einf <= 6 * e1 * (1 + 1e-12)  # here the upper end: 1/6 and 1.0
    # the zero term makes the Linf GWS contain 2 * conv of two opposite contacts' edges
    assert einf > 2 * e1


@pytest.mark.slow
def test_four_by_eight_equals_explicit_hull():
    """The full-size case (4 contacts x 8 edges, 6561 explicit points, ~15 s): epsilon,
    task quality and volume of the Linf GWS equal the explicit hull's."""
    rng = np.random.default_rng(11)
    W = sphere_formation(rng, 4, m=8)
    H = explicit_hull(W)
    nrm, off = H.equations[:, :-1], -H.equations[:, -1]
    assert M.epsilon_linf(W) == pytest.approx(float(off.min()), rel=1e-9)
    Q, a = np.diag([1.0, 4.0, 25.0, 25.0, 25.0, 25.0]), np.zeros(6)
    assert M.task_quality_linf(W, Q, a) == pytest.approx(M.li_sastry_from_facets(nrm, off, Q, a), rel=1e-9)
    assert M.volume_linf(W) == pytest.approx(float(H.volume), rel=1e-9)
