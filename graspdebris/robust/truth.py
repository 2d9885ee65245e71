"""Fly a validation where the physics differs from the model the controller believes.

The validation (``graspdebris.sim.validate``) builds the scene and its controller from one
config. A sweep run needs the physics to hold the *true* values (``perturb.truth_json``)
while the controller, the burn plan and the disturbance sizes keep the planned ones. The
validation takes the simulation class as an explicit hook (``ValidateOptions.sim_factory``);
``TruthSim(truth)`` is that factory: it builds a subclass of the validation's ``FormationSim``

- before MuJoCo data is made, the compiled model gets the true friction (every contact geom),
  debris mass and inertia (scaled with the mass);
- a centre of mass offset D (body axes) acts as the torque it causes: the contact forces'
  torque about the true centre c + D is their torque about c minus D x F (F: the net contact
  force on the debris, measured each control tick). (Shifting ``body_ipos`` instead moves the
  frame the controller tracks: the agents then miss their contacts.);
- every applied agent thrust passes through the agent's actuator truth: a gain
  (``thrust_scale``), a pointing tilt about an axis perpendicular to the burn, and, in the
  burns, no thrust until the agent's ``start_delay`` has passed.

The controller's own copies (``FormationSim.M``, ``inertia``, ``mu``, ``tmax``) stay nominal.
No MuJoCo import here: only model arrays are edited; ``graspdebris.sim`` does the rest. The
subclass overrides ``FormationSim.run_phase`` (to know the phase) and ``_apply(st, thrust,
torques)`` (where thrust meets the physics).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np


def _rotation(axis: np.ndarray, deg: float) -> np.ndarray:
    """(3, 3) rotation by ``deg`` about unit ``axis`` (Rodrigues)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    t = np.radians(deg)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(t) * K + (1 - np.cos(t)) * K @ K


@lru_cache(maxsize=None)
def _truth_sim_class():
    from ..sim.runner import FormationSim  # noqa: PLC0415 (MuJoCo only where a validation runs)

    class _TruthSim(FormationSim):
        """FormationSim whose physics holds ``truth`` (a truth_json dict)."""

        edits_model = True  # the true debris mass and inertia must reach the dynamics

        def __init__(self, scene, debris, cfg, gains=None, log=None, *, truth: dict):
            self.truth = t = truth
            m = scene.model
            b = scene.debris_body
            m.body_mass[b] = float(t["mass"])
            m.body_inertia[b] = m.body_inertia[b] * float(t["mass_scale"])
            m.geom_friction[:, 0] = float(t["friction"])
            super().__init__(scene, debris, cfg, gains, log)
            self._phase_name = ""
            self._phase_t0 = 0.0
            n = self.n
            self._gain = np.asarray(t["thrust_scale"], dtype=float).reshape(n)
            self._tilt = np.array([_rotation(a, d) for a, d in zip(t["pointing_axis"], t["pointing_deg"])])
            self._delay = np.asarray(t["start_delay"], dtype=float).reshape(n)
            # agents whose actuator is exact keep their commanded thrust bit for bit
            self._exact = (self._gain == 1.0) & (np.asarray(t["pointing_deg"], dtype=float) == 0.0)
            com = np.asarray(t["com_offset_body"], dtype=float)
            self._com_b = com if np.any(com != 0.0) else None

        def run_phase(self, name, *args, **kwargs):
            self._phase_name, self._phase_t0 = str(name), float(self.t)
            return super().run_phase(name, *args, **kwargs)

        def _apply(self, st, thrust, torques):
            if not self._exact.all():
                R_d = st["R_d"]
                # tilt about an axis fixed in the debris frame (agents track the debris attitude)
                T_b = np.einsum("nij,nj->ni", self._tilt, thrust @ R_d) * self._gain[:, None]
                thrust = np.where(self._exact[:, None], thrust, T_b @ R_d.T)
            if self._phase_name.startswith("burn"):
                late = (self.t - self._phase_t0) < self._delay
                if np.any(late):
                    thrust = np.where(late[:, None], 0.0, thrust)
            super()._apply(st, thrust, torques)
            if self._com_b is not None:
                # the contacts' torque about the true centre of mass c + D is their torque about c
                # minus D x F (F: net contact force on the debris, world; held over the tick)
                dd = self.s.debris_dof
                F = self.d.qfrc_constraint[dd : dd + 3]
                self.d.xfrc_applied[self.s.debris_body, 3:] -= np.cross(st["R_d"] @ self._com_b, F)

    return _TruthSim


@dataclass(frozen=True)
class TruthSim:
    """``ValidateOptions.sim_factory`` of a validation under ``truth`` (a truth_json dict):
    called as the validation calls ``FormationSim(scene, debris, cfg, gains, log)``."""

    truth: dict

    def __call__(self, scene, debris, cfg, gains=None, log=None):
        return _truth_sim_class()(scene, debris, cfg, gains, log, truth=self.truth)


def validate_with_truth(plan: dict, index: int, cfg, truth: dict | None, plan_path: str = "") -> dict:
    """``graspdebris.sim.validate.validate_plan`` under ``truth`` (None: the nominal physics);
    the report as a dict, with the truth it flew under (``report["truth"]``)."""
    from ..sim.validate import ValidateOptions, validate_plan

    opts = ValidateOptions(plan_path=plan_path, mesh_path=plan.get("mesh"), sim_factory=TruthSim(truth) if truth else None)
    rep = validate_plan(plan, index, cfg, opts)
    out = rep.to_json()
    out["truth"] = truth
    return out
