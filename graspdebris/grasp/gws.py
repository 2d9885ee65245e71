"""Grasp wrench spaces (DESIGN.md section 4).

* L1 GWS: conv(all w_ij), explicit qhull (few points).
* Linf GWS: Minkowski sum over contacts of conv({0} U {w_ij}). Its explicit hull has
  (k+1)^n points; instead we grow an inner hull from support points
  (``expanding_polytope``): h(u) = sum_i max(0, max_j u . w_ij). The inner hull's nearest
  facet is a lower bound on the exact distance; when the support value along that facet's
  normal equals its offset, the facet lies on the true boundary and the bound is exact.

Degenerate sets (rank < 6, coplanar, duplicates) give distance 0, never a qhull exception.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.spatial import ConvexHull, QhullError

DIM = 6
CLOSURE_TOL = 1e-9
_REL_TOL = 1e-11  # support-vs-facet tightness, relative to the wrench scale


def safe_hull(points: np.ndarray) -> ConvexHull | None:
    """qhull of points (q, d), or None when the set is degenerate (not full-dimensional)."""
    pts = np.asarray(points, dtype=float)
    if len(pts) <= pts.shape[1]:
        return None
    centered = pts - pts.mean(axis=0)
    s = np.linalg.svd(centered, compute_uv=False)
    if s[-1] <= 1e-10 * max(s[0], 1e-300):
        return None
    try:
        return ConvexHull(pts)
    except (QhullError, ValueError):
        try:
            return ConvexHull(pts, qhull_options="Qt Q12")
        except (QhullError, ValueError):
            return None


def hull_distance(hull: ConvexHull | None) -> float:
    """Distance from the origin to the nearest facet, 0 unless the origin is strictly inside."""
    if hull is None:
        return 0.0
    d = float(np.min(-hull.equations[:, -1]))
    return d if d > CLOSURE_TOL else 0.0


def l1_hull(W: np.ndarray) -> ConvexHull | None:
    """W : (n, k, 6) primitive wrenches -> qhull of their union (or None if degenerate)."""
    return safe_hull(W.reshape(-1, W.shape[-1]))


def linf_support(W: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Support of the Linf GWS. W : (n, k, 6), U : (q, 6) -> values (q,), points (q, 6)."""
    dots = np.einsum("nkd,qd->qnk", W, U)  # (q, n, k)
    j = np.argmax(dots, axis=2)  # (q, n)
    best = np.take_along_axis(dots, j[..., None], axis=2)[..., 0]  # (q, n)
    active = best > 0.0
    chosen = W[np.arange(W.shape[0])[None, :], j]  # (q, n, 6)
    pts = np.einsum("qn,qnd->qd", active.astype(float), chosen)
    vals = np.where(active, best, 0.0).sum(axis=1)
    return vals, pts


def linf_explicit_points(W: np.ndarray) -> np.ndarray:
    """All (k+1)^n Minkowski-sum points of conv({0} U W_i) (reference method; small n only)."""
    sets = [np.vstack([np.zeros((1, W.shape[-1])), Wi]) for Wi in W]
    pts = sets[0]
    for s in sets[1:]:
        pts = (pts[:, None, :] + s[None, :, :]).reshape(-1, W.shape[-1])
        h = safe_hull(pts)
        if h is not None:  # prune to the vertices of the partial sum
            pts = pts[h.vertices]
    return pts


@dataclass
class PolytopeResult:
    distance: float  # exact distance from the origin to the boundary, 0 if not strictly inside
    hull: ConvexHull | None  # the final inner hull (its nearest facet is on the true boundary)
    points: np.ndarray
    iterations: int


def _fibonacci_dirs(q: int, dim: int, rng_seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(rng_seed)
    U = rng.normal(size=(q, dim))
    return U / np.linalg.norm(U, axis=1, keepdims=True)


def expanding_polytope(
    support: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    init_points: np.ndarray,
    scale: float,
    full: bool = False,
    max_iterations: int = 400,
    batch: int = 64,
) -> PolytopeResult:
    """Grow an inner hull of a convex polytope P from its support function.

    support(U (q, d)) -> (h (q,), argmax points (q, d)); init_points (p, d) lie in P.
    Returns the exact distance from the origin to the boundary of P (0 if the origin is not
    strictly inside). With ``full=True`` iterate until every facet is tight (the hull is P).
    """
    dim = init_points.shape[1]
    tol = _REL_TOL * max(scale, 1e-300)
    axes = np.vstack([np.eye(dim), -np.eye(dim)])
    _, ax_pts = support(axes)
    pts = np.unique(np.vstack([init_points, ax_pts]).round(15), axis=0)
    hull = None
    for it in range(1, max_iterations + 1):
        hull = safe_hull(pts)
        if hull is None:
            # not full-dimensional yet: add support points along random directions
            U = _fibonacci_dirs(4 * dim, dim, it)
            h, sp = support(U)
            if np.all(h <= tol):  # the whole set sits in a half-space through the origin
                return PolytopeResult(0.0, None, pts, it)
            new = np.vstack([pts, sp])
            if len(np.unique(new.round(14), axis=0)) == len(np.unique(pts.round(14), axis=0)):
                return PolytopeResult(0.0, None, pts, it)
            pts = np.unique(new.round(15), axis=0)
            continue
        normals = hull.equations[:, :-1]
        offsets = -hull.equations[:, -1]  # n . x <= offset inside
        outside = offsets <= tol
        if np.any(outside):
            # origin on or outside the inner hull: is it outside P itself?
            idx = np.where(outside)[0]
            idx = idx[np.argsort(offsets[idx])][:batch]
            h, sp = support(normals[idx])
            if np.any(h <= tol):
                return PolytopeResult(0.0, hull, pts, it)
            grow = h > offsets[idx] + tol
            if not np.any(grow):
                return PolytopeResult(0.0, hull, pts, it)
            pts = np.vstack([pts[hull.vertices], sp[grow]])
            continue
        order = np.argsort(offsets)
        idx = order if full else order[:batch]
        h, sp = support(normals[idx])
        gap = h - offsets[idx]
        grow = gap > tol
        if not full and not grow[0]:
            return PolytopeResult(float(offsets[order[0]]), hull, pts, it)
        if not np.any(grow):
            return PolytopeResult(float(offsets[order[0]]), hull, pts, it)
        pts = np.vstack([pts[hull.vertices], sp[grow]])
    # iteration cap: the nearest facet's distance is a certified lower bound
    d = float(np.min(-hull.equations[:, -1])) if hull is not None else 0.0
    return PolytopeResult(max(d, 0.0), hull, pts, max_iterations)


def linf_polytope(W: np.ndarray, full: bool = False) -> PolytopeResult:
    """Exact inner description of the Linf GWS around the origin."""
    init = W.reshape(-1, W.shape[-1])
    scale = float(np.abs(init).max()) * W.shape[0]
    return expanding_polytope(lambda U: linf_support(W, U), init, scale, full=full)


def transformed_linf_polytope(W: np.ndarray, S: np.ndarray, shift: np.ndarray) -> PolytopeResult:
    """Linf GWS mapped by y -> S (y - shift): support h'(u) = h(S' u) - u . S shift."""
    WS = W @ S.T
    s = S @ shift

    def support(U):
        vals, pts = linf_support(WS, U)
        return vals - U @ s, pts - s

    init = WS.reshape(-1, WS.shape[-1]) - s
    scale = float(np.abs(WS).max()) * W.shape[0] + float(np.abs(s).max())
    return expanding_polytope(support, init, scale)
