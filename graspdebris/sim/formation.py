"""A formation scene in simulation: the parts of one run put together (:class:`FormationSim`).

``FormationSim`` joins the :class:`~graspdebris.sim.stepping.Stepper` (MuJoCo data, applied
forces, the contact impulse), the :class:`~graspdebris.sim.sensing.Sensing` model the controller
reads, the :class:`~graspdebris.sim.controller.FormationController`, the
:class:`~graspdebris.sim.actuation.Actuation` between its commands and the physics, and a
:class:`~graspdebris.sim.actuation.TruthModel` (a sweep's true physics). Phases are flown with
:meth:`FormationSim.fly` and a typed flight (:mod:`graspdebris.sim.flight`).
"""

from __future__ import annotations

from operator import attrgetter

import mujoco
import numpy as np

from ..agent.allocation import FormationAllocator
from ..agent.approach import min_approach_time
from ..agent.model import AgentModel
from ..geometry.frames import quat_to_matrix
from ..geometry.parts import fragile_contacts
from ..orbit import mean_motion
from .actuation import NOMINAL, ActuationContext, PhaseKind, TruthModel
from .contact_query import PRESENCE_TOL, ContactQuery
from .control import Allocator, Gains
from .controller import (APPROACH_GAP, OBSERVER_TAU, THRUST_HEADROOM, AgentParams, ApproachPlan,
                         FormationController, GraspPoints)
from .flight import ApproachFlight, DriftFlight, HoldFlight, fly
from .kinematics import Kinematics
from .measure import PhaseStats, contact_loss
from .scene import Scene
from .sensing import Sensing
from .sensed import make_sensing
from .servicer import Thrusters
from .simlog import LogBuffer
from .stepping import MUJOCO_WARNINGS, Stepper, quiet_mujoco_warnings

PHASES = ("approach", "squeeze", "burn1", "coast", "squeeze2", "burn2", "disturbance", "capture", "detumble", "slew")

__all__ = ["APPROACH_GAP", "FormationSim", "MUJOCO_WARNINGS", "OBSERVER_TAU", "PHASES", "PRESENCE_TOL", "PhaseStats",
           "THRUST_HEADROOM", "quiet_mujoco_warnings"]


def contact_normal_limits(debris, contacts_b, fragile_max_force: float | None) -> np.ndarray:
    """(n,) N: the most normal force the allocation may ask of each contact, contacts_b (n, 3)
    body frame: ``[debris] fragile_max_force`` where the contact lies on a fragile part
    (geometry/parts.py), inf elsewhere or when the limit is unset."""
    lim = np.full(len(contacts_b), np.inf)
    if fragile_max_force is not None:
        lim[fragile_contacts(debris, debris.to_mesh(contacts_b))] = float(fragile_max_force)
    return lim


def _alias(path: str, doc: str):
    """A read-only property for an earlier short name of ``path`` (kept for the existing tests)."""
    return property(attrgetter(path), doc=f"Earlier name of ``{path}``: {doc}")


