"""Planner objectives: the exact metrics, and a batched support-function surrogate.

Objectives (``--objective``): ``epsilon_l1``, ``epsilon_linf``, ``task`` (Li-Sastry with the
debris task ellipsoid on the ``[task] gws`` space), ``disturbance`` (Strandberg-Wahlberg
w' f* through the centre of mass, on ``[task] gws``), ``acceleration`` (the max feasible
stack acceleration along the burn axis, the LP of DESIGN.md section 7) and ``weighted``
(sum of ``[planner] weights`` x objective).

Surrogate (the coarse stage). Every GWS here is described by its support function. With
H_c(u) = max_j u . w_cj precomputed for every candidate c and a fixed set of q unit
directions z, a formation F has h_L1(u) = max_{c in F} H_c(u) and h_Linf(u) = sum_{c in F}
max(0, H_c(u)), n x q operations and no hull. The surrogates are the outer (upper-bound)
approximations exact as q -> infinity:

* epsilon / Li-Sastry: R = min_z h(S z) - (S z) . c0 with S = Q^(1/2), c0 = -Q^-1 a / 2
  (S = I, c0 = 0 for epsilon); rank by R;
* ray shoots (f* and the burn push): f = min over u . r > 0 of h(u) / (u . r).

A formation whose L1 value min_z h_L1(z) is <= 0 is certainly not force closure; the
surrogate then returns that (negative) value, a graded measure the search climbs out of.
"""

from __future__ import annotations

import numpy as np

from ..config import OBJECTIVES
from ..errors import ConfigError, UsageError
from ..grasp.contacts import primitive_wrenches
from ..grasp.fast_l1 import L1Evaluator, directions
from ..grasp.forces import max_stack_acceleration
from ..grasp.metrics import (
    GWSFacets,
    disturbance_rejection,
    epsilon_l1,
    epsilon_linf,
    task_quality_l1,
    task_quality_linf,
)
from ..task import BURN_AXIS, debris_task

BASE_OBJECTIVES = tuple(o for o in OBJECTIVES if o != "weighted")
SURROGATE_DIRECTIONS = 2048
_SURROGATE_SEED = 20240607  # fixed: the surrogate does not depend on the planning seed


def check_objective(name: str) -> str:
    if name not in OBJECTIVES:
        raise UsageError(f"unknown objective {name!r} (use one of: {', '.join(OBJECTIVES)})")
    return name


def objective_weights(objective: str, cfg) -> dict[str, float]:
    """{base objective: weight}: the objective itself, or ``[planner] weights`` for weighted."""
    check_objective(objective)
    if objective != "weighted":
        return {objective: 1.0}
    w = cfg["planner"].get("weights")
    if not w:
        raise ConfigError("planner.weights: objective 'weighted' needs a table such as {task = 1.0, epsilon_linf = 0.5}")
    out = {}
    for k, v in w.items():
        if k not in BASE_OBJECTIVES:
            raise ConfigError(f"planner.weights.{k}: unknown objective (use: {', '.join(BASE_OBJECTIVES)})")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v < 0:
            raise ConfigError(f"planner.weights.{k}: must be a number >= 0 (got {v!r})")
        if v > 0:
            out[k] = float(v)
    if not out:
        raise ConfigError("planner.weights: every weight is 0")
    return out


def candidate_wrenches(cands, grasp_cfg: dict, rho: float) -> np.ndarray:
    """Primitive wrenches of every feasible candidate, body frame -> (f, k, 6)."""
    return primitive_wrenches(
        cands.pos_body, cands.nrm_body, grasp_cfg["friction"], grasp_cfg["cone_edges"], rho,
        grasp_cfg["contact_model"], grasp_cfg["torsional_friction"],
    )


def quick_non_closure(W: np.ndarray) -> bool:
    """Cheap certificate that a formation is NOT force closure (before any hull).

    W : (n, k, 6). True when all wrenches lie in a closed half-space through the origin
    along one of the 12 axis directions or the direction of their mean.
    """
    P = W.reshape(-1, W.shape[-1])
    tol = 1e-12 * max(float(np.abs(P).max()), 1e-300)
    if np.any(np.all(P >= -tol, axis=0)) or np.any(np.all(P <= tol, axis=0)):
        return True
    m = P.mean(axis=0)
    nm = float(np.linalg.norm(m))
    return bool(nm > 0 and np.all(P @ (m / nm) >= -tol))


