"""A sweep under a burn window too short to settle says so (old plans carry the old 5 s default)."""

from __future__ import annotations

from graspdebris.config import load_config
from graspdebris.robust.sweep import SETTLED_WINDOW, format_sweep, run_sweep, sweep_config


def holds(job):
    return {"passed": True, "failures": []}


def test_short_window_is_flagged(cube_path):
    contacts = [{"position": p, "normal": p} for p in ([1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, 0, -1.0])]
    plan = {"version": 1, "mesh": str(cube_path), "mesh_sha256": "", "units": "m", "scale": 1.0,
            "config": load_config().to_dict(), "formations": [{"contacts": contacts}]}
    default = sweep_config(plan)
    assert default["sweep"]["burn_window"] == SETTLED_WINDOW == 20.0
    assert "note: burn window" not in format_sweep(run_sweep(plan, 0, default, runs=2, validator=holds))
    old = sweep_config({**plan, "config": {**plan["config"], "sweep": {**plan["config"]["sweep"], "burn_window": 5.0}}})
    text = format_sweep(run_sweep(plan, 0, old, runs=2, validator=holds))
    assert "note: burn window 5 s < 20 s" in text and "burn_window = 20" in text
