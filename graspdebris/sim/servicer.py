"""The servicer agents in the simulation (:mod:`graspdebris.agent`): thrusters and wheels between
the controller's commands and the physics, the tanks' mass, the attitude each agent holds.

:class:`Thrusters` is called by the simulation every control tick after the truth model's
actuation: the commanded force and torque of every agent go through its wheels and thrusters
(``agent.actuation.Actuators``: each thruster clipped at its own limit); it keeps the propellant
burnt, each agent's thruster and wheel peaks and its attitude error, and writes the agents'
falling masses into the MuJoCo model every ``MASS_UPDATE_S`` s (MuJoCo keeps compiled masses
until ``mj_setConst``, which resets the positions of the data it runs on: it runs on a scratch
copy). ``equivalent_thrust`` is the propellant flow as main-engine thrust (flow x isp x g0): the
mission's propellant book-keeping (N s / (isp g0)) then counts the thrusters' own propellant.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..agent.actuator_kernels import fused_tick, tick_fused_matches, trace_order_matches
from ..agent.actuators import Actuators
from ..agent.model import G0, AgentModel
from .control_kernels import control_kernels

MASS_UPDATE_S = 1.0  # s between two writes of the agents' masses into the model


class Thrusters:
    """The agents' actuators in a scene. attitudes : (n, 3, 3) each agent's commanded attitude in
    the debris frame; tick_dt : s per control tick; attitude_limit_deg : the attitude failure."""

    def __init__(self, model: AgentModel, scene, attitudes: np.ndarray, tick_dt: float, attitude_limit_deg: float):
        n = len(scene.agent_bodies)
        self.agent = model
        self.act = Actuators(model, n, tick_dt)
        self.Q = np.asarray(attitudes, float)
        self.limit_deg = float(attitude_limit_deg)
        self._cos_min = np.ones(n)  # cos of the largest attitude error so far
        self._cos_limit = float(np.cos(np.radians(self.limit_deg)))
        self._reserve_used = model.propellant_mass - model.reserve_mass  # kg burnt when a tank is at its reserve
        self.attitude_over_at = np.full(n, np.nan)  # s, sim clock when the limit was first passed
        self.reserve_at = np.full(n, np.nan)  # s, sim clock when the tank first reached its reserve
        self.clipped = np.zeros(n, bool)  # this tick
        self.equivalent_thrust = np.zeros(n)  # N, this tick
        self._scene = scene
        self._bodies = np.asarray(scene.agent_bodies)
        self._mass0 = scene.model.body_mass[self._bodies].copy()
        self._inertia0 = scene.model.body_inertia[self._bodies].copy()
        self._scratch = None
        self.mass_due_s = MASS_UPDATE_S  # s: the sim clock of the next write of the masses
        self._flow_to_thrust = model.isp * G0
        self._kernels = control_kernels()  # (sim/control_kernels.py) None: the Python path
        # the usual tick in one call (agent/actuator_kernels.py servicer_tick; None: the passes above):
        # its constants and the books' and buffers' arrays packed once in one array (the attitude
        # books and the buffers then views of it), the world wrenches applied returned as views
        act, self.Q = self.act, np.ascontiguousarray(self.Q)
        pinv = model.pairs_inv  # (its transpose the pair solve's operand, as numpy gets it: F contiguous)
        usual = n > 1 and act.wheels.on and pinv.flags.c_contiguous and self._kernels is not None
        tick = fused_tick() if usual else None
        self._tick_k = tick if tick is not None and trace_order_matches() else None
        self._fused = self._tick_k is not None and tick_fused_matches(n)  # the products as fused multiply-adds
        par = act.tick_params() + [self._cos_limit, self._reserve_used, self._flow_to_thrust]
        self._pack = np.concatenate([np.array(par, float), self.Q.ravel(), pinv.ravel(), self._cos_min,
                                     self.attitude_over_at, np.zeros(12 * n)])
        att = self._pack[49 + 9 * n : 49 + 11 * n].reshape(2, n)
        self._cos_min, self.attitude_over_at = att[0], att[1]
        self._buf = self._pack[49 + 11 * n :].reshape(2, n, 2, 3)  # the body wrenches, the world wrenches applied
        self._applied = (self._buf[1][:, 0], self._buf[1][:, 1])
        self._shape, self._no_clip = (n, 3), np.zeros(n, bool)
        self._no_clip.setflags(write=False)
        self._tick_args = (act.wheels.state, act.books, self._pack)

    def __call__(self, thrust, torque, kin, time_s: float):
        """-> (thrust (n, 3), torque (n, 3)) world as the thrusters and wheels give them (the
        compiled tick: views of a buffer rewritten every tick)."""
        k = self._tick_k
        if k is not None:
            R_a, R_d = kin.agent_rotation, kin.debris_rotation
            if R_a.flags.c_contiguous and R_d.flags.c_contiguous and type(thrust) is np.ndarray \
                    and type(torque) is np.ndarray and thrust.shape == self._shape == torque.shape:
                state, books, pack = self._tick_args
                code, out = k(thrust, torque, R_a, R_d, state, books, pack, time_s, self._fused)
                if code:
                    act = self.act
                    act.ticks += 1
                    act.last_flow, self.equivalent_thrust, self.clipped = out[0], out[1], self._no_clip
                    if code == 2:
                        self._mark_reserve(time_s)
                    return self._applied
                # a thruster past its limit: the wheels' tick is done, the general path from there
                f, tq, self.clipped = self.act.general_tick(self._buf[0], self._buf[1][:, 1].copy(), R_a)
                return self._books(f, tq, kin, time_s)
        f, tq, self.clipped = self.act(thrust, torque, kin.agent_rotation)
        return self._books(f, tq, kin, time_s)

    def _books(self, f, tq, kin, time_s: float):
        """The attitude and reserve book-keeping of a tick the actuators gave (f, tq) -> (f, tq)."""
        act = self.act
        # attitude error: cos of the angle between R_d Q_i and R_a, (trace - 1) / 2
        traces = np.einsum("nij,nij->n", kin.debris_rotation @ self.Q, kin.agent_rotation)
        if self._kernels is not None:  # the same book-keeping compiled
            low, self.equivalent_thrust = self._kernels.thruster_books(
                traces, self._cos_min, self._cos_limit, self.attitude_over_at, float(time_s),
                np.asarray(act.propellant_used, float), self._reserve_used, np.asarray(act.last_flow, float),
                self._flow_to_thrust)
            if low:
                self._mark_reserve(time_s)
            return f, tq
        self.equivalent_thrust = act.last_flow * self._flow_to_thrust
        traces = traces.tolist()
        self._track_attitude([(t - 1.0) * 0.5 for t in traces], time_s)
        if max(act.propellant_used.tolist()) >= self._reserve_used:
            self._mark_reserve(time_s)
        return f, tq

    def _mark_reserve(self, time_s: float) -> None:
        """reserve_at = time_s for the agents whose tank first reached its reserve now."""
        low = self.act.at_reserve() & np.isnan(self.reserve_at)
        self.reserve_at[low] = time_s

    def _track_attitude(self, cos: list, time_s: float) -> None:
        """Keep each agent's smallest attitude cosine (its peak error; degrees only when asked) and
        when it first passed the limit, from this tick's cosines (n,) in floats: np.minimum's
        choices (a NaN kept), the cosines' array only once one is past the limit."""
        cos_min, lim = self._cos_min, self._cos_limit
        for i, (c, m) in enumerate(zip(cos, cos_min.tolist())):
            if not c >= m and m == m:  # c < m, or c NaN
                cos_min[i] = c
        if any(c < lim for c in cos):
            new = (np.array(cos) < lim) & np.isnan(self.attitude_over_at)
            self.attitude_over_at[new] = time_s

    @property
    def attitude_peak(self) -> np.ndarray:
        """(n,) deg: each agent's largest attitude error over everything flown."""
        return np.degrees(np.arccos(np.clip(self._cos_min, -1.0, 1.0)))

    def update_masses(self, stepper, time_s: float, force: bool = False) -> None:
        """Write the agents' masses (and inertias, scaled alike) into the model at a low rate."""
        if not force and time_s < self.mass_due_s:
            return
        self.mass_due_s = time_s + MASS_UPDATE_S
        m = self._scene.model
        scale = self.act.mass / self.agent.mass
        m.body_mass[self._bodies] = self._mass0 * scale
        m.body_inertia[self._bodies] = self._inertia0 * scale[:, None]
        if self._scratch is None:
            self._scratch = mujoco.MjData(m)
        mujoco.mj_setConst(m, self._scratch)
        stepper.refresh_masses()

    def save(self) -> tuple:
        return self.act.save()

    def restore(self, saved: tuple, stepper, time_s: float) -> None:
        self.act.restore(saved)
        self.update_masses(stepper, time_s, force=True)

    def agents_json(self, propellant_kg) -> list[dict]:
        """report.json's ``agents[]`` for the mission's propellant per agent (n,) kg."""
        a = self.agent
        return [{"propellant_kg": float(p), "propellant_left_kg": float(a.propellant_mass - p),
                 "thruster_peak": float(self.act.thruster_peak[i]),
                 "wheel_momentum_peak": float(self.act.wheels.peak[i]),
                 "attitude_error_deg": float(self.attitude_peak[i])} for i, p in enumerate(propellant_kg)]


