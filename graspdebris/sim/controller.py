"""The formation's controller: the approach, hold and attitude commands of every agent.

It reads only what :class:`~graspdebris.sim.sensing.Sensing` gives it (kinematics, the debris'
acceleration, pad contact) and the grasp's reference points (:class:`GraspPoints`); the laws
themselves are the vectorised functions of :mod:`graspdebris.sim.control`. World frame unless a
name ends in ``_b`` (debris body frame); N, m, s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..agent.approach import APPROACH_GAP, path_time
from .control import (Allocator, Gains, agent_torques, cross, debris_torque_cmd, hold_force, smooth_path,
                      vee_error)
from .control_kernels import control_kernels, given_norms
from .hold_tick import HoldTick
from .reaction_torques import agent_torques_with_reaction
from .riding import rider_accel
from .limited import AUTHORITY_USE, PUSH_RESERVE, WrenchLimit, limited_debris_torque, limited_gains
from .kinematics import Kinematics

OBSERVER_TAU = 0.1  # s, time constant of the external-force observer (disturbance tests)
THRUST_HEADROOM = 0.9  # the allocation keeps each agent within this fraction of its max thrust
_ANY, _ALL = np.logical_or.reduce, np.logical_and.reduce  # ndarray.any / .all without their Python wrappers


@dataclass
class GraspPoints:
    """Per agent (n rows), debris body frame: planned contact points and outward normals (the
    normals become the touched-down ones once the allocator is made), the hold points the pads
    keep (NaN until touch-down), where and with what normal each pad touched down (NaN: not yet),
    which pads have touched, and how fast each came in."""

    contact_b: np.ndarray
    normal_b: np.ndarray
    hold_b: np.ndarray
    touch_point_b: np.ndarray
    touch_normal_b: np.ndarray
    touched: np.ndarray
    touch_speed: np.ndarray | None = None  # (n,) m/s, the pad's speed into the surface at touch-down (NaN: not yet)

    @classmethod
    def planned(cls, contacts_b: np.ndarray, normals_b: np.ndarray) -> "GraspPoints":
        n = len(contacts_b)
        nan = np.full((n, 3), np.nan)
        return cls(contacts_b.copy(), normals_b.copy(), nan.copy(), nan.copy(), nan.copy(), np.zeros(n, bool),
                   np.full(n, np.nan))

    def touched_contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """(points (n, 3), unit outward normals (n, 3)), body frame: where the pads touched down,
        the planned contact where one has not."""
        p = np.where(np.isfinite(self.touch_point_b), self.touch_point_b, self.contact_b)
        nrm = np.where(np.isfinite(self.touch_normal_b), self.touch_normal_b, self.normal_b)
        return p, nrm / np.linalg.norm(nrm, axis=1, keepdims=True)


@dataclass(frozen=True)
class AgentParams:
    """mass (kg), inertia (kg m^2, a solid sphere of body_radius), max_thrust (N), pad_radius (m),
    pad_offset (m, agent centre to pad centre), attitudes (n, 3, 3) each agent's attitude in the
    debris frame; brake_thrust (N) what it can thrust against its push axis (its attitude set;
    None: max_thrust), which bounds the approach's deceleration."""

    mass: float
    inertia: float
    max_thrust: float
    pad_radius: float
    pad_offset: float
    attitudes: np.ndarray
    brake_thrust: float | None = None


@dataclass(frozen=True)
class ApproachPlan:
    """approach_time (s) allowed, standoff (m) the agents start at, touch_force (N) touched agents push."""

    approach_time: float
    standoff: float
    touch_force: float


