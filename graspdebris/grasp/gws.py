"""Grasp wrench spaces (DESIGN.md section 4).

* L1 GWS: conv(all w_ij), explicit qhull (few points).
* Linf GWS: Minkowski sum over contacts of conv({0} U {w_ij}). Its explicit hull has
  (k+1)^n points; instead we grow an inner hull from support points
  (``expanding_polytope``): h(u) = sum_i max(0, max_j u . w_ij) (the support of a
  Minkowski sum is the sum of the summands' supports, one matrix product for many u).
  The inner hull's nearest facet is a lower bound on the exact distance, every support
  value an upper bound; the iteration stops when they meet (every facet below the upper
  bound lies on the true boundary). It starts from the support points along the +-axes
  and inserts one support point per step, that of the nearest facet not yet found tight,
  into an incremental beneath-beyond hull (``_InnerHull``; one qhull at the start, a qhull
  rebuild only after a degenerate step). Points are shrunk by 1e-10 towards the origin
  (still inside, general position) and the final value is refitted through the unshrunk
  facet vertices. 4 x 8: ~5 ms CPU (scripts/bench_metrics.py); the Linf volume comes
  from a mixed subdivision instead (grasp/linf_volume.py).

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
# scipy's incremental qhull (ConvexHull(..., incremental=True).add_points) calls exit()
# (code 7, qh_ERRtopology) on a qhull topology error instead of raising: random 3-8
# contact formations on LDEF hit it even on shrunk points (tests/unit/test_gws_no_exit.py).
# Never used: _InnerHull grows its own hull in numpy and falls back to a full qhull.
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


def linf_support_fn(W: np.ndarray) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """The support function of the Linf GWS of W (n, k, 6) as a callable U (q, 6) ->
    (values (q,), points (q, 6)), with W's matrices prepared once.

    h(u) = sum_i max(0, max_j u . w_ij): the support of a Minkowski sum is the sum of the
    summands' supports, and each summand conv({0} U W_i) is a row of k + 1 points, the
    zero first (argmax takes the first maximum: no contribution on a tie with 0). One
    matrix product serves all q directions."""
    W = np.asarray(W, dtype=float)
    n, k, dim = W.shape
    Wz = np.concatenate([np.zeros((n, 1, dim)), W], axis=1).reshape(n * (k + 1), dim)
    WzT = np.ascontiguousarray(Wz.T)
    base = np.arange(n) * (k + 1)

    def support(U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dots = (np.asarray(U, dtype=float) @ WzT).reshape(len(U), n, k + 1)
        j = dots.argmax(axis=2)  # (q, n)
        return dots.max(axis=2).sum(axis=1), Wz[j + base].sum(axis=1)

    return support


def linf_support(W: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Support of the Linf GWS. W : (n, k, 6), U : (q, 6) -> values (q,), points (q, 6)."""
    return linf_support_fn(W)(U)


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


@dataclass(frozen=True)
class InnerHull:
    """The final inner hull of an expanding polytope: facets ``equations`` (f, d + 1), rows
    [u, -offset] with u . x <= offset inside (qhull's convention), ``simplices`` (f, d)
    vertex rows of ``points`` (p, d) (shrunk towards the origin, see expanding_polytope)."""

    equations: np.ndarray
    simplices: np.ndarray
    points: np.ndarray


@dataclass
class PolytopeResult:
    distance: float  # exact distance from the origin to the boundary, 0 if not strictly inside
    hull: InnerHull | None  # the final inner hull (its nearest facet is on the true boundary)
    points: np.ndarray
    iterations: int
    exact: bool = True  # False only if the iteration cap hit: distance is then a lower bound