def judge_agents(thrusters: Thrusters, propellant_kg, failures, extrapolated_end_s: float | None = None) -> None:
    """Failures ``attitude`` (an agent off its attitude by more than the limit) and ``propellant``
    (:func:`judge_tanks`, with the times the simulated tanks reached their reserve)."""
    t = thrusters
    over = np.where(np.isfinite(t.attitude_over_at))[0]
    for i in over:
        failures.add("attitude", None, f"agent {i} could not hold its attitude: {t.attitude_peak[i]:.3g} deg off "
                     f"> {t.limit_deg:g} deg (t = {t.attitude_over_at[i]:.1f} s)", time_s=t.attitude_over_at[i],
                     agent=int(i), value=t.attitude_peak[i], limit=t.limit_deg)
    judge_tanks(t.agent, propellant_kg, failures, t.reserve_at, extrapolated_end_s)


def judge_tanks(agent: AgentModel, propellant_kg, failures, reserve_at=None, end_s: float | None = None) -> None:
    """Failure ``propellant``: an agent's mission propellant (n,) kg over what its tank holds above
    the reserve for ``reserve_dv`` (simulated: ``reserve_at`` (n,) s, the sim clock when the tank
    reached it, NaN: not; else, extrapolated burns or the free flyer without tank model, at
    ``end_s``). The ideal free flyer is judged so too: its thrust is propellant from the same tank."""
    a = agent
    usable = a.propellant_mass - a.reserve_mass
    at = np.full(len(propellant_kg), np.nan) if reserve_at is None else np.asarray(reserve_at, float)
    for i, p in enumerate(np.asarray(propellant_kg, float)):
        if np.isfinite(at[i]) or p > usable:
            when = at[i] if np.isfinite(at[i]) else end_s
            failures.add("propellant", None, f"agent {i} reached its propellant reserve: {p:.3g} kg needed of "
                         f"{usable:.3g} kg usable ({a.propellant_mass:g} kg less {a.reserve_mass:.3g} kg for "
                         f"reserve_dv {a.reserve_dv:g} m/s)", time_s=when, agent=int(i), value=p, limit=usable)
