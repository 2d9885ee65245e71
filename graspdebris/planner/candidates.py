"""Candidate contacts: Poisson-disk surface samples, their feasibility, and the neighbour graph.

``generate_candidates`` draws ``[planner] candidates`` area-weighted surface points with
Poisson-disk spacing (normals from the faces), tests each for contact feasibility and
keeps the reason for every rejection. Deterministic for a given generator state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..geometry.sampling import sample_surface_poisson
from .feasibility import KeepOut, compatibility, contact_reasons, parse_keep_outs


@dataclass(frozen=True, eq=False)
class CandidateSet:
    """All sampled contacts and the feasible subset the search works on.

    positions, normals : (c, 3) mesh axes (normals outward), reasons : (c,) str ("" feasible);
    feasible : (f,) indices into the c samples; the arrays below are over the f feasible
    ones: pos (f, 3) / nrm (f, 3) mesh axes, pos_body / nrm_body (f, 3) body frame,
    neighbours (f, K) nearest feasible candidates (surface neighbours, Euclidean),
    compatible (f, f) bool (spacing and body overlap). radius: the Poisson-disk radius.
    """

    positions: np.ndarray
    normals: np.ndarray
    reasons: np.ndarray
    feasible: np.ndarray
    pos: np.ndarray
    nrm: np.ndarray
    pos_body: np.ndarray
    nrm_body: np.ndarray
    neighbours: np.ndarray
    compatible: np.ndarray
    radius: float
    keep_outs: tuple[KeepOut, ...]

    @property
    def count(self) -> int:
        return len(self.positions)

    @property
    def n_feasible(self) -> int:
        return len(self.feasible)


def build_candidate_set(debris, positions, normals, reasons, agents_cfg: dict, radius: float,
                        keep_outs=(), n_neighbours: int = 8) -> CandidateSet:
    """Assemble a CandidateSet from samples and their rejection reasons (all (c, ...))."""
    positions = np.asarray(positions, dtype=float)
    normals = np.asarray(normals, dtype=float)
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    reasons = np.asarray(reasons, dtype=object)
    feas = np.where(reasons == "")[0]
    pos, nrm = positions[feas], normals[feas]
    f = len(feas)
    if f > 1:
        k = min(n_neighbours + 1, f)
        _, nb = cKDTree(pos).query(pos, k=k)
        nb = np.asarray(nb, dtype=int).reshape(f, k)[:, 1:]
    else:
        nb = np.zeros((f, 0), dtype=int)
    return CandidateSet(
        positions=positions,
        normals=normals,
        reasons=reasons,
        feasible=feas,
        pos=pos,
        nrm=nrm,
        pos_body=debris.to_body(pos) if f else np.zeros((0, 3)),
        nrm_body=debris.dir_to_body(nrm) if f else np.zeros((0, 3)),
        neighbours=nb,
        compatible=compatibility(pos, nrm, agents_cfg) if f else np.zeros((0, 0), dtype=bool),
        radius=float(radius),
        keep_outs=tuple(keep_outs),
    )


def generate_candidates(debris, cfg, rng: np.random.Generator, count: int | None = None) -> CandidateSet:
    """Sample ``count`` (default ``[planner] candidates``) contacts and test them.

    When thin parts (not allowed) cost more than half of the samples, a second Poisson-disk
    pass over the other faces tops the feasible set up towards ``count`` (a small bus with
    big wings still gets dense candidates); its samples come after the first pass's.
    """
    keep_outs = parse_keep_outs(cfg["planner"].get("keep_out", []), debris)
    n = int(count if count is not None else cfg["planner"]["candidates"])
    allow_thin = bool(cfg["debris"].get("allow_thin", False))
    s = sample_surface_poisson(debris.mesh, n, rng)
    reasons = contact_reasons(debris, s.points, s.normals, cfg["agents"], keep_outs, s.faces, allow_thin)
    pos, nrm, radius = s.points, s.normals, s.radius
    thin = getattr(debris, "thin_faces", None)
    if thin is not None and not allow_thin and np.sum(reasons == "thin") > n // 2:
        keep = np.where(~np.asarray(thin, dtype=bool))[0]
        if len(keep):
            sub = debris.mesh.submesh([keep], append=True)
            extra = max(n - int(np.sum(reasons == "")), 1)
            s2 = sample_surface_poisson(sub, extra, rng)
            faces2 = keep[s2.faces]
            d, _ = cKDTree(pos).query(s2.points)
            fresh = d >= 0.5 * s2.radius
            p2, n2 = s2.points[fresh], np.asarray(debris.mesh.face_normals, dtype=float)[faces2[fresh]]
            r2 = contact_reasons(debris, p2, n2, cfg["agents"], keep_outs, faces2[fresh], allow_thin)
            pos, nrm = np.vstack([pos, p2]), np.vstack([nrm, n2])
            reasons = np.concatenate([reasons, r2])
            radius = min(radius, s2.radius)
    return build_candidate_set(debris, pos, nrm, reasons, cfg["agents"], radius, keep_outs)


def refine_candidates(debris, cfg, cands: CandidateSet, formations, level: int,
                      per_ring: int = 8, fractions=(1 / 3, 2 / 3, 1.0)) -> CandidateSet | None:
    """Densify around the contacts of ``formations`` (tuples of feasible indices).

    New samples lie on rings in each contact's tangent plane, radius 0.75 x 0.45^(level-1)
    x the Poisson radius, projected onto the surface (face normals there), tested for
    feasibility and appended after the existing samples (old indices unchanged). Returns
    None when nothing new was added.
    """
    import trimesh

    from ..geometry.clearance import tangent_ring

    idx = sorted({int(i) for f in formations for i in f})
    if not idx:
        return None
    R = cands.radius * 0.75 * 0.45 ** (level - 1)
    ring = tangent_ring(cands.pos[idx], cands.nrm[idx], R, per_ring, fractions).reshape(-1, 3)
    pts, _, tri = trimesh.proximity.closest_point(debris.mesh, ring)
    nrm = np.asarray(debris.mesh.face_normals, dtype=float)[tri]
    d, _ = cKDTree(cands.positions).query(pts)
    fresh = d > 0.2 * R / len(fractions)
    if not np.any(fresh):
        return None
    pts, nrm, tri = pts[fresh], nrm[fresh], np.asarray(tri)[fresh]
    _, first = np.unique(np.round(pts / (0.2 * R / len(fractions))).astype(np.int64), axis=0, return_index=True)
    keep = np.sort(first)
    pts, nrm, tri = pts[keep], nrm[keep], tri[keep]
    reasons = contact_reasons(debris, pts, nrm, cfg["agents"], cands.keep_outs, tri,
                              bool(cfg["debris"].get("allow_thin", False)))
    return build_candidate_set(
        debris,
        np.vstack([cands.positions, pts]),
        np.vstack([cands.normals, nrm]),
        np.concatenate([cands.reasons, reasons]),
        cfg["agents"],
        cands.radius,
        cands.keep_outs,
    )
