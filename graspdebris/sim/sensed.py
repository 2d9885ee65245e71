"""Sensing through the agents' sensors (:mod:`graspdebris.agent.sensors`): what the controller
measures in the simulation when ``[sensing] ideal = false``.

* kinematics: the debris's pose and rates from relative navigation (its errors land on the
  debris: the agents' positions are where they are, the debris is where navigation says; its
  latency propagated with the last measured debris acceleration), each
  agent's attitude and rate from its star tracker and gyro; each pad's offset and velocity
  against the surface under it are what that agent sees there itself (taken as exact: the
  navigation error of the whole debris pose does not move a pad's hold point);
* the debris's linear acceleration: the mean of the agents' accelerometers (the agents move with
  it); its angular acceleration: the navigation rate differenced over ``RATE_WINDOW_S``;
* dv of a burn: the accelerometers' residual bias and noise integrated since the phase started;
* pad contact: the force sensor's, not MuJoCo's contact list: a pad is pressed when its sensed
  normal force (along its agent's push axis), averaged over the ``[validate] contact_loss_time``
  readings the scoring judges a lost contact on (k ticks), exceeds ``PRESENCE_Z`` standard
  deviations of that average, PRESENCE_Z x force_noise / sqrt(k) (at least PRESENCE_MIN, 1 mN,
  for a noiseless sensor): 0.22 N at the default 0.1 N and
  k = 5, a false touch once in 3.5 million averages, and a held pad's 0.5 N (min_normal_force)
  reads pressed but once in 10^9 (docs/decisions.md#presence-from-force);
* touch-down: points from the navigation pose, normals tilted by the force sensor's direction
  error over the squeeze's first second of samples.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from ..agent.sensor_kernels import add_noise, biased_noise, delta_v_step, presence, sensed_presence, sensed_tick
from ..agent.sensors import SensingParams, Sensors, small_rotation
from ..jit import compiled
from .burns import SettleNoise
from .kinematics import Kinematics
from .sensing import Sensing

RATE_WINDOW_S = 1.0  # s over which the angular acceleration is differenced from the navigation rate
PRESENCE_Z = 5.0  # a pad reads pressed when its mean sensed normal force exceeds this many of its sigmas
PRESENCE_MIN = 1e-3  # N, and at least this (a noiseless sensor: above the pad force's round-off, 1e-12 N,
# below any force the controller asks of a pad)


class SensorSensing(Sensing):
    """Sensors of n agents, read every tick_dt s; pad_offset (m) agent centre to pad centre;
    preload (N) the squeeze's normal force (the touch-down normal's error); rng: the run's."""

    name = "sensors"
    senses_force = True

    def __init__(self, params: SensingParams, n: int, tick_dt: float, pad_offset: float, preload: float,
                 rng: np.random.Generator | None = None, contact_loss_time: float = 0.1):
        self.params = params
        self.sensors = Sensors(params, n, tick_dt, rng)
        self.n, self.tick_dt = int(n), float(tick_dt)
        self.pad_offset = float(pad_offset)
        samples = max(1.0, 1.0 / tick_dt)
        self.normal_sigma = params.force_noise / max(preload, 1e-6) / math.sqrt(samples)  # rad
        self.rate_sigma = math.sqrt(2.0) * math.radians(params.nav_rate_deg) / RATE_WINDOW_S  # rad/s^2
        # compiled float passes (None: the Python path; compiled, the dv's error is a (3,) array)
        k = (None,) * 4 if self.sensors.ideal else tuple(compiled(f) for f in (add_noise, biased_noise, delta_v_step,
                                                                              presence))
        self._k_noise, self._k_biased, self._k_dv, self._k_presence = k
        self._k_pads = None if self.sensors.ideal else compiled(sensed_presence)  # (the two passes and einsum in one)
        self._keys = (("force", (self.n, 3)), ("accel_mean", (3,)), ("angular", (3,)))  # (Sensors.normals')
        # observe's readings after the kinematics in one kernel: its constants, packed
        self._k_tick = None if self.sensors.ideal else compiled(sensed_tick)
        s = self.sensors
        self._tick_consts = np.array([*s.accel_mean_bias.tolist(), s.accel_mean_sigma, self.tick_dt, params.force_noise,
                                      0.0, self.rate_sigma])
        self._agents_shape, self._rot_shape, self._zero3 = (self.n, 3), (self.n, 3, 3), np.zeros(3)
        self._dv_err = self._dv_zero()  # the dv's accumulated accelerometer error (floats)
        self._accel = None  # the last measured debris acceleration (propagates the navigation's latency)
        # pad presence: the mean of the last k sensed normal forces against PRESENCE_Z of its sigmas
        self.presence_ticks = max(1, int(round(contact_loss_time / tick_dt)))
        self.presence_threshold = max(PRESENCE_Z * params.force_noise / math.sqrt(self.presence_ticks), PRESENCE_MIN)
        self._normals = np.zeros((self.presence_ticks, self.n))  # ring of the last k readings (N)
        self._normal_i = 0
        self._tick_consts[6] = self.presence_threshold

    def _dv_zero(self):
        return [0.0, 0.0, 0.0] if self._k_dv is None else np.zeros(3)

    def describe(self) -> dict:
        """report.json ``sim.sensing``."""
        return {"model": self.name, **self.params.to_dict(), "rate_window_s": RATE_WINDOW_S,
                "presence_threshold_n": self.presence_threshold, "presence_ticks": self.presence_ticks}

    def reset(self) -> None:
        self.sensors._nav.clear()
        self._dv_err = self._dv_zero()
        self._accel = None
        self._normals[:] = 0.0
        self._normal_i = 0

    def memory(self):
        return copy.deepcopy((self.sensors.memory(), self._dv_err, self._accel, self._normals, self._normal_i))

    def restore_memory(self, memory) -> None:
        sensors, dv_err, accel, normals, normal_i = copy.deepcopy(memory)
        self.sensors.restore_memory(sensors)
        self._dv_err, self._accel, self._normals, self._normal_i = dv_err, accel, normals, normal_i

    def pads_in_contact(self, truth: np.ndarray, pad_force: np.ndarray | None = None,
                        push_axes: np.ndarray | None = None) -> np.ndarray:
        """(n,) bool from the pads' force sensors (module docstring): the truth's contact list is
        not read; pad_force (n, 3) N world, push_axes (n, 3) (the sensor's normal axis, fixed in
        the agent). Without a force (a caller that has none): the truth."""
        if self.sensors.ideal or pad_force is None or push_axes is None:
            return truth
        if self._k_pads is not None and type(pad_force) is np.ndarray and type(push_axes) is np.ndarray \
                and pad_force.shape == push_axes.shape == (self.n, 3):
            out = np.empty(self.n, bool)
            self._k_pads(pad_force, self.params.force_noise, self.sensors.sample(self._keys[0]), push_axes,
                         self._normals, self._normal_i, self.presence_threshold, out)
            self._normal_i = (self._normal_i + 1) % self.presence_ticks
            return out
        if self._k_presence is not None and isinstance(pad_force, np.ndarray) and pad_force.shape == (self.n, 3):
            # (the same draw, floats and einsum; the ring's sum in its order, in the kernel)
            f = np.empty(pad_force.shape)
            self._k_noise(pad_force, self.params.force_noise, self.sensors.sample(self._keys[0]), f)
            out = np.empty(self.n, bool)
            self._k_presence(self._normals, self._normal_i, np.einsum("nd,nd->n", f, push_axes),
                             self.presence_threshold, out)
            self._normal_i = (self._normal_i + 1) % self.presence_ticks
            return out
        f = self.sensors.pad_forces(pad_force)
        self._normals[self._normal_i] = np.einsum("nd,nd->n", f, push_axes)
        self._normal_i = (self._normal_i + 1) % self.presence_ticks
        # (np.mean's numbers without its wrapper: the rows' sum, in order, over their count)
        return np.add.reduce(self._normals, axis=0) / self.presence_ticks > self.presence_threshold

    def observe(self, truth: Kinematics, dv_truth: np.ndarray | None, present: np.ndarray, pad_force: np.ndarray,
                linear_world: np.ndarray, angular_body: np.ndarray) -> tuple:
        """Sensing.observe; compiled, the readings after the kinematics in one kernel
        (sensor_kernels.sensed_tick: the same draws in the same order, the same floats), where the
        compiled paths of the calls it replaces would be taken; the dv, the acceleration and the
        angular acceleration rows of one fresh buffer."""
        k, rot = self._k_tick, truth.agent_rotation
        if k is None or type(pad_force) is not np.ndarray or pad_force.shape != self._agents_shape \
                or type(rot) is not np.ndarray or rot.shape != self._rot_shape or type(angular_body) is not np.ndarray \
                or angular_body.shape != (3,):
            return super().observe(truth, dv_truth, present, pad_force, linear_world, angular_body)
        seen = self.kinematics(truth)
        sample, keys = self.sensors.sample, self._keys
        has_dv = dv_truth is not None
        z_dv = sample(keys[1]) if has_dv else self._zero3  # (the draws in the calls' order)
        z_f, z_a, z_w = sample(keys[0]), sample(keys[1]), sample(keys[2])
        out, pads = np.empty((3, 3)), np.empty(self.n, bool)
        k(dv_truth if has_dv else self._zero3, has_dv, self._dv_err, pad_force, rot, self._normals, self._normal_i,
          linear_world, angular_body, self._tick_consts, z_dv, z_f, z_a, z_w, out, pads)
        self._normal_i = (self._normal_i + 1) % self.presence_ticks
        self._accel = out[1]
        return seen, (out[0] if has_dv else None), pads, out[1], out[2]

    def kinematics(self, truth: Kinematics) -> Kinematics:
        s = self.sensors
        R_d, p_d, v_d, w_d, R_a, w_a = s.navigation_attitude(truth.debris_rotation, truth.debris_position,
                                                             truth.debris_velocity, truth.debris_rate, self._accel,
                                                             truth.agent_rotation, truth.agent_rate)
        return _Seen(R_d, p_d, v_d, w_d, truth.agent_position, R_a, truth.agent_velocity, w_a, truth.pad_body,
                     truth.pad_velocity, truth, self.pad_offset)

    def debris_acceleration(self, linear_world: np.ndarray) -> np.ndarray:
        """(in floats: the truth plus the accelerometers' mean error, elementwise)"""
        if self._k_biased is not None:
            s, self._accel = self.sensors, np.empty(3)
            self._k_biased(linear_world, s.accel_mean_bias, s.accel_mean_sigma, s.sample(self._keys[1]), self._accel)
            return self._accel
        (x, y, z), (ex, ey, ez) = linear_world.tolist(), self.sensors.accelerometer_mean_error_floats()
        self._accel = np.fromiter((x + ex, y + ey, z + ez), float, 3)
        return self._accel

    def debris_angular_acceleration(self, angular_body: np.ndarray) -> np.ndarray:
        if self.sensors.ideal:
            return angular_body
        if self._k_noise is not None and (angular_body.shape if type(angular_body) is np.ndarray
                                          else np.shape(angular_body)) == (3,):  # (np.shape's dispatch: ~0.4 us)
            out = np.empty(3)
            self._k_noise(angular_body, self.rate_sigma, self.sensors.sample(self._keys[2]), out)
            return out
        return angular_body + self.rate_sigma * self.sensors.normals("angular", 3)

    def delta_v(self, truth_world: np.ndarray) -> np.ndarray:
        """(in floats: the error sums err + e dt, then the truth plus it, elementwise)"""
        if self.sensors.ideal:
            return truth_world
        if self._k_dv is not None:
            s, out = self.sensors, np.empty(3)
            self._k_dv(truth_world, self._dv_err, s.accel_mean_bias, s.accel_mean_sigma, s.sample(self._keys[1]),
                       self.tick_dt, out)
            return out
        x, y, z = truth_world.tolist()
        if not (x or y or z):  # a phase starts: its dv is counted from here (ndarray.any: NaN counts)
            self._dv_err = [0.0, 0.0, 0.0]
        (dx, dy, dz), (ex, ey, ez) = self._dv_err, self.sensors.accelerometer_mean_error_floats()
        dt = self.tick_dt
        self._dv_err = [dx + ex * dt, dy + ey * dt, dz + ez * dt]
        dx, dy, dz = self._dv_err
        return np.fromiter((x + dx, y + dy, z + dz), float, 3)

    def settle_noise(self):
        """The navigation's attitude error (burns.SettleNoise.from_params): the burn window's settle
        test floor (docs/decisions.md#settle-noise)."""
        return SettleNoise.from_params(self.params)

    def touchdown(self, points_world: np.ndarray, normals_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.sensors.ideal:
            return points_world, normals_world
        r = self.sensors.rng
        tilt = small_rotation(r.normal(0.0, self.normal_sigma, normals_world.shape))
        nav = self.sensors.nav_bias_p + r.normal(0.0, self.params.nav_position, points_world.shape)
        return points_world + nav, np.einsum("nij,nj->ni", tilt, normals_world)


class _Seen(Kinematics):
    """What the sensors see (:meth:`SensorSensing.kinematics`). Built when first read (the hold
    reads none of them): ``pad_world``, each agent's own pad as it sees it (its centre plus its
    sensed +z times ``pad_offset``: the hold and slip it corrects); ``positions`` and
    ``velocities`` (the CW pseudo-forces' rows), the truth's with the debris' row from the
    navigation and the agents' angular rows from their gyro rates (angular rows in each body's
    own frame: w R)."""

    _LAZY = ("pad_world", "positions", "velocities")

    def __init__(self, R_d, p_d, v_d, w_d, p_a, R_a, v_a, w_a, pad_body, pad_velocity, truth: Kinematics,
                 pad_offset: float):
        self.debris_rotation, self.debris_position, self.debris_velocity, self.debris_rate = R_d, p_d, v_d, w_d
        self.agent_position, self.agent_rotation, self.agent_velocity, self.agent_rate = p_a, R_a, v_a, w_a
        self.pad_body, self.pad_velocity = pad_body, pad_velocity
        self.cw = None
        self._truth, self._pad_offset = truth, pad_offset

    def __getattr__(self, name: str):  # only for attributes not set: the lazy ones
        if name not in _Seen._LAZY:
            raise AttributeError(name)
        if name == "pad_world":
            self.pad_world = self.agent_position + self.agent_rotation[:, :, 2] * self._pad_offset
            return self.pad_world
        truth = self._truth
        pos = truth.positions.copy()
        pos[0] = self.debris_position
        vel = truth.velocities.copy()
        vel[0, :3] = self.debris_velocity
        vel[0, 3:] = self.debris_rate @ self.debris_rotation
        vel[1:, 3:] = (self.agent_rate[:, None, :] @ self.agent_rotation)[:, 0]
        self.positions, self.velocities = pos, vel
        return pos if name == "positions" else vel


def make_sensing(cfg, n: int, tick_dt: float, pad_offset: float, rng: np.random.Generator | None = None):
    """The sensing a validation flies under ``[sensing]``: ideal (the truth) or the sensors."""
    p = SensingParams.from_config(cfg)
    if p.ideal:
        return IdealDescribed()
    return SensorSensing(p, n, tick_dt, pad_offset, float(cfg.validate.preload), rng,
                         float(cfg.validate.contact_loss_time))


class IdealDescribed(Sensing):
    """Ideal sensing that says so in the report."""

    def describe(self) -> dict:
        return {"model": "ideal", "ideal": True}