class FormationSim:
    """One formation scene, simulated. ``sensing``, ``actuation`` and ``truth`` are the extension
    points (defaults: ideal sensing, ideal actuation, the nominal physics)."""

    def __init__(self, scene: Scene, debris, cfg, gains: Gains | None = None, log: LogBuffer | None = None, *,
                 sensing: Sensing | None = None, truth: TruthModel | None = None):
        quiet_mujoco_warnings()
        self.truth = truth or NOMINAL
        masses_changed = self.truth.edit_model(scene)
        self.scene, self.model = scene, scene.model
        self.data = mujoco.MjData(self.model)
        if masses_changed:
            # masses or inertias edited after compilation act only once the model's derived
            # constants are recomputed (MuJoCo 4: without it the dynamics keep the compiled mass)
            mujoco.mj_setConst(self.model, self.data)
        v, ag = cfg.validate, cfg.agents
        self.log = log
        self.log_every = max(1, int(round(v.control_rate / v.log_rate)))
        self.contact_loss_time = float(v.contact_loss_time)
        self.friction = float(cfg.grasp.friction)
        self.cone_edges = int(cfg.grasp.cone_edges)
        self.agent_count = len(scene.agent_bodies)
        self.debris_mass = scene.debris_mass  # what the controller believes (the truth may differ)
        self.debris_inertia = np.asarray(debris.inertia, float)
        lay = scene.layout
        mass = scene.agent_mass
        self.agent_model = AgentModel.from_config(cfg)
        ideal = cfg.agents.actuators == "ideal"
        # what the burn is sized on: the agents' thrusters, or (ideal) the thrust ball's (mass, max_thrust)
        self.burn_agent = (float(ag.mass), float(ag.max_thrust)) if ideal else self.agent_model
        self.agents = AgentParams(mass=mass, inertia=0.4 * mass * float(ag.body_radius) ** 2,
                                  max_thrust=float(ag.max_thrust), pad_radius=float(ag.pad_radius),
                                  pad_offset=float(lay.pad_offset),
                                  attitudes=np.array([quat_to_matrix(q) for q in lay.quats]),
                                  brake_thrust=None if ideal else 2.0 * self.agent_model.rcs_thrust)
        self.stepper = Stepper(scene, self.data, float(v.control_rate),
                               mean_motion(cfg.orbit.radius, cfg.orbit.mu), lay.pad_offset,
                               self.agents.pad_radius)
        self.sensing = sensing or make_sensing(cfg, self.agent_count, self.stepper.tick_dt, float(lay.pad_offset))
        self.stepper.measure_pads = bool(getattr(self.sensing, "senses_force", False))
        self.actuation = self.truth.actuation
        # the agents' own thrusters and wheels, after the truth's actuator errors (graspdebris.agent); a
        # truth model may fly other thrusters than the controller believes (its ``agent_model``)
        real = getattr(self.truth, "agent_model", None) or self.agent_model
        self.thrusters = None if ideal else Thrusters(real, scene, self.agents.attitudes, self.stepper.tick_dt,
                                                      float(v.attitude_limit_deg))
        self.contact_query = ContactQuery(scene, self.data, self.agents.pad_radius)
        self.grasp = GraspPoints.planned(lay.contacts, lay.normals)
        self.collisions = None  # a sim.collision.CollisionMonitor the flights ask (the validation sets it)
        self.controller = FormationController(self.grasp, self.agents, gains or Gains(), self.debris_mass,
                                              self.debris_inertia, self.stepper.tick_dt)
        self.normal_limits = contact_normal_limits(debris, lay.contacts, cfg.debris.fragile_max_force)
        self.lp_by_phase: dict[str, int] = {}
        self.last_thrust = np.zeros((self.agent_count, 3))
        self._phase = PhaseKind.APPROACH
        self._phase_t0 = 0.0

    # --- flying -----------------------------------------------------------------------
    @property
    def time(self) -> float:
        """s, the simulation clock (each disturbance test restarts it from the saved state)."""
        return self.stepper.time

    @property
    def normal_limits(self) -> np.ndarray:
        """(n,) N: the most normal force the controller asks of each contact (inf: no limit);
        set before :meth:`make_allocator` (setting it also restarts ``controller.peak_normal``)."""
        return self.controller.normal_limits

    @normal_limits.setter
    def normal_limits(self, limits) -> None:
        self.controller.track_normals(limits)

    @property
    def allocator(self) -> FormationAllocator | Allocator | None:
        return self.controller.allocator

    def fly(self, name: str, duration: float, flight, into: PhaseStats | None = None) -> PhaseStats:
        """Fly one phase (:func:`graspdebris.sim.flight.fly`)."""
        return fly(self, name, duration, flight, into)

    def begin_phase(self, kind: PhaseKind, clock_start: float = 0.0) -> None:
        """A phase of ``kind`` starts now, its clock at ``clock_start`` s (the actuation model
        sees both in its context)."""
        self._phase, self._phase_t0 = kind, self.stepper.time - clock_start

    def _apply(self, kin: Kinematics, thrust: np.ndarray, torques: np.ndarray) -> None:
        """This tick's commanded thrust and torques (n, 3), world, through the actuation to the
        physics, with the truth model's debris torque."""
        stepper, thrusters = self.stepper, self.thrusters
        if not self.actuation.exact:
            ctx = ActuationContext(self._phase, stepper.time - self._phase_t0, kin.debris_rotation)
            thrust, torques = self.actuation.applied(thrust, torques, ctx)
        if thrusters is not None:
            time_s = stepper.time
            thrust, torques = thrusters(thrust, torques, kin, time_s)
            if not time_s < thrusters.mass_due_s:  # (update_masses' own test, without its call every tick)
                thrusters.update_masses(stepper, time_s)
        stepper.apply(kin, thrust, torques)
        if self.truth.adds_debris_torque:
            stepper.add_debris_torque(self.truth.debris_torque(kin.debris_rotation, stepper.contact_force_now()))

    def approach_path_time(self, standoff: float) -> float:
        """Shortest smooth path (s) from the standoff to the hover gap within 70% of the thrust."""
        return self.controller.approach_path_time(standoff)

    def min_approach_time(self, standoff: float) -> float:
        """Shortest ``[validate] approach_time`` (s) that lets the agents arrive gently
        (agent/approach.py ``min_approach_time``, on this controller's braking thrust)."""
        ctrl = self.controller
        return min_approach_time(standoff, ctrl.agents.mass, ctrl.approach_thrust)

    def make_allocator(self, margin: float, scale: float) -> FormationAllocator | Allocator:
        """Allocation at the touched-down contacts (body frame, actual hull normals), each contact's
        normal force within ``normal_limits``."""
        points, normals = self.grasp.touched_contacts()
        self.grasp.normal_b = normals
        if self.thrusters is None:  # the ideal free flyer: the thrust ball
            self.controller.allocator = Allocator(points, normals, self.friction, self.cone_edges, margin,
                                                  self.agents.mass, THRUST_HEADROOM * self.agents.max_thrust, scale,
                                                  self.normal_limits)
        else:
            self.controller.allocator = FormationAllocator(points, normals, self.friction, self.cone_edges, margin,
                                                           self.agent_model, scale, frames=self.agents.attitudes,
                                                           headroom=THRUST_HEADROOM, max_normal=self.normal_limits)
        return self.controller.allocator

    # --- measuring --------------------------------------------------------------------
    def kinematics(self) -> Kinematics:
        """The true state now (copies)."""
        return self.stepper.kinematics()

    def touching(self, tol: float = PRESENCE_TOL) -> np.ndarray:
        """(n,) bool: the pad has a MuJoCo contact now, or its surface is within ``tol`` of a hull."""
        return self.contact_query.touching(tol)

    def contact_forces(self) -> np.ndarray:
        """(n, 3) world force each agent's pad puts on the debris (for logs/tests)."""
        return self.contact_query.forces()

    def contact_impulse(self) -> np.ndarray:
        """Contact impulse on the debris so far (world, N s)."""
        return self.stepper.impulse * self.stepper.dt

    # --- state ------------------------------------------------------------------------
    def recentre(self) -> None:
        """Re-centre the Hill frame on the debris: debris at the origin, at rest (translation)."""
        self.stepper.recentre()

    def save(self) -> tuple:
        """Everything :meth:`restore` needs to fly again from now: the physics, the clock and the
        impulse, the allocator's whole memory, the controller's state (a flight from a restored
        state sets its hold points: ``HoldFlight(rehold=True)``)."""
        memory = None if self.allocator is None else self.allocator.memory()
        thrusters = None if self.thrusters is None else self.thrusters.save()
        return self.stepper.save(), memory, thrusters, self.controller.memory(), self.sensing.memory()

    def restore(self, saved: tuple) -> None:
        physics, memory, thrusters, control, sensing = saved
        self.stepper.restore(physics)
        if self.thrusters is not None:
            self.thrusters.restore(thrusters, self.stepper, self.stepper.time)
        self.controller.restore_memory(control)
        self.sensing.reset()
        if sensing is not None:
            self.sensing.restore_memory(sensing)
        self.actuation.reset()
        if self.allocator is not None:
            self.allocator.restore_memory(memory)

    # --- earlier interface (the existing tests and scripts/bench_validate.py) ----------
    def run_phase(self, name: str, duration: float, mode: str, accel=None, f_min=0.0, R_ref=None, pos_ref=None,
                  thrusting: bool = False, stop_when_touched: bool = False, approach: tuple | None = None,
                  rehold: bool = False, observer: bool = False) -> PhaseStats:
        """:meth:`fly` with the earlier mode strings: "approach" (``approach``: (approach time,
        standoff, touch force)), "drift", else a hold."""
        if mode == "drift":
            if thrusting:
                raise ValueError("thrusting phases are hold phases")
            return self.fly(name, duration, DriftFlight())
        if mode == "approach":
            if thrusting:
                raise ValueError("thrusting phases are hold phases")
            return self.fly(name, duration, ApproachFlight(ApproachPlan(*approach), stop_when_touched))
        return self.fly(name, duration, HoldFlight(PhaseKind.of(name), accel, f_min, R_ref, pos_ref, thrusting,
                                                   rehold, observer))

    def state(self) -> Kinematics:
        return self.kinematics()

    def contacts(self):
        """present (n,) bool, min distance (n,) m, contact point (n, 3) world, outward normal (n, 3)."""
        return self.contact_query.contacts()

    def _presence(self, present: np.ndarray) -> float:
        return self.contact_query.presence(present)

    def _cw(self, kin) -> np.ndarray:
        return self.stepper.cw_accelerations(kin)

    def _contact_loss(self, stats, off, presents, loss_ticks: int, tick_dt: float) -> None:
        contact_loss(stats, off, presents, self.normal_b, loss_ticks, tick_dt)

    @property
    def dist_wrench(self) -> np.ndarray:
        """External disturbance wrench on the debris (6,), world: force, torque (a copy)."""
        return self.stepper.disturbance

    @dist_wrench.setter
    def dist_wrench(self, wrench) -> None:
        self.stepper.disturbance = wrench

    m = _alias("model", "the MjModel")
    d = _alias("data", "the MjData")
    s = _alias("scene", "the Scene")
    n = _alias("agent_count", "agents")
    M = _alias("debris_mass", "kg, as the controller believes it")
    K = _alias("stepper.ticks_per_control", "physics steps per control tick")
    dt = _alias("stepper.dt", "s per physics step")
    t = _alias("stepper.time", "s, the simulation clock")
    steps = _alias("stepper.steps", "physics steps taken")
    impulse = _alias("stepper.impulse", "running sum of the contact force on the debris over steps, N")
    bodies = _alias("stepper.bodies", "[debris, agents...] body ids")
    nmot = _alias("stepper.mean_motion", "rad/s orbit mean motion")
    pad_r = _alias("agents.pad_radius", "m")
    alloc = _alias("controller.allocator", "the Allocator")
    hold_b = _alias("grasp.hold_b", "hold points (n, 3), debris frame")
    normal_b = _alias("grasp.normal_b", "outward normals (n, 3), debris frame")
    contact_b = _alias("grasp.contact_b", "planned contacts (n, 3), debris frame")
    touched = _alias("grasp.touched", "(n,) bool")
    touch_point_b = _alias("grasp.touch_point_b", "touch-down points (n, 3), debris frame")
    touch_normal_b = _alias("grasp.touch_normal_b", "touch-down normals (n, 3), debris frame")
