"""The agents' actuators in the loop: a commanded force and torque -> what the thrusters and
wheels give, the propellant it burns, the tank it leaves.

``Actuators(model, n, dt)`` for n identical agents ticking every dt s. ``__call__(force, torque,
R_a)`` takes the commanded world force (n, 3) N (through the centre of mass) and torque (n, 3)
N m and the agents' attitudes (n, 3, 3); the wheels take their share of the torque, the
thrusters the rest (:meth:`AgentModel.allocate`, each thruster clipped at its own limit); it
returns the world force and torque actually applied and which agents were clipped.
"""

from __future__ import annotations

import numpy as np

from ..jit import compiled
from .actuator_kernels import pairs_pass, wheels_pass
from .model import AgentModel, Wheels


class Actuators:
    def __init__(self, model: AgentModel, n: int, dt: float):
        self.model = model
        self.n, self.dt = int(n), float(dt)
        self.wheels = Wheels(n, model)
        self.books = np.zeros((2, self.n))  # per agent: the thruster peak, the propellant used (the views below)
        self.thruster_peak = self.books[0]  # largest thruster use / its limit
        self.propellant_used = self.books[1]  # kg per agent
        self.clipped_ticks = np.zeros(n, int)
        self.ticks = 0
        self.last_flow = np.zeros(n)
        self._inp = np.zeros((self.n, 2, 3))
        self._no_clip = np.zeros(self.n, bool)
        self._no_clip.setflags(write=False)
        self._k_main, self._k_rcs = float(model.flow_per_newton[0]), float(model.flow_per_newton[1])
        self._pairs_inv_T = model.pairs_inv.T
        self._rcs_limit = model.rcs_limit
        self._wheel_k = self.dt / (Wheels.SPLIT_TIME + self.dt)  # the wheels' low-pass per tick
        # the compiled passes (graspdebris/jit.py; None: the float passes below) and their buffers
        self._wheels_k, self._pairs_k = compiled(wheels_pass), compiled(pairs_pass)
        self._rem, self._main = np.zeros((self.n, 6)), np.zeros(self.n)
        self._applied, self._flow = np.zeros((self.n, 3)), np.zeros(self.n)

    def __call__(self, force_w: np.ndarray, torque_w: np.ndarray, R_a: np.ndarray):
        """-> (force (n, 3), torque (n, 3) world, applied; clipped (n,) bool).

        The usual tick (no thruster past its limit) in few numpy calls: the body wrenches in one
        product, the wheels (:meth:`_wheels`) and the pair solve's flow and peak (:meth:`_pairs`)
        in floats, the world wrenches in one product; an agent past a limit goes through
        :meth:`AgentModel.allocate_applied` (its LP)."""
        inp = self._inp
        inp[:, 0] = force_w
        inp[:, 1] = torque_w
        body = inp @ R_a  # (n, 2, 3) rows R_a^T v: body frame
        if not self.wheels.on:
            return self._general(body, body[:, 1], body[:, 1], R_a)
        if self._wheels_k is not None:
            return self._compiled_tick(body, R_a)
        rem, main, applied = self._wheels(body)
        flow = self._pairs(rem, main)
        if flow is None:  # a thruster past its limit (or NaN): the general path
            return self._general(body, body[:, 1], np.array(rem)[:, 3:], R_a)
        self.last_flow = flow = np.array(flow)
        self.propellant_used += flow * self.dt
        self.ticks += 1
        body[:, 1] = applied  # the thrusters' torque and the wheels'
        world = body @ R_a.transpose(0, 2, 1)  # rows R_a v
        return world[:, 0], world[:, 1], self._no_clip

    def tick_params(self) -> list[float]:
        """The constants of the usual tick's float passes, as ``actuator_kernels.servicer_tick``
        reads them: the wheels' low-pass per tick, unload time, torque and momentum limits, the max
        thrust, dt, the pairs' limit, flow per newton (main, rcs), rcs thrust."""
        wh, m = self.wheels, self.model
        return [self._wheel_k, wh.UNLOAD_TIME, wh.tmax, wh.hmax, m.max_thrust, self.dt, self._rcs_limit, self._k_main,
                self._k_rcs, m.rcs_thrust]

    def general_tick(self, body: np.ndarray, tau_thr: np.ndarray, R_a: np.ndarray):
        """The tick past the wheels where a thruster is past its limit (its LP): body (n, 2, 3) the
        body wrenches, tau_thr (n, 3) the thrusters' share of the torque -> as ``__call__``."""
        return self._general(body, body[:, 1], tau_thr, R_a)

    def _compiled_tick(self, body: np.ndarray, R_a: np.ndarray):
        """``__call__``'s usual tick with the compiled passes (the same numbers)."""
        wh, m, rem, main, applied, flow = self.wheels, self.model, self._rem, self._main, self._applied, self._flow
        self._wheels_k(body, wh.state, self._wheel_k, wh.UNLOAD_TIME, wh.tmax, wh.hmax, m.max_thrust, self.dt, rem,
                       main, applied)
        if not self._pairs_k(rem @ self._pairs_inv_T, main, self._rcs_limit, self._k_main, self._k_rcs, m.rcs_thrust,
                             m.max_thrust, self.thruster_peak, flow):
            return self._general(body, body[:, 1], rem[:, 3:].copy(), R_a)
        self.last_flow = flow.copy()
        self.propellant_used += self.last_flow * self.dt
        self.ticks += 1
        body[:, 1] = applied  # the thrusters' torque and the wheels'
        world = body @ R_a.transpose(0, 2, 1)  # rows R_a v
        return world[:, 0], world[:, 1], self._no_clip

    def _wheels(self, body: np.ndarray) -> tuple[list, list, list]:
        """The wheels' tick on the body wrenches (n, 2, 3) in floats: :meth:`Wheels.split`'s
        operations in its order, element by element (max(x, lo) as ``lo if lo > x else x``, min
        alike: the same choices, NaN included), its state read and written back in one call each.
        -> (the pair solve's inputs (n rows of 6: force, thruster torque, the main engine's force
        taken off z), the main engine's force (n,), the applied torques (n rows of 3: the
        thrusters' tau_b - tau_w plus the wheels' tau_w, as ``Actuators._general`` adds them))."""
        wh, dt, k = self.wheels, self.dt, self._wheel_k
        unload, tmax, hmax, mx = wh.UNLOAD_TIME, wh.tmax, wh.hmax, self.model.max_thrust
        ntmax = -tmax

        def axis(tb, sj, hj):  # one body axis: -> (slow, h, thruster torque, applied torque)
            sj = sj + k * (tb - sj)
            tw = tb - sj + hj / unload
            tw = ntmax if ntmax > tw else tw
            tw = tmax if tmax < tw else tw
            lo = (hj - hmax) / dt
            tw = lo if lo > tw else tw
            hi = (hj + hmax) / dt  # |h - tw dt| <= hmax
            tw = hi if hi < tw else tw
            tt = tb - tw
            return sj, hj - tw * dt, tt, tt + (tb - tt)

        rem, main, applied, state = [], [], [], []
        for (fx, fy, fz, t0, t1, t2), (s0, s1, s2, h0, h1, h2, p) in zip(body.reshape(-1, 6).tolist(),
                                                                         wh.state.tolist()):
            mn = 0.0 if 0.0 > fz else fz  # min(max(fz, 0), max_thrust)
            mn = mx if mx < mn else mn
            s0, h0, u0, a0 = axis(t0, s0, h0)
            s1, h1, u1, a1 = axis(t1, s1, h1)
            s2, h2, u2, a2 = axis(t2, s2, h2)
            pk = max(abs(h0), abs(h1), abs(h2))
            state.append((s0, s1, s2, h0, h1, h2, pk if pk > p else p))  # Wheels.state's row: slow, h, peak
            rem.append((fx, fy, fz - mn, u0, u1, u2))
            main.append(mn)
            applied.append((a0, a1, a2))
        wh.state[:] = state
        return rem, main, applied

    def _pairs(self, rem: list, main: list) -> list | None:
        """The pair solve (:meth:`AgentModel.allocate_applied`'s, its operations in its order) on
        rem (n rows of 6) and the main engine's force (n,): -> the propellant flow (n,) kg/s, the
        thruster peaks kept; None when a thruster would pass its limit (or NaN; nothing kept)."""
        a = (np.array(rem) @ self._pairs_inv_T).tolist()  # (n, 6) signed pair forces
        lim, k_main, k_rcs = self._rcs_limit, self._k_main, self._k_rcs
        rcs, mx = self.model.rcs_thrust, self.model.max_thrust
        flow, peak = [], self.thruster_peak.tolist()
        up = False
        for i, ((a0, a1, a2, a3, a4, a5), mn) in enumerate(zip(a, main)):
            a0, a1, a2, a3, a4, a5 = abs(a0), abs(a1), abs(a2), abs(a3), abs(a4), abs(a5)
            pk = max(a0, a1, a2, a3, a4, a5)
            if not pk <= lim:  # (all finite past here: a NaN or inf in rem makes every pair force one)
                return None
            flow.append(mn * k_main + (a0 + a1 + a2 + a3 + a4 + a5) * k_rcs)
            pk, pm = pk / rcs, mn / mx
            pk = pk if pk >= pm else pm
            if pk > peak[i]:  # np.maximum(thruster_peak, peak) on finite values
                peak[i], up = pk, True
        if up:
            self.thruster_peak[:] = peak
        return flow

    def _general(self, body, tau_b, tau_thr, R_a):
        wrench, self.last_flow, peak, clipped = self.model.allocate_applied(np.concatenate([body[:, 0], tau_thr],
                                                                                           axis=1))
        applied = wrench.reshape(-1, 2, 3)
        applied[:, 1] += tau_b - tau_thr  # the thrusters' torque and the wheels'
        self.propellant_used += self.last_flow * self.dt  # (n,) kg/s this tick
        np.maximum(self.thruster_peak, peak, out=self.thruster_peak)
        self.clipped_ticks += clipped
        self.ticks += 1
        world = applied @ R_a.transpose(0, 2, 1)  # rows R_a v
        return world[:, 0], world[:, 1], clipped

    @property
    def mass(self) -> np.ndarray:
        """(n,) kg: each agent's mass now."""
        return self.model.mass - self.propellant_used

    @property
    def propellant_left(self) -> np.ndarray:
        return self.model.propellant_mass - self.propellant_used

    def at_reserve(self) -> np.ndarray:
        """(n,) bool: the tank is down to the reserve for ``reserve_dv``."""
        return self.propellant_left <= self.model.reserve_mass

    def save(self) -> tuple:
        return (self.propellant_used.copy(), self.thruster_peak.copy(), self.clipped_ticks.copy(), self.ticks,
                self.wheels.h.copy(), self.wheels.peak.copy(), self.wheels.slow.copy())

    def restore(self, saved: tuple) -> None:
        used, peak, clipped, ticks, h, hpeak, slow = saved
        self.propellant_used[:], self.thruster_peak[:], self.clipped_ticks[:] = used, peak, clipped
        self.ticks = ticks
        self.wheels.h[:], self.wheels.peak[:], self.wheels.slow[:] = h, hpeak, slow
