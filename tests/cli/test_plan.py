"""`graspdebris plan` through the real CLI: round trip with score, determinism, bad input."""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest
from typer.testing import CliRunner

from graspdebris.cli import app

FAST_TOML = """
[grasp]
cone_edges = 4
[planner]
coarse_steps = 300
restarts = 2
top = 2
"""


@pytest.fixture()
def fast(tmp_path):
    p = tmp_path / "fast.toml"
    p.write_text(FAST_TOML)
    return p


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_plan_then_score_reproduces_every_formation(tmp_path, cube_path, fast):
    out = tmp_path / "plan.json"
    r = run("plan", cube_path, "--config", fast, "--max-evaluations", 25, "--objective", "epsilon_linf",
            "--output", out, "--json")
    assert r.exit_code == 0, r.output
    plan = json.loads(out.read_text())
    assert json.loads(r.stdout) == plan
    assert plan["version"] == 1 and plan["objective"] == "epsilon_linf" and plan["seed"] == 0
    assert plan["mesh"] == str(cube_path.resolve()) and len(plan["mesh_sha256"]) == 64
    assert plan["config"]["grasp"]["cone_edges"] == 4 and plan["config"]["planner"]["max_evaluations"] == 25
    assert set(plan["search"]) >= {"candidates", "evaluations", "seconds"}
    assert plan["search"]["evaluations"] <= 25
    assert len(plan["formations"]) == 2
    for k, f in enumerate(plan["formations"]):
        assert len(f["contacts"]) == 4
        assert set(f["burn_forces"]) >= {"max_acceleration", "per_agent_n", "fits_max_thrust"}
        s = run("score", cube_path, out, "--index", k, "--json")
        assert s.exit_code == 0, s.output
        got = json.loads(s.stdout)
        assert got.keys() == f["metrics"].keys()
        assert got["force_closure"] == f["metrics"]["force_closure"] is True
        for a, b in ((got["epsilon"], f["metrics"]["epsilon"]), (got["task_quality"], f["metrics"]["task_quality"]),
                     (got["volume"], f["metrics"]["volume"])):
            for key in a:
                assert a[key] == pytest.approx(b[key], rel=1e-9)
        assert got["disturbance_rejection"]["f_star"] == pytest.approx(
            f["metrics"]["disturbance_rejection"]["f_star"], rel=1e-9)


