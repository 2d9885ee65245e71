"""Thin parts (geometry/thin.py): wing panels, rods and sheets."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from graspdebris.geometry.repair import orient_outward
from graspdebris.geometry.thin import segment_hits, thin_faces


def test_segment_hits_analytic():
    box = trimesh.creation.box(extents=(1, 1, 1))
    o = np.array([[0, 0, 2.0], [0, 0, 2.0], [3, 3, 3.0]])
    d = np.array([[0, 0, -1.0], [0, 0, -1.0], [0, 0, -1.0]])
    # the top face is 1.5 m below the first origin
    assert segment_hits(box, o, d, np.array([1.6, 1.4, 10.0])).tolist() == [True, False, False]


def _plate(t):
    return trimesh.creation.box(extents=(1.0, 1.0, t))


@pytest.mark.parametrize("t, limit, expect", [(0.02, 0.05, True), (0.02, 0.01, False), (0.2, 0.05, False)])
def test_plate_thickness(t, limit, expect):
    m = _plate(t)
    th = thin_faces(m, limit)
    assert th.all() == expect and th.any() == expect  # rims follow the part's majority


def test_cube_with_wing_and_rod():
    cube = trimesh.creation.box(extents=(1, 1, 1))
    wing = trimesh.creation.box(extents=(3.0, 1.0, 0.014))
    wing.apply_translation([2.5, 0, 0])
    rod = trimesh.creation.cylinder(radius=0.01, height=1.0, sections=12)
    rod.apply_translation([0, 0, 1.0])
    m = trimesh.util.concatenate([cube, wing, rod])
    th = thin_faces(m, 0.05)
    n1, n2 = len(cube.faces), len(cube.faces) + len(wing.faces)
    assert not th[:n1].any()
    assert th[n1:n2].all()
    assert th[n2:].all()
    assert not thin_faces(m, 0.0).any()


def test_single_sheet_is_thin_through_visibility():
    cube = trimesh.creation.box(extents=(1, 1, 1))
    v = np.array([[0.6, -0.5, 0], [3, -0.5, 0], [3, 0.5, 0], [0.6, 0.5, 0]], dtype=float)
    sheet = trimesh.Trimesh(v, [[0, 1, 2], [0, 2, 3]], process=False)
    m, rep = orient_outward(trimesh.util.concatenate([cube, sheet]))
    th = thin_faces(m, 0.05, rep.visibility, rep.open_faces)
    assert th[-2:].all()  # zero thickness: no material behind, back seen from outside
    assert not th[:12].any()
    # without visibility the inward ray escapes: a sheet is only found with it
    assert not thin_faces(m, 0.05)[-2:].any()
