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

from .errors import GraspDebrisError, UsageError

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
    pos, nrm, _ = project_contacts(debris, form.positions, form.normals)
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


def main() -> None:
    app()


if __name__ == "__main__":
    main()
