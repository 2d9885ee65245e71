"""Outward face orientation for real debris meshes (triangle soups, open parts, bad winding).

Method (``orient_outward``):

1. Split the mesh into connected parts (shared edges) and make the winding consistent
   inside each part (trimesh's breadth-first ``fix_winding``).
2. A closed part (watertight, consistent winding) is flipped when its signed volume is
   negative: exact.
3. An open part is oriented by what an observer outside sees: the mesh is rendered with a
   z-buffer from ``directions`` view directions spread over the sphere (``visibility``);
   each visible face votes "front" when its normal faces the viewer and "back" otherwise,
   weighted by the visible area. The part is flipped when back outweighs front. A part
   nobody sees (inside others) falls back to the centroid rule: normals point away from the
   part's centroid on (area-weighted) average.
4. Face by face in open parts: a face seen only from behind (at least ``min_votes`` pixels,
   no pixel from the front) is flipped on its own. That repairs non-orientable parts and
   single sheets mounted against something, whose only reachable side is the visible one.

The z-buffer splats points placed on every face (a barycentric grid finer than the pixel)
into an orthographic image per direction and keeps the nearest point per pixel: a ray test
of every pixel against the whole mesh, in numpy, independent of watertightness, and linear
in the number of points (capped by ``max_points``, so 100k-face meshes stay fast).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh


@dataclass(frozen=True)
class Visibility:
    """Per-face visibility from outside.

    front, back : (F,) float, projected area (m^2, summed over directions) of the face seen
        from its normal side / from behind
    front_px, back_px : (F,) int, pixels where the face is the nearest surface
    pixel : float, pixel size (m)
    """

    front: np.ndarray
    back: np.ndarray
    front_px: np.ndarray
    back_px: np.ndarray
    pixel: float


@dataclass(frozen=True, eq=False)
class OrientationReport:
    """What ``orient_outward`` did: parts (connected), closed parts, flipped parts and faces.

    open_faces : (F,) bool, faces of open (or non-orientable) parts
    visibility : visibility of the oriented mesh (None when every part is closed)
    """

    parts: int
    closed_parts: int
    flipped_parts: int
    flipped_faces: int
    unseen_parts: int
    open_faces: np.ndarray | None = None
    visibility: Visibility | None = None


def sphere_directions(n: int) -> np.ndarray:
    """(n, 3) unit vectors, a Fibonacci lattice on the sphere (deterministic)."""
    i = np.arange(n) + 0.5
    phi = np.arccos(1.0 - 2.0 * i / n)
    theta = np.pi * (1.0 + 5.0**0.5) * i
    return np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)])


def surface_points(
    mesh: trimesh.Trimesh, max_points: int = 200_000, spacing: float | None = None
) -> tuple[np.ndarray, np.ndarray, float]:
    """Points covering every face (centroids included), in rows parallel to its longest edge.

    Returns points (P, 3), face index (P,), spacing s (m): rows are at most s apart and the
    points of a row at most s apart, so every point of a face is within about s of one
    (slivers get few points: the count is ~ area / s^2 + perimeter / s per face).
    ``spacing`` is the finest asked for, made coarser until P <= ~max_points + F.
    Deterministic.
    """
    tri = np.asarray(mesh.triangles, dtype=float)
    nf = len(tri)
    # put the longest edge first: A -> B, apex C
    ln = np.linalg.norm(tri - np.roll(tri, -1, axis=1), axis=2)  # edge i: vertex i -> i+1
    first = np.argmax(ln, axis=1)
    order = (first[:, None] + np.arange(3)[None, :]) % 3
    t = tri[np.arange(nf)[:, None], order]
    a, b, c = t[:, 0], t[:, 1], t[:, 2]
    base = np.linalg.norm(b - a, axis=1)
    height = 2.0 * mesh.area_faces / np.maximum(base, 1e-300)
    budget = max(max_points - nf, nf)
    total = float(mesh.area_faces.sum())
    s = max(np.sqrt(total / budget), 1e-12) if spacing is None else float(spacing)

    def counts(s):
        rows = np.ceil(height / s).astype(np.int64) + 1  # rows j = 0..rows-1 at tau = j/(rows-1)
        return rows, rows * (np.ceil(base / s).astype(np.int64) + 1)

    for _ in range(80):
        rows, upper = counts(s)
        if int(upper.sum()) <= budget + nf:
            break
        s *= 1.2
    rows, _ = counts(s)
    # (face, row) pairs
    fr = np.repeat(np.arange(nf), rows)
    j = np.arange(len(fr)) - np.repeat(np.cumsum(rows) - rows, rows)
    tau = np.where(rows[fr] > 1, j / np.maximum(rows[fr] - 1, 1), 0.0)
    p0 = a[fr] + tau[:, None] * (c[fr] - a[fr])
    p1 = b[fr] + tau[:, None] * (c[fr] - b[fr])
    npts = np.ceil(base[fr] * (1.0 - tau) / s).astype(np.int64) + 1
    # (face, row, point) triples
    rp = np.repeat(np.arange(len(fr)), npts)
    k = np.arange(len(rp)) - np.repeat(np.cumsum(npts) - npts, npts)
    w = np.where(npts[rp] > 1, k / np.maximum(npts[rp] - 1, 1), 0.5)
    pts = p0[rp] + w[:, None] * (p1[rp] - p0[rp])
    return (
        np.concatenate([tri.mean(axis=1), pts]),
        np.concatenate([np.arange(nf), fr[rp]]),
        float(s),
    )


def visibility(
    mesh: trimesh.Trimesh,
    directions: int = 26,
    max_points: int = 200_000,
) -> Visibility:
    """Which faces an observer far outside sees, and from which side (z-buffer splatting).

    For each view direction d (a ray travelling along d) every surface point is projected
    to a pixel of an orthographic image; the nearest point of each pixel is what the ray
    through that pixel hits first. The face of that point is "front" when n . d < 0.
    """
    pts, fid, spacing = surface_points(mesh, max_points)
    pixel = 2.5 * spacing  # several points per pixel of every surface facing the viewer
    normals = mesh.face_normals
    nf = len(mesh.faces)
    front = np.zeros(nf)
    back = np.zeros(nf)
    front_px = np.zeros(nf, dtype=np.int64)
    back_px = np.zeros(nf, dtype=np.int64)
    center = mesh.bounds.mean(axis=0)
    rel = pts - center
    for d in sphere_directions(directions):
        ref = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u = np.cross(d, ref)
        u /= np.linalg.norm(u)
        v = np.cross(d, u)
        iu = np.floor(rel @ u / pixel).astype(np.int64)
        iv = np.floor(rel @ v / pixel).astype(np.int64)
        depth = rel @ d
        key = (iu - iu.min()) * (int(iv.max() - iv.min()) + 1) + (iv - iv.min())
        order = np.lexsort((depth, key))
        ks = key[order]
        first = order[np.concatenate([[True], ks[1:] != ks[:-1]])]
        f = fid[first]
        facing = normals[f] @ d  # < 0: the viewer sees the front
        px_area = pixel * pixel
        is_front = facing < 0
        np.add.at(front, f[is_front], px_area)
        np.add.at(back, f[~is_front], px_area)
        np.add.at(front_px, f[is_front], 1)
        np.add.at(back_px, f[~is_front], 1)
    return Visibility(front, back, front_px, back_px, pixel)


def face_parts(mesh: trimesh.Trimesh) -> np.ndarray:
    """(F,) int: connected part (shared edges) of every face."""
    return trimesh.graph.connected_component_labels(mesh.face_adjacency, node_count=len(mesh.faces))


def orient_outward(
    mesh: trimesh.Trimesh,
    directions: int = 26,
    max_points: int = 200_000,
    min_votes: int = 3,
) -> tuple[trimesh.Trimesh, OrientationReport]:
    """A copy of ``mesh`` whose face normals point out of the debris (see module docstring)."""
    faces = np.asarray(mesh.faces).copy()
    work = trimesh.Trimesh(mesh.vertices.copy(), faces, process=False, validate=False)
    labels = face_parts(work)
    nparts = int(labels.max()) + 1 if len(labels) else 0
    # 1. consistent winding per part (trimesh walks face adjacency breadth-first per component)
    trimesh.repair.fix_winding(work)
    faces = np.asarray(work.faces).copy()
    work = trimesh.Trimesh(work.vertices, faces, process=False, validate=False)

    # closed parts: every edge used exactly twice inside the part, consistently wound
    edges = work.edges_sorted  # (3F, 2)
    edge_face = np.repeat(np.arange(len(faces)), 3)
    _, inv, counts = np.unique(edges, axis=0, return_inverse=True, return_counts=True)
    inv = inv.reshape(-1)
    face_open = np.zeros(len(faces), dtype=bool)
    face_open[edge_face[counts[inv] != 2]] = True
    part_open = np.zeros(nparts, dtype=bool)
    np.logical_or.at(part_open, labels, face_open)
    # inconsistent winding left after fix_winding (non-orientable part): treat as open
    fe = work.face_adjacency_edges
    fa = work.face_adjacency
    if len(fa):
        # consistent neighbours traverse their shared edge in opposite directions
        def directed(fi, e):
            f = faces[fi]
            pos0 = np.argmax(f == e[:, :1], axis=1)
            return f[np.arange(len(f)), (pos0 + 1) % 3] == e[:, 1]

        bad = directed(fa[:, 0], fe) == directed(fa[:, 1], fe)
        np.logical_or.at(part_open, labels[fa[bad, 0]], True)

    # signed volume per part (divergence theorem): exact for closed parts
    tri = work.triangles
    signed = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])) / 6.0
    part_volume = np.bincount(labels, weights=signed, minlength=nparts)

    flip_part = np.zeros(nparts, dtype=bool)
    flip_part[~part_open] = part_volume[~part_open] < 0
    unseen = 0
    flip_face = np.zeros(len(faces), dtype=bool)
    vis_out = None
    if part_open.any():
        vis = visibility(work, directions, max_points)
        pf = np.bincount(labels, weights=vis.front, minlength=nparts)
        pb = np.bincount(labels, weights=vis.back, minlength=nparts)
        # centroid rule for parts nobody sees
        area = work.area_faces
        cen = tri.mean(axis=1)
        part_c = np.stack(
            [np.bincount(labels, weights=area * cen[:, j], minlength=nparts) for j in range(3)], axis=1
        ) / np.maximum(np.bincount(labels, weights=area, minlength=nparts), 1e-300)[:, None]
        away = np.einsum("ij,ij->i", work.face_normals, cen - part_c[labels]) * area
        part_away = np.bincount(labels, weights=away, minlength=nparts)
        for p in np.nonzero(part_open)[0]:
            if pf[p] + pb[p] > 0:
                flip_part[p] = pb[p] > pf[p]
            else:
                unseen += 1
                flip_part[p] = part_away[p] < 0
        # face by face: seen only from behind (after the part's flip)
        fflip = flip_part[labels]
        fr = np.where(fflip, vis.back_px, vis.front_px)
        bk = np.where(fflip, vis.front_px, vis.back_px)
        flip_face = part_open[labels] & (fr == 0) & (bk >= min_votes)
        fl = fflip ^ flip_face
        vis_out = Visibility(
            front=np.where(fl, vis.back, vis.front),
            back=np.where(fl, vis.front, vis.back),
            front_px=np.where(fl, vis.back_px, vis.front_px),
            back_px=np.where(fl, vis.front_px, vis.back_px),
            pixel=vis.pixel,
        )
    flip = flip_part[labels] ^ flip_face
    faces[flip] = faces[flip][:, ::-1]
    out = trimesh.Trimesh(mesh.vertices.copy(), faces, process=False, validate=False)
    report = OrientationReport(
        parts=nparts,
        closed_parts=int((~part_open).sum()),
        flipped_parts=int(flip_part.sum()),
        flipped_faces=int(flip_face.sum()),
        unseen_parts=unseen,
        open_faces=part_open[labels],
        visibility=vis_out,
    )
    return out, report


def outward_fraction(mesh: trimesh.Trimesh, directions: int = 26, max_points: int = 200_000) -> float:
    """Fraction of the area seen from outside that is seen from the normal side (1 = all outward)."""
    vis = visibility(mesh, directions, max_points)
    total = vis.front.sum() + vis.back.sum()
    return float(vis.front.sum() / total) if total > 0 else 1.0
