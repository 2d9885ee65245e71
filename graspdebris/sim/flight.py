"""Flying one phase: the control loop at ``[validate] control_rate`` over the physics steps.

Three kinds of flight (typed, no mode strings): :class:`ApproachFlight` (agents fly in and touch
down), :class:`HoldFlight` (the formation holds the debris: squeeze, burns, coast, disturbance
tests) and :class:`DriftFlight` (no thrust: free motion in the CW field). :func:`fly` runs one
and returns what it measured (:class:`~graspdebris.sim.measure.PhaseStats`); a diverging
simulation ends the flight early with ``stats.unstable`` set (the mission stops there).

Each control tick: the stepper reads the truth, the sensing model turns it into what the
controller sees, the controller commands thrust and torque, the saturation and the actuation
model turn them into what is applied, and the stepper advances the physics; the measurements
(slip, rotation, contact presence, thrust use) are taken from the truth at the start of the tick.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .actuation import PhaseKind
from .control_kernels import compiled_saturate_norm as saturate_norm  # (control.saturate_norm, compiled)
from .controller import ApproachPlan
from .measure import PhaseStats, contact_loss, free_tick, hold_metrics

APPROACH_SETTLE = 1.0  # s the approach goes on after the last touch-down (damps rebounds)


@dataclass(frozen=True)
class ApproachFlight:
    """Fly in along the normals (``plan``); with ``stop_when_touched`` end APPROACH_SETTLE s after
    the last pad touched down."""

    plan: ApproachPlan
    stop_when_touched: bool = True
    kind: PhaseKind = PhaseKind.APPROACH


@dataclass(frozen=True)
class HoldFlight:
    """Hold the debris. accel: (t_phase s, dv (3,) m/s measured since the phase start) -> commanded
    stack acceleration (3,) m/s^2, world (None: zero); f_min: minimal normal force per contact, N,
    or a function of t_phase; R_ref (3, 3) attitude held (None: the attitude at the start);
    pos_ref (3,) position held (None: free); thrusting: contact loss and clipping are scored;
    rehold: the hold points become the pads' positions at the start; observer: an external-force
    observer opposes a load (disturbance tests); attitude, riders: a turning debris
    (sim/tumble_phases.py); clock_start (s): the phase clock at the start (a flight that goes
    on with a phase: accel and the actuation see the phase's time); dv_start (3,) m/s: the dv
    the phase had measured before (None: zero)."""

    kind: PhaseKind
    accel: Callable | None = None
    f_min: float | Callable = 0.0
    R_ref: np.ndarray | None = None
    pos_ref: np.ndarray | None = None
    thrusting: bool = False
    rehold: bool = False
    observer: bool = False
    attitude: Callable | None = None  # (seen Kinematics, t_phase) -> (3,) body torque, instead of holding R_ref
    riders: bool = False  # the agents follow their own acceleration on the turning debris
    clock_start: float = 0.0
    dv_start: np.ndarray | None = None


@dataclass(frozen=True)
class DriftFlight:
    """No thrust, no torque."""

    kind: PhaseKind = PhaseKind.DRIFT


def fly(sim, name: str, duration: float, flight, into: PhaseStats | None = None) -> PhaseStats:
    """Fly ``flight`` for ``duration`` s (fewer when an approach ends early or the simulation
    diverges) as phase ``name`` (a label: logs, LP counts); ``into``: the stats of the phase this
    flight goes on with (its measurements are appended; thrust impulse and clipping go on)."""
    if into is None:
        stats = PhaseStats(name, sim.time)
        stats.clipped = np.zeros(sim.agent_count, int)
        stats.thrust_impulse = np.zeros(sim.agent_count)
    else:
        stats = into
    sim.begin_phase(flight.kind, getattr(flight, "clock_start", 0.0))
    lp0 = sim.allocator.solves if sim.allocator is not None else 0
    log_t0 = sim.stepper.steps * sim.stepper.dt
    ticks = int(np.ceil(duration / (sim.stepper.ticks_per_control * sim.stepper.dt) - 1e-9))
    if isinstance(flight, DriftFlight):
        _drift(sim, stats, ticks)
    elif isinstance(flight, ApproachFlight):
        _approach(sim, stats, ticks, flight)
    else:
        _hold(sim, stats, ticks, flight)
    if stats.unstable is not None:
        return stats
    stats.t1 = sim.time
    if sim.log is not None:
        sim.log.span(name, log_t0, sim.stepper.steps * sim.stepper.dt)
    if sim.allocator is not None:
        sim.lp_by_phase[name] = sim.lp_by_phase.get(name, 0) + sim.allocator.solves - lp0
    return stats


def _drift(sim, stats: PhaseStats, ticks: int) -> None:
    stepper = sim.stepper
    t_start = sim.time
    zero = np.zeros((sim.agent_count, 3))
    for _ in range(ticks):
        truth = stepper.kinematics()
        sim._apply(truth, zero, zero)
        stats.times.append(sim.time - t_start)
        stats.ticks += 1
        stepper.advance_free()


def _tick_end(sim, stats: PhaseStats, truth, thrust, dmin: float, ok: bool, slip) -> bool:
    """The bookkeeping every controlled tick shares; -> False when the simulation diverged."""
    stats.infeasible.append(not ok)
    if not ok:
        stats.alloc_infeasible += 1
    if dmin < 0.0:
        stats.max_penetration = max(stats.max_penetration, -dmin)
    stepper = sim.stepper
    why = stepper.instability(dmin)
    if why is not None:
        stats.unstable = why
        return False
    mon = sim.collisions
    if mon is not None and mon.due():  # agent bodies vs each other and the debris mesh, at a low rate
        hits = mon.check(sim.data, (truth.agent_position - truth.debris_position) @ truth.debris_rotation,
                         sim.time - stats.t0)
        if hits:
            stats.collisions.extend(hits)
            return False
    K = stepper.ticks_per_control
    if sim.log is not None and (stepper.steps // K) % sim.log_every == 0:
        # log time = all simulated time so far (each disturbance test restarts the sim clock)
        if slip is None:
            off = truth.pad_body - sim.grasp.hold_b
            slip = np.sqrt((off * off).sum(axis=1))
        sim.log.add(stepper.steps * stepper.dt, stats.name, truth, thrust, sim.contact_forces(), slip,
                    stepper.impulse * stepper.dt / sim.debris_mass, sim.agents.max_thrust)
    stats.ticks += 1
    stepper.advance()
    return True


def _approach(sim, stats: PhaseStats, ticks: int, flight: ApproachFlight) -> None:
    stepper, ctrl, gp, sensing = sim.stepper, sim.controller, sim.grasp, sim.sensing
    t_start = sim.time
    R_ref = sim.data.xmat[sim.scene.debris_body].reshape(3, 3).copy()
    settle_until = None
    tick_dt = stepper.tick_dt
    apply = sim._apply
    # the last MuJoCo contact of each pad: where a pad the force sensor finds pressed touched (a
    # pressed pad's contact flickers at sub-micron separations: ContactQuery.touching)
    last_pos = np.full((sim.agent_count, 3), np.nan)
    last_nrm = np.full((sim.agent_count, 3), np.nan)
    for _ in range(ticks):
        tp = sim.time - t_start
        sensing.begin_tick(sim.time)
        truth = stepper.kinematics()
        present, dist, cpos, cnrm = sim.contact_query.contacts()
        dmin = float(dist.min())  # inf where no pad touches
        first = present & np.isnan(gp.touch_speed)  # the pad's first true contact: its speed (a score)
        if np.any(first):
            gp.touch_speed[first] = -np.einsum("nd,nd->n", truth.pad_velocity[first], cnrm[first])
        last_pos[present], last_nrm[present] = cpos[present], cnrm[present]
        new = sensing.pads_in_contact(present, stepper.pad_force, truth.agent_rotation[:, :, 2]) & ~gp.touched
        if np.any(new):
            gp.touched |= new
            gp.hold_b[new] = truth.pad_body[new]
            pos, nrm = last_pos[new], last_nrm[new]
            none = np.isnan(pos[:, 0])  # pressed by its sensor, no contact seen yet: the pad under its centre
            if np.any(none):
                n_w = gp.normal_b[new][none] @ truth.debris_rotation.T
                pos[none] = truth.pad_world[new][none] - n_w * sim.agents.pad_radius
                nrm[none] = n_w
            pts, nrms = sensing.touchdown(pos, nrm)
            seen = sensing.kinematics(truth)
            gp.touch_point_b[new] = (pts - seen.debris_position) @ seen.debris_rotation
            gp.touch_normal_b[new] = nrms @ seen.debris_rotation
        if flight.stop_when_touched and gp.touched.all():
            if settle_until is None:
                settle_until = tp + APPROACH_SETTLE
            elif tp >= settle_until:
                break
        seen = sensing.kinematics(truth)
        thrust = ctrl.approach_command(seen, tp, flight.plan)
        thrust, _, t_norm = saturate_norm(thrust, sim.agents.max_thrust)
        torque = ctrl.attitude_torques(seen, thrust, holding=False, all_touched=False)
        apply(truth, thrust, torque)
        if sim.thrusters is not None:
            t_norm = sim.thrusters.equivalent_thrust  # propellant flow as main-engine thrust
        sim.last_thrust = thrust
        stats.times.append(tp)
        stats.impulse_series.append(stepper.impulse.copy())
        slip = free_tick(stats, truth.pad_body, gp.hold_b, truth.debris_rotation, R_ref, truth.debris_rate, t_norm,
                         tick_dt)
        if not _tick_end(sim, stats, truth, thrust, dmin, True, slip):
            return


def _hold(sim, stats: PhaseStats, ticks: int, flight: HoldFlight) -> None:
    stepper, ctrl, gp, sensing = sim.stepper, sim.controller, sim.grasp, sim.sensing
    n = sim.agent_count
    tick_dt = stepper.tick_dt
    loss_ticks = max(1, int(np.ceil(sim.contact_loss_time / tick_dt)))
    R_ref = flight.R_ref
    if R_ref is None:
        R_ref = sim.data.xmat[sim.scene.debris_body].reshape(3, 3).copy()
    zero3 = np.zeros(3)
    t_start = sim.time - flight.clock_start
    imp = stepper.impulse
    imp0 = imp.copy()
    if flight.rehold:
        gp.hold_b = stepper.kinematics().pad_body
    all_touched = bool(gp.touched.all())  # fixed outside the approach
    present_ext = np.zeros(n + 1, bool)  # [n]: contacts of no pad (ContactQuery.presence)
    present = present_ext[:n]  # a view
    pads, rots, rates, t_norms, presents = [], [], [], [], []  # per tick (measure.hold_metrics)
    dv_per_imp = stepper.dt / sim.debris_mass
    accel, f_min, observer, thrusting = flight.accel, flight.f_min, flight.observer, flight.thrusting
    f_min_of_t = callable(f_min)
    apply = sim._apply
    # the loop's lookups once (a control tick is some 150 us of Python against MuJoCo's 130-250:
    # each attribute chain here is a few tenths of a microsecond, scripts/tick_parts.py)
    kinematics, presence, observe, cw_of = stepper.kinematics, sim.contact_query.presence, sensing.observe, stepper.cw_debris
    begin_tick = sensing.begin_tick
    hold_command, attitude_torques = ctrl.hold_command, ctrl.attitude_torques
    max_thrust, thrusters, pos_ref, riders, attitude = sim.agents.max_thrust, sim.thrusters, flight.pos_ref, flight.riders, flight.attitude
    dv_start = flight.dv_start
    times, impulses, positions = stats.times.append, stats.impulse_series.append, stats.positions.append
    for _ in range(ticks):
        now = stepper.time  # (sim.time)
        tp = now - t_start
        begin_tick(now)
        truth = kinematics()
        dmin = presence(present_ext)
        # what the controller sees, in one call (sensing.observe: the kinematics, the dv where a burn
        # asks for it, the pads pressed, the debris' accelerations; the draws in that order)
        if accel is None:
            dv = None
        elif dv_start is None:
            dv = (imp - imp0) * dv_per_imp
        else:
            dv = dv_start + (imp - imp0) * dv_per_imp
        seen, dv, pressed, lin_seen, ang_seen = observe(truth, dv, present, stepper.pad_force, stepper.debris_accel,
                                                        stepper.debris_angular_accel)
        cw_debris = cw_of(seen)
        a_w = zero3 if accel is None else accel(tp, dv)
        fm = f_min(tp) if f_min_of_t else f_min
        thrust, ok = hold_command(seen, a_w, fm, R_ref, pos_ref, observer, pressed, cw_debris, lin_seen, ang_seen,
                                  None if attitude is None else attitude(seen, tp), riders)
        thrust, clipped, t_norm = saturate_norm(thrust, max_thrust)
        torque = attitude_torques(seen, thrust, holding=True, all_touched=all_touched)
        apply(truth, thrust, torque)
        if thrusters is not None:
            t_norm = thrusters.equivalent_thrust  # propellant flow as main-engine thrust
            clipped = clipped | thrusters.clipped  # a thruster at its own limit
        sim.last_thrust = thrust
        times(tp)
        impulses(imp.copy())
        pads.append(truth.pad_body)
        positions(truth.debris_position)
        rots.append(truth.debris_rotation)
        rates.append(truth.debris_rate)
        t_norms.append(t_norm)
        if thrusting:
            presents.append(present.copy())
            stats.clipped += clipped
        if not _tick_end(sim, stats, truth, thrust, dmin, ok, None):
            return
    stats.attitudes.extend(rots)
    if pads:
        off = hold_metrics(stats, gp.hold_b, pads, rots, rates, t_norms, R_ref, tick_dt, observer)
        if presents:
            contact_loss(stats, off, presents, gp.normal_b, loss_ticks, tick_dt)
