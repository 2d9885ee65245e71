"""Agent-body collisions: with each other (MuJoCo contacts) and with the real debris mesh.

The agent bodies (spheres of ``[agents] body_radius``) collide with each other in the scene
(their own contact bits, ``scene.BODY_BITS``); they do not collide with the debris' coarse
convex hulls, which stand off the surface (docs/design.md#scene). Their
clearance from the debris is measured on the mesh itself instead: an agent whose body centre
comes within ``body_radius`` of the mesh has hit the debris.

The mesh query (closest point, trimesh) is exact but costs milliseconds on a 20k-face mesh,
so it runs only when it could find something: the distance to the mesh changes at most as
fast as the body moves (it is 1-Lipschitz), so a body that has moved less than half its last
clearance margin (distance - body_radius) since its last query is still clear. The monitor
looks at ``CHECK_RATE`` (exact at those instants; a graze shorter than one interval, 0.1 s,
goes unseen: at the approach's centimetres per second that is a sub-millimetre graze). While
the agents hold the debris they do not move relative to it, and no query runs at all
(docs/decisions.md#collision-checks).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from ..jit import compiled
from .collision_kernels import agent_pair, all_at_least, moves

CHECK_RATE = 10.0  # Hz: how often the monitor looks (agents move mm per interval in the approach)


@dataclass(frozen=True)
class Collision:
    """One collision. kind: "agents" (two bodies touch) or "mesh" (a body within its radius
    of the debris mesh); agents: the agents' indices; time_s: the phase clock (s);
    distance_m: the body-centre distance to the mesh ("mesh") or the MuJoCo contact distance
    ("agents", <= 0: penetration); limit_m: the smallest allowed value of that distance."""

    kind: str
    agents: tuple
    time_s: float
    distance_m: float
    limit_m: float

    def message(self, phase: str) -> str:
        if self.kind == "agents":
            a, b = self.agents
            return (f"{phase}: agents {a} and {b} collide (bodies {-1e3 * self.distance_m:.3g} mm into each other, "
                    f"t = {self.time_s:.2f} s)")
        return (f"{phase}: agent {self.agents[0]}'s body hits the debris mesh (centre {self.distance_m:.4g} m from "
                f"the surface < body radius {self.limit_m:.4g} m, t = {self.time_s:.2f} s)")


class MeshClearance:
    """Distance of each agent body centre to the debris mesh, body frame (see the module docstring).

    vertices_b : (v, 3) mesh vertices in the debris body frame (m); faces : (f, 3);
    body_radius : m; n : agents.
    """

    def __init__(self, vertices_b, faces, body_radius: float, n: int):
        self.mesh = trimesh.Trimesh(np.asarray(vertices_b, float), np.asarray(faces, np.int64), process=False)
        self.radius = float(body_radius)
        self.last = np.full((n, 3), np.nan)  # body centres at their last query, body frame
        self.distance = np.full(n, np.inf)  # m, centre to mesh at the last query
        self.queries = 0  # closest-point queries run (for the cost measurement)
        self._half_margin = np.full(n, -np.inf)  # half of (distance - radius): a move below it is safe
        self._moves, self._all_at_least = compiled(moves), compiled(all_at_least)
        self._moved, self._lower = np.empty(n), np.empty(n)

    def query(self, centres_b) -> np.ndarray:
        """(n,) m: each body centre's distance to the mesh, from a fresh query where the body has
        moved by half its last margin (or is within its radius and has moved at all), else the
        last query's value less the move (a lower bound, above the radius)."""
        c = np.asarray(centres_b, float)
        moved = self._moved_since(c)  # NaN before the first query
        if (moved < self._half_margin).all():  # the usual case, in one test
            return self.distance - moved
        stale = ~(moved < self._half_margin) & (moved != 0.0)  # unmoved since an exact query: still exact
        if stale.any():
            _, dist, _ = trimesh.proximity.closest_point(self.mesh, c[stale])
            self.distance[stale] = dist
            self.last[stale] = c[stale]
            self._half_margin = 0.5 * (self.distance - self.radius)
            self.queries += 1
            moved[stale] = 0.0
        return self.distance - moved

    def _moved_since(self, c) -> np.ndarray:
        d = c - self.last
        return np.sqrt((d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) + d[:, 2] * d[:, 2])

    def clear(self, centres_b) -> bool:
        """Nothing to report without a query: every body has moved less than half its last margin
        and ``query`` would give each a distance >= ``radius`` (False where a query must run)."""
        c = np.asarray(centres_b, float)
        if self._moves is not None:  # (the same floats, compiled)
            return self._moves(c, self.last, self._half_margin, self.distance, self._moved, self._lower) and \
                self._all_at_least(self._lower, self.radius)
        moved = self._moved_since(c)
        return bool((moved < self._half_margin).all() and ((self.distance - moved) >= self.radius).all())


class CollisionMonitor:
    """Checks a running scene for agent collisions at ``CHECK_RATE``.

    scene : sim.scene.Scene (its ``agent_body_geoms``); mesh_b : (vertices (v, 3) body frame,
    faces (f, 3)) of the real debris mesh; body_radius : m; tick_dt : s per control tick.
    ``check`` reports each agent (pair) once, at its first collision.
    """

    def __init__(self, scene, mesh_b, body_radius: float, tick_dt: float):
        n = len(scene.agent_bodies)
        self.every = max(1, int(round(1.0 / (CHECK_RATE * tick_dt))))
        self.clearance = MeshClearance(mesh_b[0], mesh_b[1], body_radius, n)
        self.body_geoms = np.asarray(scene.agent_body_geoms, int)
        self.geom2agent = -np.ones(scene.model.ngeom, int)
        self.geom2agent[self.body_geoms] = np.arange(n)
        self.seen: set = set()
        self._count = 0
        self._pair = compiled(agent_pair)

    def due(self) -> bool:
        """True on every ``every``-th call (one call per control tick)."""
        self._count += 1
        return self._count % self.every == 1 or self.every == 1

    def check(self, data, centres_b, t: float) -> list[Collision]:
        """New collisions now. data : the MjData; centres_b : (n, 3) agent body centres, debris
        body frame (m); t : phase clock (s)."""
        out = []
        nc = data.ncon
        if nc:
            pairs = data.contact.geom[:nc]
            if self._pair is not None:  # (the same test, compiled)
                g = self.geom2agent[pairs] if self._pair(pairs, self.geom2agent) else None
            else:
                g = self.geom2agent[pairs]  # (nc, 2): -1 where a geom is no agent body
                g = g if g.min(axis=1).max() >= 0 else None
            if g is not None:  # a contact between two bodies (rare: skip the rest)
                for k in np.where(g.min(axis=1) >= 0)[0]:
                    pair = tuple(sorted(int(x) for x in g[k]))
                    if pair not in self.seen:
                        self.seen.add(pair)
                        out.append(Collision("agents", pair, float(t), float(data.contact.dist[k]), 0.0))
        if self.clearance.clear(centres_b):
            return out
        dist = self.clearance.query(centres_b)
        if dist.min() >= self.clearance.radius:
            return out
        for i in np.where(dist < self.clearance.radius)[0]:
            if (int(i),) not in self.seen:
                self.seen.add((int(i),))
                out.append(Collision("mesh", (int(i),), float(t), float(dist[i]), self.clearance.radius))
        return out
