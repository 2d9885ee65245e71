"""Surface sampling (Poisson disk, area weighting) and clearance tests, also on soups."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial.distance import pdist

from graspdebris.geometry.clearance import (
    capped_distance,
    corridor_clearance,
    pad_support,
    ray_first_hit,
    sphere_clearance,
)
from graspdebris.geometry.sampling import sample_area_weighted, sample_surface_poisson


def test_poisson_disk_spacing_count_and_surface():
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    s = sample_surface_poisson(mesh, 200, np.random.default_rng(3))
    assert len(s.points) == 200
    assert pdist(s.points).min() >= s.radius - 1e-12
    # expected radius for 200 disks on 4 pi: about sqrt(0.7 * 4 pi / 200) = 0.21
    assert 0.1 < s.radius < 0.3
    _, dist, tri = trimesh.proximity.closest_point(mesh, s.points)
    assert dist.max() < 1e-9
    assert np.allclose(s.normals, mesh.face_normals[s.faces])


def test_sampling_is_deterministic_for_a_seed():
    mesh = trimesh.creation.box(extents=(1, 2, 3))
    a = sample_surface_poisson(mesh, 100, np.random.default_rng(7))
    b = sample_surface_poisson(mesh, 100, np.random.default_rng(7))
    c = sample_surface_poisson(mesh, 100, np.random.default_rng(8))
    assert np.array_equal(a.points, b.points)
    assert not np.array_equal(a.points, c.points)


def test_area_weighting_follows_face_area():
    # box 1 x 1 x 4: the four long sides hold 16 of the 18 m^2
    mesh = trimesh.creation.box(extents=(1.0, 1.0, 4.0))
    pts, faces = sample_area_weighted(mesh, 20000, np.random.default_rng(0))
    on_caps = np.abs(np.abs(pts[:, 2]) - 2.0) < 1e-9
    assert abs(on_caps.mean() - 2.0 / 18.0) < 0.01


def test_clearance_on_a_triangle_soup():
    # an open box (top face removed) is not watertight; the tests must still work
    box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    keep = box.face_normals[:, 2] < 0.5
    soup = trimesh.Trimesh(box.vertices, box.faces[keep], process=False)
    assert not soup.is_watertight
    # a ray from the floor upward leaves through the open top
    assert np.isinf(ray_first_hit(soup, [[0.0, 0.0, -0.999]], [[0, 0, 1.0]])[0])
    # sideways it hits the wall 1 m away
    assert ray_first_hit(soup, [[0.0, 0.0, 0.0]], [[1.0, 0, 0]])[0] == pytest.approx(1.0)
    d = capped_distance(soup, [[0.0, 0.0, 0.0], [0.0, 0.0, 5.0]], 0.9)
    assert d[0] == pytest.approx(0.9)  # 1 m to every wall, capped
    assert d[1] == pytest.approx(0.9)
    assert capped_distance(soup, [[0.7, 0.0, 0.0]], 2.0)[0] == pytest.approx(0.3)
    # a 0.5 m sphere at the centre clears the walls; one at x = 0.7 cuts the wall
    cl = sphere_clearance(soup, [[0.0, 0.0, 0.0], [0.7, 0.0, 0.0]], 0.5)
    assert cl[0] == pytest.approx(0.0) and cl[1] == pytest.approx(-0.2)


def test_corridor_and_pad_support_on_a_box():
    box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    plate = trimesh.creation.box(extents=(0.5, 0.5, 0.05))
    plate.apply_translation([0.0, 0.0, 2.0])  # hovers 1 m above the top face
    mesh = trimesh.util.concatenate([box, plate])
    pts = np.array([[0.0, 0.0, 1.0], [0.6, 0.6, 1.0]])
    up = np.array([[0, 0, 1.0], [0, 0, 1.0]])
    corr = corridor_clearance(mesh, pts, up, 0.2, 2.0)
    assert corr[0] < 0 and corr[1] >= 0
    # pad of 0.15 m: flat in the middle of a face, hanging over the edge near it
    ang, gap = pad_support(box, [[0.0, 0.0, 1.0], [0.95, 0.0, 1.0]], up, 0.15)
    assert ang[0] == pytest.approx(0.0, abs=1e-9) and gap[0] == pytest.approx(0.0, abs=1e-9)
    assert gap[1] > 0.05 or ang[1] > 45.0
