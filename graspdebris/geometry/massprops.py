"""Mass properties of the debris: uniform density over the enclosed volume.

Watertight meshes use trimesh's exact volume integrals (``mesh.center_mass``,
``mesh.moment_inertia``). Other meshes use a solid built for the purpose (see
``solid_for_mass``); ``method`` says which was used. ``[debris]`` may override the mass,
centre of mass and inertia.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

from ..errors import MeshError


@dataclass(frozen=True)
class MassProperties:
    mass: float
    center_of_mass: np.ndarray  # (3,) mesh axes
    inertia_mesh_axes: np.ndarray  # (3, 3) about the centre of mass
    volume: float
    method: str
    warnings: tuple[str, ...] = field(default=())


def solid_for_mass(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, str]:
    """A watertight solid standing in for ``mesh`` when computing mass properties."""
    if mesh.is_watertight and mesh.is_volume:
        return mesh, "volume"
    if mesh.is_watertight:
        m = mesh.copy()
        m.fix_normals()
        if m.is_volume:
            return m, "volume (normals fixed)"
    raise MeshError(
        "mesh is not watertight: mass properties of open meshes are not supported yet "
        "(give [debris] mass, center_of_mass and inertia in a config)"
    )


def mass_properties(mesh: trimesh.Trimesh, debris_cfg: dict) -> MassProperties:
    """Mass, centre of mass and inertia (uniform density) from ``mesh`` and ``[debris]``."""
    override_all = all(debris_cfg.get(k) is not None for k in ("mass", "center_of_mass", "inertia"))
    if override_all:
        return MassProperties(
            mass=float(debris_cfg["mass"]),
            center_of_mass=np.asarray(debris_cfg["center_of_mass"], dtype=float),
            inertia_mesh_axes=np.eye(3),  # replaced by the configured inertia in load_debris
            volume=float("nan"),
            method="config",
        )
    solid, method = solid_for_mass(mesh)
    volume = float(solid.volume)
    if not volume > 0:
        raise MeshError("mesh encloses no volume: cannot compute mass properties")
    mass = float(debris_cfg["mass"]) if debris_cfg.get("mass") is not None else volume * float(debris_cfg["density"])
    com = np.asarray(solid.center_mass, dtype=float)
    # trimesh: moment_inertia is about the centre of mass for density 1 -> scale to mass
    inertia = np.asarray(solid.moment_inertia, dtype=float) * (mass / volume)
    if debris_cfg.get("center_of_mass") is not None:
        new = np.asarray(debris_cfg["center_of_mass"], dtype=float)
        d = new - com
        # parallel axis theorem: inertia about the new point
        inertia = inertia + mass * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
        com = new
        method += " + configured centre of mass"
    return MassProperties(mass, com, inertia, volume, method)
