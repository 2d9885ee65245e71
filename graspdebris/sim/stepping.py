"""Advancing the scene: the forces applied each control tick, MuJoCo's steps, the contact impulse.

:class:`Stepper` owns the scene's ``MjData``. Each control tick it writes the applied forces
(the CW pseudo-forces of every body, the agents' thrust and torque as actuated, an external
disturbance on the debris, the truth model's extra debris torque), then steps ``ticks_per_control``
physics steps at once and adds the constraint force on the debris' translational degrees of
freedom summed over them (``qfrc_constraint``: the sum of the contact forces, world frame; taken
from the debris' momentum change less the applied force, which equals the per-step sum) to the
impulse accumulator: the burn's dv is that impulse over the debris mass (docs/design.md#phases).
"""

from __future__ import annotations

import math
from collections import deque

import mujoco
import numpy as np

from ..jit import compiled
from .kinematics import (Kinematics, cw_coefficients, cw_rows, read_kinematics, read_kinematics_compiled, read_truth,
                         truth_cuts)
from .kinematics_kernels import (cw_one, forces_write, fused_truth_read, state_bounded, step_save, step_settle,
                                 tick_save, tick_settle, truth_block, truth_fused_matches, truth_rows)

_BADQACC = int(mujoco.mjtWarning.mjWARN_BADQACC)

# MuJoCo's own warnings (e.g. "Nan, Inf or huge value in QACC"): without a handler it prints them
# on stdout (into --json output) and appends them to MUJOCO_LOG.TXT in the working directory.
# The stepper detects what they mean (instability), so they are kept here, the last few, instead.
MUJOCO_WARNINGS: deque = deque(maxlen=20)


