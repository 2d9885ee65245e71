"""The compiled truth read and stepper passes (sim/kinematics_kernels.py) give the Python path's bits."""

import types

import numpy as np
import pytest

from graspdebris.jit import compiled
from graspdebris.sim import kinematics_kernels as kk
from graspdebris.sim.kinematics import cw_coefficients, read_kinematics, read_kinematics_compiled
from graspdebris.sim.stepping import _BADQACC, Stepper

from rotation_support import random_rotations

NM = 0.00113
CW_P = np.array([[3 * NM * NM, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, -NM * NM]])
CW_V = np.array([[0.0, -2 * NM, 0.0], [2 * NM, 0.0, 0.0], [0.0, 0.0, 0.0]])
FIELDS = ("debris_rotation", "debris_position", "debris_velocity", "debris_rate", "agent_position", "agent_rotation",
          "agent_velocity", "agent_rate", "pad_world", "pad_body", "pad_velocity", "positions", "velocities", "cw")


def _need(k):
    f = compiled(k)
    if f is None:
        pytest.skip("numba missing or GRASPDEBRIS_NO_JIT")
    return f


def same_bits(a, b) -> bool:
    """Bit for bit, apart from NaN payloads (NaN where the other has NaN)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        return False
    na, nb = np.isnan(a), np.isnan(b)
    return bool(np.array_equal(na, nb) and np.array_equal(a[~na].view(np.int64), b[~nb].view(np.int64)))


def _spoil(rng, *arrays):
    """Put a NaN, an inf, a -inf, a -0.0 or a huge value into some entries."""
    for a in arrays:
        flat = a.reshape(-1)
        for i in rng.choice(flat.size, rng.integers(1, 4), replace=False):
            flat[i] = rng.choice([np.nan, np.inf, -np.inf, -0.0, 0.0, 1e300, -1e-310])


def _state(rng, k):
    n = int(rng.integers(0, 7)) if k % 10 == 0 else 4
    pos = rng.normal(0.0, 10.0 ** rng.uniform(-4, 2), (n + 1, 3))
    rot = random_rotations(rng, n + 1)
    vel = rng.normal(0.0, 10.0 ** rng.uniform(-5, 0), (n + 1, 6))
    if k % 5 == 0:
        pos[0], vel[0] = 0.0, 0.0  # the debris at the Hill origin, at rest (after a recentre)
    if k % 7 == 0:
        vel[0, :3] = -0.0
    if k % 4 == 1:
        _spoil(rng, pos, rot, vel)
    return pos, rot, vel


def test_truth_read_is_the_python_reads_bits():
    k = _need(kk.truth_block)
    rng = np.random.default_rng(11)
    coeff = cw_coefficients(CW_P, CW_V)
    for i in range(3000):
        pos, rot, vel = _state(rng, i)
        offset = float(rng.uniform(0.05, 1.0)) if i % 9 else 0.0
        with_cw = i % 3 != 0
        params = np.array((offset, *coeff))
        with np.errstate(all="ignore"):
            ref = read_kinematics(pos, rot, vel, offset, coeff if with_cw else None)
            got = read_kinematics_compiled(k, pos, rot, vel, params, with_cw)
        for name in FIELDS:
            a, b = getattr(ref, name), getattr(got, name)
            if a is None:
                assert b is None, name
            else:
                assert same_bits(a, b), (i, name)
                assert b.flags.c_contiguous == a.flags.c_contiguous, name


def test_truth_block_on_many_rows():
    """The float loop alone, 10^5 agent rows (NaN, inf and -0.0 among them): the block's bits."""
    k = _need(kk.truth_block)
    rng = np.random.default_rng(12)
    coeff = cw_coefficients(CW_P, CW_V)
    for i in range(25):
        pos, rot, vel = _state(rng, 1)
        n = 4000
        pos = rng.normal(0.0, 10.0 ** rng.uniform(-4, 2), (n + 1, 3))
        rot, vel = random_rotations(rng, n + 1), rng.normal(0.0, 10.0 ** rng.uniform(-5, 0), (n + 1, 6))
        for _ in range(40):
            _spoil(rng, pos, rot, vel)
        params = np.array((0.3, *coeff))
        with np.errstate(all="ignore"):
            ref = read_kinematics(pos, rot, vel, 0.3, coeff)
            got = read_kinematics_compiled(k, pos, rot, vel, params)
        for name in ("pad_world", "pad_body", "pad_velocity", "cw"):
            assert same_bits(getattr(ref, name), getattr(got, name)), (i, name)


