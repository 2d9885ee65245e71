"""The sensor models' compiled kernels (graspdebris.agent.sensor_kernels) give the Python path's
bits: each kernel against its own Python function on random inputs (NaN and inf included), and
the sensing objects' compiled paths against their Python paths over many ticks (the readings,
the state they keep and the generator's state afterwards all equal)."""

from types import SimpleNamespace

import numpy as np
import pytest

pytestmark = [pytest.mark.filterwarnings("ignore::RuntimeWarning")]

from graspdebris.agent import sensor_kernels as sk
from graspdebris.agent.sensors import SensingParams, Sensors
from graspdebris.jit import compiled
from graspdebris.sim.sensed import SensorSensing
from kernel_support import needs_products

pytestmark.append(pytest.mark.skipif(compiled(sk.add_noise) is None, reason="numba missing or GRASPDEBRIS_NO_JIT"))


def same(a, b) -> bool:
    """Bit for bit (the sign of zero too), NaN where NaN (its payload aside: which operand's NaN
    an operation passes on is the compiler's choice)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype != float:
        return np.array_equal(a, b)
    nan = np.isnan(a)
    return np.array_equal(nan, np.isnan(b)) and np.array_equal(a[~nan].view(np.int64), b[~nan].view(np.int64))


def spiky(rng, shape, scale=1.0, bad=0.02):
    """Normal samples of scale with NaN, +-inf, +-0 and huge entries sprinkled in (fraction bad)."""
    x = rng.normal(0.0, scale, shape)
    pick = rng.random(shape) < bad
    x[pick] = rng.choice([np.nan, np.inf, -np.inf, 0.0, -0.0, 1e200, -1e-310], pick.sum())
    return x


def test_navigation_step_kernel():
    k, py = compiled(sk.navigation_step), sk.navigation_step.py_func
    rng = np.random.default_rng(0)
    raised = 0
    for t in range(6000):
        bad = 0.0 if t % 2 else 0.01
        e = spiky(rng, 12, 1e-3 if t % 3 else 1.0, bad)
        args = (rng.random(), np.abs(spiky(rng, 12, 1e-3, bad)), spiky(rng, 12, 1.0, bad), spiky(rng, 3, 5.0, bad),
                spiky(rng, 3, 1e-3, bad), spiky(rng, 3, 0.1, bad), spiky(rng, 3, 0.1, bad))
        old = spiky(rng, (3, 3), 0.1, bad)
        age = float(rng.integers(0, 6)) * 0.02
        accel, has = spiky(rng, 3, 1e-3, bad), bool(t % 4)
        outs = []
        for f in (k, py):
            ee, out = e.copy(), np.empty((4, 3, 3))
            try:
                f(ee, *args, old if t % 5 else out[3], age, accel, has, out)
            except ValueError:
                outs.append("raised")
            else:
                outs.append((ee, out))
        if outs[0] == "raised" or outs[1] == "raised":
            assert outs[0] == outs[1] == "raised"
            raised += 1
            continue
        for a, b in zip(*outs):
            assert same(a, b), t
    assert raised > 0  # (an infinite rotation vector: math.sin's domain error in both)


def test_elementwise_kernels():
    rng = np.random.default_rng(1)
    for t in range(5000):
        n = int(rng.integers(1, 7))
        w, b, z = spiky(rng, (n, 3)), spiky(rng, (n, 3), 1e-5), spiky(rng, (n, 3))
        sigma = float(rng.choice([0.0, 1e-4, 0.1, np.nan, np.inf]))
        cases = [(sk.rate_noise, (w[:, ::-1], b, sigma, z), (n, 3)), (sk.add_noise, (w, sigma, z), (n, 3)),
                 (sk.add_noise, (w[0], sigma, z[0]), (3,)), (sk.biased_noise, (w[0], b[0], sigma, z[0]), (3,))]
        for kern, args, shape in cases:
            o1, o2 = np.empty(shape), np.empty(shape)
            compiled(kern)(*args, o1)
            kern.py_func(*args, o2)
            assert same(o1, o2), (kern.__name__, t)


def test_delta_v_kernel():
    rng = np.random.default_rng(2)
    for t in range(5000):
        truth = spiky(rng, 3, 1e-2, 0.1)
        if t % 3 == 0:
            truth[:] = rng.choice([0.0, -0.0], 3)
        err, bias, z = spiky(rng, 3, 1e-4), spiky(rng, 3, 1e-5), spiky(rng, 3)
        outs = []
        for f in (compiled(sk.delta_v_step), sk.delta_v_step.py_func):
            e, o = err.copy(), np.empty(3)
            f(truth, e, bias, 1e-3, z, 0.02, o)
            outs.append((e, o))
        assert all(same(a, b) for a, b in zip(*outs)), t


def test_presence_kernel():
    """The ring's sum against numpy's (np.add.reduce along axis 0: from 0.0, row after row, the
    rows added elementwise; pairwise summation is only along the fast axis): 10^5 rings through
    the kernel against the Python path's numpy test, and the sums themselves bit for bit against
    the kernel's order."""
    k_c, k_py = compiled(sk.presence), sk.presence.py_func
    rng = np.random.default_rng(3)
    thresholds = [0.22, 1e-3, 0.0, -0.0, -1e16, 1e16]
    for k in range(1, 8):
        n = 4 if k % 2 else int(rng.integers(1, 7))
        m = 15000
        rings = spiky(rng, (m, k, n), 0.3, 0.05) * rng.choice([1e16, 1.0, -0.0, 1.0, 1.0], (m, k, n))
        readings, rows = spiky(rng, (m, n), 0.3, 0.05), rng.integers(0, k, m)
        for t in range(m):
            ring, o, row, thr = rings[t].copy(), np.empty(n, bool), int(rows[t]), thresholds[t % 6]
            k_c(ring, row, readings[t], thr, o)
            ref = rings[t]
            ref[row] = readings[t]
            assert np.array_equal(o, np.add.reduce(ref, axis=0) / k > thr), (k, t)
            if t % 50 == 0:
                ring2, o2 = rings[t].copy(), np.empty(n, bool)
                k_py(ring2, row, readings[t], thr, o2)
                assert same(ring, ref) and same(ring2, ring) and same(o2, o), (k, t)
        sums = [np.add.reduce(r, axis=0) for r in rings[:3000]]
        seq = np.zeros((3000, n))
        for r in range(k):
            seq = seq + rings[:3000, r]
        assert same(np.array(sums), seq), k