class ExactObjective:
    """The configured objective, exactly, on formations of feasible candidates.

    ``evaluate(idx)`` with idx : (n,) candidate indices -> (closure: bool, value: float).
    Counts its evaluations in ``count``. The closure test and epsilon_l1 come from
    ``grasp.fast_l1.L1Evaluator`` (the value of ``metrics.epsilon_l1``, ~3x faster, with the
    candidates' support functions shared by every formation).
    """

    def __init__(self, debris, cfg, objective: str, cands, W_all: np.ndarray):
        self.weights = objective_weights(objective, cfg)
        self.cfg = cfg
        self.debris = debris
        self.cands = cands
        self.W_all = W_all
        self.task = debris_task(cfg["task"])
        self.count = 0
        self._l1 = L1Evaluator(W_all)

    def _component(self, name: str, W: np.ndarray, idx: np.ndarray) -> float:
        t = self.task
        if name == "epsilon_l1":
            return epsilon_l1(W)
        if name == "epsilon_linf":
            return epsilon_linf(W)
        if name == "task":
            if t.gws == "l1":
                return task_quality_l1(W, t.Q, t.a)
            return task_quality_linf(W, t.Q, t.a)
        if name == "disturbance":
            return disturbance_rejection(GWSFacets(W, t.gws), t.directions, t.weights, self.debris.rho).objective
        if name == "acceleration":
            return burn_forces(self.debris, self.cands.pos_body[idx], self.cands.nrm_body[idx], self.cfg).max_acceleration
        raise AssertionError(name)

    def evaluate(self, idx) -> tuple[bool, float]:
        idx = np.asarray(idx, dtype=int)
        self.count += 1
        W = self.W_all[idx]
        eps1 = self._l1(idx)
        closure = eps1 > 0.0
        if not closure and "acceleration" not in self.weights:
            return False, 0.0
        val = 0.0
        for name, w in self.weights.items():
            if name == "acceleration":
                v = self._component(name, W, idx)
            elif not closure:
                v = 0.0
            elif name == "epsilon_l1":
                v = eps1
            else:
                v = self._component(name, W, idx)
            val += w * (v if np.isfinite(v) else 0.0)
        return bool(closure), float(val)


def burn_forces(debris, pos_body, nrm_body, cfg):
    """graspdebris.grasp.forces.max_stack_acceleration with the [agents]/[validate] settings."""
    a, v, g = cfg["agents"], cfg["validate"], cfg["grasp"]
    return max_stack_acceleration(
        pos_body, nrm_body, g["friction"], g["cone_edges"], debris.mass, a["mass"], a["max_thrust"],
        v["friction_margin"], v["min_normal_force"], BURN_AXIS, v["burn_fraction"],
    )


def direction_set(q: int = SURROGATE_DIRECTIONS, dim: int = 6) -> np.ndarray:
    """Fixed unit directions (q, dim) of the surrogate (the fast L1 test's rule, own seed)."""
    return directions(q, dim, seed=_SURROGATE_SEED)


def _sqrtm(Q: np.ndarray) -> np.ndarray:
    w, V = np.linalg.eigh(Q)
    return (V * np.sqrt(w)) @ V.T


