"""Fly a validation where the physics differs from the model the controller believes.

The validation (``graspdebris.sim.validate``) builds the scene and its controller from one
config. A sweep run needs the physics to hold the *true* values (``perturb.truth_json``)
while the controller, the burn plan and the disturbance sizes keep the planned ones. This
module does that with a subclass of the validation's ``FormationSim``:

- before MuJoCo data is made, the compiled model gets the true friction (every contact geom),
  debris mass, inertia (scaled with the mass) and centre of mass (``body_ipos``);
- every applied agent thrust passes through the agent's actuator truth: a gain
  (``thrust_scale``), a pointing tilt about an axis perpendicular to the burn, and, in the
  burns, no thrust until the agent's ``start_delay`` has passed.

The controller's own copies (``FormationSim.M``, ``inertia``, ``mu``, ``tmax``) stay nominal.
No MuJoCo import here: only model arrays are edited; ``graspdebris.sim`` does the rest.

NOTE: this relies on ``graspdebris.sim.validate`` looking up ``FormationSim`` at call time and
on ``FormationSim._apply(st, thrust, torques)``; a ``ValidateOptions`` hook for the truth in
the validation itself would replace it.
"""

from __future__ import annotations

import contextlib
import threading

import numpy as np

_LOCK = threading.Lock()


def _rotation(axis: np.ndarray, deg: float) -> np.ndarray:
    """(3, 3) rotation by ``deg`` about unit ``axis`` (Rodrigues)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    t = np.radians(deg)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(t) * K + (1 - np.cos(t)) * K @ K


def _truth_sim_class(base):
    class TruthSim(base):
        """FormationSim whose physics holds ``truth`` (class attribute, set per run)."""

        truth: dict | None = None

        def __init__(self, scene, debris, cfg, *args, **kwargs):
            t = self.truth
            if t:
                m = scene.model
                b = scene.debris_body
                m.body_mass[b] = float(t["mass"])
                m.body_inertia[b] = m.body_inertia[b] * float(t["mass_scale"])
                # body_ipos is in the body frame = the debris body frame (origin: nominal CoM)
                m.body_ipos[b] = m.body_ipos[b] + np.asarray(t["com_offset_body"], dtype=float)
                m.geom_friction[:, 0] = float(t["friction"])
            super().__init__(scene, debris, cfg, *args, **kwargs)
            self._phase_name = ""
            self._phase_t0 = 0.0
            if t:
                n = self.n
                self._gain = np.asarray(t["thrust_scale"], dtype=float).reshape(n)
                self._tilt = np.array([_rotation(a, d) for a, d in zip(t["pointing_axis"], t["pointing_deg"])])
                self._delay = np.asarray(t["start_delay"], dtype=float).reshape(n)
                # agents whose actuator is exact keep their commanded thrust bit for bit
                self._exact = (self._gain == 1.0) & (np.asarray(t["pointing_deg"], dtype=float) == 0.0)

        def run_phase(self, name, *args, **kwargs):
            self._phase_name, self._phase_t0 = str(name), float(self.t)
            return super().run_phase(name, *args, **kwargs)

        def _apply(self, st, thrust, torques):
            if self.truth:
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

    return TruthSim


@contextlib.contextmanager
def physics_truth(truth: dict | None):
    """Within the block, validations simulate ``truth`` (None: no change)."""
    if not truth:
        yield
        return
    from ..sim import validate as sv

    with _LOCK:
        original = sv.FormationSim
        cls = _truth_sim_class(original)
        cls.truth = truth
        sv.FormationSim = cls
        try:
            yield
        finally:
            sv.FormationSim = original


def validate_with_truth(plan: dict, index: int, cfg, truth: dict | None, plan_path: str = "") -> dict:
    """``graspdebris.sim.validate.validate_plan`` under ``truth``; the report as a dict,
    with the truth it flew under (``report["truth"]``)."""
    from ..sim.validate import ValidateOptions, validate_plan

    with physics_truth(truth):
        rep = validate_plan(plan, index, cfg, ValidateOptions(plan_path=plan_path, mesh_path=plan.get("mesh")))
    out = rep.to_json()
    out["truth"] = truth
    return out