def test_same_seed_same_plan_and_default_output_path(tmp_path, cube_path, fast, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = ("plan", cube_path, "--config", fast, "--max-evaluations", 12, "--objective", "epsilon_l1",
            "--top", 1, "--seed", 3)
    r1 = run(*args)
    assert r1.exit_code == 0, r1.output
    assert "written to plan.json" in r1.stdout and "#0" in r1.stdout
    a = json.loads((tmp_path / "plan.json").read_text())
    r2 = run(*args, "--output", "again.json")
    assert r2.exit_code == 0, r2.output
    b = json.loads((tmp_path / "again.json").read_text())
    a["search"].pop("seconds")
    b["search"].pop("seconds")
    assert a == b


@pytest.mark.parametrize("agents", ["1", "13", "0", "three"])
def test_agents_out_of_range_is_a_usage_error(tmp_path, cube_path, agents):
    r = run("plan", cube_path, "--agents", agents, "--output", tmp_path / "p.json")
    assert r.exit_code == 2
    assert "--agents" in r.stderr and "Traceback" not in r.output
    assert not (tmp_path / "p.json").exists()


def test_unknown_objective_is_a_usage_error(tmp_path, cube_path):
    r = run("plan", cube_path, "--objective", "speed", "--output", tmp_path / "p.json")
    assert r.exit_code == 2
    assert "unknown objective 'speed'" in r.stderr
    assert not (tmp_path / "p.json").exists()


def test_no_feasible_contact_says_why_and_writes_nothing(tmp_path, cube_path):
    cfg = tmp_path / "ko.toml"
    cfg.write_text('[planner]\nkeep_out = [{type = "box", min = [-5, -5, -5], max = [5, 5, 5]}]\n')
    r = run("plan", cube_path, "--config", cfg, "--output", tmp_path / "p.json")
    assert r.exit_code == 1
    assert r.stderr.count("\n") == 1
    assert "no feasible contact" in r.stderr and "keep-out" in r.stderr
    assert not (tmp_path / "p.json").exists()


def test_no_closure_exit_1_unless_allow_open(tmp_path, cube_path, fast):
    cfg = tmp_path / "open.toml"
    cfg.write_text(FAST_TOML.replace("[grasp]\n", '[grasp]\ncontact_model = "frictionless"\n'))
    out = tmp_path / "p.json"
    r = run("plan", cube_path, "--config", cfg, "--agents", 2, "--max-evaluations", 8, "--output", out)
    assert r.exit_code == 1 and "no force-closure formation" in r.stderr and "--allow-open" in r.stderr
    assert not out.exists()
    r = run("plan", cube_path, "--config", cfg, "--agents", 2, "--max-evaluations", 8, "--output", out,
            "--allow-open", "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(out.read_text())["formations"][0]["metrics"]["force_closure"] is False


def test_mesh_or_scenario_required(tmp_path):
    r = run("plan", "--output", tmp_path / "p.json")
    assert r.exit_code == 2 and "--scenario" in r.stderr
    r = run("plan", "--scenario", "nope", "--output", tmp_path / "p.json")
    assert r.exit_code == 2 and "unknown scenario" in r.stderr


def test_scenario_ldef_with_a_recording(tmp_path, fast):
    out, rrd = tmp_path / "p.json", tmp_path / "plan.rrd"
    r = run("plan", "--scenario", "ldef", "--config", fast, "--top", 1, "--max-evaluations", 10,
            "--objective", "epsilon_l1", "--output", out, "--record", rrd)
    assert r.exit_code == 0, r.output
    plan = json.loads(out.read_text())
    assert plan["mesh"].endswith("orbiter_LDEF.obj")
    assert plan["config"]["debris"]["mass"] == 9700.0  # from configs/ldef.toml
    assert rrd.exists() and rrd.stat().st_size > 10000
    assert not list(tmp_path.glob(".plan.rrd.*"))  # the temporary file is gone
    exe = shutil.which("rerun")
    if exe:
        v = subprocess.run([exe, "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=120)
        assert v.returncode == 0, v.stderr
    s = run("score", plan["mesh"], out, "--json", "--record", tmp_path / "score.rrd")
    assert s.exit_code == 0, s.output
    assert json.loads(s.stdout)["epsilon"]["l1"] == pytest.approx(plan["formations"][0]["metrics"]["epsilon"]["l1"],
                                                                  rel=1e-9)
    if exe:
        v = subprocess.run([exe, "rrd", "verify", str(tmp_path / "score.rrd")], capture_output=True, text=True,
                           timeout=120)
        assert v.returncode == 0, v.stderr


def test_negative_seed_is_a_usage_error(tmp_path, cube_path):
    r = run("plan", cube_path, "--seed", "-3", "--output", tmp_path / "p.json")
    assert r.exit_code == 2 and r.stderr.strip() == "Error: --seed must be >= 0 (got -3)"
    assert not (tmp_path / "p.json").exists()


def test_agents_auto_says_why_it_chose_its_count(tmp_path, cube_path, fast):
    out = tmp_path / "p.json"
    r = run("plan", cube_path, "--agents", "auto", "--config", fast, "--max-evaluations", 40, "--output", out)
    assert r.exit_code == 0, r.output
    auto = json.loads(out.read_text())["search"]["auto"]
    line = next(ln for ln in r.stdout.splitlines() if "--agents auto" in ln)
    first = auto["tried"][0]
    assert f"tried {first['agents']}: " in line and f"chose {len(json.loads(out.read_text())['formations'][0]['contacts'])}" in line
    assert ("reaches [planner] target_quality" in line) == auto["reached_target"]
    assert auto["target_quality"] == 0.05  # configs/default.toml
