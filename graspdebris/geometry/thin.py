"""Thin parts (solar wings, antennas, booms): faces an agent should not push on.

A face is thin when

* another surface lies behind it closer than ``thickness``: a ray from the face centroid
  along the inward normal hits the mesh within ``thickness`` (a wing panel 1.4 cm thick,
  an antenna rod); for a face of a closed part only the part's own faces count, so a part
  poking into a bus does not make the bus wall thin; or
* it is a sheet: in an open part, its back side is seen from outside
  (``repair.visibility``): a single-surface panel has no material behind it at all.

Whole parts follow their majority: a connected part whose area is at least ``part_fraction``
thin is thin everywhere (so the rims of a wing panel count too).

The segment ray test uses the mesh's R-tree of triangle bounds (``intersection_v``: all
segments at once) and a vectorised Moeller-Trumbore test on the candidate pairs, so it is
linear in the number of faces for short segments and needs no watertightness.
"""

from __future__ import annotations

import numpy as np
import trimesh

from .repair import Visibility, face_parts


def segment_hits(
    mesh: trimesh.Trimesh,
    origins: np.ndarray,
    directions: np.ndarray,
    length: float | np.ndarray,
    skip_faces: np.ndarray | None = None,
    only_part: np.ndarray | None = None,
    labels: np.ndarray | None = None,
    chunk: int = 50_000,
) -> np.ndarray:
    """Does the segment ``o + t d, 0 < t <= length`` cross a face of ``mesh``?

    origins, directions : (n, 3) (directions unit); length : float or (n,);
    skip_faces : (n,) int face to ignore per segment (its own face) or None;
    only_part : (n,) int, count only faces with ``labels == only_part`` (-1: any face).
    Returns (n,) bool.
    """
    o = np.asarray(origins, dtype=float)
    d = np.asarray(directions, dtype=float)
    n = len(o)
    ln = np.broadcast_to(np.asarray(length, dtype=float), (n,))
    hit = np.zeros(n, dtype=bool)
    if n == 0:
        return hit
    tree = mesh.triangles_tree
    tri = mesh.triangles
    for s in range(0, n, chunk):
        sl = slice(s, min(n, s + chunk))
        end = o[sl] + d[sl] * ln[sl, None]
        lo = np.minimum(o[sl], end)
        hi = np.maximum(o[sl], end)
        ids, counts = tree.intersection_v(lo, hi)
        ray = np.repeat(np.arange(sl.start, sl.stop), np.asarray(counts, dtype=np.int64))
        ids = np.asarray(ids, dtype=np.int64)
        if skip_faces is not None:
            keep = ids != np.asarray(skip_faces)[ray]
            ray, ids = ray[keep], ids[keep]
        if only_part is not None and labels is not None:
            want = np.asarray(only_part)[ray]
            keep = (want < 0) | (labels[ids] == want)
            ray, ids = ray[keep], ids[keep]
        if len(ids) == 0:
            continue
        v0 = tri[ids, 0]
        e1 = tri[ids, 1] - v0
        e2 = tri[ids, 2] - v0
        dr = d[ray]
        p = np.cross(dr, e2)
        det = np.einsum("ij,ij->i", e1, p)
        ok = np.abs(det) > 1e-18
        inv = np.zeros_like(det)
        inv[ok] = 1.0 / det[ok]
        tv = o[ray] - v0
        u = np.einsum("ij,ij->i", tv, p) * inv
        q = np.cross(tv, e1)
        v = np.einsum("ij,ij->i", dr, q) * inv
        t = np.einsum("ij,ij->i", e2, q) * inv
        good = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & (t <= ln[ray])
        hit[ray[good]] = True
    return hit


def thin_faces(
    mesh: trimesh.Trimesh,
    thickness: float,
    vis: Visibility | None = None,
    open_faces: np.ndarray | None = None,
    part_fraction: float = 0.5,
    min_votes: int = 3,
) -> np.ndarray:
    """(F,) bool: True where the face belongs to a part thinner than ``thickness`` (m).

    mesh : outward-oriented mesh (``repair.orient_outward``); vis : its visibility (sheets
    are found only when given); open_faces : (F,) bool, faces of open parts (default: all).
    """
    nf = len(mesh.faces)
    if thickness <= 0 or nf == 0:
        return np.zeros(nf, dtype=bool)
    n = mesh.face_normals
    c = mesh.triangles_center
    eps = 1e-7 * float(np.linalg.norm(mesh.extents))
    labels = face_parts(mesh)
    # a closed part is thin by its own walls only (another part poking inside it is not its
    # thickness); faces of open parts and soups count every surface behind them
    own = np.full(nf, -1) if open_faces is None else np.where(open_faces, -1, labels)
    thin = segment_hits(mesh, c - n * eps, -n, thickness, skip_faces=np.arange(nf), only_part=own, labels=labels)
    if vis is not None:
        sheet = (vis.back_px >= min_votes) & (vis.back_px * 4 >= vis.front_px)
        if open_faces is not None:
            sheet &= open_faces
        thin |= sheet
    area = mesh.area_faces
    part_area = np.bincount(labels, weights=area)
    part_thin = np.bincount(labels, weights=area * thin, minlength=len(part_area))
    whole = part_thin >= part_fraction * part_area
    return thin | whole[labels]
