"""Grasp wrench spaces (DESIGN.md section 4).

* L1 GWS: conv(all w_ij), explicit qhull (few points).
* Linf GWS: Minkowski sum over contacts of conv({0} U {w_ij}). Its explicit hull has
  (k+1)^n points; instead we grow an inner hull from support points
  (``expanding_polytope``): h(u) = sum_i max(0, max_j u . w_ij). The inner hull's nearest
  facet is a lower bound on the exact distance, every support value an upper bound; the
  iteration stops when they meet (the nearest facet lies on the true boundary). A warm
  start (projected subgradient descent of h on the sphere) gives a good upper bound first,
  so facets above it are never refined; points are shrunk by 1e-10 towards the origin
  (still inside, general position for qhull) and the final value is refitted through the
  unshrunk facet vertices. 4 x 8: ~10 ms CPU, ~1500 x faster than the explicit hull here;
  the Linf volume comes from a mixed subdivision instead (grasp/linf_volume.py).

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
_SHRINK = 1e-10  # random inward shrink of inner-hull points (general position for qhull)
# Incremental qhull is 1.5-10x faster than rebuilding every step, but a qhull topology
# error inside scipy's add_points calls exit() (code 7, qh_ERRtopology) instead of raising:
# random 3-8 contact formations on LDEF hit it even on shrunk points (see
# tests/unit/test_gws_no_exit.py). Off until scipy raises there; rebuilds are safe.
_INCREMENTAL = False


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


_L1_CACHE: tuple = (None, None)  # (key, hull) of the last call: score asks 5 metrics of one W


def l1_hull(W: np.ndarray) -> ConvexHull | None:
    """W : (n, k, 6) primitive wrenches -> qhull of their union (or None if degenerate)."""
    global _L1_CACHE
    W = np.ascontiguousarray(W, dtype=float)
    key = (W.shape, W.tobytes())
    cached = _L1_CACHE  # one tuple, read and written atomically
    if cached[0] == key:
        return cached[1]
    hull = safe_hull(W.reshape(-1, W.shape[-1]))
    _L1_CACHE = (key, hull)
    return hull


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
    exact: bool = True  # False only if the iteration cap hit: distance is then a lower bound


def _fibonacci_dirs(q: int, dim: int, rng_seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(rng_seed)
    U = rng.normal(size=(q, dim))
    return U / np.linalg.norm(U, axis=1, keepdims=True)


class _InnerHull:
    """Incremental qhull of a growing set of support points (never raises QhullError).

    On a qhull precision/topology error (the point sets of Minkowski sums are highly
    degenerate) the hull is rebuilt from all points with the next option set (wide merges
    allowed, exact merges, then joggled). The equations only ever serve as lower bounds
    (an inner hull) and as directions to query the support function, so a rebuilt or
    joggled hull keeps the certificate valid.
    """

    _OPTIONS = ("Q12", "Qx Q12", "Q12 Q3 Q5")

    def __init__(self, points: np.ndarray, shrink: float = 0.0, seed: int = 0):
        self._shrink = shrink
        self._rng = np.random.default_rng(seed)
        pts = np.asarray(points, dtype=float)
        self._keys = {p.tobytes() for p in pts}
        self.exact_points = pts  # unshrunk, row for row with ``points``
        self.points = self._perturb(pts)
        self.hull: ConvexHull | None = None
        self.incremental = False
        self._build()

    def _perturb(self, pts: np.ndarray) -> np.ndarray:
        """Shrink each point towards the origin by a random factor in [1 - shrink, 1]: the
        points stay in P (0 is in P, P convex), and leave the coplanar positions that make
        qhull merge facets."""
        if self._shrink <= 0:
            return pts
        return pts * (1.0 - self._shrink * self._rng.random((len(pts), 1)))

    def _build(self, start: int = 0) -> None:
        self.close()
        self.hull = None
        if len(self.points) <= self.points.shape[1]:
            return
        for opt in self._OPTIONS[start:]:
            try:
                # scipy's incremental add_points ends the process (exit code 7,
                # qh_ERRtopology) on a qhull topology error instead of raising: only use it
                # on shrunk points (general position, no merges), see _INCREMENTAL
                inc = _INCREMENTAL and self._shrink > 0
                self.hull = ConvexHull(self.points, incremental=inc, qhull_options=opt)
                self.incremental = inc
                return
            except (QhullError, ValueError):
                continue
        self.incremental = False
        try:
            self.hull = ConvexHull(self.points, qhull_options="QJ")
        except (QhullError, ValueError):
            self.hull = None

    def add(self, new: np.ndarray) -> int:
        """Add the points not yet in the set; returns how many were new."""
        fresh = []
        for p in np.asarray(new, dtype=float):
            key = p.tobytes()
            if key not in self._keys:
                self._keys.add(key)
                fresh.append(p)
        if not fresh:
            return 0
        fresh = np.array(fresh)
        shrunk = self._perturb(fresh)
        self.exact_points = np.vstack([self.exact_points, fresh])
        self.points = np.vstack([self.points, shrunk])
        if self.hull is not None and self.incremental:
            try:
                self.hull.add_points(shrunk)
                return len(fresh)
            except (QhullError, ValueError):
                pass
        self._build()
        return len(fresh)

    def close(self) -> None:
        if self.hull is not None and self.incremental:
            try:
                self.hull.close()
            except Exception:  # a hull left broken by a qhull error
                pass
        self.incremental = False


_SPREAD = True
_MAX_BATCH = 64
_WARM = 48  # warm-start directions from descent_directions (0: none)


def _spread(simplices: np.ndarray, cand: np.ndarray, batch: int) -> np.ndarray:
    """Up to ``batch`` of the candidate facets (nearest first) that share no vertex with an
    already chosen one: their support points tend to lift different regions of the hull,
    so a step adds fewer redundant points (each step costs a full export of the hull)."""
    used: set = set()
    out = []
    for f in cand:
        vs = simplices[f]
        if used.isdisjoint(vs.tolist()):
            out.append(f)
            used.update(vs.tolist())
            if len(out) >= batch:
                break
    return np.array(out if out else cand[:1], dtype=np.int64)


def descent_directions(support, dim: int, starts: int = 48, steps: int = 60, seed: int = 0) -> np.ndarray:
    """Directions near local minima of h(u) on the unit sphere (projected subgradient
    descent from the +-axes and random starts, all at once). Only a warm start: their
    support values are upper bounds that let the exact iteration skip facets above them.
    Returns (q, d) unit vectors, the best first."""
    rng = np.random.default_rng(seed)
    U = np.vstack([np.eye(dim), -np.eye(dim), rng.normal(size=(max(starts - 2 * dim, 0), dim))])
    U /= np.linalg.norm(U, axis=1, keepdims=True)
    best_h = np.full(len(U), np.inf)
    best_u = U.copy()
    for k in range(steps):
        h, g = support(U)
        better = h < best_h
        best_h[better], best_u[better] = h[better], U[better]
        grad = g - h[:, None] * U  # tangential part of the subgradient of h on the sphere
        gn = np.linalg.norm(grad, axis=1, keepdims=True)
        U = U - (0.3 / (1.0 + 0.15 * k)) * grad / np.maximum(gn, 1e-300) * np.minimum(1.0, gn)
        U /= np.linalg.norm(U, axis=1, keepdims=True)
    return best_u[np.argsort(best_h)]


def _refit(support, inner: "_InnerHull", facets: np.ndarray, tol: float) -> float:
    """Upper bounds from the exact (unshrunk) hyperplanes of the nearest facets: min over
    them of h(n) with n the unit normal through the facet's unshrunk vertices (inf if none
    is well defined). On a facet of P this is its exact offset."""
    best = np.inf
    simp = inner.hull.simplices[facets]
    for s in simp:
        X = inner.exact_points[s]  # (d, d)
        try:
            n = np.linalg.solve(X, np.ones(len(s)))  # n . x = 1 on the facet
        except np.linalg.LinAlgError:
            continue
        norm = float(np.linalg.norm(n))
        if not np.isfinite(norm) or norm <= 0:
            continue
        u = n / norm
        h, _ = support(u[None, :])
        if h[0] > tol:
            best = min(best, float(h[0]))
    return best


def expanding_polytope(
    support: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    init_points: np.ndarray,
    scale: float,
    full: bool = False,
    max_iterations: int = 2000,
    batch: int = 32,
    seed_dirs: np.ndarray | None = None,
) -> PolytopeResult:
    """Exact distance from the origin to the boundary of a convex polytope P given by its
    support function (an expanding-polytope / EPA iteration in R^d).

    support(U (q, d)) -> (h (q,), argmax points (q, d)); init_points (p, d) lie in P (used
    only if the support points along the +-axes do not span R^d).

    Certificate: the inner hull H = conv(support points) lies in P (each point is shrunk
    towards the origin by a random factor in [1 - 1e-10, 1], which keeps it in P and puts
    the points in general position for qhull, and costs at most that relative factor on
    the bound), so its nearest facet offset L is a lower bound on the distance; every
    support value h(u), |u| = 1, is an upper bound U. Each step queries h along the normals
    of up to ``batch`` distinct facets of H below U, nearest first and sharing no vertex
    (all facets tied with the nearest, up to 64, for symmetric grasps), and adds the support
    points beyond their facets (incremental qhull; each step costs about 1 us per facet of
    H, so fewer, fuller steps pay). It stops when L >= U (1 - 4e-10) - tol, at the latest
    when the nearest facet of H lies on a facet of P, then refits the nearest facets through
    their unshrunk vertices and returns the smallest support value found (exact on a facet
    of P; the distance is within 4e-10 relative of it in any case). 0 when P has a
    supporting half-space through (or beyond) the origin. ``seed_dirs`` (q, d): extra
    initial support directions. ``full=True`` iterates until every facet is tight (H = P up
    to the shrink).
    """
    dim = init_points.shape[1]
    tol = 1e-3 * _REL_TOL * max(scale, 1e-300)  # float64 round-off of support values

    def slack(v):
        return 4.0 * _SHRINK * np.abs(v) + tol

    axes = np.vstack([np.eye(dim), -np.eye(dim)])
    if seed_dirs is not None and len(seed_dirs):
        axes = np.vstack([axes, seed_dirs / np.linalg.norm(seed_dirs, axis=1, keepdims=True)])
    h_ax, ax_pts = support(axes)
    if np.any(h_ax <= tol):  # a coordinate half-space through the origin contains P
        return PolytopeResult(0.0, None, ax_pts, 0)
    upper = float(np.min(h_ax))
    inner = _InnerHull(np.unique(ax_pts, axis=0), shrink=_SHRINK)
    it = 0
    try:
        while inner.hull is None:  # the axis support points do not span R^d yet
            it += 1
            h, sp = support(_fibonacci_dirs(4 * dim, dim, it))
            if np.any(h <= tol):
                return PolytopeResult(0.0, None, inner.points, it)
            upper = min(upper, float(np.min(h)))
            added = inner.add(np.vstack([sp, init_points]) if it == 1 else sp)
            if it > 20 or (added == 0 and it > 2):
                return PolytopeResult(0.0, None, inner.points, it)
        stalls = 0
        while it < max_iterations:
            it += 1
            hull = inner.hull
            eq = hull.equations
            offsets = -eq[:, -1]  # n . x <= offset inside
            order = np.argsort(offsets)
            lower = float(offsets[order[0]])
            if not full and lower >= upper - slack(upper):
                upper = min(upper, _refit(support, inner, order[:8], tol))
                return PolytopeResult(upper if upper > tol else 0.0, hull, inner.points, it)
            if full:
                idx = order
            else:
                # distinct hyperplanes below the upper bound, nearest first (one facet of P
                # may come as several simplices)
                k = max(1, int(np.searchsorted(offsets[order], upper - slack(upper))))
                cand = order[: min(k, max(64 * batch, 4096))]
                _, first = np.unique(np.round(eq[cand] * 1e9), axis=0, return_index=True)
                cand = cand[np.sort(first)]
                # symmetric grasps: refine every facet tied with the nearest in one step
                tied = int(np.sum(offsets[cand] <= lower + 1e-7 * abs(lower) + tol))
                nb = min(max(batch, tied), _MAX_BATCH)
                idx = _spread(hull.simplices, cand, nb) if _SPREAD else cand[:nb]
            h, sp = support(eq[idx, :-1])
            if np.any(h <= tol):  # P lies in a half-space n . x <= ~0: origin not inside
                return PolytopeResult(0.0, hull, inner.points, it)
            upper = min(upper, float(np.min(h)))
            grow = h - offsets[idx] > slack(h)
            if not np.any(grow):
                if full:
                    return PolytopeResult(lower if lower > tol else 0.0, hull, inner.points, it)
                continue  # these facets are tight: the upper bound came down to them
            if inner.add(sp[grow]) == 0:
                # known points beyond a facet: a qhull precision artefact; rebuild with the
                # next option set, and give the certified lower bound if it persists
                stalls += 1
                if stalls > 2:
                    return PolytopeResult(lower if lower > tol else 0.0, hull, inner.points, it, exact=False)
                inner._build(start=stalls)
            if inner.hull is None:
                return PolytopeResult(0.0, None, inner.points, it)
        hull = inner.hull
        d = float(np.min(-hull.equations[:, -1]))
        return PolytopeResult(d if d > tol else 0.0, hull, inner.points, max_iterations, exact=False)
    finally:
        inner.close()


def linf_polytope(W: np.ndarray, full: bool = False) -> PolytopeResult:
    """Exact inner description of the Linf GWS around the origin."""
    init = W.reshape(-1, W.shape[-1])
    scale = float(np.abs(init).max()) * W.shape[0]

    def support(U):
        return linf_support(W, U)

    seeds = None if full or not _WARM else descent_directions(support, init.shape[1])[:_WARM]
    return expanding_polytope(support, init, scale, full=full, seed_dirs=seeds)


def transformed_linf_polytope(W: np.ndarray, S: np.ndarray, shift: np.ndarray) -> PolytopeResult:
    """Linf GWS mapped by y -> S (y - shift): support h'(u) = h(S' u) - u . S shift."""
    WS = W @ S.T
    s = S @ shift

    def support(U):
        vals, pts = linf_support(WS, U)
        return vals - U @ s, pts - s

    init = WS.reshape(-1, WS.shape[-1]) - s
    scale = float(np.abs(WS).max()) * W.shape[0] + float(np.abs(s).max())
    seeds = descent_directions(support, init.shape[1])[:_WARM] if _WARM else None
    return expanding_polytope(support, init, scale, seed_dirs=seeds)