def quiet_mujoco_warnings() -> None:
    """Route MuJoCo's warnings into MUJOCO_WARNINGS (unless the process already has a handler)."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(MUJOCO_WARNINGS.append)


def _span(index: np.ndarray):
    """A slice for contiguous indices (copies, not gathers), else the indices."""
    index = np.asarray(index)
    if np.array_equal(index, index[0] + np.arange(len(index))):
        return slice(int(index[0]), int(index[0]) + len(index))
    return index


class Stepper:
    """The physics of one scene: ``ticks_per_control`` MuJoCo steps per control tick."""

    def __init__(self, scene, data, control_rate: float, mean_motion: float, pad_offset: float, pad_radius: float):
        self.scene, self.model, self.data = scene, scene.model, data
        self.pad_radius = float(pad_radius)
        self.dt = float(self.model.opt.timestep)
        self.ticks_per_control = max(1, int(round(1.0 / (control_rate * self.dt))))
        self.tick_dt = self.ticks_per_control * self.dt
        self.mean_motion = float(mean_motion)
        self.pad_offset = float(pad_offset)
        self.time = 0.0  # s, the simulation clock (restored with a saved state)
        self.steps = 0  # physics steps taken in all (never restored)
        self.impulse = np.zeros(3)  # running sum over steps of the contact force on the debris (world), N
        n = len(scene.agent_bodies)
        self.bodies = np.concatenate([[scene.debris_body], scene.agent_bodies])
        self.body_mass = self.model.body_mass.copy()
        self._body_mass_col = self.body_mass[self.bodies][:, None]
        self._agent_mass = self._body_mass_col[1:, 0].tolist()  # floats (the pad forces)
        # debris and agents in one gather: qvel[dof6] is (n + 1, 6) (linear world, angular local)
        self.dof6 = np.concatenate([[scene.debris_dof], scene.agent_dof])[:, None] + np.arange(6)
        self._bodies_sel = _span(self.bodies)  # the scene adds the bodies and dofs in order
        self._dof_sel = _span(self.dof6.ravel())
        # [debris, agents...]'s rows of xpos, xmat (n + 1, 3, 3) and qvel (n + 1, 6) as views (None:
        # the bodies or dofs are not in order, gathered each tick)
        self._rows = None
        if isinstance(self._bodies_sel, slice) and isinstance(self._dof_sel, slice):
            self._rows = (data.xpos[self._bodies_sel], data.xmat[self._bodies_sel].reshape(-1, 3, 3),
                          data.qvel[self._dof_sel].reshape(-1, 6))
        # CW pseudo-acceleration (orbit.cw_acceleration) as two constant maps: pos @ cw_p + vel @ cw_v
        nm = self.mean_motion
        self.cw_position_map = np.array([[3 * nm * nm, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, -nm * nm]])
        self.cw_velocity_map = np.array([[0.0, -2 * nm, 0.0], [2 * nm, 0.0, 0.0], [0.0, 0.0, 0.0]])
        self._cw = cw_coefficients(self.cw_position_map, self.cw_velocity_map)
        dd = scene.debris_dof
        self.debris_accel = data.qacc[dd : dd + 3]  # views, valid for the data
        self.debris_angular_accel = data.qacc[dd + 3 : dd + 6]
        self._xpos, self._xmat, self._qvel, self._xfrc = data.xpos, data.xmat, data.qvel, data.xfrc_applied
        self._qpos = data.qpos
        self._warnings = data.warning.number  # view, (mjNWARNING,)
        self._force_buf = np.zeros((n + 1, 6))
        # apply()'s views: the CW forces, the agents' thrust and torque rows, the bodies' rows of xfrc_applied
        # (None where the bodies are not in order: a gather)
        buf = self._force_buf
        self._buf_cw, self._buf_thrust, self._buf_torque = buf[:, :3], buf[1:, :3], buf[1:, 3:]
        self._xfrc_rows = self._xfrc[self._bodies_sel] if isinstance(self._bodies_sel, slice) else None
        self._disturbance = np.zeros(6)
        self._disturbance_on = False
        self._qv_debris = data.qvel[dd : dd + 3]  # views
        self._xf_debris = data.xfrc_applied[scene.debris_body, :3]
        self._debris_mass_per_dt = float(self.model.body_mass[scene.debris_body]) / self.dt  # the true mass
        # each pad's force on the debris, the mean over the last tick (the force sensors' truth): only
        # while ``measure_pads`` (sensor sensing; ideal sensing sees MuJoCo's contacts)
        self.measure_pads = False
        self.pad_force = np.zeros((n, 3))
        self._agent_lin = (scene.agent_dof[:, None] + np.arange(3)).ravel()
        # views (no gathers a tick) where the agents' dofs and bodies come in order, as the scene adds them
        dof0 = int(scene.agent_dof[0]) if n else 0
        if n and np.array_equal(scene.agent_dof, dof0 + 6 * np.arange(n)):
            self._agent_v = data.qvel[dof0 : dof0 + 6 * n].reshape(n, 6)[:, :3]
        else:
            self._agent_v = None
        self._agent_bodies_sel = _span(scene.agent_bodies) if n else np.zeros(0, int)
        # the compiled float passes (kinematics_kernels; None: the Python path): the truth read, the
        # debris' CW row, apply's writes and the steps' velocity saves and settlement (where the rows
        # are views), instability's usual case; _params: pad_offset and the CW coefficients, fixed
        self._params = np.array((self.pad_offset, *self._cw))
        self._k_truth, self._k_cw = compiled(truth_block), compiled(cw_one)
        # the whole read in one kernel where the rows are views: its buffer's rows and the cuts
        # (its products as fused multiply-adds where they give the BLAS calls' bits on this machine)
        self._k_read = fused_truth_read() if self._rows is not None else None
        if self._k_read is not None:
            N = n + 1
            self._read_fused = truth_fused_matches(N)
            self._read_shape = (truth_rows(N), 3)
            self._read_rows = (self._rows[0], self._rows[1].reshape(N, 9), self._rows[2])
            self._cuts = truth_cuts(N)
        self._k_bounded = compiled(state_bounded)
        self._k_apply = compiled(forces_write) if self._xfrc_rows is not None else None
        self._agents_shape = (n, 3)
        self._k_step = None
        if n and self._agent_v is not None and isinstance(self._agent_bodies_sel, slice):
            save, settle = compiled(step_save), compiled(step_settle)
            if save is not None and settle is not None:
                self._k_step = save, settle
                self._v0, self._va0 = np.zeros(3), np.zeros((n, 3))
                self._agent_f = self._xfrc[self._agent_bodies_sel]  # (n, 6) view
                self._agent_mass_arr = np.array(self._agent_mass)
        # the same on the rows (fewer arguments) where the rows are views: their scratch and constants
        self._k_tick = None
        if n and self._rows is not None and self._xfrc_rows is not None:
            save, settle = compiled(tick_save), compiled(tick_settle)
            if save is not None and settle is not None:
                self._k_tick = save, settle
                self._scratch = np.zeros(3 * (n + 1))
                self._tick_consts = np.array([self._debris_mass_per_dt, self.ticks_per_control, self.tick_dt,
                                              *self._agent_mass])
        mujoco.mj_forward(self.model, data)

    def refresh_masses(self) -> None:
        """The model's body masses changed (the agents' tanks): the CW pseudo-forces follow them."""
        self.body_mass = self.model.body_mass.copy()
        self._body_mass_col = self.body_mass[self.bodies][:, None]
        self._agent_mass = self._body_mass_col[1:, 0].tolist()  # floats (the pad forces)
        if self._k_step is not None:
            self._agent_mass_arr[:] = self._agent_mass
        if self._k_tick is not None:
            self._tick_consts[3:] = self._agent_mass

    # --- what acts on the bodies ------------------------------------------------------
    @property
    def disturbance(self) -> np.ndarray:
        """External disturbance wrench on the debris (6,), world: force N, torque N m (a copy)."""
        return self._disturbance.copy()

    @disturbance.setter
    def disturbance(self, wrench) -> None:
        self._disturbance = np.array(wrench, dtype=float).reshape(6)
        self._disturbance_on = bool(np.any(self._disturbance != 0.0))
        if not self._disturbance_on:
            self._force_buf[0, 3:] = 0.0  # apply() writes the debris torque only while a disturbance is on

    def cw_accelerations(self, kin) -> np.ndarray:
        """(n + 1, 3) CW pseudo-accelerations of [debris, agents...] (centres of mass: the scene puts
        every body's frame at its centre of mass, so xpos is xipos); cached on a Kinematics (the
        stepper's own snapshots come with them: :meth:`kinematics`)."""
        if isinstance(kin, Kinematics):
            if kin.cw is None:
                kin.cw = kin.positions @ self.cw_position_map + kin.velocities[:, :3] @ self.cw_velocity_map
            return kin.cw
        return kin["X"] @ self.cw_position_map + kin["V"][:, :3] @ self.cw_velocity_map

    def cw_debris(self, kin: Kinematics) -> np.ndarray:
        """(3,) the debris' CW pseudo-acceleration, ``cw_accelerations(kin)[0]`` bit for bit
        (kinematics.cw_rows), from the debris' own position and velocity only."""
        if kin.cw is not None:
            return kin.cw[0]
        if self._k_cw is not None:
            out = np.empty(3)
            self._k_cw(kin.debris_position, kin.debris_velocity, self._params, out)
            return out
        return np.fromiter(cw_rows((kin.debris_position.tolist(),), (kin.debris_velocity.tolist(),), self._cw), float, 3)

    def apply(self, kin: Kinematics, thrust: np.ndarray, torques: np.ndarray) -> None:
        """Write this tick's applied forces: CW pseudo-forces, the disturbance, thrust (n, 3) N and
        torques (n, 3) N m (world, as actuated); through views made once (no slicing a tick)."""
        k = self._k_apply
        if k is not None and type(thrust) is np.ndarray and type(torques) is np.ndarray \
                and thrust.shape == self._agents_shape and torques.shape == self._agents_shape:  # the same, compiled
            k(self.cw_accelerations(kin), self._body_mass_col, self._force_buf, self._disturbance,
              self._disturbance_on, thrust, torques, self._xfrc_rows)
            return
        buf = self._force_buf
        np.multiply(self.cw_accelerations(kin), self._body_mass_col, out=self._buf_cw)
        if self._disturbance_on:
            buf[0, :3] += self._disturbance[:3]
            buf[0, 3:] = self._disturbance[3:]
        self._buf_thrust += thrust
        self._buf_torque[...] = torques
        if self._xfrc_rows is None:
            self._xfrc[self._bodies_sel] = buf
        else:
            self._xfrc_rows[...] = buf

    def add_debris_torque(self, torque: np.ndarray) -> None:
        """Add (3,) N m, world, to the debris' applied torque of this tick."""
        self._xfrc[self.scene.debris_body, 3:] += torque

    def contact_force_now(self) -> np.ndarray:
        """(3,) N, world: the net contact force on the debris in the last physics step (a view)."""
        dd = self.scene.debris_dof
        return self.data.qfrc_constraint[dd : dd + 3]

    # --- state ------------------------------------------------------------------------
    def kinematics(self) -> Kinematics:
        """The true state now (copies), its CW pseudo-accelerations filled in."""
        if self._k_read is not None:  # the same, one kernel into one fresh buffer (its views)
            return read_truth(self._k_read, self._read_rows, self._params, self._read_shape, self._cuts,
                              self._read_fused)
        if self._rows is not None:  # views of the rows, made once: one copy each
            xpos, xmat, qvel = self._rows
            positions, rotations, velocities = xpos.copy(), xmat.copy(), qvel.copy()
        else:
            b = self._bodies_sel
            positions = self._xpos[b].copy()
            rotations = self._xmat[b].reshape(-1, 3, 3).copy()
            velocities = self._qvel[self._dof_sel].reshape(-1, 6).copy()
        if self._k_truth is not None:
            return read_kinematics_compiled(self._k_truth, positions, rotations, velocities, self._params)
        return read_kinematics(positions, rotations, velocities, self.pad_offset, self._cw)

    # --- stepping ---------------------------------------------------------------------
    def advance_free(self) -> None:
        """One control tick of physics, the contact impulse not counted (free drift)."""
        mujoco.mj_step(self.model, self.data, self.ticks_per_control)
        self.steps += self.ticks_per_control
        self.time += self.tick_dt

    def advance(self) -> None:
        """One control tick of physics, the contact force on the debris summed into ``impulse``.

        K physics steps in one call; the contact force summed over them from the debris'
        momentum: with its centre of mass at the body origin, no damping and implicitfast,
        m (v_K - v_0) / dt = sum over the steps of (qfrc_constraint + the tick's constant
        xfrc_applied force) (tests/sim/test_runner_tick.py checks it against the per-step sum)."""
        K = self.ticks_per_control
        if self._k_tick is not None:  # the same, compiled on the rows
            save, settle = self._k_tick
            pads, rows = self.measure_pads, self._rows[2]
            save(rows, self._scratch, pads)
            mujoco.mj_step(self.model, self.data, K)
            settle(self.impulse, rows, self._xfrc_rows, self._scratch, self._tick_consts, pads, self.pad_force)
        elif self._k_step is not None:  # the same, compiled
            save, settle = self._k_step
            pads = self.measure_pads
            save(self._qv_debris, self._v0, self._agent_v, self._va0, pads)
            mujoco.mj_step(self.model, self.data, K)
            settle(self.impulse, self._qv_debris, self._xf_debris, self._v0, self._debris_mass_per_dt, K, pads,
                   self.pad_force, self._agent_f, self._agent_v, self._va0, self._agent_mass_arr, self.tick_dt)
        else:
            v0 = self._qv_debris.tolist()
            va0 = self._agent_velocities() if self.measure_pads else None
            mujoco.mj_step(self.model, self.data, K)
            self._add_impulse(v0, K)
            if self.measure_pads:  # the same momentum balance on each agent: -(its contact force) = its pad's
                self._measure_pad_force(va0)
        self.steps += K
        self.time += self.tick_dt

    def _add_impulse(self, v0: list, K: int) -> None:
        """impulse += m / dt (v - v0) - K xfrc (the debris' velocity v0 before the K steps, floats):
        elementwise in floats, the same operations in the same order as on the arrays."""
        (q0, q1, q2), (f0, f1, f2) = self._qv_debris.tolist(), self._xf_debris.tolist()
        (i0, i1, i2), (a0, a1, a2), m = self.impulse.tolist(), v0, self._debris_mass_per_dt
        self.impulse[:] = (i0 + (m * (q0 - a0) - K * f0), i1 + (m * (q1 - a1) - K * f1), i2 + (m * (q2 - a2) - K * f2))

    def _agent_velocities(self) -> list:
        """The agents' linear velocities, rows of floats."""
        return (self._qvel[self._agent_lin].reshape(-1, 3) if self._agent_v is None else self._agent_v).tolist()

    def _measure_pad_force(self, va0: list) -> None:
        """pad_force = xfrc (agents, force) - m (v - v0) / tick_dt (v0: before the steps), in floats
        (the same elementwise operations in the same order as on the arrays)."""
        out, dt = [], self.tick_dt
        for (fx, fy, fz, _, _, _), (x, y, z), (x0, y0, z0), m in zip(self._xfrc[self._agent_bodies_sel].tolist(),
                                                                     self._agent_velocities(), va0, self._agent_mass):
            out += (fx - m * (x - x0) / dt, fy - m * (y - y0) / dt, fz - m * (z - z0) / dt)
        self.pad_force.reshape(-1)[:] = out

    def instability(self, dist_min: float) -> str | None:
        """Why the simulation diverged (non-finite state, MuJoCo's bad-acceleration reset, a pad
        sunk deeper than half its radius ``pad_radius`` into the debris), or None. ``dist_min``:
        the smallest pad contact distance (m; negative: penetration)."""
        d = self.data
        k = self._k_bounded
        if k is not None and k(self._qpos, self._qvel, self._warnings, _BADQACC) and -dist_min <= 0.5 * self.pad_radius:
            return None  # the usual case (below: the Python test decides, as without the kernel)
        if math.isfinite(np.add.reduce(self._qpos) + np.add.reduce(self._qvel)) and self._warnings[_BADQACC] == 0 \
                and -dist_min <= 0.5 * self.pad_radius:  # the usual case, in one test
            return None
        if not np.isfinite(d.qpos.sum() + d.qvel.sum()):  # a NaN or inf anywhere poisons the sum
            return f"state became non-finite at t = {self.time:.3f} s"
        if self._warnings[_BADQACC] > 0:
            return f"MuJoCo reported bad accelerations (reset) at t = {self.time:.3f} s"
        depth = -min(dist_min, 0.0)
        if depth <= 0.5 * self.pad_radius:
            return None
        return f"penetration runaway ({depth:.3g} m) at t = {self.time:.3f} s"

    def recentre(self) -> None:
        """Re-centre the Hill frame on the debris: debris at the origin, at rest (translation)."""
        d, s = self.data, self.scene
        p0 = d.qpos[s.debris_qpos : s.debris_qpos + 3].copy()
        v0 = d.qvel[s.debris_dof : s.debris_dof + 3].copy()
        for qa, da in [(s.debris_qpos, s.debris_dof)] + list(zip(s.agent_qpos, s.agent_dof)):
            d.qpos[qa : qa + 3] -= p0
            d.qvel[da : da + 3] -= v0
        mujoco.mj_forward(self.model, d)

    def save(self) -> tuple:
        """(MuJoCo integration state, clock, impulse): what :meth:`restore` takes."""
        size = mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_INTEGRATION)
        state = np.empty(size)
        mujoco.mj_getState(self.model, self.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        return state, self.time, self.impulse.copy()

    def restore(self, saved: tuple) -> None:
        state, time_s, impulse = saved
        mujoco.mj_setState(self.model, self.data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        self.data.xfrc_applied[:] = 0.0
        self.data.warning.number[:] = 0
        mujoco.mj_forward(self.model, self.data)
        self.time = time_s
        self.impulse[:] = impulse
        self.pad_force[:] = 0.0
