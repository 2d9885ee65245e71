"""What the controller measures. The default, :class:`IdealSensing`, hands it the truth.

The stepper reads the true state of the scene every control tick; the controller sees it only
through a :class:`Sensing` model, while the scoring (slip, rotation, contact loss, dv) always
uses the truth. A noisy model overrides the methods it changes; each takes the true value and
returns the measured one (same shape, same frame, same units), and may keep its own state
(biases, filters, a random generator seeded from the run), cleared by :meth:`Sensing.reset`.
"""

from __future__ import annotations

import numpy as np

from .kinematics import Kinematics


class Sensing:
    """Ideal sensing: every measurement is the truth (no copy: the controller only reads)."""

    name = "ideal"
    senses_force = False  # pads_in_contact reads the pads' forces (the stepper measures them: Stepper.pad_force)

    def reset(self) -> None:
        """The simulation went back to a saved state (a disturbance test restarts)."""

    def memory(self):
        """Everything the model carries from tick to tick (its random generator's state included):
        a disturbance test and its unloaded twin, restored from one saved state, then see the same
        sensing errors, so that their difference is the load's. None: nothing."""
        return None

    def restore_memory(self, memory) -> None:
        """Go back to a :meth:`memory` (after :meth:`reset`)."""

    def begin_tick(self, time_s: float) -> None:
        """A control tick starts at ``time_s`` (s, the simulation clock)."""

    def kinematics(self, truth: Kinematics) -> Kinematics:
        """Relative navigation (debris pose and rate), the agents' own attitude and rate, the pads."""
        return truth

    def debris_acceleration(self, linear_world: np.ndarray) -> np.ndarray:
        """(3,) m/s^2, world: the debris' linear acceleration (CW pseudo-acceleration included)."""
        return linear_world

    def debris_angular_acceleration(self, angular_body: np.ndarray) -> np.ndarray:
        """(3,) rad/s^2, debris body frame."""
        return angular_body

    def delta_v(self, truth_world: np.ndarray) -> np.ndarray:
        """(3,) m/s, world: the debris' velocity change from the contacts since the phase started
        (the dv loop closes on it)."""
        return truth_world

    def pads_in_contact(self, truth: np.ndarray, pad_force: np.ndarray | None = None,
                        push_axes: np.ndarray | None = None) -> np.ndarray:
        """(n,) bool: which pads the controller believes are pressed on the debris. truth (n,):
        the pads with a MuJoCo contact (ideal sensing returns it); pad_force (n, 3) N, world: each
        pad's force on the debris over the last tick (``Stepper.pad_force``), push_axes (n, 3) the
        agents' push axes (the pads' sensor normals), for a model that senses the force instead."""
        return truth

    def observe(self, truth: Kinematics, dv_truth: np.ndarray | None, present: np.ndarray, pad_force: np.ndarray,
                linear_world: np.ndarray, angular_body: np.ndarray) -> tuple:
        """A held tick's readings in the order the hold reads them (sim/flight.py): (:meth:`kinematics`
        (truth), :meth:`delta_v` (dv_truth) or None where dv_truth is None, :meth:`pads_in_contact`
        (present, pad_force, the truth's push axes: its agents' +z), :meth:`debris_acceleration`
        (linear_world), :meth:`debris_angular_acceleration` (angular_body))."""
        seen = self.kinematics(truth)
        dv = None if dv_truth is None else self.delta_v(dv_truth)
        pads = self.pads_in_contact(present, pad_force, truth.agent_rotation[:, :, 2])
        return seen, dv, pads, self.debris_acceleration(linear_world), self.debris_angular_acceleration(angular_body)

    def settle_noise(self):
        """What the sensing noise alone makes a held burn's rotation and slip wander
        (:class:`~graspdebris.sim.burns.SettleNoise`); None: nothing (the truth is seen)."""
        return None

    def touchdown(self, points_world: np.ndarray, normals_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Where the pads that just touched down touched, (k, 3) each: points and outward normals."""
        return points_world, normals_world


IdealSensing = Sensing
