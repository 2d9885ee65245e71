"""The controller's contact-force allocation with the agents' own thrusters.

:class:`FormationAllocator` gives contact forces (n, 3), debris body frame, for a desired
debris wrench: the tank-share LP of :class:`~graspdebris.agent.capability.StackLP`
(each agent's thrusters within ``headroom`` x their limits, its moment balance about its pad)
re-solved (HiGHS, warm-started: about 0.6 ms) whenever the linear correction leaves the cones or
an agent's thrusters; otherwise the LP's own linear map at its last optimal basis (the forces are
affine in the wrench and the agents' own force there; docs/decisions.md#tank-share) carries the
corrections from the last LP solution (exact: the sum of its wrenches is the commanded wrench). A force is
called feasible only when its wrench is the commanded one.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..jit import compiled
from . import allocation_kernels as kern
from .authority import WrenchAuthority
from .capability import StackLP
from .model import AgentModel

_ALL = np.logical_and.reduce


class FormationAllocator:
    """positions : (n, 3) contact points relative to the debris centre of mass; normals : (n, 3)
    outward; mu, edges, margin : friction cone; agent : AgentModel; scale : N, the burn force
    (sets the reuse distances); frames : (n, 3, 3) agent attitudes in the debris frame;
    max_normal : (n,) N or None, the most normal force each contact may be asked for (inf: no
    limit): a bound of the LP, of the linear corrections' test and of the projection."""

    REUSE = 0.5  # the linear map is used up to this x scale away from the last LP (if admissible)
    SLACK = 1.05  # the linear corrections may use the thrusters up to this x the LP's limits
    BASIS_TOLERANCE = 1e-3  # x scale the basis map may leave the LP's rows by (sim.control's BASIS_TOLERANCE)

    def __init__(self, positions, normals, mu, edges, margin, agent: AgentModel, scale: float, frames=None,
                 headroom: float = 0.9, max_normal=None):
        self.p = np.asarray(positions, float)
        nrm = np.asarray(normals, float)
        self.nrm = nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
        self.d = -self.nrm
        self.mu, self.margin = float(mu), float(margin)
        self.agent = agent
        held = replace(agent, max_thrust=headroom * agent.max_thrust, rcs_thrust=headroom * agent.rcs_thrust)
        self.max_normal = np.full(len(self.p), np.inf) if max_normal is None else \
            np.asarray(max_normal, float).reshape(len(self.p))
        self.lp = StackLP(self.p, self.nrm, mu, edges, margin, held, frames, self.max_normal)
        self._main_lim = self.SLACK * held.max_thrust
        self._rcs_lim = self.SLACK * held.rcs_thrust
        self.scale = float(scale)
        n = len(self.p)
        G = np.zeros((6, 3 * n))
        for i, pi in enumerate(self.p):
            G[:3, 3 * i : 3 * i + 3] = np.eye(3)
            G[3:, 3 * i : 3 * i + 3] = np.array([[0, -pi[2], pi[1]], [pi[2], 0, -pi[0]], [-pi[1], pi[0], 0]])
        self.G = G  # (6, 3n) grasp map: contact forces -> debris wrench
        self.P = np.linalg.pinv(G)
        self.lever = max(float(np.max(np.linalg.norm(self.p, axis=1))), 1e-6)
        Rp = np.eye(6) - G @ self.P  # the part of a wrench no contact forces give (fewer than 6 dims)
        Rp[:, 3:] /= self.lever
        self._outside = Rp if np.abs(Rp).max() > 1e-9 else None
        self._wsq = np.array([1.0, 1.0, 1.0] + [1.0 / self.lever**2] * 3)
        # the fast path's per-call constants (the same floats its tests computed on every call)
        self._reuse_sq = (self.REUSE * self.scale) ** 2
        self._basis_tol = self.BASIS_TOLERANCE * self.scale
        self._auth_reuse_sq = (self.AUTHORITY_REUSE * self.scale) ** 2
        loose = 0.5 * (1.0 + self.margin) * self.mu
        self._cone_k = 1.0 + loose * loose
        self._cone_rows = list(zip(self.d.tolist(), self.max_normal.tolist()))  # (d_i, max normal_i)
        # (w, f_min, f, agent force, K, v0, vz) of the last LP solution; K (3n, 9): the forces' change
        # per change z of (wrench, agent force) at its optimal basis, optimal while v0 + z @ vz <= 0
        # (``StackLP.linear_map``)
        self._last: tuple | None = None
        self._bad: tuple | None = None  # (w normalised, f_min) of the last infeasible LP
        self._s_last: float | None = None  # best_effort's last torque scale
        self._authority: WrenchAuthority | None = None
        self._auth_at: dict = {}  # slot -> (force (3,), agent force (3,), f_min, authority (12,), forces as floats)
        self.solves = 0
        self.infeasible = 0
        # the fast path's compiled float passes (graspdebris.jit; None: the Python path). The authority's
        # reuse test stays in Python floats: a kernel call for its six numbers was slower (0.79 vs 0.71 us)
        self._k_z, self._k_cones, self._k_fits = compiled(kern.fast_z), compiled(kern.basis_cones), \
            compiled(kern.fits_pairs)
        self._z, self._dsq = np.empty(9), np.empty(6)  # the compiled fast path's z and reuse squares
        self._pack: tuple | None = None  # (last, auth_at, fused_pack's answer for them)

    AUTHORITY_REUSE = 0.25  # the authority is solved again when the push moves this x scale

    def authority(self, force, agent_force, f_min: float, slot: int = 0) -> np.ndarray:
        """(12,): the largest force (N) along +x, +y, +z, -x, -y, -z (body) the formation can add
        to the debris force ``force`` (3,) N, then the largest torque (N m) about them, with each
        agent's own force ``agent_force`` (3,) N (:class:`~graspdebris.agent.authority.WrenchAuthority`:
        twelve warm LPs), kept (per ``slot``: one per push the caller asks about) while the forces
        stay within ``AUTHORITY_REUSE`` x scale of those it was solved for."""
        F, af = np.asarray(force, float), np.asarray(agent_force, float)
        at = self._auth_at.get(slot)
        if at is not None and at[2] == f_min:  # (in floats: called twice a tick, six numbers)
            (a0, a1, a2, b0, b1, b2), (f0, f1, f2), (g0, g1, g2) = at[4], F.tolist(), af.tolist()
            d0, d1, d2, d3, d4, d5 = f0 - a0, f1 - a1, f2 - a2, g0 - b0, g1 - b1, g2 - b2
            if d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3 + d4 * d4 + d5 * d5 <= self._auth_reuse_sq:
                return at[3]
        if self._authority is None:
            self._authority = WrenchAuthority(self.lp)
        a = self._authority(F, af, f_min)
        self.solves += 12
        # (force, agent force, f_min, authority, both forces as floats for the reuse test)
        self._auth_at = {**self._auth_at, slot: (F.copy(), af.copy(), f_min, a, F.tolist() + af.tolist())}
        return a

    # --- state (disturbance tests restart from a saved state) -------------------------------
    def memory(self) -> tuple:
        return self._last, self._bad, self._s_last, self._auth_at

    def restore_memory(self, mem: tuple) -> None:
        self._last, self._bad, self._s_last, self._auth_at = mem

    # --- tests of a candidate -------------------------------------------------------------
    def in_cones(self, f: np.ndarray, f_min: float) -> bool:
        """The LP sits on the margin cone; its linear corrections may use half the remaining slack.

        (In floats, contact by contact: called every tick on a few contacts, where numpy's
        per-call overhead is most of the time; the same operations in the same order as the
        row sums of the arrays, so the same verdicts, NaN included: False.)"""
        lo, k = 0.5 * f_min - 1e-9, self._cone_k
        for (x, y, z), ((dx, dy, dz), top) in zip(f.tolist(), self._cone_rows):
            fn = x * dx + y * dy + z * dz
            if not (fn >= lo and fn <= top and x * x + y * y + z * z <= k * (fn * fn) + 1e-12):
                return False
        return True

    def fits(self, f: np.ndarray, agent_force) -> bool:
        """Every agent's thrusters give its share (pushing f_i, accelerating itself, balancing the
        pad's moment) within SLACK x the LP's limits (the pair solve of ``AgentModel.allocate``).

        The agents' body wrenches (``StackLP.agent_wrenches``) are linear in f and the agent
        force: main engines m = clip(Z f + Za af) and signed pairs s = Sf f + Sa af - m p_z with
        the block matrices of ``_fit_maps`` (the same numbers in a few matrix products)."""
        Sf, Sa, pz, Z, Za = self._maps if hasattr(self, "_maps") else self._fit_maps()
        fr = f.reshape(-1)
        af = np.asarray(agent_force, float)
        if af.ndim == 2:  # one force per agent: the block-diagonal maps on all of them
            Sa_af = (Sa.reshape(self.lp.n, 6, 3) @ af[:, :, None]).reshape(-1)
            za = (Za * af).sum(axis=1)
        else:
            Sa_af, za = Sa @ af, Za @ af
        main = Z @ fr
        main += za
        np.maximum(main, 0.0, out=main)
        np.minimum(main, self._main_lim, out=main)
        s = Sf @ fr
        s += Sa_af
        s -= np.multiply(main[:, None], pz).reshape(-1)  # np.outer's products
        return bool(np.maximum.reduce(np.abs(s, out=s)) <= self._rcs_lim)

    def _fit_maps(self):
        """(Sf (6n, 3n), Sa (6n, 3), pz (6,), Z (n, 3n), Za (n, 3)): signed pair forces per unit
        contact force (block diagonal) and per unit agent force, per unit main-engine thrust, and
        the main engines' inputs (each agent's push axis z_i, debris frame)."""
        maps = getattr(self, "_maps", None)
        if maps is None:
            n = self.lp.n
            Q = self.lp.Q
            Qt = Q.transpose(0, 2, 1)
            z = Q[:, :, 2]
            Pinv = self.agent.pairs_inv
            skew_z = np.zeros((n, 3, 3))
            skew_z[:, 0, 1], skew_z[:, 0, 2], skew_z[:, 1, 2] = -z[:, 2], z[:, 1], -z[:, 0]
            skew_z[:, 1, 0], skew_z[:, 2, 0], skew_z[:, 2, 1] = z[:, 2], -z[:, 1], z[:, 0]
            M = np.concatenate([Qt, self.agent.pad_lever * (Qt @ skew_z)], axis=1)  # f_i -> body wrench
            Sf = np.zeros((6 * n, 3 * n))
            Z = np.zeros((n, 3 * n))
            for i in range(n):
                Sf[6 * i : 6 * i + 6, 3 * i : 3 * i + 3] = Pinv @ M[i]
                Z[i, 3 * i : 3 * i + 3] = z[i]
            Sa = (Pinv[:, :3] @ Qt).reshape(6 * n, 3)
            maps = self._maps = (Sf, Sa, Pinv[:, 2].copy(), Z, np.ascontiguousarray(z))
        return maps

    def project(self, f: np.ndarray, f_min: float) -> np.ndarray:
        """Each force moved into its (margin) cone with normal >= f_min."""
        fn0 = np.einsum("nd,nd->n", f, self.d)
        fn = np.minimum(np.maximum(fn0, f_min), self.max_normal)  # the limit wins over f_min
        t = f - fn0[:, None] * self.d
        tn = np.linalg.norm(t, axis=1)
        s = np.minimum(1.0, self.margin * self.mu * fn / np.maximum(tn, 1e-300))
        return fn[:, None] * self.d + t * s[:, None]

    BISECTIONS = 6  # halvings of the scale in best_effort (1/64 of the command)

    def best_effort(self, w: np.ndarray, af: np.ndarray, f_min: float) -> np.ndarray | None:
        """An LP solution for the largest scale s of the commanded torque the agents can give with
        the whole force (s in [0, 1] by bisection; the last tick's s is tried first), or, when not
        even the force can be given, for the largest scale of force, torque and the agents' own
        acceleration together; None when not even the squeeze alone is admissible."""
        F, tau = w[:3], w[3:]
        if self._s_last is not None:  # the command changes slowly: the last tick's scale first
            y = self.lp.allocate(F, self._s_last * tau, af, f_min)
            self.solves += 1
            if y is not None:
                return y
        self._s_last = None
        x = self.lp.allocate(F, np.zeros(3), af, f_min)
        self.solves += 1
        torque_only = x is not None
        if not torque_only:
            x = self.lp.allocate(np.zeros(3), np.zeros(3), np.zeros(3), f_min)
            self.solves += 1
            if x is None:
                return None
        lo, hi = 0.0, 1.0
        for _ in range(self.BISECTIONS):
            mid = 0.5 * (lo + hi)
            y = (self.lp.allocate(F, mid * tau, af, f_min) if torque_only
                 else self.lp.allocate(mid * F, mid * tau, mid * af, f_min))
            self.solves += 1
            if y is None:
                hi = mid
            else:
                lo, x = mid, y
        if torque_only:
            self._s_last = lo
        return x

    def _linear(self, w: np.ndarray, af: np.ndarray) -> np.ndarray:
        """The linear map's forces for w (6,) with the agents' own force af (3,): around the last
        LP solution its basis map (the tank-share LP's own answer while the basis holds;
        docs/decisions.md#tank-share), else the pseudo-inverse of the grasp map."""
        last = self._last
        if last is not None:
            return last[2] + (last[4] @ np.concatenate((w - last[0], af - last[3]))).reshape(-1, 3)
        return (self.P @ w).reshape(-1, 3)

    def _fast(self, w: np.ndarray, af: np.ndarray, f_min: float, last: tuple) -> np.ndarray | None:
        """The basis map's forces for w (6,) and the agents' own force af (3,) around the last LP
        solution ``last`` (same f_min), or None where the LP must be solved again: w beyond
        REUSE x scale of the last LP's (torques over the lever), the map beyond its basis
        (v0 + z @ vz > BASIS_TOLERANCE x scale), or its forces outside :meth:`in_cones` or
        :meth:`fits`. (``_linear``'s forces and the same tests, with z = (w - w_last, af - af_last)
        made once and the forces only once the basis holds; the basis test as its largest row,
        which is NaN where any row is: False, as the rows' all().)"""
        if self._k_z is not None and af.ndim == 1:
            return self._fast_compiled(w, af, f_min, last)
        d0 = w - last[0]
        if not (d0 * d0) @ self._wsq <= self._reuse_sq:
            return None
        z = np.concatenate((d0, af - last[3]))
        v = z @ last[6]
        v += last[5]
        if not np.maximum.reduce(v, initial=-np.inf) <= self._basis_tol:
            return None
        f = last[2] + (last[4] @ z).reshape(-1, 3)  # (_linear)
        return f if self.in_cones(f, f_min) and self.fits(f, af) else None

    def _fast_compiled(self, w: np.ndarray, af: np.ndarray, f_min: float, last: tuple) -> np.ndarray | None:
        """``_fast`` with its float passes compiled (``allocation_kernels``): the same products in
        numpy (the reuse test's weighted sum, z @ vz, K @ z, ``fits``' maps), the same floats."""
        z, dsq = self._z, self._dsq
        self._k_z(w, last[0], af, last[3], z, dsq)
        if not dsq @ self._wsq <= self._reuse_sq:
            return None
        f = np.empty((self.lp.n, 3))
        if self._k_cones(z @ last[6], last[5], self._basis_tol, last[2], last[4] @ z, self.d, self.max_normal, f_min,
                         self._cone_k, f):
            return None
        Sf, Sa, pz, Z, Za = self._maps if hasattr(self, "_maps") else self._fit_maps()
        fr = f.reshape(-1)
        return f if self._k_fits(Z @ fr, Za @ af, self._main_lim, Sf @ fr, Sa @ af, pz, self._rcs_lim) else None

    def __call__(self, force, torque, f_min: float, agent_accel=None) -> tuple[np.ndarray, bool]:
        """-> (contact forces (n, 3) body frame, feasible). agent_accel : (3,) body frame, the
        agents' own acceleration (their thrusters carry m_a of it). Infeasible: admissible forces
        for as much of the commanded torque as the agents can give (then of the whole wrench),
        :meth:`best_effort`; the linear map's forces projected into the cones when none exist."""
        w = np.concatenate((force, torque))
        af = np.zeros(3) if agent_accel is None else self.agent.mass * np.asarray(agent_accel, float)
        if self._outside is not None:
            r = self._outside @ w
            if r @ r > (1e-3 * self.scale) ** 2:
                self.infeasible += 1
                return self.project(self._linear(w, af), f_min), False
        last = self._last
        if last is not None and last[1] == f_min:
            f = self._fast(w, af, f_min, last)
            if f is not None:
                return f, True
        return self._solve(w, af, f_min)

    def resolve(self, force, torque, f_min: float, agent_accel) -> tuple[np.ndarray, bool]:
        """``__call__`` where its fast path is known to fail (a compiled caller tested it:
        sim/hold_kernels.py) and no part of the wrench is outside the grasp map's reach."""
        return self._solve(np.concatenate((force, torque)), self.agent.mass * np.asarray(agent_accel, float), f_min)

    def fused_pack(self) -> tuple | None:
        """What a compiled caller's fast path (sim/hold_kernels.py) needs, made again when the last
        LP solution or the authority changes: (L: the last solution's f_min, wrench, agent force,
        forces and basis offsets as one array, K, vz, the fit maps (Sf, Sa, pz, Z, Za), the
        allocator's constants as one array, the authorities' reuse entries per slot); None where
        the fast path is not taken (no LP solution yet, a wrench the contacts may not reach)."""
        last = self._last
        if last is None or self._outside is not None:
            return None
        pk = self._pack
        if pk is not None and pk[0] is last and pk[1] is self._auth_at:
            return pk[2]
        w, f_min, f, af, K, v0, vz = last
        if not (K.flags.c_contiguous and (vz.flags.c_contiguous or vz.flags.f_contiguous)) or vz.shape[1] == 1:
            return None  # (the compiled caller's products take numpy's layouts of these two, a 1-column vz not)
        L = np.concatenate(([f_min], w, af, f.ravel(), v0))
        maps = self._maps if hasattr(self, "_maps") else self._fit_maps()
        consts = np.concatenate(([self._auth_reuse_sq, self._reuse_sq, self._basis_tol, self._cone_k, self._main_lim,
                                  self._rcs_lim, self.agent.mass], self._wsq, maps[2], self.d.ravel(), self.max_normal))
        out = (L, K, vz, *maps, consts, self._auth_at.get(0), self._auth_at.get(1))
        self._pack = (last, self._auth_at, out)
        return out

    def _solve(self, w: np.ndarray, af: np.ndarray, f_min: float) -> tuple[np.ndarray, bool]:
        """``__call__`` past its fast path: the LP (or its best effort)."""
        wn = w.copy()
        wn[3:] /= self.lever
        near_bad = self._bad is not None and self._bad[1] == f_min and \
            np.linalg.norm(wn - self._bad[0]) <= 0.05 * self.scale
        x = None if near_bad else self.lp.allocate(w[:3], w[3:], af, f_min)
        self.solves += 0 if near_bad else 1
        if x is None:
            self.infeasible += 1
            self._bad = (wn, f_min)
            x = self.best_effort(w, af, f_min)
            return (self.project(self._linear(w, af), f_min) if x is None else self.lp.forces(x)), False
        f = self.lp.forces(x)
        lm = self.lp.linear_map()
        if lm is None:  # no basis map: the pseudo-inverse for the wrench, the thrusters take the agent force
            lm = (np.hstack([self.P, np.zeros((3 * self.lp.n, 3))]), np.zeros(0), np.zeros((9, 0)))
        self._last = (w, f_min, f, af.copy(), *lm)
        self._bad = None
        self._s_last = None
        return f, True
