"""The controller's compiled kernels (graspdebris/sim/control_kernels.py) against the Python paths
they replace, bit for bit, on random inputs with NaN and inf sprinkled in."""

from __future__ import annotations

import numpy as np
import pytest

from graspdebris.sim import control_kernels as ck
from graspdebris.sim.control import Gains, hold_force, vee_error
from graspdebris.sim.reaction_torques import agent_torques_with_reaction
from graspdebris.sim.limited import AUTHORITY_USE, PUSH_RESERVE, WrenchLimit

from rotation_support import random_rotations

kr = ck.control_kernels()
pytestmark = [pytest.mark.skipif(kr is None, reason="numba not available or GRASPDEBRIS_NO_JIT"),
              pytest.mark.filterwarnings("ignore::RuntimeWarning")]  # (NaN and inf inputs)
N = 2000  # random cases per kernel (each a few rows)


def same(a, b) -> bool:
    """Bit for bit, NaN equal to NaN wherever (its sign and payload are the hardware's choice of
    operand: numpy's vector loops and the kernels may pick another one; NaN is NaN on both paths)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape or not np.array_equal(np.isnan(a), np.isnan(b)):
        return False
    ok = ~np.isnan(a)
    return np.array_equal(a[ok].view(np.int64), b[ok].view(np.int64))


def floats(rng, shape, bad=0.02):
    """Values over many magnitudes and both signs, a few NaN, inf, -inf and signed zeros."""
    x = rng.standard_normal(shape) * np.exp(rng.uniform(-8, 8, shape))
    u = rng.random(shape)
    x[u < bad] = np.nan
    x[(u >= bad) & (u < 1.5 * bad)] = np.inf
    x[(u >= 1.5 * bad) & (u < 2 * bad)] = -np.inf
    x[(u >= 2 * bad) & (u < 2.5 * bad)] = 0.0
    x[(u >= 2.5 * bad) & (u < 3 * bad)] = -0.0
    return x


def test_hold_after_and_sum():
    """hold_after (residual filter, force sums, hold force's tangential error) and hold_sum against
    hold_command's Python lines and hold_force."""
    rng = np.random.default_rng(2)
    g = Gains(w_hold=float(rng.uniform(0.5, 2.0)))
    for i in range(N):
        n = int(rng.integers(1, 9))
        pad_b, vrel, hold_b, f_cmd, rider = (floats(rng, (n, 3), 0.05) for _ in range(5))
        f_w = floats(rng, (n, 3), 0.1)
        nrm = rng.standard_normal((n, 3))
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        if i % 10 == 0:  # signed zeros: the sums' +0.0 start
            pad_b, hold_b, f_w = np.copysign(0.0, pad_b), np.copysign(0.0, hold_b), np.copysign(0.0, f_w)
        R_d = random_rotations(rng, 1)[0]
        m_a, M, alpha = float(rng.uniform(1, 300)), float(rng.uniform(1, 1e4)), float(rng.random())
        r, acc, cw, fa_old, ext = (floats(rng, 3) for _ in range(5))
        observer = bool(i % 2)
        (a0, a1, a2), (c0, c1, c2) = acc.tolist(), cw.tolist()
        (f0, f1, f2), (r0, r1, r2) = fa_old.tolist(), r.tolist()
        r_ref = np.array((r0 + alpha * (a0 - c0 - f0 - r0), r1 + alpha * (a1 - c1 - f1 - r1),
                          r2 + alpha * (a2 - c2 - f2 - r2)))
        fsum = np.add.reduce(f_w, axis=0)
        fa_ref = fsum / M
        st_ref = (fsum + ext) / M if observer else fa_ref + r_ref
        fa, st, tan = kr.hold_after(r, acc, cw, fa_old, alpha, f_w, M, ext, observer, pad_b, hold_b, nrm)
        assert same(r, r_ref) and same(fa, fa_ref) and same(st, st_ref)
        e_b = hold_b - pad_b  # (hold_force's tangential error, before its product with R_d.T)
        assert same(tan, e_b - np.add.reduce(e_b * nrm, axis=1)[:, None] * nrm)
        Fh = hold_force(pad_b, vrel, hold_b, nrm, R_d, m_a, g)
        e_t = tan @ R_d.T
        got = kr.hold_sum(f_cmd, m_a, st, f_cmd, False, e_t, vrel, m_a * g.kp_hold, m_a * g.kd_hold)
        assert same(got, f_cmd + m_a * st + Fh)
        got = kr.hold_sum(f_cmd, m_a, st, rider, True, e_t, vrel, m_a * g.kp_hold, m_a * g.kd_hold)
        assert same(got, f_cmd + m_a * (st[None] + rider) + Fh)


@pytest.mark.parametrize("with_reserve", [False, True])
def test_wrench_limited(with_reserve):
    rng = np.random.default_rng(3 + with_reserve)
    for i in range(N):
        auth = np.abs(rng.standard_normal(12)) * np.exp(rng.uniform(-3, 3, 12))
        auth[rng.random(12) < 0.1] = 0.0  # a side without authority
        reserve = auth * rng.uniform(0.3, 1.0, 12) if with_reserve else None
        lim = WrenchLimit(auth, reserve)
        res = lim.full if lim.reserve is None else lim.reserve
        sides = (np.array([*lim.full, *res], float), lim.reserve is not None)
        scale = np.exp(rng.uniform(-4, 3))  # inside and beyond the authority
        F_b, Ma_b = floats(rng, 3, 0.005) * scale, floats(rng, 3, 0.005) * scale
        a_b, tau_b, M = floats(rng, 3, 0.005), floats(rng, 3, 0.005) * scale, float(rng.uniform(100, 1e4))
        dF, tq, push = lim(F_b - Ma_b, tau_b)
        F, T = kr.wrench_limited(F_b, Ma_b, a_b, M, tau_b, *sides, AUTHORITY_USE, PUSH_RESERVE)
        assert same(F, push * M * a_b + dF) and same(T, tq)


def test_torques_with_reaction():
    rng = np.random.default_rng(6)
    g = Gains(w_att=float(rng.uniform(1, 4)))
    for i in range(N):
        n = int(rng.integers(1, 7))
        R_a, Q = random_rotations(rng, n), random_rotations(rng, n)
        R_d = random_rotations(rng, 1)[0]
        w_a, thrust, w_d = floats(rng, (n, 3)), floats(rng, (n, 3)), floats(rng, 3)
        kind = i % 3
        less = floats(rng, (n, 3)) if kind == 0 else floats(rng, 3) if kind == 1 else float(floats(rng, 1)[0])
        touched = rng.random(n) < 0.6
        inertia, lever = float(rng.uniform(0.1, 10)), float(rng.uniform(0.1, 1))
        e = vee_error(R_d @ Q, R_a)  # (in numpy on both paths)
        la = np.asarray(less, float)
        la = la if la.ndim == 2 else np.full((1, 3), float(la)) if la.ndim == 0 else la.reshape(1, 3)
        for mask in (None, touched):
            ref = agent_torques_with_reaction(R_a, w_a, R_d, w_d, Q, inertia, g, lever, thrust, less, mask)
            got = kr.torques_with_reaction(e, w_a, w_d, R_a, thrust, la, inertia * g.kp_att, inertia * g.kd_att, lever,
                                           touched, mask is None)
            assert same(got, ref)


def test_thruster_books():
    from graspdebris.sim.servicer import Thrusters

    rng = np.random.default_rng(7)
    for i in range(N):
        n = int(rng.integers(1, 7))
        traces = rng.uniform(-1.2, 3.2, n)
        traces[rng.random(n) < 0.1] = np.nan
        cos_min = rng.uniform(-1, 1, n)
        cos_min[rng.random(n) < 0.1] = np.nan
        over = np.where(rng.random(n) < 0.5, np.nan, rng.uniform(0, 10, n))
        used = rng.uniform(0, 2, n)
        used[rng.random(n) < 0.1] = np.nan
        lim, t, reserve_used = float(rng.uniform(0.5, 1)), float(rng.uniform(0, 100)), float(rng.uniform(0, 2))
        th = object.__new__(Thrusters)
        th._cos_min, th._cos_limit, th.attitude_over_at = cos_min.copy(), lim, over.copy()
        th._track_attitude([(c - 1.0) * 0.5 for c in traces.tolist()], t)
        ref_low = max(used.tolist()) >= reserve_used
        flow, ftt = floats(rng, n), float(rng.uniform(100, 3000))
        cm, ov = cos_min.copy(), over.copy()
        low, eq = kr.thruster_books(traces, cm, lim, ov, t, used, reserve_used, flow, ftt)
        assert low == ref_low and same(cm, th._cos_min) and same(ov, th.attitude_over_at) and same(eq, flow * ftt)


class _Allocator:
    """A stand-in allocator with an authority: forces linear in the wrench (the wiring's test)."""

    def __init__(self, rng, n):
        self.auth = np.abs(rng.standard_normal(12)) * 5.0
        self.K = rng.standard_normal((3 * n, 9))
        self.G = rng.standard_normal((6, 3 * n))

    def authority(self, push, agent_push, f_min, side=0):
        return self.auth if side == 0 else self.auth * 0.9

    def __call__(self, force, torque, f_min, a_b):
        return (self.K @ np.concatenate((force, torque, a_b))).reshape(-1, 3), True


@pytest.mark.parametrize("case", range(4))
def test_hold_command_and_torques_wired(case):
    """FormationController.hold_command and attitude_torques, compiled against _kernels = None,
    over ticks that carry state (the residual filter, force_accel, the limited gains)."""
    from types import SimpleNamespace

    from graspdebris.sim.controller import AgentParams, FormationController, GraspPoints

    rng = np.random.default_rng(10 + case)
    n = 4
    observer, riders, pos_ref = case == 1, case == 2, (rng.standard_normal(3) if case == 3 else None)
    grasp = GraspPoints.planned(rng.standard_normal((n, 3)), rng.standard_normal((n, 3)))
    grasp.normal_b /= np.linalg.norm(grasp.normal_b, axis=1, keepdims=True)
    grasp.hold_b, grasp.touched = rng.standard_normal((n, 3)), np.ones(n, bool)
    agents = AgentParams(120.0, 3.0, 5.0, 0.1, 0.4, random_rotations(rng, n))
    ctl = [FormationController(grasp, agents, Gains(), 9700.0, np.diag([4e4, 5e4, 6e4]), 0.02) for _ in range(2)]
    alloc = _Allocator(rng, n)
    for c in ctl:
        c.allocator = alloc
    ctl[1]._kernels = None
    R_ref = random_rotations(rng, 1)[0]
    for tick in range(30):
        kin = SimpleNamespace(debris_rotation=random_rotations(rng, 1)[0], debris_position=rng.standard_normal(3),
                              debris_velocity=rng.standard_normal(3) * 0.01, debris_rate=rng.standard_normal(3) * 0.01,
                              pad_body=rng.standard_normal((n, 3)), pad_velocity=rng.standard_normal((n, 3)) * 0.01,
                              agent_position=rng.standard_normal((n, 3)), agent_rotation=random_rotations(rng, n),
                              agent_rate=rng.standard_normal((n, 3)) * 0.01)
        a_w, acc, cw, aa = (rng.standard_normal(3) * 1e-3 for _ in range(4))
        present = rng.random(n) < 0.8 if tick % 3 == 0 else np.ones(n, bool)
        out = [c.hold_command(kin, a_w, 1.0, R_ref, pos_ref, observer, present, cw, acc, aa, None, riders) for c in ctl]
        assert same(out[0][0], out[1][0]) and out[0][1] == out[1][1]
        for k in FormationController._STATE:
            assert same(getattr(ctl[0], k), getattr(ctl[1], k)), k
        tq = [c.attitude_torques(kin, out[0][0], True, tick % 2 == 0) for c in ctl]
        assert same(tq[0], tq[1])


def test_saturate_norm():
    """control_kernels.compiled_saturate_norm (the kernel's norms and test) against control.saturate_norm."""
    from graspdebris.sim import control

    rng = np.random.default_rng(8)
    for i in range(N):
        n = int(rng.integers(1, 9))
        T = floats(rng, (n, 3), 0.02)
        if i % 10 == 0:
            T = np.copysign(0.0, T)
        tmax = float(np.exp(rng.uniform(-8, 8)))
        ref, got = control.saturate_norm(T, tmax), ck.compiled_saturate_norm(T, tmax)
        assert all(same(a, b) for a, b in zip(ref, got))
        norm, clipped, some = kr.thrust_norms(T, tmax * (1 + 1e-9))
        assert same(norm, ref[2] if not some else np.sqrt(np.add.reduce(T * T, axis=1)))
        assert np.array_equal(clipped, ref[1]) and some == any(ref[1].tolist())


def test_hold_pushes():
    from graspdebris.sim.limited import PUSH_RESERVE

    rng = np.random.default_rng(9)
    for i in range(N):
        a_b = floats(rng, 3, 0.1) if i % 5 else np.copysign(0.0, floats(rng, 3))
        M, m_a = float(rng.uniform(1, 1e4)), float(rng.uniform(1, 300))
        Ma, ma, rs, some = kr.hold_pushes(a_b, M, m_a, PUSH_RESERVE)
        assert same(Ma, M * a_b) and same(ma, m_a * a_b) and same(rs, PUSH_RESERVE * M * a_b)
        assert some == bool(np.logical_or.reduce(a_b))