class Surrogate:
    """Batched support-function surrogate of the objective (see the module docstring).

    ``values(idx)`` with idx : (B, n) candidate indices -> (B,) float (higher is better;
    <= 0: not force closure for certain when negative).
    """

    def __init__(self, W_all: np.ndarray, objective: str, cfg, q: int = SURROGATE_DIRECTIONS):
        self.weights = objective_weights(objective, cfg)
        task = debris_task(cfg["task"])
        Z = direction_set(q)
        D = np.einsum("fkd,qd->fqk", W_all, Z).max(axis=2)  # (f, q) support of each candidate
        self.H1 = D
        self.terms = []  # (weight, kind, gws, H (f, q'), extra)
        for name, w in self.weights.items():
            if name in ("epsilon_l1", "epsilon_linf"):
                gws = "l1" if name == "epsilon_l1" else "linf"
                self.terms.append((w, "ball", gws, D, np.zeros(q)))
            elif name == "task":
                S = _sqrtm(task.Q)
                c0 = -np.linalg.solve(task.Q, task.a) / 2.0
                U = Z @ S  # z uniform in the task space S (P - c0)
                H = np.einsum("fkd,qd->fqk", W_all, U).max(axis=2)
                self.terms.append((w, "ball", task.gws, H, U @ c0))
            elif name == "disturbance":
                rays = [(float(wk), -np.concatenate([e, np.zeros(3)])) for e, wk in zip(task.directions, task.weights)]
                self.terms.append((w, "rays", task.gws, D, [(wk, Z @ r) for wk, r in rays if wk > 0]))
            elif name == "acceleration":
                r = np.concatenate([BURN_AXIS, np.zeros(3)])
                # proxy of the burn LP: the largest pure +y force (zero torque) in the Linf GWS,
                # i.e. with every agent's contact force bounded by one unit
                self.terms.append((w, "rays", "linf", D, [(1.0, Z @ r)]))
        self.count = 0

    @staticmethod
    def _support(H: np.ndarray, idx: np.ndarray, gws: str) -> np.ndarray:
        Hs = H[idx]  # (B, n, q)
        if gws == "l1":
            return Hs.max(axis=1)
        return np.maximum(Hs, 0.0).sum(axis=1)

    def values(self, idx) -> np.ndarray:
        idx = np.atleast_2d(np.asarray(idx, dtype=int))
        self.count += len(idx)
        closure = self.H1[idx].max(axis=1).min(axis=1)  # (B,) L1 epsilon outer bound
        total = np.zeros(len(idx))
        for w, kind, gws, H, extra in self.terms:
            h = self._support(H, idx, gws)
            if kind == "ball":
                total += w * (h - extra[None, :]).min(axis=1)
            else:
                for wk, ur in extra:
                    pos = ur > 1e-12
                    total += w * wk * (h[:, pos] / ur[pos][None, :]).min(axis=1)
        return np.where(closure > 0.0, total, closure)


class HullSurrogate:
    """The middle stage: the objective's L1 analogue on a coarser friction cone.

    One qhull of the formation's primitive wrenches with ``edges`` cone edges (default 4:
    16 points for 4 contacts, about 1 ms, against about 6 ms for 8 edges) gives facets
    k . w <= d; from them: epsilon (nearest facet), Li-Sastry (closed form over the facets),
    and the ray shoots of f* and of the burn push. ``values(idx)`` : (B, n) -> (B,); a
    non-closure formation gets its (negative or zero) nearest-facet offset minus 1.
    """

    def __init__(self, debris, cands, objective: str, cfg, edges: int = 4):
        from ..grasp.metrics import li_sastry_from_facets, ray_shoot_facets

        self._li, self._ray = li_sastry_from_facets, ray_shoot_facets
        g = dict(cfg["grasp"])
        g["cone_edges"] = min(int(g["cone_edges"]), edges)
        self.W = candidate_wrenches(cands, g, debris.rho)
        self.weights = objective_weights(objective, cfg)
        self.task = debris_task(cfg["task"])
        self.count = 0
        # ordering local-search moves pays only when the exact objective costs much more
        # than this hull (everything but epsilon_l1, which is itself one L1 hull)
        self.order_moves = set(self.weights) != {"epsilon_l1"}

    def value(self, idx) -> float:
        from ..grasp.gws import l1_hull

        self.count += 1
        h = l1_hull(self.W[np.asarray(idx, dtype=int)])
        if h is None:
            return -2.0
        K, d = h.equations[:, :-1], -h.equations[:, -1]
        dmin = float(d.min())
        if dmin <= 1e-9:
            return dmin - 1.0
        t = self.task
        total = 0.0
        for name, w in self.weights.items():
            if name in ("epsilon_l1", "epsilon_linf"):
                v = dmin
            elif name == "task":
                v = self._li(K, d, t.Q, t.a)
            elif name == "disturbance":
                v = sum(wk * self._ray(K, d, np.zeros(6), -np.concatenate([e, np.zeros(3)]))
                        for e, wk in zip(t.directions, t.weights) if wk > 0)
            else:  # acceleration
                v = self._ray(K, d, np.zeros(6), np.concatenate([BURN_AXIS, np.zeros(3)]))
            total += w * (v if np.isfinite(v) else 0.0)
        return total

    def values(self, idx) -> np.ndarray:
        return np.array([self.value(i) for i in np.atleast_2d(np.asarray(idx, dtype=int))])
