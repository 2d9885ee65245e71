"""Surface sampling: area-weighted points with Poisson-disk spacing (works on triangle soups).

Nothing here needs a watertight mesh: points are drawn on the faces, normals are the faces'
normals (outward when the mesh is oriented; orienting soups is the loader's job).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

# random sequential addition of disks covers about 55% of the plane: count ~ 0.7 A / r^2
_RSA_DENSITY = 0.7


@dataclass(frozen=True)
class SurfaceSamples:
    """points : (c, 3), faces : (c,) int face index, normals : (c, 3) outward face normals,
    radius : the Poisson-disk radius (no two points closer than this, Euclidean)."""

    points: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    radius: float


def sample_area_weighted(mesh: trimesh.Trimesh, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``count`` points uniform by area. Returns points (count, 3), face indices (count,)."""
    area = np.asarray(mesh.area_faces, dtype=float)
    total = float(area.sum())
    if not np.isfinite(total) or total <= 0.0:
        raise ValueError("mesh has no surface area")
    faces = rng.choice(len(area), size=count, p=area / total)
    tri = mesh.triangles[faces]  # (count, 3, 3)
    r1 = np.sqrt(rng.random(count))
    r2 = rng.random(count)
    w0, w1, w2 = 1.0 - r1, r1 * (1.0 - r2), r1 * r2
    pts = w0[:, None] * tri[:, 0] + w1[:, None] * tri[:, 1] + w2[:, None] * tri[:, 2]
    return pts, faces


def poisson_disk_select(points: np.ndarray, radius: float) -> np.ndarray:
    """Dart throwing in the given order: keep a point unless a kept one is closer than radius.

    points : (p, 3) -> indices (c,) of the kept points, in order of acceptance.
    """
    tree = cKDTree(points)
    removed = np.zeros(len(points), dtype=bool)
    keep = []
    for i in range(len(points)):
        if removed[i]:
            continue
        keep.append(i)
        removed[tree.query_ball_point(points[i], radius)] = True
    return np.asarray(keep, dtype=int)


def sample_surface_poisson(
    mesh: trimesh.Trimesh,
    count: int,
    rng: np.random.Generator,
    oversample: int = 20,
) -> SurfaceSamples:
    """About ``count`` area-weighted surface points at least ``radius`` apart (Poisson disk).

    Draws ``oversample * count`` area-weighted points, then thins them by dart throwing with
    the radius expected to leave ``count`` points; shrinks the radius when too few remain and
    keeps the first ``count`` accepted otherwise. Deterministic for a given ``rng`` state.
    """
    count = int(count)
    if count < 1:
        raise ValueError("count must be >= 1")
    pool, faces = sample_area_weighted(mesh, max(oversample * count, 1000), rng)
    area = float(mesh.area)
    radius = float(np.sqrt(_RSA_DENSITY * area / count))
    keep = poisson_disk_select(pool, radius)
    for _ in range(12):
        if len(keep) >= count:
            break
        radius *= 0.85
        keep = poisson_disk_select(pool, radius)
    keep = keep[:count]
    normals = np.asarray(mesh.face_normals, dtype=float)[faces[keep]]
    return SurfaceSamples(pool[keep], faces[keep], normals, radius)