def python_path(s: SensorSensing) -> SensorSensing:
    for obj, names in ((s, ("_k_noise", "_k_biased", "_k_dv", "_k_presence", "_k_pads", "_k_tick")),
                       (s.sensors, ("_k_nav", "_k_rate", "_k_seen"))):
        for name in names:
            setattr(obj, name, None)
    s._dv_err = [0.0, 0.0, 0.0]
    return s


@pytest.mark.parametrize("latency", [0.1, 0.0, 0.03])
def test_sensing_compiled_equals_python(latency):
    """Ticks of the hold loop's sensing calls, the compiled path against the Python path: the same
    readings, the same kept state, the same generator state."""
    n, dt = 4, 0.02
    params = SensingParams(nav_latency=latency)
    made = [SensorSensing(params, n, dt, 0.3, 5.0, np.random.default_rng(7), 0.1) for _ in range(2)]
    fast, slow = made[0], python_path(made[1])
    assert fast.sensors._k_nav is not None and fast._k_presence is not None
    rng = np.random.default_rng(3)
    R = np.linalg.qr(rng.normal(size=(n + 1, 3, 3)))[0]
    for t in range(1300):  # over 5 blocks of 250 samples of each stream
        if t == 600:
            saved = fast.memory(), slow.memory()
        if t == 900:  # back to tick 600 and on again: the memory restores the same state
            fast.restore_memory(saved[0])
            slow.restore_memory(saved[1])
        if t == 1100:
            fast.reset()
            slow.reset()
        truth = SimpleNamespace(debris_rotation=R[0], debris_position=rng.normal(size=3),
                                debris_velocity=rng.normal(0, 0.01, 3), debris_rate=rng.normal(0, 0.01, 3),
                                agent_rotation=R[1:], agent_rate=rng.normal(0, 0.01, (n, 3)),
                                agent_position=rng.normal(size=(n, 3)), agent_velocity=rng.normal(size=(n, 3)),
                                pad_body=None, pad_velocity=None)
        dv = np.zeros(3) if t % 50 == 0 else rng.normal(0, 0.01, 3)
        force = rng.normal(0.5, 0.3, (n, 3))
        lin, ang = rng.normal(0, 1e-3, 3), rng.normal(0, 1e-3, 3)
        got = []
        for s in (fast, slow):
            seen = s.kinematics(truth)
            got.append([seen.debris_rotation, seen.debris_position, seen.debris_velocity, seen.debris_rate,
                        seen.agent_rotation, seen.agent_rate, s.delta_v(dv),
                        s.pads_in_contact(np.zeros(n, bool), force, truth.agent_rotation[:, :, 2]),
                        s.debris_acceleration(lin), s.debris_angular_acceleration(ang)])
        for i, (a, b) in enumerate(zip(*got)):
            assert same(a, b), (t, i)
        assert same(np.asarray(fast._dv_err), np.asarray(slow._dv_err)) and same(fast._normals, slow._normals)
        assert fast._normal_i == slow._normal_i
    assert fast.sensors.rng.bit_generator.state == slow.sensors.rng.bit_generator.state
    assert same(fast.sensors._nav_err, slow.sensors._nav_err)
    # the kept solutions: the same rotations and the same floats
    for (Rf, sol), (Rs, p, v, w) in zip(fast.sensors._nav, slow.sensors._nav):
        assert same(Rf, Rs) and same(sol, np.array((p, v, w)))


