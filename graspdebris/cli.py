"""Command-line interface: parse, call one library function, print or save.

Errors: a library GraspDebrisError becomes one line ``Error: ...`` on stderr and exit code
1 (UsageError: 2), here in ``_handle``; nothing else in the package prints or exits.
"""

from __future__ import annotations

import functools
import os
import sys
from enum import Enum
from pathlib import Path
from typing import Optional

import typer

from .errors import FormationError, GraspDebrisError, UsageError

app = typer.Typer(
    name="graspdebris",
    help="Plan and validate multi-agent grasps of space debris.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def _root() -> None:
    """Plan and validate multi-agent grasps of space debris."""


class Units(str, Enum):
    m = "m"
    cm = "cm"
    mm = "mm"


def _err(msg: str) -> None:
    typer.echo(f"Error: {msg}", err=True)


def _handle(fn):
    """Turn library errors into one stderr line and an exit code; never a traceback."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except typer.Exit:
            raise
        except UsageError as e:
            _err(str(e))
            raise typer.Exit(2)
        except GraspDebrisError as e:
            _err(str(e).splitlines()[0] if str(e) else type(e).__name__)
            raise typer.Exit(1)
        except KeyboardInterrupt:
            _err("interrupted")
            raise typer.Exit(130)
        except MemoryError:
            _err("out of memory")
            raise typer.Exit(1)
        except Exception as e:  # a bug: still one line, no traceback (GRASPDEBRIS_DEBUG=1 shows it)
            if os.environ.get("GRASPDEBRIS_DEBUG"):
                raise
            _err(f"internal error ({type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''})")
            raise typer.Exit(1)

    return wrapper


def _warn(lines) -> None:
    for w in lines:
        typer.echo(f"Warning: {w}", err=True)


def _config(config: Optional[Path], overrides: dict | None = None, base: dict | None = None):
    from .config import load_config

    return load_config(config, overrides=overrides, base=base)


def _grasp_overrides(mu: Optional[float], edges: Optional[int]) -> dict:
    g = {}
    if mu is not None:
        g["friction"] = mu
    if edges is not None:
        g["cone_edges"] = edges
    return {"grasp": g} if g else {}


def _fmt(x) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return "inf" if x == float("inf") else f"{x:.6g}"
    return str(x)


def metrics_table(m: dict) -> str:
    """Readable table of a metrics object."""
    rows = [
        ("force closure", _fmt(m["force_closure"])),
        ("form closure", _fmt(m["form_closure"])),
        ("epsilon L1", _fmt(m["epsilon"]["l1"])),
        ("epsilon Linf", _fmt(m["epsilon"]["linf"])),
        ("volume L1", _fmt(m["volume"]["l1"])),
        ("volume Linf", _fmt(m["volume"]["linf"])),
        ("task quality L1", _fmt(m["task_quality"]["l1"])),
        ("task quality Linf", _fmt(m["task_quality"]["linf"])),
    ]
    d = m["disturbance_rejection"]
    names = {(0, 1, 0): "+y", (0, -1, 0): "-y", (1, 0, 0): "+x", (-1, 0, 0): "-x"}
    for e, f in zip(d["directions"], d["f_star"]):
        key = tuple(int(round(x)) for x in e)
        rows.append((f"f* {names.get(key, str(e))} ({d['gws']})", _fmt(f)))
    rows.append((f"disturbance objective ({d['gws']})", _fmt(d["objective"])))
    rows.append(("rho (m)", _fmt(m["rho"])))
    rows.append(("contacts", _fmt(m["n_contacts"])))
    w = max(len(r[0]) for r in rows)
    return "\n".join(f"  {k:<{w}}  {v}" for k, v in rows)


@app.command()
@_handle
def score(
    mesh: Path = typer.Argument(..., help="Debris mesh (STL, OBJ, PLY, GLB/GLTF, OFF)."),
    formation: Path = typer.Argument(..., help="Formation JSON ({'contacts': [...]}) or a plan file."),
    config: Optional[Path] = typer.Option(None, "--config", help="TOML config overriding the defaults."),
    mu: Optional[float] = typer.Option(None, "--mu", help="Friction coefficient (overrides [grasp] friction)."),
    edges: Optional[int] = typer.Option(None, "--edges", help="Friction-cone edges (overrides [grasp] cone_edges)."),
    index: int = typer.Option(0, "--index", help="Formation index when FORMATION is a plan."),
    units: Units = typer.Option(Units.m, "--units", help="Units of the mesh file."),
    scale: float = typer.Option(1.0, "--scale", help="Extra scale factor for the mesh."),
    record: Optional[Path] = typer.Option(None, "--record", help="Write a Rerun recording (.rrd)."),
    json_out: bool = typer.Option(False, "--json", help="Print one JSON object on stdout."),
):
    """Score a formation: force closure, epsilon (L1, Linf), volumes, task quality, disturbance rejection."""
    from .geometry import load_debris, project_contacts
    from .grasp.quality import score_formation
    from .io import dumps, load_formation

    form, plan = load_formation(formation, index)
    base = plan.get("config") if plan else None
    if plan:
        units_v = plan.get("units", units.value)
        scale_v = float(plan.get("scale", scale))
    else:
        units_v, scale_v = units.value, scale
    cfg = _config(config, _grasp_overrides(mu, edges), base=base)
    debris = load_debris(mesh, cfg, units_v, scale_v if not (plan and cfg.get("debris", "size")) else 1.0)
    _warn(debris.warnings)
    if plan and plan.get("mesh_sha256") and plan["mesh_sha256"] != debris.sha256:
        raise FormationError(f"{mesh}: not the plan's mesh (sha256 {debris.sha256[:12]}... vs the plan's "
                             f"{str(plan['mesh_sha256'])[:12]}..., planned on {plan.get('mesh')})")
    try:
        pos, nrm, _ = project_contacts(debris, form.positions, form.normals)
    except FormationError as e:
        raise FormationError(f"{formation}: {e}") from None
    metrics = score_formation(debris, pos, nrm, cfg)
    if record is not None:
        from .viz import record_score

        record_score(record, debris, pos, nrm, metrics, cfg)
    if json_out:
        typer.echo(dumps(metrics))
    else:
        typer.echo(f"{mesh}: {len(pos)} contacts, mu {cfg['grasp']['friction']}, {cfg['grasp']['cone_edges']} edges")
        typer.echo(metrics_table(metrics))


# --- commands added by the planner, validation and scenario modules follow ---------------


def _parse_agents(agents: str) -> int | None:
    """``--agents N`` (2..12) or ``auto`` (None). UsageError otherwise."""
    if agents.strip().lower() == "auto":
        return None
    try:
        n = int(agents)
    except ValueError:
        raise UsageError(f"--agents {agents!r}: must be an integer 2..12 or 'auto'") from None
    if not 2 <= n <= 12:
        raise UsageError(f"--agents {n}: must be between 2 and 12 (or 'auto')")
    return n


def plan_summary(plan: dict, output: Path) -> str:
    """Readable summary of a plan dict."""
    s = plan["search"]
    lines = [
        f"{plan['mesh']}: {s['agents']} agents, objective {plan['objective']}, seed {plan['seed']}",
        f"  candidates {s['candidates']} ({s['feasible_candidates']} feasible"
        + (", rejected: " + ", ".join(f"{k} {v}" for k, v in s["rejected"].items()) if s["rejected"] else "")
        + f"), {s['evaluations']} exact evaluations, {s['seconds']:.1f} s ({s['stopped']})",
    ]
    for i, f in enumerate(plan["formations"]):
        m, b = f["metrics"], f["burn_forces"]
        lines.append(
            f"  #{i}: objective {_fmt(s['objective_values'][i])}  closure {_fmt(m['force_closure'])}  "
            f"eps L1 {_fmt(m['epsilon']['l1'])}  eps Linf {_fmt(m['epsilon']['linf'])}  "
            f"task Linf {_fmt(m['task_quality']['linf'])}  max accel {_fmt(b['max_acceleration'])} m/s^2"
            f"{'' if b['fits_max_thrust'] else ' (exceeds max thrust)'}"
        )
    lines.append(f"  written to {output}")
    return "\n".join(lines)


@app.command()
@_handle
def plan(
    mesh: Optional[Path] = typer.Argument(None, help="Debris mesh (omit with --scenario)."),
    agents: str = typer.Option(None, "--agents", help="Number of agents 2..12, or 'auto' ([planner] agents_range)."),
    objective: Optional[str] = typer.Option(
        None, "--objective", help="epsilon_l1, epsilon_linf, task, disturbance, acceleration or weighted."
    ),
    config: Optional[Path] = typer.Option(None, "--config", help="TOML config overriding the defaults."),
    seed: Optional[int] = typer.Option(None, "--seed", help="Random seed ([planner] seed)."),
    top: Optional[int] = typer.Option(None, "--top", help="Distinct formations kept ([planner] top)."),
    output: Path = typer.Option(Path("plan.json"), "--output", "-o", help="Plan file to write."),
    json_out: bool = typer.Option(False, "--json", help="Print the plan as JSON on stdout."),
    units: Optional[Units] = typer.Option(None, "--units", help="Units of the mesh file (default m)."),
    scale: Optional[float] = typer.Option(None, "--scale", help="Extra scale factor for the mesh."),
    time_limit: Optional[float] = typer.Option(None, "--time-limit", help="Search time bound, s."),
    max_evaluations: Optional[int] = typer.Option(
        None, "--max-evaluations", help="Exact metric evaluations bound (deterministic)."
    ),
    record: Optional[Path] = typer.Option(None, "--record", help="Write a Rerun recording (.rrd)."),
    allow_open: bool = typer.Option(False, "--allow-open", help="Write the best formation even without force closure."),
    scenario: Optional[str] = typer.Option(None, "--scenario", help="Bundled scenario (mesh, config, units)."),
):
    """Plan the best formations of N free-flying agents on a debris mesh; write plan.json."""
    from .geometry import load_debris
    from .io import write_json
    from .planner.objectives import check_objective
    from .planner.plan import plan_formations

    n_agents = _parse_agents(agents) if agents is not None else 0
    if objective is not None:
        check_objective(objective)
    if top is not None and not 1 <= top <= 100:
        raise UsageError(f"--top {top}: must be between 1 and 100")
    if max_evaluations is not None and max_evaluations < 1:
        raise UsageError(f"--max-evaluations {max_evaluations}: must be >= 1")
    if time_limit is not None and not time_limit > 0:
        raise UsageError(f"--time-limit {time_limit}: must be > 0")
    base = None
    units_v, scale_v = "m", 1.0
    if scenario is not None:
        import tomllib

        from .scenarios import get_scenario

        sc = get_scenario(scenario)
        with open(sc.config, "rb") as fh:
            base = tomllib.load(fh)
        units_v, scale_v = sc.units, sc.scale
        if mesh is None:
            mesh = sc.mesh
    if mesh is None:
        raise UsageError("give a MESH or --scenario NAME")
    units_v = units.value if units is not None else units_v
    scale_v = scale if scale is not None else scale_v
    pl = {k: v for k, v in (("objective", objective), ("seed", seed), ("top", top), ("time_limit", time_limit),
                            ("max_evaluations", max_evaluations)) if v is not None}
    ov = {"planner": pl} if pl else {}
    if n_agents:
        ov["agents"] = {"count": n_agents}
    cfg = _config(config, ov, base=base)
    debris = load_debris(mesh, cfg, units_v, scale_v)
    _warn(debris.warnings)
    from rich.console import Console

    console = Console(stderr=True)
    if json_out or not console.is_terminal:  # a bar only on a terminal, never with --json
        result = plan_formations(debris, cfg, auto_agents=n_agents is None, allow_open=allow_open)
    else:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                      console=console, transient=True) as bar:
            tasks: dict = {}

            def progress(stage: str, done: int, total: int) -> None:
                if stage not in tasks:
                    label = "coarse search" if stage == "coarse" else "exact evaluations"
                    tasks[stage] = bar.add_task(label, total=total)
                bar.update(tasks[stage], completed=done, total=total)

            result = plan_formations(debris, cfg, auto_agents=n_agents is None, allow_open=allow_open,
                                     progress=progress)
    data = result.plan.to_json()
    write_json(output, data)
    if record is not None:
        from .viz import record_plan

        record_plan(record, debris, result, cfg)
    if json_out:
        from .io import dumps

        typer.echo(dumps(data))
    else:
        typer.echo(plan_summary(data, output))



def validation_summary(rep: dict) -> str:
    """Readable summary of a validation report dict."""
    lines = [f"{rep['plan']} formation {rep['formation_index']}: {'PASSED' if rep['passed'] else 'FAILED'}"
             + ("" if rep["completed"] else " (run stopped early)")]
    for b in rep["burns"]:
        ex = " (extrapolated)" if b["extrapolated"] else ""
        lines.append(
            f"  {b['name']}: dv {b['delta_v_achieved']:.4g}/{b['delta_v_target']:.4g} m/s{ex}, "
            f"{b['duration_s']:.0f} s ({b['simulated_s']:.0f} s simulated), accel {b['acceleration']:.3g} m/s^2, "
            f"max slip {1000 * b['max_slip_m']:.3g} mm, rotation {b['max_rotation_deg']:.3g} deg, "
            f"contacts lost {b['contacts_lost']}, clipped {100 * b['saturation']:.2g}%")
    c = rep.get("coast")
    if c:
        lines.append(f"  coast: {c['total_s'] / 3600:.2f} h ({c['simulated_s']:g} s simulated, rest analytic), "
                     f"max slip {1000 * c['max_slip_m']:.3g} mm")
    d = rep["disturbance_tests"]
    if d:
        lines.append(f"  disturbance tests: {sum(x['held'] for x in d)}/{len(d)} held")
    if rep["propellant_kg"]:
        lines.append(f"  propellant per agent: {', '.join(f'{x:.3g}' for x in rep['propellant_kg'])} kg")
    s = rep["sim"]
    lines.append(f"  sim: {s['steps']} steps, {s['simulated_s']:.0f} s simulated in {s['wall_s']:.1f} s, "
                 f"{s['hulls']} hulls ({s['hull_method']}{', cached' if s['hull_cache_hit'] else ''})")
    for f in rep["failures"]:
        lines.append(f"  failed: {f}")
    for n in rep.get("notes", ()):
        lines.append(f"  note: {n}")
    return "\n".join(lines)


@app.command()
@_handle
def validate(
    plan_file: Path = typer.Argument(..., metavar="PLAN", help="plan.json written by 'graspdebris plan'."),
    index: int = typer.Option(0, "--index", help="Formation index in the plan (0 = best)."),
    config: Optional[Path] = typer.Option(None, "--config", help="TOML config over the plan's config."),
    output: Path = typer.Option(Path("report.json"), "--output", "-o", help="Report file to write."),
    record: Optional[Path] = typer.Option(None, "--record", help="Write a Rerun recording (.rrd)."),
    export_scene: Optional[Path] = typer.Option(None, "--export-scene", help="Write the MuJoCo scene (MJCF)."),
    json_out: bool = typer.Option(False, "--json", help="Print the report as JSON on stdout."),
    strict: bool = typer.Option(False, "--strict", help="Exit 1 when the validation fails."),
    snapshot: Optional[Path] = typer.Option(None, "--snapshot", help="PNG of the formation at contact and after burn 1."),
    mesh: Optional[Path] = typer.Option(None, "--mesh", help="The plan's mesh moved here (sha256 must match)."),
):
    """Fly a planned formation through approach, burns, coast and disturbance tests in MuJoCo; score it."""
    from .io import dumps, load_plan, write_json

    if index < 0:
        raise UsageError(f"--index {index}: must be >= 0")
    for opt_name, p, ext in (("--record", record, ".rrd"), ("--snapshot", snapshot, ".png")):
        if p is not None and p.suffix.lower() != ext:
            raise UsageError(f"{opt_name} {p}: must end in {ext}")
    if snapshot is not None:
        os.environ.setdefault("MUJOCO_GL", "egl")
    plan_d = load_plan(plan_file)
    cfg = _config(config, base=plan_d["config"])
    from .sim.validate import ValidateOptions, run_validation

    opts = ValidateOptions(plan_path=str(plan_file), mesh_path=str(mesh) if mesh else None, record=record is not None,
                           snapshot=snapshot is not None, export_scene=str(export_scene) if export_scene else None)
    if json_out:
        run = run_validation(plan_d, index, cfg, opts)
    else:
        from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

        with Progress(SpinnerColumn(), TextColumn("{task.description}"), TimeElapsedColumn(),
                      transient=True) as bar:
            task = bar.add_task("validate: preparing (CoACD hulls)")
            run = run_validation(plan_d, index, cfg, opts,
                                 progress=lambda name: bar.update(task, description=f"validate: {name}"))
    rep = run.report.to_json()
    write_json(output, rep)
    if record is not None and run.log is not None:
        from .viz import record_validation

        record_validation(record, run.log, rep)
    if snapshot is not None and run.images:
        from .sim.render import side_by_side, write_png

        write_png(snapshot, side_by_side([im for _, im in run.images]))
    if json_out:
        typer.echo(dumps(rep))
    else:
        typer.echo(validation_summary(rep))
        extra = [str(output)] + [str(p) for p in (record, snapshot) if p is not None]
        if export_scene is not None:
            extra.append(str(export_scene))
        typer.echo(f"  written: {', '.join(extra)}")
    if strict and not rep["passed"]:
        raise typer.Exit(1)


def scenarios_table(rows: list[dict]) -> str:
    """Readable table of ``Scenario.summary()`` rows."""
    head = ("name", "debris", "agents", "mesh", "description")
    body = []
    for r in rows:
        mass = r["mass_kg"]
        debris = "-" if mass is None else (f"{mass / 1000:.3g} t" if mass >= 1000 else f"{mass:.3g} kg")
        agents = f"{r['agents']} x {r['agent_max_thrust_n']:g} N, {r['agent_mass_kg']:g} kg"
        mesh = Path(r["mesh"]).name + ("" if r["units"] == "m" else f" ({r['units']})")
        body.append((r["name"] + (" *" if r["default"] else ""), debris, agents, mesh, r["description"]))
    w = [max(len(x[i]) for x in [head] + body) for i in range(4)]
    lines = ["  ".join(h.ljust(w[i]) if i < 4 else h for i, h in enumerate(row)).rstrip() for row in [head] + body]
    lines.insert(1, "  ".join("-" * w[i] for i in range(4)) + "  " + "-" * 11)
    lines.append("* default scenario (graspdebris demo); use one with --scenario NAME on plan, validate and demo")
    return "\n".join(lines)


@app.command()
@_handle
def scenarios(
    json_out: bool = typer.Option(False, "--json", help="Print the scenarios as a JSON list on stdout."),
):
    """List the bundled scenarios (debris mesh, real mass and agents; use one with --scenario NAME)."""
    from .io import dumps
    from .scenarios import list_scenarios

    rows = [sc.summary() for sc in list_scenarios()]
    if json_out:
        typer.echo(dumps(rows))
    else:
        typer.echo(scenarios_table(rows))


def main() -> None:
    app()


if __name__ == "__main__":
    main()
