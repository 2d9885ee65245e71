"""The compiled hold tick (graspdebris/sim/hold_kernels.py) against the controller's other paths
(its separate kernels, and pure Python) on a real allocator, and against its own Python function
on random inputs with NaN and inf, bit for bit."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from graspdebris.agent.allocation import FormationAllocator
from graspdebris.agent.capability import stack_burn
from graspdebris.agent.model import AgentModel
from graspdebris.jit import compiled
from graspdebris.sim import control, hold_kernels
from graspdebris.sim.hold_tick import hold_fused_matches, hold_products
from graspdebris.sim.control import Gains
from graspdebris.sim.controller import AgentParams, FormationController, GraspPoints

from kernel_support import assert_same, needs_products
from rotation_support import random_rotations

pytestmark = [needs_products, pytest.mark.skipif(compiled(hold_kernels.hold_tick) is None, reason="numba missing or GRASPDEBRIS_NO_JIT"),
              pytest.mark.filterwarnings("ignore::RuntimeWarning")]  # (NaN and inf inputs)

AGENT = AgentModel(wheel_torque=0.1, wheel_momentum=1.0)
P = np.array([[0.2, -1.0, 0.1], [1.0, 0.1, 0.0], [-1.0, -0.1, 0.2], [0.1, 0.0, 1.0]])
N = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
M = 2000.0
E = np.array([0.0, 1.0, 0.0])


def test_vee_map_is_controls():
    assert np.array_equal(hold_kernels.VEE9_T.view(np.int64), control._VEE9_T.view(np.int64))
    assert hold_kernels.VEE9_T.flags.c_contiguous


def _controllers(rng, k: int):
    """k controllers on the same grasp, each with its own (identical) allocator after one LP."""
    sb = stack_burn(P, N, 0.5, 8, M, AGENT, 0.7, 0.5, burn_fraction=0.8)
    out = []
    for _ in range(k):
        grasp = GraspPoints.planned(P, N)
        grasp.hold_b, grasp.touched = P.copy(), np.ones(4, bool)
        agents = AgentParams(AGENT.mass, 3.0, 5.0, 0.1, 0.4, random_rotations(np.random.default_rng(1), 4))
        c = FormationController(grasp, agents, Gains(), M, np.diag([400.0, 500.0, 600.0]), 0.02)
        c.allocator = FormationAllocator(P, N, 0.5, 8, 0.7, AGENT, M * sb.acceleration)
        out.append(c)
    return out, sb.acceleration


@pytest.mark.parametrize("case", range(3))
def test_hold_command_fused_bit_for_bit(case):
    """hold_command with the fused tick against the separate kernels and the pure Python path,
    ticks that carry state (the residual filter, the allocator's last LP, the authority),
    the fused tick's three answers all taken."""
    rng = np.random.default_rng(30 + case)
    ctl, acc = _controllers(rng, 3)
    ctl[1]._fused = None
    ctl[2]._fused = ctl[2]._kernels = None
    for al in (ctl[2].allocator,):
        al._k_z = al._k_cones = al._k_fits = None
    seen = []
    fz = ctl[0]._fused

    class Spy:
        max_thrust = fz.max_thrust

        def __call__(self, *a):
            got = fz(*a)
            seen.append(got[0])
            return got

    ctl[0]._fused = Spy()
    R0 = random_rotations(rng, 1)[0]
    pos_ref = rng.standard_normal(3) * 0.01 if case == 2 else None
    for tick in range(160):
        R_d = R0 @ (np.eye(3) + control.skew(rng.standard_normal(3) * 1e-5))
        scale = 10.0 ** rng.uniform(-4, -1.5) if tick % 20 else 0.3
        a_w = (0.5 + (0.2 if tick % 40 == 39 else 0.0)) * acc * (E @ R_d.T) + scale * acc * rng.standard_normal(3)
        if case == 1 and tick % 25 == 7:
            a_w = np.zeros(3)
        f_min = 0.5 if tick % 50 != 49 else 0.6
        kin = SimpleNamespace(debris_rotation=R_d, debris_position=rng.standard_normal(3) * 0.01,
                              debris_velocity=rng.standard_normal(3) * 0.001, debris_rate=rng.standard_normal(3) * 1e-5,
                              pad_body=P + rng.standard_normal((4, 3)) * 1e-3, pad_velocity=rng.standard_normal((4, 3)) * 1e-3)
        present = None if tick % 7 == 3 else np.ones(4, bool) if tick % 11 else np.array([True, False, True, True])
        acc_w, cw = rng.standard_normal(3) * 1e-4, rng.standard_normal(3) * 1e-5
        out = []
        for c in ctl:
            out.append(c.hold_command(kin, a_w, f_min, R0, pos_ref, False, present, cw, acc_w, np.zeros(3)))
        for o in out[1:]:
            assert_same(out[0][0], o[0], products=True)
            assert out[0][1] == o[1]
        for k in FormationController._STATE:
            for c in ctl[1:]:
                assert_same(np.asarray(getattr(ctl[0], k), float), np.asarray(getattr(c, k), float), products=True)
    assert {0, 1, 2} <= set(seen) and seen.count(0) > 15, (case, [seen.count(j) for j in range(3)])


def _spoil(rng, x, p=0.05):
    """x (a copy) with random entries NaN, inf, -inf, 0 or scaled by 10^[-8, 8]."""
    x = np.array(x, float)
    flat = x.reshape(-1)
    for j in range(flat.size):
        u = rng.random()
        if u < p:
            flat[j] = rng.choice([np.nan, np.inf, -np.inf, 0.0, -0.0])
        elif u < 2 * p:
            flat[j] *= 10.0 ** rng.uniform(-8, 8)
    return x


def test_hold_tick_against_its_python_function():
    """hold_tick compiled against hold_tick.py_func: each answer (0, 1, 2) and what it writes, on the
    packed constants of a real controller and random tick inputs around its state, NaN and inf in."""
    rng = np.random.default_rng(41)
    (c,), acc = _controllers(rng, 1)
    R0 = random_rotations(rng, 1)[0]
    kin = SimpleNamespace(debris_rotation=R0, debris_position=np.zeros(3), debris_velocity=np.zeros(3),
                          debris_rate=np.zeros(3), pad_body=P.copy(), pad_velocity=np.zeros((4, 3)))
    for _ in range(2):  # the authority, then the fused tick's packs
        c.hold_command(kin, 0.5 * acc * (E @ R0.T), 0.5, R0, None, False, None, np.zeros(3), np.zeros(3), np.zeros(3))
    fz = c._fused
    B0 = fz._B
    oc, oL = hold_kernels.layout(4, int(B0[0]))[0], hold_kernels.layout(4, int(B0[0]))[8]
    k, py = compiled(hold_kernels.hold_tick), hold_kernels.hold_tick.py_func
    answers = {0: 0, 1: 0, 2: 0}
    for t in range(1500):
        bad = 0.0 if t % 3 else 0.05
        R_d = _spoil(rng, R0 @ (np.eye(3) + control.skew(rng.standard_normal(3) * 1e-5)), bad)
        a_w = _spoil(rng, 0.5 * acc * (E @ R0.T) + 1e-3 * acc * rng.standard_normal(3), bad)
        f_min = 0.5 if t % 17 else rng.choice([0.6, np.nan])
        has_pos = t % 4 == 1
        ins = [R_d, _spoil(rng, rng.standard_normal(3) * 1e-5, bad), _spoil(rng, rng.standard_normal(3) * 0.01, bad),
               _spoil(rng, rng.standard_normal(3) * 1e-3, bad), a_w, R0, rng.standard_normal(3) * 0.01, has_pos, f_min,
               _spoil(rng, rng.standard_normal(3) * 1e-4, bad), _spoil(rng, rng.standard_normal(3) * 1e-5, bad),
               _spoil(rng, P + rng.standard_normal((4, 3)) * 1e-3, bad), _spoil(rng, rng.standard_normal((4, 3)) * 1e-3, bad),
               _spoil(rng, P, bad), N.copy(), rng.random(4) < (0.9 if t % 5 == 0 else 2.0)]
        r, fa = _spoil(rng, rng.standard_normal(3) * 1e-4, bad), _spoil(rng, rng.standard_normal(3) * 1e-4, bad)
        B = B0.copy()  # (its c and last-LP segments spoilt)
        B[oc:oc + 88], B[oL:oL + 22] = _spoil(rng, B0[oc:oc + 88], bad / 10), _spoil(rng, B0[oL:oL + 22], bad / 10)
        outs = []
        for f, own in ((k, float(hold_products(4))), (py, 0.0)):  # (written-out products: compiled only)
            B[2] = own
            r_i, o = r.copy(), [np.zeros((11, 3)), np.zeros(4), np.zeros(4, bool)]
            st = f(*ins, r_i, fa, B, *o)
            outs.append((st, r_i, *o))
        assert outs[0][0] == outs[1][0]
        answers[int(outs[0][0]) % 3] += 1  # (3: 0 with a thrust past the limit)
        for a, b in zip(outs[0][1:], outs[1][1:]):
            assert_same(a, b, products=True)
    assert min(answers.values()) > 50, answers


def test_unusual_inputs_take_the_usual_path():
    """A list for the acceleration, an F-ordered attitude reference: the fused tick answers 1 (the
    usual path, nothing written), the same thrust and state as without it."""
    rng = np.random.default_rng(5)
    ctl, acc = _controllers(rng, 2)
    ctl[1]._fused = None
    R0 = random_rotations(rng, 1)[0]
    kin = SimpleNamespace(debris_rotation=R0, debris_position=np.zeros(3), debris_velocity=np.zeros(3),
                          debris_rate=np.zeros(3), pad_body=P.copy(), pad_velocity=np.zeros((4, 3)))
    a_w = 0.5 * acc * (E @ R0.T)
    for t, (a, R_ref, cw) in enumerate([(a_w, R0, np.zeros(3)), (a_w, R0, np.zeros(3)), (list(a_w), R0, np.zeros(3)),
                                        (a_w, np.asfortranarray(R0), np.zeros(3)), (a_w, R0, np.zeros(3))]):
        out = [c.hold_command(kin, a, 0.5, R_ref, None, False, None, cw, np.zeros(3), np.zeros(3)) for c in ctl]
        assert_same(out[0][0], out[1][0], products=True)
        for k in FormationController._STATE:
            assert_same(np.asarray(getattr(ctl[0], k), float), np.asarray(getattr(ctl[1], k), float), products=True)


def test_products_do_not_depend_on_where_an_operand_starts():
    """numpy's (and so BLAS's) products on views into a buffer at each of 8 offsets, as B's
    segments are, against the same products on fresh arrays: the shapes hold_tick takes from B."""
    rng = np.random.default_rng(9)
    for sa, sb, vec_first in (((12, 9), (9,), False), ((24, 12), (12,), False), ((24, 3), (3,), False),
                              ((4, 12), (12,), False), ((3, 3), (3,), False), ((9, 3), (9,), True),
                              ((145, 9), (9,), True)):
        for off in range(8):
            for _ in range(100):
                A, x = rng.normal(size=sa), rng.normal(size=sb)
                buf = np.empty(A.size + 16)
                st = (-buf.ctypes.data // 8) % 8 + off
                V = buf[st:st + A.size].reshape(sa)
                V[...] = A
                if sa == (145, 9):  # vz: F-ordered (9, 145), its transpose's rows stored
                    A, V = A.T, V.T
                got, want = (x @ V, x @ A) if vec_first else (V @ x, A @ x)
                assert np.array_equal(got.view(np.int64), want.view(np.int64)), (sa, off)


def test_written_out_products_are_blas_here():
    """The check behind B[2] finds the written-out 3 x 3 products BLAS's bits for 2, 4 and 6 agents and
    the matrix-vector ones for 4 (where it did not, the tick would call BLAS: the same bits, slower)."""
    assert all(hold_fused_matches(n) for n in (2, 4, 6))
    assert hold_products(4) == 3


def test_saturate_norm_takes_the_ticks_norms_for_that_thrust_only():
    """After a fused tick (no thrust past the limit), compiled_saturate_norm answers the tick's norms
    for that very thrust, bit for bit control.saturate_norm's; for any other array (or another
    limit) its own, and the tick's answer is taken once."""
    from graspdebris.sim import control_kernels as ck

    rng = np.random.default_rng(12)
    (c,), acc = _controllers(rng, 1)
    R0 = random_rotations(rng, 1)[0]
    kin = SimpleNamespace(debris_rotation=R0, debris_position=np.zeros(3), debris_velocity=np.zeros(3),
                          debris_rate=np.zeros(3), pad_body=P.copy(), pad_velocity=np.zeros((4, 3)))
    taken = 0
    for t in range(40):
        a_w = 0.5 * acc * (E @ R0.T) + 1e-3 * acc * rng.standard_normal(3)
        thrust, _ = c.hold_command(kin, a_w, 0.5, R0, None, False, None, np.zeros(3), np.zeros(3), np.zeros(3))
        tmax = c.agents.max_thrust if t % 5 else 0.5 * c.agents.max_thrust
        given = ck.given_norms[0]
        taken += given is not None and given[0] is thrust and tmax == given[1]
        T = thrust if t % 7 else thrust.copy()
        got, want = ck.compiled_saturate_norm(T, tmax), control.saturate_norm(T.copy(), tmax)
        assert ck.given_norms[0] is None
        for x, y in zip(got, want):
            assert_same(np.asarray(x, float), np.asarray(y, float))
    assert taken > 20
