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
   nobody sees (inside others, or too small for a pixel) follows the nearest decided face
   when that one is nearly parallel and close (pieces of one surface split by cracks), else
   the centroid rule: normals point away from the part's centroid on (area-weighted) average.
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
    (slivers get few points: the count is ~ area / s^2 + perimeter / s per face); a face
    whose longest edge is shorter than s has its centroid only.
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
    budget = max(max_points - nf, 3 * nf)  # big meshes: about 4 points per face
    total = float(mesh.area_faces.sum())
    s = max(np.sqrt(0.5 * total / budget), 1e-12) if spacing is None else float(spacing)

    def counts(s):
        # faces shorter than s keep only their centroid; rows j = 0..rows-1 at tau = j/(rows-1)
        rows = np.where(base > s, np.ceil(height / s).astype(np.int64) + 1, 0)
        fr = np.repeat(np.arange(nf), rows)
        j = np.arange(len(fr)) - np.repeat(np.cumsum(rows) - rows, rows)
        tau = np.where(rows[fr] > 1, j / np.maximum(rows[fr] - 1, 1), 0.0)
        npts = np.ceil(base[fr] * (1.0 - tau) / s - 1e-9).astype(np.int64) + 1
        return rows, fr, tau, npts

    for _ in range(80):
        rows, fr, tau, npts = counts(s)
        if int(npts.sum()) <= budget:
            break
        s *= 1.15
    # (face, row) pairs, then (face, row, point) triples
    p0 = a[fr] + tau[:, None] * (c[fr] - a[fr])
    p1 = b[fr] + tau[:, None] * (c[fr] - b[fr])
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
    front_px = np.zeros(nf, dtype=np.int64)
    back_px = np.zeros(nf, dtype=np.int64)
    rel = pts - mesh.bounds.mean(axis=0)
    radius = float(np.linalg.norm(rel, axis=1).max()) + pixel
    side = int(np.ceil(2.0 * radius / pixel)) + 1  # pixels per image side, any direction
    key_bits = int(np.ceil(np.log2(side * side + 1)))
    idx_bits = int(np.ceil(np.log2(len(pts) + 1)))
    depth_bits = 63 - key_bits - idx_bits
    x, y, z = (np.ascontiguousarray(rel[:, j]) for j in range(3))
    for d in sphere_directions(directions):
        ref = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u = np.cross(d, ref)
        u /= np.linalg.norm(u)
        v = np.cross(d, u)
        # column arithmetic, not BLAS: a (P, 3) @ (3, 3) product is slow under threaded BLAS
        pu = x * u[0] + y * u[1] + z * u[2]
        pv = x * v[0] + y * v[1] + z * v[2]
        pd = x * d[0] + y * d[1] + z * d[2]
        iu = np.floor((pu + radius) / pixel).astype(np.int64)
        iv = np.floor((pv + radius) / pixel).astype(np.int64)
        key = iu * side + iv
        if depth_bits >= 16:
            # one int64 per point: pixel | depth (quantised) | point index; a plain sort
            dq = np.floor((pd + radius) / (2.0 * radius) * ((1 << depth_bits) - 1)).astype(np.int64)
            packed = np.sort((key << (depth_bits + idx_bits)) | (dq << idx_bits) | np.arange(len(pts)))
            ks = packed >> (depth_bits + idx_bits)
            first = (packed[np.concatenate([[True], ks[1:] != ks[:-1]])] & ((1 << idx_bits) - 1))
        else:  # huge images: argsort on a float key
            order = np.argsort(key + (pd + radius) / (2.001 * radius), kind="stable")
            ks = key[order]
            first = order[np.concatenate([[True], ks[1:] != ks[:-1]])]
        f = fid[first]
        nfc = normals[f]
        is_front = nfc[:, 0] * d[0] + nfc[:, 1] * d[1] + nfc[:, 2] * d[2] < 0  # the viewer sees the front
        front_px += np.bincount(f[is_front], minlength=nf)
        back_px += np.bincount(f[~is_front], minlength=nf)
    px_area = pixel * pixel
    front = front_px * px_area
    back = back_px * px_area
    return Visibility(front, back, front_px, back_px, pixel)


def face_parts(mesh: trimesh.Trimesh) -> np.ndarray:
    """(F,) int: connected part (shared edges) of every face."""
    return trimesh.graph.connected_component_labels(mesh.face_adjacency, node_count=len(mesh.faces))


def _edge_direction(faces: np.ndarray, fi: np.ndarray, e: np.ndarray) -> np.ndarray:
    """(n,) bool: does face ``fi`` traverse edge ``e`` (n, 2) as e[0] -> e[1]?"""
    f = faces[fi]
    pos0 = np.argmax(f == e[:, :1], axis=1)
    return f[np.arange(len(f)), (pos0 + 1) % 3] == e[:, 1]


