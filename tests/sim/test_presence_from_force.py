"""The controller takes pad contact from the pads' force sensors, not from MuJoCo's contact list
(issue 13 item 4; sim/sensed.py, docs/decisions.md#presence-from-force): a pad is pressed when its
sensed normal force, averaged over the contact_loss_time readings (k = 5 at 50 Hz), exceeds 5
sigma of that average, 5 x 0.1 N / sqrt(5) = 0.224 N. The truth still scores (contact loss,
squeeze) from the contact list."""

import math

import numpy as np
import pytest
import trimesh

from graspdebris.agent.sensors import SensingParams
from graspdebris.sim.mission import approach, squeeze
from graspdebris.sim.sensed import PRESENCE_MIN, PRESENCE_Z, SensorSensing
from graspdebris.sim.stepping import Stepper
from graspdebris.sim.validate import ValidateOptions, validate_plan

from validate_support import CUBE6_NRM, CUBE6_POS, make_plan

pytestmark = pytest.mark.sim


def _sensing(n=4, **params):
    return SensorSensing(SensingParams(**params), n, 0.02, 0.3, 2.0, np.random.default_rng(5), contact_loss_time=0.1)


def test_presence_threshold_is_the_force_noise_of_the_averaged_reading():
    s = _sensing()
    assert s.presence_ticks == 5
    assert s.presence_threshold == pytest.approx(PRESENCE_Z * 0.1 / math.sqrt(5)) == pytest.approx(0.2236, abs=1e-4)
    assert s.describe()["presence_threshold_n"] == s.presence_threshold
    assert 0.5 > s.presence_threshold + 6 * 0.1 / math.sqrt(5)  # a held pad's 0.5 N: 6 sigma above it


def test_a_noiseless_force_sensor_still_needs_a_force():
    """force_noise = 0 (a sweep's corner): the threshold stays at PRESENCE_MIN (1 mN), so a free
    pad's round-off force (1e-13 N) is no touch-down."""
    s = _sensing(force_noise=0.0)
    assert s.presence_threshold == PRESENCE_MIN == 1e-3
    axes = np.tile([0.0, 0.0, 1.0], (4, 1))
    f = np.zeros((4, 3))
    f[:, 2] = [1e-13, -1e-13, 0.01, 0.0]
    seen = [s.pads_in_contact(np.ones(4, bool), f, axes) for _ in range(10)]
    assert (seen[-1] == [False, False, True, False]).all()


def test_presence_reads_the_force_not_the_contact_list():
    s = _sensing()
    axes = np.tile([0.0, 0.0, 1.0], (4, 1))
    truth = np.array([True, True, False, False])  # what MuJoCo's contact list says: not read
    f = np.zeros((4, 3))
    f[1, 2] = 0.5  # pad 1 pressed at min_normal_force; pad 2 pressed though the list flickered off
    f[2, 2] = 0.5
    f[3, 0] = 2.0  # pad 3: a tangential force only (no normal): not pressed
    seen = np.array([s.pads_in_contact(truth, f, axes) for _ in range(20000)])[10:]
    assert not seen[:, 0].any() and not seen[:, 3].any()  # 20,000 readings without a false touch
    assert seen[:, 1].all() and seen[:, 2].all()
    # a pad whose force falls away reads released within the k readings
    s2 = _sensing()
    for _ in range(10):
        s2.pads_in_contact(truth, f, axes)
    gone = [s2.pads_in_contact(truth, np.zeros((4, 3)), axes)[1] for _ in range(5)]
    assert gone[-1] == False  # noqa: E712
    # ideal sensing (or no force given): the truth
    ideal = _sensing(ideal=True)
    assert ideal.pads_in_contact(truth, f, axes) is truth


@pytest.fixture(scope="module")
def cube(tmp_path_factory):
    path = tmp_path_factory.mktemp("presence") / "cube.stl"
    trimesh.creation.box(extents=(2.0, 2.0, 2.0)).export(path)
    return path


def test_servicer_touches_down_and_squeezes_on_its_force_sensors(cube, monkeypatch):
    """Six servicers with their sensors fly the approach and the squeeze on the cube: every pad
    touches down and is held; the controller's presence came from the sensed forces (the
    recorded calls); the pads' tick-mean forces (Stepper.pad_force) add up to the debris'
    momentum change (its contact impulse): the force sensors' truth is the contact force."""
    calls = []
    orig = SensorSensing.pads_in_contact

    def spy(self, truth, pad_force=None, push_axes=None):
        out = orig(self, truth, pad_force, push_axes)
        calls.append((truth.copy(), None if pad_force is None else pad_force.copy(), out.copy()))
        return out

    monkeypatch.setattr(SensorSensing, "pads_in_contact", spy)
    orig_observe = SensorSensing.observe

    def observe_spy(self, truth, dv, present, pad_force, linear, angular):  # the hold's reads (sensing.observe)
        n0 = len(calls)
        out = orig_observe(self, truth, dv, present, pad_force, linear, angular)
        if len(calls) == n0:  # (its compiled path: pads_in_contact's pass inside its kernel)
            calls.append((present.copy(), pad_force.copy(), out[2].copy()))
        return out

    monkeypatch.setattr(SensorSensing, "observe", observe_spy)
    ticks = []
    advance = Stepper.advance

    def advance_spy(self):
        j0 = self.impulse.copy()
        advance(self)
        ticks.append(((self.impulse - j0) * self.dt / self.tick_dt, self.pad_force.sum(axis=0)))

    monkeypatch.setattr(Stepper, "advance", advance_spy)
    over = {"agents": {"actuators": "servicer"}, "sensing": {"ideal": False}, "validate": {"approach_time": 25.0}}
    plan, cfg = make_plan(cube, CUBE6_POS, CUBE6_NRM, over)
    rep = validate_plan(plan, 0, cfg, ValidateOptions(disturbance=False, phases=(approach, squeeze)))
    assert not rep.failure_records, rep.failures
    assert all(c["touchdown_speed_m_s"] is not None and c["touchdown_speed_m_s"] < 0.05 for c in rep.contacts)
    assert all(f is not None for _, f, _ in calls)
    truth = np.array([t for t, _, _ in calls])
    seen = np.array([o for _, _, o in calls])
    forces = np.array([f for _, f, _ in calls])
    # the last second of the squeeze: every pad pressed near its 2 N preload and seen pressed every tick
    tail = slice(-50, None)
    assert seen[tail].all()
    normal = np.linalg.norm(forces[tail], axis=2)
    assert 1.0 < normal.mean() < 3.0
    # the controller did not follow the contact list: it differs where the list flickers or
    # a pad rests without force
    assert (seen != truth).any()
    debris_side, pads_side = (np.array(x) for x in zip(*ticks))
    # (the squeeze's pads press 2 N each against each other: the net is what is left; 1 mN)
    np.testing.assert_allclose(pads_side, debris_side, atol=1e-3)
    assert rep.sim["sensing"]["presence_threshold_n"] == pytest.approx(0.2236, abs=1e-4)
