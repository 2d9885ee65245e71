"""What the controller measures: sensor models of one run (pure numpy, sampled each control tick).

* relative navigation (lidar/camera at a few metres): the debris's pose and rates with the
  error of a navigation filter's output (first-order Gauss-Markov: ``nav_*`` sigma, correlated
  over ``nav_correlation_s``), a constant bias drawn once per run, and a latency: the controller
  gets the solution of ``nav_latency`` s ago, propagated to now at its own measured rates;
* star tracker and gyro: each agent's own attitude (white noise) and rate (angle random walk
  as white rate noise at the tick rate, plus a constant residual bias);
* pad force sensors: each pad's 3-axis force with white noise;
* accelerometers: each agent's specific force (thrust plus contact over its mass) with white
  noise and the residual bias left after estimating the bias during the squeeze.

World (Hill frame) vectors; angles in rad inside, the ``[sensing]`` table in deg, arcsec and
deg/sqrt(h) as the data sheets give them. ``[sensing] ideal = true``: every reading is the truth.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass

import numpy as np

from ..jit import compiled
from .sensor_kernels import fused_seen_step, navigation_step, rate_noise, seen_fused_matches

ARCSEC = math.pi / (180.0 * 3600.0)
BLOCK = 250  # samples of each noise stream drawn from the generator at once (5 s at 50 Hz)
_NAV = ("nav", (12,))  # the navigation's noise stream (Sensors.normals' key)
_ACCEL_MEAN = ("accel_mean", (3,))  # the accelerometers' mean's
_F64 = np.dtype(np.float64)


@dataclass(frozen=True)
class SensingParams:
    """The ``[sensing]`` table (units there)."""

    ideal: bool = False
    nav_position: float = 0.002
    nav_attitude_deg: float = 0.02
    nav_velocity: float = 0.0002
    nav_rate_deg: float = 0.002
    nav_bias_position: float = 0.002
    nav_bias_attitude_deg: float = 0.02
    nav_latency: float = 0.1
    nav_correlation_s: float = 5.0
    star_tracker_arcsec: float = 10.0
    gyro_arw: float = 0.15
    gyro_bias_deg_h: float = 0.5
    force_noise: float = 0.1
    accel_noise: float = 7.0e-5
    accel_residual_bias: float = 2.0e-5
    seed: int = 0

    @classmethod
    def from_config(cls, cfg) -> "SensingParams":
        d = cfg.sensing.to_dict()
        return cls(**{k: d[k] for k in cls.__dataclass_fields__ if k in d})

    def to_dict(self) -> dict:
        """report.json's ``sim.sensing``: what the controller was assumed to measure."""
        return asdict(self)