class FormationController:
    """Commands of all agents from the sensed state. Holds the observer's state between ticks."""

    def __init__(self, grasp: GraspPoints, agents: AgentParams, gains: Gains, debris_mass: float,
                 debris_inertia: np.ndarray, tick_dt: float):
        self.grasp, self.agents, self.gains = grasp, agents, gains
        self.debris_mass = float(debris_mass)
        self.debris_inertia = np.asarray(debris_inertia, float)  # (3, 3) body frame, kg m^2
        self._inertia_inv = np.linalg.inv(self.debris_inertia)
        self.observer_gain = tick_dt / (OBSERVER_TAU + tick_dt)  # observer low-pass, per tick
        self.allocator: Allocator | None = None
        self.follow_spin = False  # the debris turns: the approach feeds its points' accelerations forward
        n = len(grasp.contact_b)
        self.stack_accel = np.zeros(3)  # last commanded stack acceleration the agents follow (world)
        self.last_force = np.zeros((n, 3))  # last allocated contact forces (world)
        self.external_force = np.zeros(3)  # observer estimate of the external force on the debris (world)
        self.external_torque = np.zeros(3)  # ... and of the external torque (body frame)
        # ((authorities), kp, kd attitude, kp, kd position, their WrenchLimit)
        self._limited: tuple = ((None, None), 0.0, 0.0, 0.0, 0.0, None)
        self._sides: tuple = ()  # the compiled path's: _limited's WrenchLimit sides as arrays, has_reserve
        self._kernels = control_kernels()  # (sim/control_kernels.py) None: the Python path
        self._fused = HoldTick.make(n, agents.mass, self.debris_mass, self.debris_inertia, gains, self.observer_gain,
                                     agents.max_thrust)
        self.track_normals(np.full(n, np.inf))
        self.reset()

    def track_normals(self, limits) -> None:
        """limits (n,) N, the most normal force asked of each contact (inf: none): the touched
        agents' approach push is held within them (the allocator bounds the rest), and where any
        is finite ``peak_normal`` (n,) N keeps the largest normal force the allocation asked."""
        self.normal_limits = np.asarray(limits, float).reshape(len(self.grasp.contact_b))
        self._track_normals = bool(np.isfinite(self.normal_limits).any())
        self.peak_normal = np.zeros(len(self.normal_limits))

    def reset(self) -> None:
        """Forget the observer's and the followed acceleration's state (a saved state was restored)."""
        self.external_force[:] = 0.0
        self.external_torque[:] = 0.0
        self.residual_accel = np.zeros(3)  # low-passed measured debris acceleration the command misses
        self.last_force[:] = 0.0
        self.force_accel = np.zeros(3)  # last_force.sum(axis=0) / debris mass, from the tick that set it
        self.rider_accel = 0.0  # (n, 3) world, or 0: the agents' own acceleration on a turning debris
        self.approach_ride = 0.0  # (n, 3) N, or 0: the thrust the approach adds for that acceleration

    _STATE = ("stack_accel", "last_force", "external_force", "external_torque", "residual_accel", "force_accel",
              "rider_accel", "approach_ride")

    def memory(self) -> tuple:
        """Copies of everything the controller carries from tick to tick."""
        return tuple(np.array(getattr(self, k), copy=True) for k in self._STATE)

    def restore_memory(self, memory: tuple) -> None:
        for k, v in zip(self._STATE, memory):
            setattr(self, k, np.array(v, copy=True))

    # --- approach ---------------------------------------------------------------------
    @property
    def approach_thrust(self) -> float:
        """N the approach path may use: it accelerates along the push axis and brakes against it."""
        b = self.agents.brake_thrust
        return self.agents.max_thrust if b is None else min(self.agents.max_thrust, b)

    def approach_path_time(self, standoff: float) -> float:
        """Shortest smooth path (s) from the standoff to the hover gap within 70% of the thrust
        (agent/approach.py ``path_time``)."""
        return path_time(standoff, self.agents.mass, self.approach_thrust)

    def approach_command(self, kin: Kinematics, t_phase: float, plan: ApproachPlan) -> np.ndarray:
        """(n, 3) thrust. Fly in along the normal: a smooth path to a hover gap (0.6 approach_time),
        then a slow creep (the gap in 0.25 of it) until the pad touches; touched agents push
        touch_force along the normal, the normal motion damped, a tangential hold on the touch point."""
        g, ag, gp = self.gains, self.agents, self.grasp
        gap = APPROACH_GAP
        standoff = plan.standoff
        dist = max(standoff - gap, 0.0)
        # the path peak acceleration 6 d / T^2 stays within 70% of the thrust; the creep touches
        # by 0.8 approach_time (FormationSim.min_approach_time)
        T_path = max(0.5 * plan.approach_time, self.approach_path_time(standoff))
        v_creep = gap / max(0.8 * plan.approach_time - T_path, 0.25 * T_path)
        acc = 0.0
        if t_phase < T_path:
            sv, sdot = smooth_path(t_phase, T_path)
            off = standoff - dist * sv
            doff = -dist * sdot
            x = t_phase / T_path
            acc = -dist * (6.0 - 12.0 * x) / T_path**2
        else:
            off = gap - v_creep * (t_phase - T_path)
            doff = -v_creep
        R_d, p_d = kin.debris_rotation, kin.debris_position
        n_w = gp.normal_b @ R_d.T
        tgt_b = gp.contact_b + gp.normal_b * (ag.pad_radius + off)
        tgt_w = p_d + tgt_b @ R_d.T
        vt_w = kin.debris_velocity + cross(kin.debris_rate[None], tgt_w - p_d) + n_w * doff
        v_pad = kin.agent_velocity + cross(kin.agent_rate, kin.pad_world - kin.agent_position)
        F = ag.mass * (g.kp_app * (tgt_w - kin.pad_world) + g.kd_app * (vt_w - v_pad) + n_w * acc)
        hold = np.where(np.isfinite(gp.hold_b), gp.hold_b, kin.pad_body)
        Fh = hold_force(kin.pad_body, kin.pad_velocity, hold, gp.normal_b, R_d, ag.mass, g)
        vn = np.einsum("nd,nd->n", kin.pad_velocity, n_w)
        touch = np.minimum(plan.touch_force, self.normal_limits)[:, None] if self._track_normals else plan.touch_force
        push = -n_w * touch - ag.mass * g.kd_app * vn[:, None] * n_w
        if self.follow_spin:  # a turning debris: each agent's target (or, touched, its point) accelerates
            r = np.where(gp.touched[:, None], kin.agent_position, tgt_w + kin.agent_position - kin.pad_world) - p_d
            F = F + 2.0 * ag.mass * cross(kin.debris_rate[None], n_w * doff)  # Coriolis of the path along n
            ride = ag.mass * rider_accel(R_d, kin.debris_rate, self.debris_inertia, self._inertia_inv, np.zeros(3), r)
            self.approach_ride = ride  # acts at the agent's centre: no part of its pad's force
            return np.where(gp.touched[:, None], Fh + push, F) + ride
        return np.where(gp.touched[:, None], Fh + push, F)

    # --- holding ----------------------------------------------------------------------
    def hold_command(self, kin: Kinematics, a_w: np.ndarray, f_min: float, R_ref, pos_ref, observer: bool,
                     present: np.ndarray | None, cw_debris: np.ndarray, accel_world: np.ndarray,
                     angular_accel_body: np.ndarray, tau_b: np.ndarray | None = None,
                     riders: bool = False) -> tuple[np.ndarray, bool]:
        """(n, 3) thrust, and whether the allocation found admissible contact forces: allocated
        contact forces + each agent's share of the stack acceleration + hold PD.

        a_w (3,) commanded stack acceleration; R_ref (3, 3) attitude the debris is held at;
        pos_ref (3,) or None position it is held at; cw_debris (3,) its CW pseudo-acceleration;
        accel_world (3,), angular_accel_body (3,) its measured accelerations. tau_b (3,) body
        torque the contacts give instead of the attitude hold on R_ref (a spinning debris:
        sim/tumble_phases.py); riders: each agent also follows its own acceleration on the turning
        debris (sim/riding.py).
        Burns and coast: agents follow the debris' measured acceleration (relative navigation).
        ``observer`` (disturbance tests): the formation holds the debris still; an observer
        estimates the external force from the debris' acceleration and the allocation opposes it,
        agents expect the commanded acceleration only, so the contacts carry the load.
        """
        fz, st = self._fused if self._kernels is not None else None, 1
        if fz is not None and tau_b is None and not (observer or riders or self._track_normals):  # (one call)
            st, X, norm, clipped = fz(kin, a_w, f_min, R_ref, pos_ref, present, cw_debris, accel_world,
                                      self.residual_accel, self.force_accel, self.grasp, self.allocator, self._limited,
                                      self._sides)
            if st == 0 or st == 3:  # (sim/hold_kernels.py: this path's floats, the allocator's fast path taken)
                n = len(norm)
                thrust = X[:n]
                self.force_accel, self.last_force, self.stack_accel, self.rider_accel = X[2 * n], X[n:2 * n], \
                    X[2 * n + 1], 0.0
                if st == 0:  # no thrust past the limit: saturate_norm's answer known (control_kernels.given_norms)
                    given_norms[0] = (thrust, fz.max_thrust, norm, clipped)
                return thrust, True
        if st == 2:  # the same wrench, the allocator's fast path failed: its LP
            n = 2 * len(norm)
            f_b, ok = self.allocator.resolve(X[n], X[n + 1], f_min, X[n + 2])
        else:
            f_b, ok, tau_b = self._hold_allocate(kin, a_w, f_min, R_ref, pos_ref, observer, cw_debris, accel_world,
                                                 angular_accel_body, tau_b)
        return self._hold_rest(kin, f_b, ok, accel_world, cw_debris, observer, present, tau_b, riders)

    def _hold_allocate(self, kin: Kinematics, a_w, f_min, R_ref, pos_ref, observer, cw_debris, accel_world,
                       angular_accel_body, tau_b) -> tuple:
        """hold_command's wrench and its allocation -> (forces (n, 3) body, feasible, tau_b)."""
        g, M = self.gains, self.debris_mass
        R_d = kin.debris_rotation
        # the debris acceleration the agents follow: the commanded one (the allocated forces over
        # the mass, no lag) plus the low-passed measured residual (contact micro-vibrations are no
        # acceleration to follow: 150 kg x 1 mm/s^2 of noise is 0.15 N on a lightly pressed pad)
        alpha = self.observer_gain
        r = self.residual_accel  # += alpha (accel_world - cw_debris - force_accel - r), in floats
        kr = self._kernels
        if kr is None:  # (compiled: after the allocation, with the force sums; nothing reads r before)
            (a0, a1, a2), (c0, c1, c2) = np.asarray(accel_world, float).tolist(), np.asarray(cw_debris, float).tolist()
            (f0, f1, f2), (r0, r1, r2) = np.asarray(self.force_accel, float).tolist(), r.tolist()
            r[:] = (r0 + alpha * (a0 - c0 - f0 - r0), r1 + alpha * (a1 - c1 - f1 - r1),
                    r2 + alpha * (a2 - c2 - f2 - r2))
        a_b = a_w @ R_d  # body frame
        # agents with a force and torque authority (their thrusters): the hold laws' gains and
        # their corrections follow what the formation can add to the commanded push (sim/control.py)
        authority_of = getattr(self.allocator, "authority", None) if tau_b is None else None
        auth = reserve = None
        if authority_of is not None and kr is not None:  # (the same pushes and test, compiled)
            Ma_b, ma_b, res_b, some = kr.hold_pushes(np.asarray(a_b, float), M, self.agents.mass, PUSH_RESERVE)
            auth = authority_of(Ma_b, ma_b, f_min)
            reserve = authority_of(res_b, ma_b, f_min, 1) if some else None
            authority_of = None
        else:
            Ma_b = M * a_b  # (the push; computed once)
        if authority_of is not None:  # at the full push, and at the reserve the laws may cut it to
            ma_b = self.agents.mass * a_b
            auth = authority_of(Ma_b, ma_b, f_min)
            reserve = authority_of(PUSH_RESERVE * M * a_b, ma_b, f_min, 1) if _ANY(a_b) else None
        if auth is not None and (auth is not self._limited[0][0] or reserve is not self._limited[0][1]):
            # a new authority: its gains (from the larger reach of the two pushes) and its limit
            self._limited = ((auth, reserve), *limited_gains(auth if reserve is None else np.maximum(auth, reserve),
                                                             self.debris_inertia, g, M), WrenchLimit(auth, reserve))
            lim = self._limited[5]
            res = lim.full if lim.reserve is None else lim.reserve
            self._sides = (np.array([*lim.full, *res], float), lim.reserve is not None)
        kp_pos, kd_pos = (g.kp_dpos, g.kd_dpos) if auth is None else self._limited[3:5]
        if pos_ref is None and not observer:
            F_b = Ma_b
        else:
            F_w = M * a_w
            if pos_ref is not None:
                F_w = F_w - M * (kp_pos * (kin.debris_position - pos_ref) + kd_pos * kin.debris_velocity)
            if observer:
                raw = M * (accel_world - cw_debris) - self.last_force.sum(axis=0)
                self.external_force += alpha * (raw - self.external_force)
                F_w = F_w - self.external_force
            F_b = F_w @ R_d
        if auth is not None:
            tau_b = limited_debris_torque(R_d, kin.debris_rate, R_ref, self.debris_inertia, *self._limited[1:3])
        elif tau_b is None:
            tau_b = debris_torque_cmd(R_d, kin.debris_rate, R_ref, self.debris_inertia, g)
        if observer:  # external torque: I alpha - torque of the last contact forces (body frame)
            tau_c = (self.allocator.G @ (self.last_force @ R_d).ravel())[3:]
            raw_t = self.debris_inertia @ angular_accel_body - tau_c
            self.external_torque += alpha * (raw_t - self.external_torque)
            tau_b = tau_b - self.external_torque
        if auth is not None and kr is not None:  # (the compiled limit_wrench and push)
            F_b, tau_b = kr.wrench_limited(F_b, Ma_b, a_b, M, np.asarray(tau_b, float), *self._sides, AUTHORITY_USE,
                                           PUSH_RESERVE)
        elif auth is not None:  # the corrections within the authority (the push cut for them if need be)
            dF, tau_b, push = self._limited[5](F_b - Ma_b, tau_b)  # (limit_wrench)
            F_b = push * M * a_b + dF
        f_b, ok = self.allocator(F_b, tau_b, f_min, a_b)
        return f_b, ok, tau_b

    def _hold_rest(self, kin: Kinematics, f_b, ok, accel_world, cw_debris, observer, present, tau_b, riders) -> tuple:
        """hold_command after the allocation: the forces' sums, the residual filter, the thrust."""
        g, M, R_d, alpha, r, kr = self.gains, self.debris_mass, kin.debris_rotation, self.observer_gain, \
            self.residual_accel, self._kernels
        if self._track_normals:
            np.maximum(self.peak_normal, -(f_b * self.grasp.normal_b).sum(axis=1), out=self.peak_normal)
        f_w = f_b @ R_d.T
        if kr is not None:  # (the residual filter, the same sums, the hold force's tangential error)
            self.force_accel, a_stack, tan = kr.hold_after(r, np.asarray(accel_world, float), np.asarray(cw_debris, float),
                                                           np.asarray(self.force_accel, float), alpha, f_w, M,
                                                           self.external_force, bool(observer), kin.pad_body,
                                                           self.grasp.hold_b, self.grasp.normal_b)
            Fh = None
        else:
            fsum = np.add.reduce(f_w, axis=0)
            self.force_accel = fsum / M
            # observer: the debris should move as commanded (contacts + estimated external force)
            a_stack = (fsum + self.external_force) / M if observer else self.force_accel + self.residual_accel
            Fh = hold_force(kin.pad_body, kin.pad_velocity, self.grasp.hold_b, self.grasp.normal_b, R_d,
                            self.agents.mass, g)
        self.last_force, self.stack_accel, f_cmd = f_w, a_stack, f_w
        if present is not None and not _ALL(present):
            # a pad that bounced off carries no friction: its agent pushes back along the normal
            # only (the allocated tangential force would fly it sideways, off its hold point)
            n_w = self.grasp.normal_b @ R_d.T
            f_n = np.einsum("nd,nd->n", f_w, n_w)[:, None] * n_w
            f_cmd = np.where(present[:, None], f_w, f_n)
        if riders:
            self.rider_accel = rider_accel(R_d, kin.debris_rate, self.debris_inertia, self._inertia_inv, tau_b,
                                           kin.agent_position - kin.debris_position)
            if Fh is None:
                return self._hold_sum(kin, R_d, tan, f_cmd, a_stack, self.rider_accel), ok
            return f_cmd + self.agents.mass * (a_stack[None] + self.rider_accel) + Fh, ok
        self.rider_accel = 0.0
        if Fh is None:
            return self._hold_sum(kin, R_d, tan, f_cmd, a_stack, None), ok
        return f_cmd + self.agents.mass * a_stack + Fh, ok

    def _hold_sum(self, kin: Kinematics, R_d, tan, f_cmd, a_stack, rider) -> np.ndarray:
        """The compiled f_cmd + m_a (a_stack + rider) + hold_force(...) (rider None: none), tan (n, 3) its e_t body."""
        kr, m_a, g = self._kernels, self.agents.mass, self.gains
        e_t = tan @ R_d.T
        return kr.hold_sum(np.asarray(f_cmd, float), m_a, a_stack, f_cmd if rider is None else rider, rider is not None,
                           e_t, kin.pad_velocity, m_a * g.kp_hold, m_a * g.kd_hold)

    # --- attitude ---------------------------------------------------------------------
    def attitude_torques(self, kin: Kinematics, thrust: np.ndarray, holding: bool, all_touched: bool) -> np.ndarray:
        """(n, 3) world torques: track R_d Q_i, plus (touched agents) a feedforward cancelling the
        torque of the pad's contact reaction about the agent's centre; thrust (n, 3) after saturation
        (both in one pass: sim/reaction_torques.py)."""
        if "_attitude" not in self.__dict__:  # once: the tick in one compiled call (sim/attitude_kernels.py)
            from .attitude_kernels import AttitudeTorques
            self._attitude = AttitudeTorques.of(self)
        out = None if self._attitude is None else self._attitude(self, kin, thrust, holding, all_touched)
        if out is not None:  # (None: not compiled, or declined: the paths below)
            return out
        ag = self.agents
        touched = self.grasp.touched
        if not holding and not np.any(touched):
            return agent_torques(kin.agent_rotation, kin.agent_rate, kin.debris_rotation, kin.debris_rate,
                                 ag.attitudes, ag.inertia, self.gains)
        # the pad's reaction: the thrust less what accelerates the agent itself
        if holding:  # (rider_accel: 0.0, or (n, 3) on a turning debris)
            ride = self.rider_accel
            less = ag.mass * (self.stack_accel if isinstance(ride, float) else self.stack_accel + ride)
        else:  # (approach_ride: 0.0, or (n, 3) on a turning debris)
            less = self.approach_ride
        kr = self._kernels
        if kr is not None:  # the same pass compiled (vee_error in numpy)
            less = np.asarray(less, float)
            less = less if less.ndim == 2 else np.full((1, 3), float(less)) if less.ndim == 0 else less.reshape(1, 3)
            e = vee_error(kin.debris_rotation @ ag.attitudes, kin.agent_rotation)
            on = holding and all_touched
            return kr.torques_with_reaction(e, kin.agent_rate, kin.debris_rate, kin.agent_rotation, thrust, less,
                                            ag.inertia * self.gains.kp_att, ag.inertia * self.gains.kd_att,
                                            ag.pad_offset + ag.pad_radius, touched, on)
        return agent_torques_with_reaction(kin.agent_rotation, kin.agent_rate, kin.debris_rotation, kin.debris_rate,
                                      ag.attitudes, ag.inertia, self.gains, ag.pad_offset + ag.pad_radius, thrust,
                                      less, None if holding and all_touched else touched)

