"""The servicer's tick in one compiled call (agent/actuator_kernels.py ``servicer_tick``, called by
sim/servicer.py ``Thrusters``) gives the Python path's numbers bit for bit: the applied wrenches,
the wheels' state, flow, peaks, propellant, the attitude books and the reserve over runs of random
commands and attitudes, thrusters past their limits (the general path), NaN and inf included."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from graspdebris.agent.actuator_kernels import tick_fused_matches, trace_order_matches
from graspdebris.agent.model import AgentModel
from graspdebris.config import load_config
from graspdebris.sim.servicer import Thrusters

from kernel_support import assert_same, needs_products, same_bits

pytestmark = needs_products


def _thrusters(n: int, model: AgentModel, Q: np.ndarray) -> Thrusters:
    scene = SimpleNamespace(agent_bodies=list(range(1, n + 1)),
                            model=SimpleNamespace(body_mass=np.full(n + 1, 40.0), body_inertia=np.ones((n + 1, 3))))
    return Thrusters(model, scene, Q, 0.02, 5.0)


def _pair(n: int, propellant: float | None = None):
    over = {"agents": {"actuators": "servicer"}}
    model = AgentModel.from_config(load_config(overrides=over))
    if propellant is not None:  # a small tank: the reserve reached within the run
        model = AgentModel.from_config(load_config(overrides={"agents": {"actuators": "servicer",
                                                                          "propellant_mass": propellant}}))
    Q = Rotation.random(n, random_state=np.random.default_rng(n + 7)).as_matrix()
    fast, ref = _thrusters(n, model, Q), _thrusters(n, model, Q)
    assert fast._tick_k is not None, "the compiled tick is off (numba missing, GRASPDEBRIS_NO_JIT, or einsum's order)"
    ref._tick_k = ref._kernels = None  # the Python path throughout
    ref.act._wheels_k = ref.act._pairs_k = None
    return model, fast, ref


def _state(t: Thrusters) -> list:
    a = t.act
    return [a.propellant_used, a.thruster_peak, a.clipped_ticks, a.last_flow, a.wheels.state, t._cos_min,
            t.attitude_over_at, t.reserve_at, t.equivalent_thrust, t.clipped]


@pytest.mark.parametrize("fused", [True, False])
@pytest.mark.parametrize("n,propellant", [(2, None), (4, None), (6, None), (4, 0.05)])
def test_servicer_tick_is_bit_identical(n, propellant, fused):
    """Both ways of the kernel's products: fused multiply-adds (where this machine's BLAS sums so:
    ``tick_fused_matches``) and the BLAS calls."""
    if fused and not tick_fused_matches(n):
        pytest.skip("this machine's BLAS does not sum as the fused multiply-adds do")
    model, fast, ref = _pair(n, propellant)
    fast._fused = fused
    rng = np.random.default_rng(100 + n)
    general = 0
    for k in range(200):
        R_d = Rotation.random(random_state=rng).as_matrix()
        # the agents near their attitudes R_d Q_i (every seventh tick far off: the limit passed)
        err = Rotation.from_rotvec(rng.normal(0.0, 0.02 if k % 7 else 0.5, (n, 3))).as_matrix()
        R_a = err @ (R_d @ fast.Q)
        scale = 0.3 if k % 5 else 3.0  # every fifth tick some thrusters past their limits
        F = rng.normal(0.0, scale * model.rcs_thrust, (n, 3))
        F[:, 2] += rng.uniform(-2.0, 1.2 * model.max_thrust, n)
        T = rng.normal(0.0, scale * 0.2 * model.rcs_thrust * model.rcs_lever, (n, 3))
        if k == 133:
            F[n // 2, 1] = np.nan  # a NaN command: every pair force NaN, the general path
        if k == 150:
            T[0, 2] = np.inf
        if k == 171:
            R_a = R_a.copy()
            R_a[-1, 1, 1] = np.nan  # a NaN attitude: its cosine NaN (kept as the minimum)
        kin = SimpleNamespace(agent_rotation=R_a, debris_rotation=R_d)
        t = 0.02 * k
        out_f, out_r = fast(F.copy(), T.copy(), kin, t), ref(F.copy(), T.copy(), kin, t)
        for x, y in zip(out_f, out_r):
            assert_same(x, y, products=True)
        general += int(np.any(ref.clipped))
        for x, y in zip(_state(fast), _state(ref)):
            assert same_bits(x, y), k
        assert fast.act.ticks == ref.act.ticks
    assert general > 0  # the general path was taken too (clipped thrusters)
    assert np.isfinite(ref.attitude_over_at).any()
    if propellant is not None:
        assert np.isfinite(ref.reserve_at).any()


def test_equivalent_thrust_is_a_new_array_each_tick():
    """The flight keeps each tick's equivalent thrust (its t_norms): no buffer rewritten."""
    _, fast, _ = _pair(4)
    kin = SimpleNamespace(agent_rotation=np.stack([np.eye(3)] * 4), debris_rotation=np.eye(3))
    fast(np.ones((4, 3)), np.zeros((4, 3)), kin, 0.0)
    first = fast.equivalent_thrust
    kept = first.copy()
    fast(2.0 * np.ones((4, 3)), np.zeros((4, 3)), kin, 0.02)
    assert fast.equivalent_thrust is not first and same_bits(first, kept)


def test_einsum_order_and_fused_products_are_the_kernels_here():
    """On this machine (the project's): numpy's einsum adds the traces as the kernel does, and
    OpenBLAS's small products are the fused multiply-adds (else the slower ways are taken)."""
    assert trace_order_matches()
    assert all(tick_fused_matches(n) for n in (2, 4, 6))
