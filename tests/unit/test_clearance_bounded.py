"""closest_point_bounded: trimesh's closest point, with the query box bounded by a known
distance (pad rings on big faces), and the feasibility it feeds unchanged."""

from __future__ import annotations

import numpy as np
import trimesh

from graspdebris.config import load_config
from graspdebris.geometry import load_debris
from graspdebris.geometry.clearance import closest_point_bounded, face_distance, pad_support, tangent_ring
from graspdebris.geometry.sampling import sample_surface_poisson


def test_same_closest_points_as_trimesh_near_a_sphere():
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    rng = np.random.default_rng(0)
    s = sample_surface_poisson(mesh, 200, rng)
    ring = tangent_ring(s.points, s.normals, 0.1, 8).reshape(-1, 3)
    faces = np.repeat(s.faces, 16)
    ub = face_distance(mesh, ring, faces)
    close, dist, tri = closest_point_bounded(mesh, ring, ub)
    c0, d0, t0 = trimesh.proximity.closest_point(mesh, ring)
    np.testing.assert_allclose(dist, d0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(close, c0, rtol=0, atol=1e-9)
    assert np.all(dist <= ub + 1e-12) and np.mean(tri == t0) > 0.99
    # a loose bound (twice the distance) and no bound give the same answer
    _, d2, _ = closest_point_bounded(mesh, ring, 2.0 * ub + 0.01)
    np.testing.assert_allclose(d2, d0, atol=1e-12)


def test_equidistant_faces_take_the_one_facing_the_point():
    # a point beside a cube's edge, nearer the +x face: both faces of the edge are at the same
    # distance from the edge's closest point; the one whose normal faces the point is taken
    box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    p = np.array([[1.3, 1.1, 0.2]])  # closest point (1, 1, 0.2) on the edge x = y = 1
    close, dist, tri = closest_point_bounded(box, p, np.array([1.0]))
    np.testing.assert_allclose(close[0], [1.0, 1.0, 0.2], atol=1e-12)
    assert np.isclose(dist[0], np.hypot(0.3, 0.1))
    n = box.face_normals[tri[0]]
    assert np.allclose(n, [1.0, 0.0, 0.0])  # (p - q) . n is 0.3 for +x, 0.1 for +y


def test_pad_support_with_faces_matches_the_unbounded_query(cube_path, cylinder_path):
    cfg = load_config()
    for path in (cube_path, cylinder_path):
        d = load_debris(path, cfg)
        s = sample_surface_poisson(d.mesh, 150, np.random.default_rng(1))
        a0, g0 = pad_support(d.mesh, s.points, s.normals, 0.15)
        a1, g1 = pad_support(d.mesh, s.points, s.normals, 0.15, faces=s.faces)
        np.testing.assert_allclose(g1, g0, atol=1e-12)
        np.testing.assert_allclose(a1, a0, atol=1e-6)
