"""Contact-force LPs (grasp/forces.py) against hand-derived limits.

Formation on a box of half-width 1 (body frame, COM at the origin), burn along +y:
two "back" agents at (+-0.5, -1, 0) push +y; two "side" agents at (+-1, 0, 0) squeeze along
x and carry the debris by friction. Each agent's thrust is contact force + m_a a e_y, at
most T. Back agents: thrust along y, f_b = T - m_a a. Side agents (friction mu' = margin mu,
reached exactly along y by the 8-edge cone: its edge t = 3 pi / 2 points along +y):
F_y = mu' N with N^2 + (mu' N + m_a a)^2 = T^2, so
N(a) = (-mu' m_a a + sqrt((1 + mu'^2) T^2 - m_a^2 a^2)) / (1 + mu'^2).
The stack limit solves M a = 2 (T - m_a a) + 2 mu' N(a); symmetric forces balance the
torques, and by convexity and symmetry the LP optimum is the symmetric one.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from graspdebris.grasp.forces import allocate_forces, form_closure, max_stack_acceleration

M_DEBRIS, M_AGENT, T_MAX, MU, MARGIN = 1000.0, 100.0, 20.0, 0.5, 0.7
BACK_P = np.array([[0.5, -1.0, 0.0], [-0.5, -1.0, 0.0]])
BACK_N = np.array([[0.0, -1.0, 0.0]] * 2)
SIDE_P = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
SIDE_N = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])


def test_back_push_only_is_total_thrust_over_total_mass():
    res = max_stack_acceleration(BACK_P, BACK_N, MU, 8, M_DEBRIS, M_AGENT, T_MAX, MARGIN, 0.0, burn_fraction=0.8)
    expected = 2 * T_MAX / (M_DEBRIS + 2 * M_AGENT)
    assert res.max_acceleration == pytest.approx(expected, rel=1e-6)
    assert res.acceleration == pytest.approx(0.8 * expected, rel=1e-6)
    assert res.fits_max_thrust


def test_back_plus_side_friction_matches_hand_derivation():
    mu_e = MARGIN * MU

    def side_normal(a):
        return (-mu_e * M_AGENT * a + np.sqrt((1 + mu_e**2) * T_MAX**2 - (M_AGENT * a) ** 2)) / (1 + mu_e**2)

    a_ref = brentq(lambda a: 2 * (T_MAX - M_AGENT * a) + 2 * mu_e * side_normal(a) - M_DEBRIS * a, 1e-9, T_MAX / M_AGENT)
    p = np.vstack([BACK_P, SIDE_P])
    n = np.vstack([BACK_N, SIDE_N])
    res = max_stack_acceleration(p, n, MU, 8, M_DEBRIS, M_AGENT, T_MAX, MARGIN, 0.0, burn_fraction=0.8)
    assert res.max_acceleration == pytest.approx(a_ref, rel=1e-5)
    assert res.max_acceleration > 2 * T_MAX / (M_DEBRIS + 2 * M_AGENT)  # friction adds to the push
    # at burn_fraction x a_max the forces are an allocation of the burn
    a = res.acceleration
    f = res.contact_forces
    assert f.sum(axis=0) == pytest.approx([0.0, M_DEBRIS * a, 0.0], abs=1e-6)
    assert np.cross(p, f).sum(axis=0) == pytest.approx([0.0, 0.0, 0.0], abs=1e-6)
    assert np.all(np.linalg.norm(res.thrusts, axis=1) <= T_MAX * (1 + 1e-6))
    assert res.thrusts == pytest.approx(f + M_AGENT * a * np.array([0, 1.0, 0]))


def test_infeasible_pull_gives_zero():
    """Contacts can only push: agents on the front face cannot accelerate the stack +y."""
    p = np.array([[0.5, 1.0, 0.0], [-0.5, 1.0, 0.0]])
    n = np.array([[0.0, 1.0, 0.0]] * 2)
    res = max_stack_acceleration(p, n, MU, 8, M_DEBRIS, M_AGENT, T_MAX, MARGIN, 0.0)
    assert res.max_acceleration == 0.0 and not res.fits_max_thrust


@pytest.mark.parametrize("f_min", [0.0, 0.5])
def test_allocation_balances_force_and_torque(f_min):
    C = np.vstack([np.eye(3), -np.eye(3)])  # six face centres of the cube
    force = np.array([0.5, 3.0, -0.2])
    torque = np.array([0.1, -0.05, 0.2])
    f = allocate_forces(C, C, MU, 8, force, torque, MARGIN, f_min)
    assert f is not None
    assert f.sum(axis=0) == pytest.approx(force, abs=1e-7)
    assert np.cross(C, f).sum(axis=0) == pytest.approx(torque, abs=1e-7)
    d = -C  # inward
    normal = np.einsum("nd,nd->n", f, d)
    tangential = np.linalg.norm(f - normal[:, None] * d, axis=1)
    assert np.all(normal >= f_min - 1e-7)
    assert np.all(tangential <= MARGIN * MU * normal + 1e-7)


def test_allocation_infeasible_returns_none():
    """Two antipodal contacts cannot produce a torque about their joining line."""
    p = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    assert allocate_forces(p, p, MU, 8, np.zeros(3), np.array([1.0, 0, 0]), MARGIN) is None


def test_form_closure():
    """Frictionless: 6 face centres never form-close (needs >= 7, metric_cases.md); two
    contacts per face at distinct offsets (12 contacts) do; all on one side never."""
    C = np.vstack([np.eye(3), -np.eye(3)])
    assert not form_closure(C, C, np.sqrt(3))
    rng = np.random.default_rng(0)
    pts, nrm = [], []
    for axis in range(3):
        for s in (1.0, -1.0):
            o1, o2 = [k for k in range(3) if k != axis]
            for _ in range(2):
                p = np.zeros(3)
                p[axis] = s
                p[[o1, o2]] = rng.uniform(-0.8, 0.8, 2)
                pts.append(p)
                nrm.append(s * np.eye(3)[axis])
    pts, nrm = np.array(pts), np.array(nrm)
    assert form_closure(pts, nrm, np.sqrt(3))
    top = pts[:, 2] >= -0.5  # drop the bottom face: nothing pushes up
    assert not form_closure(pts[top], nrm[top], np.sqrt(3))