def test_sensors_navigation_without_accel():
    """Sensors alone (no measured acceleration: the propagation without it)."""
    made = [Sensors(SensingParams(), 3, 0.02, np.random.default_rng(5)) for _ in range(2)]
    made[1]._k_nav = made[1]._k_rate = made[1]._k_seen = None
    rng = np.random.default_rng(6)
    for _ in range(600):
        R, p, v, w = np.eye(3), rng.normal(size=3), rng.normal(size=3), rng.normal(0, 0.1, 3)
        Ra, wa = np.tile(np.eye(3), (3, 1, 1)), rng.normal(size=(3, 3))
        a, b = [s.navigation(R, p, v, w) + s.attitude(Ra, wa) for s in made]
        assert all(same(x, y) for x, y in zip(a, b))
    assert made[0].rng.bit_generator.state == made[1].rng.bit_generator.state


@pytest.mark.parametrize("fused", [True, False])
@pytest.mark.parametrize("latency", [0.1, 0.0, 0.02])
@needs_products
def test_seen_step_is_navigation_and_attitude(latency, fused):
    """Sensors.navigation_attitude (sensor_kernels.seen_step, its products inside) against
    navigation then attitude on the Python path: the same six readings, kept solutions, error
    and generator state, over 2,000 ticks of random truths with NaN, inf and huge entries, with
    and without the measured acceleration, across the blocks' refills and a memory restore; an
    infinite rotation vector of the error raises in both, the draws and state left the same.
    ``fused``: the products as fused multiply-adds (where seen_fused_matches finds them BLAS's here)
    or BLAS calls."""
    from kernel_support import assert_same

    from rotation_support import random_rotations

    n = 4
    made = [Sensors(SensingParams(nav_latency=latency), n, 0.02, np.random.default_rng(11)) for _ in range(2)]
    fast, slow = made
    slow._k_nav = slow._k_rate = slow._k_seen = None
    assert fast._k_seen is not None
    from graspdebris.agent.sensor_kernels import seen_fused_matches

    if fused and not seen_fused_matches(n):
        pytest.skip("the fused multiply-adds are not this machine's BLAS bits")
    fast._seen_fused = fused
    rng = np.random.default_rng(12)
    raised = 0
    for t in range(2000):
        if t == 1200:
            saved = fast.memory(), slow.memory()
        if t == 1500:
            fast.restore_memory(saved[0])
            slow.restore_memory(saved[1])
        bad = 0.02 if t % 3 == 0 else 0.0
        R = random_rotations(rng, n + 1)
        if bad and t % 2:
            R[rng.integers(0, n + 1), rng.integers(0, 3), rng.integers(0, 3)] = rng.choice([np.nan, np.inf, 1e300])
        p, v, w = spiky(rng, 3, 5.0, bad), spiky(rng, 3, 0.01, bad), spiky(rng, 3, 0.01, bad)
        w[~(np.abs(w) < 1e100)] = np.nan  # (an infinite kept rate raises after the Python path keeps it, not before)
        if t % 97 == 5:
            for s in made:
                s._nav_err[0] = np.inf  # an infinite rotation vector of the error: math's domain error
        wa = spiky(rng, (n, 3), 0.01, bad)
        accel = None if t % 4 == 0 else spiky(rng, 3, 1e-3, bad)
        got = []
        for s in made:
            try:
                got.append(s.navigation_attitude(R[0], p, v, w, accel, R[1:], wa))
            except ValueError:
                got.append("raised")
        if got[0] == "raised" or got[1] == "raised":
            assert got[0] == got[1] == "raised", t
            raised += 1
            for s in made:
                s._nav_err[:] = 1e-4
        else:
            for a, b in zip(*got):
                assert_same(a, b, products=True)
        assert fast.rng.bit_generator.state == slow.rng.bit_generator.state, t
        assert same(fast._nav_err, slow._nav_err) and len(fast._nav) == len(slow._nav), t
        for (Rf, sol), (Rs, q, u, r) in zip(fast._nav, slow._nav):
            assert_same(Rf, Rs, products=True)
            assert same(sol, np.array((q, u, r))), t
    assert raised > 0