def test_cw_one_is_cw_debris_python_bits():
    k = _need(kk.cw_one)
    rng = np.random.default_rng(13)
    from graspdebris.sim.kinematics import cw_rows

    coeff = cw_coefficients(CW_P, CW_V)
    params = np.array((0.3, *coeff))
    for i in range(20000):
        p, v = rng.normal(0.0, 10.0 ** rng.uniform(-4, 2), 3), rng.normal(0.0, 10.0 ** rng.uniform(-5, 0), 3)
        if i % 4 == 1:
            _spoil(rng, p, v)
        ref = np.fromiter(cw_rows((p.tolist(),), (v.tolist(),), coeff), float, 3)
        out = np.empty(3)
        k(p, v, params, out)
        assert same_bits(ref, out), i


def _fake_stepper(rng, n, pads):
    """A Stepper's attributes that advance's float helpers read, over arrays shaped as MuJoCo's."""
    nb = n + 2
    qvel = rng.normal(0.0, 1e-2, 6 * (n + 1) + 3)  # debris dofs at 3, the agents' after
    xfrc = rng.normal(0.0, 5.0, (nb, 6))
    s = types.SimpleNamespace()
    s._qvel, s._xfrc = qvel, xfrc
    s._qv_debris = qvel[3:6]
    s._xf_debris = xfrc[0, :3]
    s._agent_v = qvel[9 : 9 + 6 * n].reshape(n, 6)[:, :3]
    s._agent_lin = (9 + 6 * np.arange(n)[:, None] + np.arange(3)).ravel()
    s._agent_bodies_sel = slice(1, 1 + n)
    s._agent_mass = rng.uniform(50.0, 300.0, n).tolist()
    s._debris_mass_per_dt = float(rng.uniform(1e3, 1e7))
    s.tick_dt = float(rng.choice([0.02, 0.01, 0.025]))
    s.impulse = rng.normal(0.0, 10.0, 3)
    s.pad_force = np.zeros((n, 3))
    s.measure_pads = pads
    s._agent_velocities = lambda: Stepper._agent_velocities(s)
    return s


def test_step_passes_are_advances_python_bits():
    save, settle = _need(kk.step_save), _need(kk.step_settle)
    tick_save, tick_settle = _need(kk.tick_save), _need(kk.tick_settle)
    rng = np.random.default_rng(14)
    for i in range(5000):
        n, pads = int(rng.integers(1, 7)), bool(i % 3)
        s = _fake_stepper(rng, n, pads)
        c = _fake_stepper(rng, n, pads)  # the compiled path's copy of the same state
        for name in ("_qvel", "_xfrc", "impulse"):
            getattr(c, name)[...] = getattr(s, name)
        c._agent_mass, c._debris_mass_per_dt, c.tick_dt = s._agent_mass, s._debris_mass_per_dt, s.tick_dt
        K = int(rng.integers(1, 20))
        impulse0, qvel = s.impulse.copy(), s._qvel.copy()
        # the Python path (Stepper.advance's helpers, on the namespace)
        v0 = s._qv_debris.tolist()
        va0 = Stepper._agent_velocities(s) if pads else None
        v0c, va0c = np.zeros(3), np.zeros((n, 3))
        save(c._qv_debris, v0c, c._agent_v, va0c, pads)
        step = rng.normal(0.0, 10.0 ** rng.uniform(-6, -1), s._qvel.shape)  # "the physics"
        if i % 4 == 1:
            _spoil(rng, step, s._xfrc)
            c._xfrc[...] = s._xfrc
        s._qvel += step
        c._qvel += step
        with np.errstate(all="ignore"):
            Stepper._add_impulse(s, v0, K)
            if pads:
                Stepper._measure_pad_force(s, va0)
            settle(c.impulse, c._qv_debris, c._xf_debris, v0c, c._debris_mass_per_dt, K, pads, c.pad_force,
                   c._xfrc[c._agent_bodies_sel], c._agent_v, va0c, np.array(c._agent_mass), c.tick_dt)
        assert same_bits(s.impulse, c.impulse), i
        assert same_bits(s.pad_force, c.pad_force), i
        # the rows' kernels (Stepper.advance where the rows are views), on a third copy
        xfrc, imp, pad_force, scratch = c._xfrc.copy(), impulse0, np.zeros((n, 3)), np.zeros(3 * n + 3)
        rows = qvel[3 : 3 + 6 * (n + 1)].reshape(n + 1, 6)
        tick_save(rows, scratch, pads)
        qvel += step
        with np.errstate(all="ignore"):
            tick_settle(imp, rows, xfrc[: n + 1], scratch, np.array([c._debris_mass_per_dt, K, c.tick_dt, *c._agent_mass]),
                        pads, pad_force)
        assert same_bits(s.impulse, imp), i
        assert same_bits(s.pad_force, pad_force), i