def _fibonacci_dirs(q: int, dim: int, rng_seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(rng_seed)
    U = rng.normal(size=(q, dim))
    return U / np.linalg.norm(U, axis=1, keepdims=True)


# facet and point ids: int32 halves the memory the random gathers of an insertion touch (ids stay
# far below 2^31: a hull that large would not fit in memory anyway)
_IDX = np.int32


class _HullError(Exception):
    """A beneath-beyond step met a degenerate configuration: rebuild with qhull."""


class _InnerHull:
    """Convex hull of a growing point set in R^d with simplicial facets (never raises
    QhullError, never calls scipy's incremental qhull, see ``_INCREMENTAL``).

    Built by qhull (option sets tried in turn, joggle last), then grown point by point
    (beneath-beyond): the facets a new point sees are replaced by the cone from the point
    over their horizon ridges. A new facet's hyperplane comes from the two facets at its
    ridge (the pencil of hyperplanes through a ridge: a positive combination of the seen
    and the unseen one, so no cancellation), its neighbours from matching the sub-ridges
    through the new point. A point within ``eps`` of a facet's hyperplane counts as beneath
    it (a flat ridge, at most eps away from convex); an inconsistent step (an open horizon)
    rebuilds everything with qhull. Facets: rows of ``V`` (vertex ids into ``points``),
    ``N`` (the neighbour opposite each vertex), columns of ``E`` (d + 1, cap) = [u; -offset]
    (unit outward normal u, u . x <= offset inside; dead columns are [0; -inf]); ``open``
    the offsets of the facets not yet found tight (inf for tight and dead ones).

    ``exact_points`` are the points as given; ``points`` are shrunk towards the origin by
    a random factor in [1 - shrink, 1] (they stay in P when 0 is in P, and leave the
    coplanar positions of Minkowski sums). Both hold ``npts`` rows.
    """

    _OPTIONS = ("Q12", "Qx Q12", "Q12 Q3 Q5", "QJ")
    _NOKEY = np.iinfo(np.int64).max  # sub-ridge key of the slot of the new point (unpaired)

    def __init__(self, points: np.ndarray, shrink: float, scale: float, seed: int = 0):
        self._shrink = shrink
        self._rng = np.random.default_rng(seed)
        pts = np.asarray(points, dtype=float)
        self.d = d = pts.shape[1]
        self._keys = {p.tobytes() for p in pts}
        self.npts = len(pts)
        cap = max(64, 2 * len(pts))
        self._P = np.ones((cap, d + 1))  # shrunk points (homogeneous: last column 1)
        self._X = np.zeros((cap, d))  # exact points
        self._P[: self.npts, :d] = self._perturb(pts)
        self._X[: self.npts] = pts
        self.eps = 2e-15 * max(scale, 1e-300)
        # a sub-ridge's key: the sum of random 63-bit tags of its vertex ids (order-free,
        # wrapping int64 sums; a collision would show as a key three times: a rebuild)
        self._tag_rng = np.random.default_rng(seed + 1)
        self._tag = self._tag_rng.integers(0, self._NOKEY, size=cap, dtype=np.int64)
        self.rebuilds = 0
        self.ok = False
        self.build()

    @property
    def points(self) -> np.ndarray:
        return self._P[: self.npts, : self.d]

    @property
    def exact_points(self) -> np.ndarray:
        return self._X[: self.npts]

    def offsets(self) -> np.ndarray:
        """(nfac,) facet offsets, inf for dead facets."""
        return -self.E[self.d, : self.nfac]

    def offsets_of(self, idx: np.ndarray) -> np.ndarray:
        return -self.E[self.d, idx]

    def normals(self, idx: np.ndarray) -> np.ndarray:
        """(len(idx), d) unit outward normals of facets idx."""
        return self.E[: self.d, idx].T

    def _perturb(self, pts: np.ndarray) -> np.ndarray:
        if self._shrink <= 0:
            return pts
        return pts * (1.0 - self._shrink * self._rng.random((len(pts), 1)))

    def build(self, start: int = 0) -> None:
        """(Re)build from all points with qhull; ``ok`` False if no option set works."""
        self.rebuilds += 1
        self.ok = False
        self.incremental = False
        if self.npts <= self.d:
            return
        for opt in self._OPTIONS[start:]:
            try:
                hull = ConvexHull(self.points, qhull_options=opt)
            except (QhullError, ValueError):
                continue
            self._from_qhull(hull, joggled=opt == "QJ")
            return

    def _from_qhull(self, hull: ConvexHull, joggled: bool) -> None:
        self.V = np.array(hull.simplices, dtype=_IDX)
        self.N = np.array(hull.neighbors, dtype=_IDX)
        self.E = np.ascontiguousarray(hull.equations.T)
        self.open = -self.E[self.d].copy()  # offsets of the facets not yet found tight, else inf
        self.nfac = len(self.V)
        self.ndead = 0
        self.ok = True
        # grow incrementally only from a consistent triangulated boundary (each facet is
        # its neighbours' neighbour) on unjoggled points
        back = self.N[self.N]
        sym = np.any(back == np.arange(self.nfac)[:, None, None], axis=2).all()
        self.incremental = bool(sym) and self.d >= 3 and not joggled
        if self.incremental:
            self._reserve(max(16384, 4 * self.nfac))  # room to grow (np.empty: cheap)

    def _reserve(self, extra: int) -> None:
        """Capacity for ``extra`` more facets (rows past ``nfac`` are never read)."""
        F, cap = self.nfac, len(self.V)
        if F + extra <= cap:
            return
        new = max(F + extra, 2 * cap)
        V, N = np.empty((new, self.d), dtype=_IDX), np.empty((new, self.d), dtype=_IDX)
        E, op = np.empty((self.d + 1, new)), np.empty(new)
        V[:F], N[:F], E[:, :F], op[:F] = self.V[:F], self.N[:F], self.E[:, :F], self.open[:F]
        self.V, self.N, self.E, self.open = V, N, E, op

    def _compact(self) -> None:
        """Drop dead facets in place (the capacity stays)."""
        live = self.live()
        L = len(live)
        ren = np.full(len(self.V), -1, dtype=_IDX)
        ren[live] = np.arange(L)
        self.V[:L], self.N[:L] = self.V[live], ren[self.N[live]]
        self.E[:, :L], self.open[:L] = self.E[:, live], self.open[live]
        self.nfac, self.ndead = L, 0

    def live(self) -> np.ndarray:
        return np.flatnonzero(np.isfinite(self.E[self.d, : self.nfac]))

    def _insert(self, pi: int) -> None:
        """Beneath-beyond step for point row ``pi`` (raises _HullError when inconsistent).
        A new facet is a seen facet's row with the vertex across the horizon ridge
        replaced by pi; its other d - 1 sub-ridges (the row less one slot) contain pi and
        pair up among the new facets."""
        F, d = self.nfac, self.d
        dist = self._P[pi] @ self.E[:, :F]  # signed distances (dead facets: -inf)
        vf = np.flatnonzero(dist > self.eps)
        if len(vf) == 0:
            return
        nb = self.N[vf]
        fh, ih = np.nonzero(dist[nb] <= self.eps)  # horizon ridges: (seen facet, opposite slot)
        m = len(fh)
        if m < d:
            raise _HullError("horizon too small")
        src, g = vf[fh], nb[fh, ih]
        ar = np.arange(m)
        newV = self.V[src]
        newV[ar, ih] = pi  # the neighbour across the ridge, g, is opposite slot ih
        # hyperplane through ridge and p: dist_f E_g - dist_g E_f (dist_f > 0 >= dist_g)
        En = self.E[:, g] * dist[src] - self.E[:, src] * dist[g]
        nn = np.sqrt(np.einsum("im,im->m", En[:d], En[:d]))
        if not np.all(nn > 0):
            raise _HullError("degenerate new facet")
        # neighbours among the new facets: each sub-ridge through p is shared by two
        T = self._tag[newV]  # (m, d)
        key = T.sum(axis=1)[:, None] - T  # (m, d): the facet less slot l
        key[ar, ih] = self._NOKEY
        # sort the keys with their flat index packed into the low bits (a plain sort is about
        # twice as fast as argsort); the high bits still tell sub-ridges apart (a collision of
        # two shows as four equal keys: a rebuild)
        bits = max(16, (m * d - 1).bit_length())
        low = (1 << bits) - 1
        packed = np.sort((key & ~low).ravel() | np.arange(m * d))[: m * (d - 1)]  # unpaired slots last
        o = packed & low
        ks = packed >> bits
        if np.any(ks[0::2] != ks[1::2]) or np.any(ks[1:-1:2] == ks[2::2]):
            raise _HullError("horizon is not a closed manifold")
        # the new facets take the slots of the ones they replace first (no dead rows in the
        # arrays, and neighbours stay close in memory), the rest go at the end
        nv = len(vf)
        if m >= nv:
            ids = np.concatenate([vf, np.arange(F, F + m - nv)]).astype(_IDX, copy=False)
            dead, grow = vf[:0], m - nv
        else:
            ids, dead, grow = vf[:m], vf[m:], 0
        if F + grow > len(self.V):
            self._reserve(grow)
        pos = np.argmax(self.N[g] == src[:, None], axis=1)
        self.N[g, pos] = ids  # the unseen neighbour now borders the new facet
        newN = np.empty((m, d), dtype=_IDX)
        newN[ar, ih] = g
        q, r = np.divmod(o, d)  # (facet, slot) of each sub-ridge end; pairs are adjacent
        newN[q[0::2], r[0::2]] = ids[q[1::2]]
        newN[q[1::2], r[1::2]] = ids[q[0::2]]
        self.V[ids] = newV
        self.N[ids] = newN
        En /= nn
        self.E[:, ids] = En
        self.open[ids] = -En[d]
        if len(dead):
            self.open[dead] = np.inf
            self.E[:, dead] = 0.0
            self.E[d, dead] = -np.inf
            self.ndead += len(dead)
        self.nfac += grow
        if self.ndead > self.nfac // 4 and self.nfac > 512:  # dead rows cost every O(F) pass
            self._compact()

    def add(self, new: np.ndarray) -> int:
        """Add the points not yet in the set (rows of new (q, d)); returns how many."""
        fresh = []
        for p in np.asarray(new, dtype=float):
            key = p.tobytes()
            if key not in self._keys:
                self._keys.add(key)
                fresh.append(p)
        if not fresh:
            return 0
        fresh = np.array(fresh)
        first, k = self.npts, len(fresh)
        if first + k > len(self._P):
            grow = max(first + k, 2 * len(self._P)) - len(self._P)
            self._P = np.vstack([self._P, np.ones((grow, self.d + 1))])
            self._X = np.vstack([self._X, np.zeros((grow, self.d))])
        self._P[first : first + k, : self.d] = self._perturb(fresh)
        self._X[first : first + k] = fresh
        self.npts += k
        if len(self._tag) < len(self._P):
            more = self._tag_rng.integers(0, self._NOKEY, size=len(self._P) - len(self._tag), dtype=np.int64)
            self._tag = np.concatenate([self._tag, more])
        if not self.ok or not self.incremental:
            self.build()
            return k
        try:
            for pi in range(first, self.npts):
                self._insert(pi)
        except _HullError:
            self.build()
        return k

    def view(self) -> InnerHull:
        live = self.live()
        return InnerHull(self.E[:, live].T.copy(), self.V[live], self.points.copy())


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


def _refit(support, inner: _InnerHull, facets: np.ndarray, tol: float):
    """The exact (unshrunk) hyperplanes of the given facets, n the unit normal through a
    facet's unshrunk vertices, and the support along them: (h(n) (f,), support points
    (f, d), gaps h(n) - n . x_vertex (f,)), for the facets where n is well defined. On a
    facet of P, h(n) is its exact offset and the gap is round-off."""
    X = inner.exact_points[inner.V[facets]]  # (f, d, d)
    d = inner.d
    ok = np.abs(np.linalg.det(X)) > 1e-14 * np.abs(X).max(axis=(1, 2)) ** d if len(X) else X[:, 0, 0] > 0
    X = X[ok]
    if len(X) == 0:
        return np.zeros(0), np.zeros((0, d)), np.zeros(0)
    n = np.linalg.solve(X, np.ones((len(X), d, 1)))[..., 0]  # n . x = 1 on the facet
    norm = np.linalg.norm(n, axis=1)
    good = np.isfinite(norm) & (norm > 0)
    if not np.any(good):
        return np.zeros(0), np.zeros((0, d)), np.zeros(0)
    h, sp = support(n[good] / norm[good, None])
    return h, sp, h - 1.0 / norm[good]


_QUERY = 8  # facets queried per step (nearest open ones first; one support call)
_BATCH = 1  # support points inserted per step (those of the nearest facets not tight)
_WARM = 0  # warm-start directions from descent_directions (0: none; they add points)


def expanding_polytope(
    support: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]],
    init_points: np.ndarray,
    scale: float,
    full: bool = False,
    max_iterations: int = 4000,
    batch: int | None = None,
    seed_dirs: np.ndarray | None = None,
) -> PolytopeResult:
    """Exact distance from the origin to the boundary of a convex polytope P given by its
    support function (an expanding-polytope / EPA iteration in R^d).

    support(U (q, d)) -> (h (q,), argmax points (q, d)); init_points (p, d) lie in P (used
    only if the support points along the +-axes and ``seed_dirs`` do not span R^d).

    Certificate: the inner hull H = conv(support points) lies in P (each point is shrunk
    towards the origin by a random factor in [1 - 1e-10, 1], which keeps it in P and puts
    the points in general position, and costs at most that relative factor on the bound),
    so its nearest facet offset L is a lower bound on the distance; every support value
    h(u), |u| = 1, is an upper bound U. Each step queries h along the normals of the
    ``_QUERY`` nearest facets of H below U not yet found tight (one support call), marks
    the tight ones, and inserts the support points beyond the nearest ``batch`` (default
    1) of the others (beneath-beyond, ``_InnerHull``): one point at a time, nearest facet
    first, adds the fewest points (each insertion costs about 0.3 ms at 10^4 facets, warm
    starts and larger batches only added points). It stops when every facet below
    U (1 - 4e-10) - tol is tight (then L >= U up to that slack). A polish follows: the
    nearest facets are refitted through their unshrunk vertices, and a vertex of P beyond
    such an exact hyperplane (missed within the slack) is inserted and the loop resumes
    (at most 3 times). It returns the smallest support value found (exact on a facet of
    P; within 4e-10 relative of the distance in any case). 0 when P
    has a supporting half-space through (or beyond) the origin. ``seed_dirs`` (q, d):
    extra initial support directions. ``full=True`` iterates until every facet is tight
    (H = P up to the shrink).
    """
    dim = init_points.shape[1]
    batch = batch or _BATCH
    query = max(_QUERY, batch)
    tol = 1e-3 * _REL_TOL * max(scale, 1e-300)  # float64 round-off of support values

    def slack(v):
        return 4.0 * _SHRINK * np.abs(v) + tol

    axes = np.vstack([np.eye(dim), -np.eye(dim)])
    if seed_dirs is not None and len(seed_dirs):
        axes = np.vstack([axes, seed_dirs / np.linalg.norm(seed_dirs, axis=1, keepdims=True)])
    h_ax, ax_pts = support(axes)
    if np.any(h_ax <= tol):  # a half-space through the origin contains P
        return PolytopeResult(0.0, None, ax_pts, 0)
    upper = float(np.min(h_ax))
    inner = _InnerHull(np.unique(ax_pts, axis=0), _SHRINK, scale)
    it = 0
    while not inner.ok:  # the support points do not span R^d yet
        it += 1
        h, sp = support(_fibonacci_dirs(4 * dim, dim, it))
        if np.any(h <= tol):
            return PolytopeResult(0.0, None, inner.points, it)
        upper = min(upper, float(np.min(h)))
        added = inner.add(np.vstack([sp, init_points]) if it == 1 else sp)
        if it > 20 or (added == 0 and it > 2):
            return PolytopeResult(0.0, None, inner.points, it)
    stalls = polish = 0
    while it < max_iterations:
        it += 1
        F = inner.nfac
        open_ = inner.open[:F]  # facets not yet found tight (else inf)
        cut = np.inf if full else upper - slack(upper)
        nq = max(query, 64) if full else query
        sel = np.flatnonzero(open_ < cut)
        if len(sel) > nq:
            sel = sel[np.argpartition(open_[sel], nq - 1)[:nq]]
        sel = sel[np.argsort(open_[sel], kind="stable")]
        if len(sel) == 0:  # every facet below the upper bound is tight
            if full:
                d = float(inner.offsets().min())
                return PolytopeResult(d if d > tol else 0.0, inner.view(), inner.points, it)
            # polish: the exact hyperplanes of the nearest facets; a vertex of P beyond
            # one (within the shrink slack, so the loop let it pass) goes in, and the
            # loop goes on: the nearest facets then lie on facets of P to round-off
            live = inner.live()
            near = live[np.argsort(inner.offsets()[live], kind="stable")[:8]]
            hr, spr, gap = _refit(support, inner, near, tol)
            hr_ok = hr > tol
            if np.any(hr_ok):
                upper = min(upper, float(hr[hr_ok].min()))
            beyond = gap > tol
            if polish < 3 and np.any(beyond) and inner.add(spr[beyond]) > 0:
                polish += 1
                if not inner.ok:
                    return PolytopeResult(0.0, None, inner.points, it)
                continue
            break
        h, sp = support(inner.normals(sel))
        if np.any(h <= tol):  # P lies in a half-space n . x <= ~0: origin not inside
            return PolytopeResult(0.0, inner.view(), inner.points, it)
        upper = min(upper, float(np.min(h)))
        grow = h - inner.offsets_of(sel) > slack(h)
        inner.open[sel[~grow]] = np.inf
        if not np.any(grow):
            continue
        new = sp[grow][: max(batch, 64) if full else batch]
        if inner.add(new) == 0:
            # known points beyond a facet: a precision artefact; rebuild with the next
            # qhull option set, and give the certified lower bound if it persists
            stalls += 1
            if stalls > 2:
                d = float(inner.offsets().min())
                return PolytopeResult(d if d > tol else 0.0, inner.view(), inner.points, it, exact=False)
            inner.build(start=stalls)
        if not inner.ok:
            return PolytopeResult(0.0, None, inner.points, it)
    else:
        d = float(inner.offsets().min())
        return PolytopeResult(d if d > tol else 0.0, inner.view(), inner.points, it, exact=False)
    return PolytopeResult(upper if upper > tol else 0.0, inner.view(), inner.points, it)


def linf_polytope(W: np.ndarray, full: bool = False) -> PolytopeResult:
    """Exact inner description of the Linf GWS around the origin."""
    init = W.reshape(-1, W.shape[-1])
    scale = float(np.abs(init).max()) * W.shape[0]

    support = linf_support_fn(W)
    seeds = None if full or not _WARM else descent_directions(support, init.shape[1])[:_WARM]
    return expanding_polytope(support, init, scale, full=full, seed_dirs=seeds)


def transformed_linf_polytope(W: np.ndarray, S: np.ndarray, shift: np.ndarray) -> PolytopeResult:
    """Linf GWS mapped by y -> S (y - shift): support h'(u) = h(S' u) - u . S shift."""
    WS = W @ S.T
    s = S @ shift

    base = linf_support_fn(WS)

    def support(U):
        vals, pts = base(U)
        return vals - U @ s, pts - s

    init = WS.reshape(-1, WS.shape[-1]) - s
    scale = float(np.abs(WS).max()) * W.shape[0] + float(np.abs(s).max())
    seeds = descent_directions(support, init.shape[1])[:_WARM] if _WARM else None
    return expanding_polytope(support, init, scale, seed_dirs=seeds)
