"""Rerun recording of a validation run (``validate --record run.rrd``).

Takes the plain-array :class:`graspdebris.sim.simlog.SimLog` (the simulation never imports
rerun) and the report dict. Entities (world = Hill frame, metres):

* ``world/debris`` (transform on the ``sim_time`` timeline) with static children
  ``mesh`` (the debris mesh, body frame) and ``hulls/<k>`` (the CoACD hulls MuJoCo collides);
* ``world/agents/<i>`` (transform) with a static body sphere and pad;
* ``world/contact_forces`` and ``world/thrust`` arrows at the pads / agent centres (N, scaled);
* time series ``plots/slip/agent_<i>`` (mm), ``plots/rotation_rate`` (deg/s), ``plots/dv``
  (m/s), ``plots/thrust_use/agent_<i>`` (fraction of max thrust), ``plots/phase`` (index);
* ``phases`` text markers at each phase start, ``report`` (the verdict and failures).

Series and transforms go out as columns (``send_columns``); the blueprint puts the 3D view
beside the plots. The file is written to a temporary name and renamed when complete.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr

from .recording import write_recording
import rerun.blueprint as rrb

from ..geometry.frames import wxyz_to_xyzw

_AGENT_COLORS = [(60, 120, 230), (230, 120, 40), (60, 200, 90), (220, 60, 160), (160, 100, 230), (40, 200, 200),
                 (230, 200, 40), (140, 140, 140), (250, 90, 90), (90, 250, 160), (90, 160, 250), (200, 160, 90)]


def _sphere(radius: float, center=(0.0, 0.0, 0.0)):
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=2, radius=radius)
    return np.asarray(s.vertices) + np.asarray(center), np.asarray(s.faces)


def _time(times) -> list:
    return [rr.TimeColumn("sim_time", duration=np.asarray(times, float))]


def _log(rec: rr.RecordingStream, log, report: dict) -> None:
    t = log.times
    k = len(t)
    n = log.agent_pos.shape[1] if k else 0
    # static geometry
    rec.log("world/debris/mesh", rr.Mesh3D(vertex_positions=log.mesh_vertices, triangle_indices=log.mesh_faces,
                                           albedo_factor=(180, 180, 190, 255)), static=True)
    for h, (v, f) in enumerate(zip(log.hull_vertices, log.hull_faces)):
        rng = np.random.default_rng(h)
        col = tuple(int(x) for x in rng.integers(80, 230, 3)) + (120,)
        rec.log(f"world/debris/hulls/{h:03d}", rr.Mesh3D(vertex_positions=v, triangle_indices=f, albedo_factor=col),
                static=True)
    bv, bf = _sphere(log.body_radius)
    pv, pf = _sphere(log.pad_radius, (0.0, 0.0, log.body_radius))
    for i in range(n):
        c = _AGENT_COLORS[i % len(_AGENT_COLORS)]
        rec.log(f"world/agents/{i}/body", rr.Mesh3D(vertex_positions=bv, triangle_indices=bf, albedo_factor=c + (255,)),
                static=True)
        rec.log(f"world/agents/{i}/pad", rr.Mesh3D(vertex_positions=pv, triangle_indices=pf,
                                                   albedo_factor=(250, 160, 40, 255)), static=True)
    rec.log("report", rr.TextDocument(_report_text(report), media_type=rr.MediaType.MARKDOWN), static=True)
    if k == 0:
        return
    idx = _time(t)
    # transforms
    rec.send_columns("world/debris", indexes=idx,
                     columns=rr.Transform3D.columns(translation=log.debris_pos, quaternion=wxyz_to_xyzw(log.debris_quat)))
    for i in range(n):
        rec.send_columns(f"world/agents/{i}", indexes=idx,
                         columns=rr.Transform3D.columns(translation=log.agent_pos[:, i],
                                                        quaternion=wxyz_to_xyzw(log.agent_quat[:, i])))
    # arrows (n per sample): contact forces on the debris at the pads, thrust at the agent centres
    fmax = max(float(np.max(np.linalg.norm(log.contact_force, axis=2))), 1e-9)
    tmax = max(float(np.max(np.linalg.norm(log.thrust, axis=2))), 1e-9)
    scale_f = 1.0 / fmax
    scale_t = 1.0 / tmax
    lengths = [n] * k
    rec.send_columns("world/contact_forces", indexes=idx,
                     columns=rr.Arrows3D.columns(origins=log.pad_pos.reshape(-1, 3),
                                                 vectors=(log.contact_force * scale_f).reshape(-1, 3)).partition(lengths))
    rec.send_columns("world/thrust", indexes=idx,
                     columns=rr.Arrows3D.columns(origins=log.agent_pos.reshape(-1, 3),
                                                 vectors=(-log.thrust * scale_t).reshape(-1, 3)).partition(lengths))
    rec.log("world/contact_forces", rr.Arrows3D.from_fields(colors=[(240, 60, 60)]), static=True)
    rec.log("world/thrust", rr.Arrows3D.from_fields(colors=[(60, 180, 255)]), static=True)
    # time series
    for i in range(n):
        c = _AGENT_COLORS[i % len(_AGENT_COLORS)]
        rec.log(f"plots/slip/agent_{i}", rr.SeriesLines(colors=[c], names=[f"agent {i}"]), static=True)
        rec.send_columns(f"plots/slip/agent_{i}", indexes=idx, columns=rr.Scalars.columns(scalars=1000 * log.slip[:, i]))
        rec.log(f"plots/thrust_use/agent_{i}", rr.SeriesLines(colors=[c], names=[f"agent {i}"]), static=True)
        rec.send_columns(f"plots/thrust_use/agent_{i}", indexes=idx,
                         columns=rr.Scalars.columns(scalars=log.thrust_use[:, i]))
    rec.log("plots/rotation_rate", rr.SeriesLines(names=["debris rate (deg/s)"]), static=True)
    rec.send_columns("plots/rotation_rate", indexes=idx, columns=rr.Scalars.columns(scalars=np.degrees(log.rate)))
    rec.log("plots/dv", rr.SeriesLines(names=["dv from contact impulse (m/s)"]), static=True)
    rec.send_columns("plots/dv", indexes=idx, columns=rr.Scalars.columns(scalars=log.dv))
    rec.log("plots/phase", rr.SeriesLines(names=["phase index"]), static=True)
    rec.send_columns("plots/phase", indexes=idx, columns=rr.Scalars.columns(scalars=log.phase.astype(float)))
    # phase markers
    for name, t0, t1 in log.phase_spans:
        rec.set_time("sim_time", duration=t0)
        rec.log("phases", rr.TextLog(f"{name} starts ({t1 - t0:.1f} s simulated)", level=rr.TextLogLevel.INFO))


def _report_text(rep: dict) -> str:
    lines = [f"# Validation: {'PASSED' if rep.get('passed') else 'FAILED'}", ""]
    for b in rep.get("burns", []):
        lines.append(f"* **{b['name']}**: dv {b['delta_v_achieved']:.4g} / {b['delta_v_target']:.4g} m/s, "
                     f"max slip {1000 * b['max_slip_m']:.3g} mm, rotation {b['max_rotation_deg']:.3g} deg"
                     + (" (extrapolated)" if b.get("extrapolated") else ""))
    d = rep.get("disturbance_tests", [])
    if d:
        lines.append(f"* disturbance tests held: {sum(x['held'] for x in d)}/{len(d)}")
    for f in rep.get("failures", []):
        lines.append(f"* failed: {f}")
    return "\n".join(lines)


def _blueprint(n: int) -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="world", name="formation"),
                rrb.TextDocumentView(origin="report", name="report"),
                row_shares=[3, 1],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="plots/slip", name="slip per agent (mm)"),
                rrb.TimeSeriesView(origin="plots/rotation_rate", name="debris rotation rate (deg/s)"),
                rrb.TimeSeriesView(origin="plots/dv", name="dv (m/s)"),
                rrb.TimeSeriesView(origin="plots/thrust_use", name="thrust use (fraction of max)"),
                rrb.TextLogView(origin="phases", name="phases"),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=True,
    )


def record_validation(path: str | Path, log, report: dict) -> None:
    """Write the recording of one validation run to ``path`` (.rrd)."""
    n_agents = log.agent_pos.shape[1] if len(log.times) else 0
    write_recording(path, lambda rec: _log(rec, log, report), "graspdebris_validate", _blueprint(n_agents))