def test_sensed_presence_is_noise_einsum_and_presence():
    """sensor_kernels.sensed_presence against the Python path's operations (the noise, np.einsum
    "nd,nd->n" over the strided push axes R[:, :, 2], the ring's np.add.reduce test): the ring
    and the answer bit for bit on 25,000 random draws, NaN, inf, -0.0 and huge entries among
    them (10^5 checked when it was written)."""
    from rotation_support import random_rotations

    k = compiled(sk.sensed_presence)
    rng = np.random.default_rng(21)
    for t in range(25000):
        n, m = (4 if t % 3 else int(rng.integers(1, 7))), int(rng.integers(1, 7))
        force, z = spiky(rng, (n, 3), 0.5, 0.02), spiky(rng, (n, 3), 1.0, 0.01)
        sigma = float(rng.choice([0.1, 0.0, 1e-3, np.inf]))
        R = random_rotations(rng, n)
        if t % 5 == 0:
            R[:, rng.integers(0, 3), 2] = rng.choice([0.0, -0.0, np.nan, 1e300])
        axes, ring, row = R[:, :, 2], spiky(rng, (m, n), 0.3, 0.02), int(rng.integers(0, m))
        threshold = float(rng.choice([0.22, 1e-3, 0.0, -0.0]))
        got, out = ring.copy(), np.empty(n, bool)
        k(force, sigma, z, axes, got, row, threshold, out)
        ref = ring.copy()
        ref[row] = np.einsum("nd,nd->n", force + sigma * z, axes)
        assert same(got, ref) and np.array_equal(out, np.add.reduce(ref, axis=0) / m > threshold), t


@pytest.mark.parametrize("latency", [0.1, 0.0])
def test_observe_is_the_hold_loops_calls(latency):
    """SensorSensing.observe (sensor_kernels.sensed_tick after the kinematics) against
    Sensing.observe's calls one by one, compiled and on the Python path: the same readings (dv
    or None), kept state (dv error, presence ring and row, last acceleration) and generator
    state, over 1,300 ticks (the blocks' refills, a memory restore, a reset) of random truths
    with NaN, inf, signed zeros and huge entries, the dv asked for or not, phases starting."""
    from graspdebris.sim.sensing import Sensing

    n, dt = 4, 0.02
    params = SensingParams(nav_latency=latency)
    made = [SensorSensing(params, n, dt, 0.3, 5.0, np.random.default_rng(17), 0.1) for _ in range(3)]
    fast, calls, slow = made[0], made[1], python_path(made[2])
    assert fast._k_tick is not None
    rng = np.random.default_rng(13)
    for t in range(1300):
        if t == 600:
            saved = [s.memory() for s in made]
        if t == 900:
            for s, m in zip(made, saved):
                s.restore_memory(m)
        if t == 1100:
            for s in made:
                s.reset()
        bad = 0.03 if t % 3 == 0 else 0.0
        R = np.linalg.qr(rng.normal(size=(n + 1, 3, 3)))[0]
        truth = SimpleNamespace(debris_rotation=R[0], debris_position=rng.normal(size=3),
                                debris_velocity=rng.normal(0, 0.01, 3), debris_rate=rng.normal(0, 0.01, 3),
                                agent_rotation=R[1:], agent_rate=rng.normal(0, 0.01, (n, 3)),
                                agent_position=rng.normal(size=(n, 3)), agent_velocity=rng.normal(size=(n, 3)),
                                pad_body=None, pad_velocity=None)
        dv = None if t % 7 == 3 else np.zeros(3) if t % 50 == 0 else spiky(rng, 3, 0.01, bad)
        force = spiky(rng, (n, 3), 0.5, bad)
        lin, ang = spiky(rng, 3, 1e-3, bad), spiky(rng, 3, 1e-3, bad)
        got = []
        for s, f in ((fast, SensorSensing.observe), (calls, Sensing.observe), (slow, SensorSensing.observe)):
            seen, d, pads, a, w = f(s, truth, None if dv is None else dv.copy(), np.zeros(n, bool), force, lin, ang)
            got.append([seen.debris_rotation, seen.debris_position, seen.debris_velocity, seen.debris_rate,
                        seen.agent_rotation, seen.agent_rate, np.zeros(0) if d is None else d, pads, a, w,
                        np.asarray(s._dv_err, float), s._normals, np.array([s._normal_i]), s._accel])
        for other in got[1:]:
            for i, (a, b) in enumerate(zip(got[0], other)):
                assert same(a, b), (t, i)
    for s in made[1:]:
        assert fast.sensors.rng.bit_generator.state == s.sensors.rng.bit_generator.state