def consistent_winding(mesh: trimesh.Trimesh) -> np.ndarray:
    """(F, 3) column order per face that makes the winding consistent inside every part.

    Neighbours across a shared (manifold) edge must traverse it in opposite directions.
    A breadth-first tree over the face adjacency (one virtual root joined to every part)
    fixes each face's flip relative to its parent: flip = parent's flip XOR (the pair is
    inconsistent). Returns index rows [0, 1, 2] or [2, 1, 0] for ``faces[np.arange(F)[:, None], rows]``.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order, connected_components

    faces = np.asarray(mesh.faces)
    nf = len(faces)
    fa = np.asarray(mesh.face_adjacency)
    fe = np.asarray(mesh.face_adjacency_edges)
    rows = np.tile(np.arange(3), (nf, 1))
    if len(fa) == 0:
        return rows
    inc = _edge_direction(faces, fa[:, 0], fe) == _edge_direction(faces, fa[:, 1], fe)
    ncomp, lab = connected_components(
        coo_matrix((np.ones(len(fa)), (fa[:, 0], fa[:, 1])), shape=(nf, nf)), directed=False
    )
    roots = np.unique(lab, return_index=True)[1]
    # graph with a virtual root nf joined to one face of every part; weights 1 (consistent), 2
    i = np.concatenate([fa[:, 0], fa[:, 1], np.full(len(roots), nf)])
    j = np.concatenate([fa[:, 1], fa[:, 0], roots])
    w = np.concatenate([1 + inc, 1 + inc, np.ones(len(roots))]).astype(float)
    g = coo_matrix((w, (i, j)), shape=(nf + 1, nf + 1)).tocsr()
    order, pred = breadth_first_order(g, nf, directed=True, return_predecessors=True)
    order = order[1:]  # drop the virtual root
    par = pred[order]
    edge_w = np.asarray(g[par, order]).reshape(-1)
    flip = np.zeros(nf + 1, dtype=bool)
    step = edge_w == 2
    # order is breadth-first: a parent is always set before its children
    fl = flip.tolist()
    for node, parent, s in zip(order.tolist(), par.tolist(), step.tolist()):
        fl[node] = fl[parent] ^ s
    flip = np.array(fl[:nf], dtype=bool)
    rows[flip] = [2, 1, 0]
    return rows


def _inherit(
    mesh: trimesh.Trimesh, labels: np.ndarray, hidden: np.ndarray, flip_part: np.ndarray, part_away: np.ndarray
) -> np.ndarray:
    """Flip decision for the ``hidden`` parts (nobody sees them): follow the nearest decided
    face that is nearly parallel (pieces of one surface split by cracks), else the centroid
    rule (``part_away`` < 0: the normals point inwards on average)."""
    from scipy.spatial import cKDTree

    area = mesh.area_faces
    cen = mesh.triangles_center
    nrm = mesh.face_normals * np.where(flip_part[labels], -1.0, 1.0)[:, None]
    decided = ~hidden[labels]
    out = part_away[hidden] < 0
    if not decided.any():
        return out
    tree = cKDTree(cen[decided])
    ask = np.nonzero(hidden[labels])[0]
    dist, j = tree.query(cen[ask])
    near = np.nonzero(decided)[0][j]
    dot = np.einsum("ij,ij->i", mesh.face_normals[ask], nrm[near])
    reach = 3.0 * np.sqrt(area[ask] + area[near]) + 1e-12
    w = area[ask] * dot * ((dist <= reach) & (np.abs(dot) > 0.8))
    vote = np.bincount(labels[ask], weights=w, minlength=len(flip_part))[hidden]
    total = np.bincount(labels[ask], weights=area[ask], minlength=len(flip_part))[hidden]
    sure = np.abs(vote) > 0.1 * total
    out[sure] = vote[sure] < 0
    return out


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
    # 1. consistent winding per part (breadth-first over shared edges)
    faces = faces[np.arange(len(faces))[:, None], consistent_winding(work)]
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
        bad = _edge_direction(faces, fa[:, 0], fe) == _edge_direction(faces, fa[:, 1], fe)
        np.logical_or.at(part_open, labels[fa[bad, 0]], True)

    # signed volume per part (divergence theorem): exact for closed parts
    tri = work.triangles
    signed = np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])) / 6.0
    part_volume = np.bincount(labels, weights=signed, minlength=nparts)
    # a closed part with (almost) no volume (two coincident sheets) has no inside: decide it
    # like an open part, by what is seen
    part_area = np.bincount(labels, weights=work.area_faces, minlength=nparts)
    flat = np.abs(part_volume) <= 1e-9 * part_area * float(np.linalg.norm(work.extents))
    part_open |= flat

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
        seen = (pf + pb > 0) | ~part_open
        flip_part[part_open & seen] = (pb > pf)[part_open & seen]
        hidden = part_open & ~seen
        unseen = int(hidden.sum())
        if unseen:
            flip_part[hidden] = _inherit(work, labels, hidden, flip_part, part_away)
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
