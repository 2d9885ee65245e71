"""Shared fixtures: small watertight meshes written to a temp folder, default config."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh


@pytest.fixture(scope="session")
def mesh_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("meshes")


@pytest.fixture(scope="session")
def cube_path(mesh_dir):
    """Cube of half-width 1 m centred at the origin."""
    p = mesh_dir / "cube.stl"
    trimesh.creation.box(extents=(2.0, 2.0, 2.0)).export(p)
    return p


@pytest.fixture(scope="session")
def sphere_path(mesh_dir):
    """Unit sphere (icosphere, 4 subdivisions)."""
    p = mesh_dir / "sphere.stl"
    trimesh.creation.icosphere(subdivisions=4, radius=1.0).export(p)
    return p


@pytest.fixture(scope="session")
def cylinder_path(mesh_dir):
    """Rocket-body-like cylinder: radius 1.5 m, length 8 m along y (the burn axis)."""
    p = mesh_dir / "cylinder.stl"
    m = trimesh.creation.cylinder(radius=1.5, height=8.0, sections=32)
    m.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    m.export(p)
    return p


@pytest.fixture()
def default_config():
    from graspdebris.config import load_config

    return load_config()
