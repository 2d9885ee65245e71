"""The attitude torques in one compiled call (graspdebris/sim/attitude_kernels.py, through
``FormationController.attitude_torques``) against the controller's Python path, bit for bit: every
way the reaction's ``less`` is formed (holding with rider_accel a float, an (n, 3) array or a 0-d
array as a restored memory leaves it; the approach with approach_ride 0.0 or (n, 3); no pad
touched), all or some pads touched, on random rotations and rates with NaN and inf sprinkled in."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from graspdebris.jit import compiled
from graspdebris.sim.attitude_kernels import attitude_fused_matches, attitude_pass
from graspdebris.sim.control import Gains
from graspdebris.sim.controller import AgentParams, FormationController, GraspPoints

from kernel_support import assert_same, needs_products
from rotation_support import random_rotations

pytestmark = [needs_products, pytest.mark.skipif(compiled(attitude_pass) is None, reason="numba not available or GRASPDEBRIS_NO_JIT"),
              pytest.mark.filterwarnings("ignore::RuntimeWarning")]  # (NaN and inf inputs)


def _sprinkle(rng, x, bad=0.02):
    u = rng.random(x.shape)
    x[u < bad] = np.nan
    x[(u >= bad) & (u < 1.5 * bad)] = np.inf
    x[(u >= 1.5 * bad) & (u < 2 * bad)] = -0.0
    return x


def _controllers(rng, n):
    grasp = GraspPoints.planned(rng.standard_normal((n, 3)), rng.standard_normal((n, 3)))
    agents = AgentParams(120.0, 3.0, 5.0, 0.1, 0.4, random_rotations(rng, n))
    fast, ref = (FormationController(grasp, agents, Gains(), 9700.0, np.diag([4e4, 5e4, 6e4]), 0.02) for _ in range(2))
    ref._attitude = ref._kernels = None  # the Python path
    return grasp, fast, ref


@pytest.mark.parametrize("fused", [True, False])
@pytest.mark.parametrize("n", [2, 4, 6])
def test_attitude_torques_are_bit_identical(n, fused):
    """Both ways of the kernel's products: fused multiply-adds (where this machine's BLAS sums so:
    ``attitude_fused_matches``) and the BLAS calls."""
    if fused and not attitude_fused_matches(n):
        pytest.skip("this machine's BLAS does not sum as the fused multiply-adds do")
    rng = np.random.default_rng(40 + n)
    grasp, fast, ref = _controllers(rng, n)
    fast.attitude_torques(SimpleNamespace(debris_rotation=np.eye(3), agent_rotation=np.stack([np.eye(3)] * n),
                                          agent_rate=np.zeros((n, 3)), debris_rate=np.zeros(3)), np.zeros((n, 3)),
                          False, False)
    fast._attitude.fused = fused
    compiled_calls = 0
    for k in range(1500):
        holding = k % 4 != 0
        grasp.touched = rng.random(n) < 0.6 if k % 3 else np.zeros(n, bool)
        all_touched = bool(k % 5 == 0)
        if all_touched:
            grasp.touched = np.ones(n, bool)
        bad = 0.02 if k % 2 else 0.0
        kin = SimpleNamespace(debris_rotation=random_rotations(rng, 1)[0], agent_rotation=random_rotations(rng, n),
                              agent_rate=_sprinkle(rng, rng.standard_normal((n, 3)) * 0.05, bad),
                              debris_rate=_sprinkle(rng, rng.standard_normal(3) * 0.05, bad))
        if k % 11 == 0:
            kin.agent_rotation[0, 1, 2] = np.nan
        thrust = _sprinkle(rng, rng.standard_normal((n, 3)) * 3.0, bad)
        sa = _sprinkle(rng, rng.standard_normal(3) * 1e-3, bad)
        ride = (0.0, rng.standard_normal((n, 3)) * 1e-4, np.array(0.0), np.float64(0.0))[k % 4]
        approach = (0.0, rng.standard_normal((n, 3)), np.array(0.0))[k % 3]
        for c in (fast, ref):
            c.stack_accel, c.rider_accel, c.approach_ride = sa, ride, approach
        if k == 700:  # new gains: the pass's constants again
            fast.gains = ref.gains = Gains(w_att=4.5, zeta=0.7)
            fast.attitude_torques(kin, thrust, holding, all_touched)
            fast._attitude.fused = fused
        got = fast.attitude_torques(kin, thrust, holding, all_touched)
        want = ref.attitude_torques(kin, thrust, holding, all_touched)
        assert_same(got, want, products=True)
        compiled_calls += fast._attitude(fast, kin, thrust, holding, all_touched) is not None
    assert compiled_calls == 1500


def test_declines_where_numpy_would_sum_otherwise():
    """A strided agent rotation, or one agent: the controller's own paths (None from the pass)."""
    rng = np.random.default_rng(3)
    grasp, fast, ref = _controllers(rng, 4)
    grasp.touched = np.ones(4, bool)
    R = np.ascontiguousarray(random_rotations(rng, 4).transpose(0, 2, 1)).transpose(0, 2, 1)
    kin = SimpleNamespace(debris_rotation=random_rotations(rng, 1)[0], agent_rotation=R,
                          agent_rate=rng.standard_normal((4, 3)), debris_rate=rng.standard_normal(3))
    thrust = rng.standard_normal((4, 3))
    fast.attitude_torques(kin, thrust, True, True)
    assert fast._attitude(fast, kin, thrust, True, True) is None
    assert_same(fast.attitude_torques(kin, thrust, True, True), ref.attitude_torques(kin, thrust, True, True))
    _, one, _ = _controllers(rng, 1)
    one.attitude_torques(SimpleNamespace(debris_rotation=np.eye(3), agent_rotation=np.eye(3)[None],
                                         agent_rate=np.zeros((1, 3)), debris_rate=np.zeros(3)), np.zeros((1, 3)), True,
                         True)
    assert one._attitude is None


def test_fused_products_are_blas_here():
    """On this machine (the project's) OpenBLAS's small products are the fused multiply-adds."""
    assert all(attitude_fused_matches(n) for n in (2, 4, 6))