def small_rotation(v: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of rotation vectors v (..., 3) (Rodrigues)."""
    v = np.asarray(v, float)
    if v.ndim == 1:  # one rotation (the usual call): scalar arithmetic, no masks
        return _rotation(*v.tolist())
    th = np.linalg.norm(v, axis=-1)[..., None, None]
    K = np.zeros(v.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    safe = np.where(th > 1e-12, th, 1.0)
    a = np.where(th > 1e-12, np.sin(safe) / safe, 1.0)
    b = np.where(th > 1e-12, (1.0 - np.cos(safe)) / (safe * safe), 0.5)
    return np.eye(3) + a * K + b * (K @ K)


def _rotation(x: float, y: float, z: float) -> np.ndarray:
    """:func:`small_rotation` of one rotation vector (x, y, z) given as floats."""
    t2 = x * x + y * y + z * z
    if t2 < 1e-24:
        a, b = 1.0, 0.5
    else:
        t = math.sqrt(t2)
        a, b = math.sin(t) / t, (1.0 - math.cos(t)) / t2
    # I + a K + b K^2, K = [v]x, K^2 = v v^T - t2 I: entry by entry in floats, one array
    bxy, bxz, byz = b * x * y, b * x * z, b * y * z
    return np.fromiter((1.0 - b * (y * y + z * z), bxy - a * z, bxz + a * y,
                        bxy + a * z, 1.0 - b * (x * x + z * z), byz - a * x,
                        bxz - a * y, byz + a * x, 1.0 - b * (x * x + y * y)), float, 9).reshape(3, 3)


class Normals:
    """Standard normal samples of one shape from a generator, drawn ``BLOCK`` at a time (one
    generator call per block instead of one per control tick); ``map`` turns a block (BLOCK,
    *shape) into what each sample stands for (e.g. rotation matrices), once per block."""

    def __init__(self, rng: np.random.Generator, shape: tuple, map=None):
        self.rng, self.shape, self.map = rng, tuple(shape), map
        self._block, self._i = None, BLOCK

    def next(self) -> np.ndarray:
        if self._i >= BLOCK:
            b = self.rng.normal(0.0, 1.0, (BLOCK,) + self.shape)
            self._block, self._i = (b if self.map is None else self.map(b)), 0
        self._i += 1
        return self._block[self._i - 1]


class Sensors:
    """The sensors of one run: n agents, readings every ``dt`` s, errors from ``rng``
    (default: ``SeedSequence(params.seed)``)."""

    def __init__(self, params: SensingParams, n: int, dt: float, rng: np.random.Generator | None = None):
        self.p = params
        self.n, self.dt = int(n), float(dt)
        self.ideal = bool(params.ideal)
        self.rng = rng if rng is not None else np.random.default_rng(params.seed)
        r, deg = self.rng, math.pi / 180.0
        self.nav_bias_p = r.normal(0.0, params.nav_bias_position, 3)
        self.nav_bias_R = small_rotation(r.normal(0.0, params.nav_bias_attitude_deg * deg, 3))
        self.gyro_bias = r.normal(0.0, params.gyro_bias_deg_h * deg / 3600.0, (n, 3))
        self.accel_bias = r.normal(0.0, params.accel_residual_bias, (n, 3))
        # navigation error: e' = phi e + sqrt(1 - phi^2) sigma w (stationary sigma, correlation time tau)
        self.phi = math.exp(-dt / params.nav_correlation_s) if params.nav_correlation_s > 0 else 0.0
        self._nav_sigma = np.array([params.nav_attitude_deg * deg] * 3 + [params.nav_position] * 3
                                   + [params.nav_velocity] * 3 + [params.nav_rate_deg * deg] * 3)
        self._nav_err = r.normal(0.0, 1.0, 12) * self._nav_sigma  # drawn from the stationary law
        self.lag = max(0, int(round(params.nav_latency / dt)))
        self._nav: deque = deque(maxlen=self.lag + 1)
        # white noise per sample of a density (per sqrt(Hz)) or a random walk (per sqrt(s))
        self.gyro_sigma = params.gyro_arw * deg / 60.0 / math.sqrt(dt)  # deg/sqrt(h) -> rad/s per sample
        self.accel_sigma = params.accel_noise / math.sqrt(dt)
        self._accel_bias_mean = self.accel_bias.mean(axis=0)
        self._accel_bias_floats = tuple(self._accel_bias_mean.tolist())
        self._accel_mean_sigma = self.accel_sigma / math.sqrt(self.n)
        self.accel_mean_bias, self.accel_mean_sigma = self._accel_bias_mean, self._accel_mean_sigma  # (the kernels')
        self._nav_kick = math.sqrt(1.0 - self.phi * self.phi) * self._nav_sigma
        star = params.star_tracker_arcsec * ARCSEC
        self._star = Normals(self.rng, (self.n, 3), lambda b: small_rotation(star * b))
        self._streams: dict[tuple, Normals] = {}
        self._gyro_key = ("gyro", (self.n, 3))  # the gyros' noise stream
        # compiled float passes (None: the Python path); the compiled navigation keeps its solutions
        # as (R, (3, 3) rows position, velocity, rate)
        self._k_nav = None if self.ideal else compiled(navigation_step)
        self._k_rate = None if self.ideal else compiled(rate_noise)
        self._zero3 = np.zeros(3)
        # navigation and attitude in one kernel (their products inside): its constants, packed
        # (its 3 x 3 products as fused multiply-adds where they give the BLAS calls' bits on this machine)
        self._k_seen = None if self.ideal else fused_seen_step()
        self._seen_fused = self._k_seen is not None and seen_fused_matches(self.n)
        self._consts = np.concatenate([self._nav_kick, [self.phi], self.nav_bias_p, [self.gyro_sigma],
                                       self.nav_bias_R.ravel(), self.gyro_bias.ravel()])
        self._seen_shape = (12 + 4 * self.n, 3)
        self._rates_shape = self.gyro_bias.shape
        self._seen_cuts = (12 + 3 * self.n, (self.n, 3, 3))

    def memory(self) -> tuple:
        """The state the readings go on from (the generator's, the drawn blocks, the navigation
        filter's error and its latency queue); :meth:`restore_memory` goes back to it."""
        blocks = {k: (st._block, st._i) for k, st in self._streams.items()}
        return (self.rng.bit_generator.state, blocks, (self._star._block, self._star._i), self._nav_err.copy(),
                list(self._nav))

    def restore_memory(self, memory: tuple) -> None:
        state, blocks, star, nav_err, nav = memory
        self.rng.bit_generator.state = state
        for k, (block, i) in blocks.items():
            st = self._streams.get(k) or self._streams.setdefault(k, Normals(self.rng, k[1]))
            st._block, st._i = block, i
        for k in set(self._streams) - set(blocks):
            del self._streams[k]
        self._star._block, self._star._i = star
        self._nav_err[:] = nav_err
        self._nav.clear()
        self._nav.extend(nav)

    def normals(self, name: str, shape) -> np.ndarray:
        """The next standard normal sample (shape) of the noise stream ``name``."""
        return self._next((name, shape if isinstance(shape, tuple) else (int(shape),)))

    def _next(self, key: tuple) -> np.ndarray:
        """:meth:`normals` of the stream ``key``: (name, shape tuple)."""
        st = self._streams.get(key)
        if st is None:
            st = self._streams[key] = Normals(self.rng, key[1])
        return st.next()

    sample = _next  # (public: the compiled paths' draws, their keys made once)

    def navigation(self, R_d, p_d, v_d, w_d, accel=None):
        """The debris's attitude (3, 3), position, velocity, angular velocity (3,) world as measured
        now: the solution of ``lag`` ticks ago, noisy and biased, propagated by the lag at its
        measured rates and ``accel`` (3,) m/s^2, the debris's measured acceleration (None: 0).

        The vector arithmetic in floats (the same elementwise operations in the same order as
        on the arrays: p + bias + e, v + e, w + e; then pos + (v + 0.5 age accel) age, v + accel
        age); the kept solutions are (R, position, velocity, rate) with the vectors as floats."""
        if self.ideal:
            return R_d, p_d, v_d, w_d
        if self._k_nav is not None:
            return self._navigation_compiled(R_d, p_d, v_d, w_d, accel)
        e = self._nav_err
        e *= self.phi
        e += self._nav_kick * self._next(_NAV)
        e0, e1, e2, e3, e4, e5, e6, e7, e8, e9, e10, e11 = e.tolist()
        (px, py, pz), (bx, by, bz) = p_d.tolist(), self.nav_bias_p.tolist()
        (vx, vy, vz), (wx, wy, wz) = v_d.tolist(), w_d.tolist()
        self._nav.append((_rotation(e0, e1, e2) @ self.nav_bias_R @ R_d, (px + bx + e3, py + by + e4, pz + bz + e5),
                          (vx + e6, vy + e7, vz + e8), (wx + e9, wy + e10, wz + e11)))
        R, (px, py, pz), (vx, vy, vz), w = self._nav[0]  # the oldest kept: lag ticks ago (fewer at the start)
        age = (len(self._nav) - 1) * self.dt
        wx, wy, wz = w
        turn = _rotation(wx * age, wy * age, wz * age) @ R  # (small_rotation(w * age): the same products)
        if accel is None:
            out = (px + vx * age, py + vy * age, pz + vz * age, vx, vy, vz, wx, wy, wz)
        else:
            (ax, ay, az), h = accel.tolist(), 0.5 * age
            out = (px + (vx + h * ax) * age, py + (vy + h * ay) * age, pz + (vz + h * az) * age,
                   vx + ax * age, vy + ay * age, vz + az * age, wx, wy, wz)
        pvw = np.fromiter(out, float, 9)
        return turn, pvw[:3], pvw[3:6], pvw[6:]

    def _navigation_compiled(self, R_d, p_d, v_d, w_d, accel):
        """:meth:`navigation` through :func:`~.sensor_kernels.navigation_step` (the same draw,
        floats and products; the kept solutions (R, (3, 3) rows p, v, w))."""
        nav = self._nav
        m = len(nav)  # m: how many are kept after this one is appended
        if m == nav.maxlen:
            old = nav[1] if m > 1 else None  # (None: the one of now)
        else:
            old = nav[0] if m else None
            m += 1
        out = np.empty((4, 3, 3))
        sol = out[3]  # (views by index: unpacking an array is slower)
        self._k_nav(self._nav_err, self.phi, self._nav_kick, self._next(_NAV), p_d, self.nav_bias_p, v_d, w_d,
                    sol if old is None else old[1], (m - 1) * self.dt, self._zero3 if accel is None else accel,
                    accel is not None, out)
        R = out[0] @ self.nav_bias_R @ R_d
        nav.append((R, sol))
        q = out[2]
        return out[1] @ (R if old is None else old[0]), q[0], q[1], q[2]

    def navigation_attitude(self, R_d, p_d, v_d, w_d, accel, R_a, w_a):
        """:meth:`navigation` (R_d, p_d, v_d, w_d, accel) then :meth:`attitude` (R_a, w_a): their six
        readings, the same draws in the same order; compiled, one kernel (:func:`~.sensor_kernels.seen_step`:
        the same floats and products, where the rotations are contiguous float arrays; the
        readings views of one fresh buffer, the kept solution too)."""
        k = self._k_seen
        # (dtype identity, not equality: numpy's own float64 dtype; any other takes the two calls, the same bits)
        if k is None or type(R_d) is not np.ndarray or type(R_a) is not np.ndarray or type(w_a) is not np.ndarray \
                or w_a.shape != self._rates_shape or R_a.dtype is not _F64 or R_d.dtype is not _F64 \
                or not (R_d.flags.c_contiguous and R_a.flags.c_contiguous):
            return self.navigation(R_d, p_d, v_d, w_d, accel) + self.attitude(R_a, w_a)
        star, gyro = self._star, self._streams.get(self._gyro_key)
        if gyro is None or star._i >= BLOCK or gyro._i >= BLOCK:  # a block is drawn: the two calls (their order of draws)
            return self.navigation(R_d, p_d, v_d, w_d, accel) + self.attitude(R_a, w_a)
        nav = self._nav
        m = len(nav)  # m: how many are kept after this one is appended (as _navigation_compiled)
        if m == nav.maxlen:
            old = nav[1] if m > 1 else None  # (None: the one of now)
        else:
            old = nav[0] if m else None
            m += 1
        buf = np.empty(self._seen_shape)
        z, zs, zg = self._next(_NAV), star.next(), gyro.next()  # (the Python path's order)
        try:
            if old is None:
                k(self._nav_err, self._consts, z, zs, zg, R_d, p_d, v_d, w_d, R_a, w_a, accel, buf, buf, True, 0.0, buf,
                  self._seen_fused)
            else:
                k(self._nav_err, self._consts, z, zs, zg, R_d, p_d, v_d, w_d, R_a, w_a, accel, old[0], old[1], False,
                  (m - 1) * self.dt, buf, self._seen_fused)
        except ValueError:  # (navigation's, before attitude's draws: they are taken back)
            star._i -= 1
            gyro._i -= 1
            raise
        nav.append((buf[:3], buf[3:6]))
        c, shape = self._seen_cuts
        return buf[6:9], buf[9], buf[10], buf[11], buf[12:c].reshape(shape), buf[c:]

    def attitude(self, R_a, w_a):
        """Each agent's attitude (n, 3, 3) and angular velocity (n, 3) world from its star tracker
        and gyro."""
        if self.ideal:
            return R_a, w_a
        if self._k_rate is not None and isinstance(w_a, np.ndarray) and w_a.shape == self.gyro_bias.shape:
            R, w = self._star.next() @ R_a, np.empty(w_a.shape)  # (the draws in order: star tracker, gyros)
            self._k_rate(w_a, self.gyro_bias, self.gyro_sigma, self._next(self._gyro_key), w)
            return R, w
        return self._star.next() @ R_a, w_a + self.gyro_bias + self.gyro_sigma * self._next(self._gyro_key)

    def pad_forces(self, f):
        """(n, 3) N: each pad's force as its 3-axis sensor reads it."""
        if self.ideal:
            return f
        return f + self.p.force_noise * self._next(("force", f.shape if isinstance(f, np.ndarray) else np.shape(f)))

    def accelerometer_mean_error(self) -> np.ndarray:
        """(3,) m/s^2: the error of the mean of the n accelerometers' readings (the debris's
        acceleration, the agents riding with it): the mean residual bias plus the mean of n white
        noises, drawn as one of sigma / sqrt(n) (the same law as :meth:`accelerometers` averaged)."""
        if self.ideal:
            return np.zeros(3)
        return self._accel_bias_mean + self._accel_mean_sigma * self.normals("accel_mean", 3)

    def accelerometer_mean_error_floats(self) -> tuple[float, float, float]:
        """:meth:`accelerometer_mean_error` as floats (the same draw and operations: bias + sigma z)."""
        if self.ideal:
            return 0.0, 0.0, 0.0
        (bx, by, bz), (zx, zy, zz), sigma = self._accel_bias_floats, self._next(_ACCEL_MEAN).tolist(), self._accel_mean_sigma
        return bx + sigma * zx, by + sigma * zy, bz + sigma * zz

    def accelerometers(self, a):
        """(n, 3) m/s^2: each agent's specific force as its accelerometer reads it after the bias
        estimate of the squeeze (the residual bias stays)."""
        if self.ideal:
            return a
        return a + self.accel_bias + self.accel_sigma * self.normals("accel", np.shape(a))