def test_state_bounded_is_instabilitys_usual_case():
    k = _need(kk.state_bounded)
    rng = np.random.default_rng(15)
    warnings = np.zeros(8, np.int32)
    for i in range(20000):
        qpos, qvel = rng.normal(0.0, 10.0 ** rng.uniform(-3, 3), 31), rng.normal(0.0, 1.0, 30)
        if i % 2:
            _spoil(rng, qpos, qvel)
        if i % 5 == 0:
            qpos[rng.integers(31)] = rng.choice([1.5e308, -1.7e308, 9e307])  # finite, the sum may not be
        warnings[_BADQACC] = int(i % 11 == 0)
        with np.errstate(all="ignore"):
            usual = np.isfinite(np.add.reduce(qpos) + np.add.reduce(qvel)) and warnings[_BADQACC] == 0
        got = k(qpos, qvel, warnings, _BADQACC)
        assert not got or usual, i  # True only where the Python test is true
        if np.all(np.abs(np.concatenate([qpos, qvel])) < 1e300):
            assert got == (warnings[_BADQACC] == 0), i


def _apply_state(rng, n, disturbed):
    """A Stepper's attributes that apply reads (the bodies' rows of xfrc_applied as a view)."""
    s = types.SimpleNamespace()
    s._xfrc = rng.normal(0.0, 1.0, (n + 3, 6))
    s._bodies_sel = slice(1, n + 2)
    s._xfrc_rows = s._xfrc[s._bodies_sel]
    s._force_buf = rng.normal(0.0, 1.0, (n + 1, 6))  # last tick's
    buf = s._force_buf
    s._buf_cw, s._buf_thrust, s._buf_torque = buf[:, :3], buf[1:, :3], buf[1:, 3:]
    s._body_mass_col = rng.uniform(10.0, 1e4, (n + 1, 1))
    s._disturbance = rng.normal(0.0, 3.0, 6) if disturbed else np.zeros(6)
    s._disturbance_on = disturbed
    s._k_apply = None
    s.cw_accelerations = lambda kin: kin.cw
    return s


def test_forces_write_is_applys_python_bits():
    k = _need(kk.forces_write)
    rng = np.random.default_rng(16)
    for i in range(5000):
        n, disturbed = int(rng.integers(1, 7)), bool(i % 2)
        s = _apply_state(rng, n, disturbed)
        c = _apply_state(rng, n, disturbed)
        c._xfrc[...], c._force_buf[...], c._body_mass_col, c._disturbance = (s._xfrc, s._force_buf, s._body_mass_col,
                                                                             s._disturbance)
        kin = types.SimpleNamespace(cw=rng.normal(0.0, 1e-5, (n + 1, 3)))
        thrust, torques = rng.normal(0.0, 2.0, (n, 3)), rng.normal(0.0, 0.1, (n, 3))
        if i % 3 == 1:
            _spoil(rng, kin.cw, thrust, torques)
        if i % 5 == 2:  # non-contiguous rows, as a caller's slices may give
            thrust, torques = np.repeat(thrust, 2, axis=0)[::2], np.asfortranarray(torques)
        with np.errstate(all="ignore"):
            Stepper.apply(s, kin, thrust, torques)
            k(kin.cw, c._body_mass_col, c._force_buf, c._disturbance, c._disturbance_on, thrust, torques, c._xfrc_rows)
        assert same_bits(s._force_buf, c._force_buf), i
        assert same_bits(s._xfrc, c._xfrc), i


def test_fused_truth_read_is_the_python_reads_bits():
    """kinematics_kernels.truth_read through kinematics.read_truth (Stepper.kinematics' one
    kernel, its products inside) against read_kinematics on copies of the same rows: every
    field bit for bit (NaN, inf, -0.0 and huge entries among them), the same layouts."""
    from kernel_support import assert_same

    from graspdebris.sim.kinematics import read_truth, truth_cuts

    k = kk.fused_truth_read()
    if k is None:
        pytest.skip("numba missing or GRASPDEBRIS_NO_JIT")
    rng = np.random.default_rng(29)
    coeff = cw_coefficients(CW_P, CW_V)
    for i in range(4000):
        pos, rot, vel = _state(rng, i)
        N = len(pos)
        offset = float(rng.uniform(0.05, 1.0)) if i % 9 else 0.0
        params = np.array((offset, *coeff))
        with np.errstate(all="ignore"):
            ref = read_kinematics(pos.copy(), rot.copy(), vel.copy(), offset, coeff)
            got = read_truth(k, (pos, rot.reshape(N, 9), vel), params, (kk.truth_rows(N), 3), truth_cuts(N))
            fused = kk.truth_fused_matches(N)
            if fused:  # (the fused multiply-adds where they are the BLAS calls' bits here: Stepper.kinematics')
                also = read_truth(k, (pos, rot.reshape(N, 9), vel), params, (kk.truth_rows(N), 3), truth_cuts(N), True)
        for name in FIELDS:
            a, b = getattr(ref, name), getattr(got, name)
            assert_same(b, a, products=True)
            assert b.shape == a.shape and b.flags.c_contiguous == a.flags.c_contiguous, (i, name)
            if fused:
                assert_same(getattr(also, name), a, products=True)
        assert np.shares_memory(got.debris_position, got.positions)  # (views, as read_kinematics')
