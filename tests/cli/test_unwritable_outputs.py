"""Outputs that cannot be written: one Error line naming the path, exit 1, nothing left behind."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from graspdebris.cli import app

CUBE6 = {"contacts": [{"position": p} for p in
                      ([1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1])]}


def _run(args):
    r = CliRunner().invoke(app, [str(a) for a in args])
    return r.exit_code, r.stderr


def test_record_into_a_directory(cube_path, tmp_path):
    f = tmp_path / "f.json"
    f.write_text(json.dumps(CUBE6))
    code, err = _run(["score", cube_path, f, "--record", tmp_path])
    assert code == 1 and err.strip() == f"Error: {tmp_path}: is a directory, not an output file"
    assert "Traceback" not in err


def test_output_under_a_file(cube_path, tmp_path):
    f = tmp_path / "f.json"
    f.write_text(json.dumps(CUBE6))
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    code, err = _run(["score", cube_path, f, "--record", blocker / "sub" / "s.rrd"])
    assert code == 1 and err.startswith(f"Error: {blocker / 'sub' / 's.rrd'}: cannot write")
    assert len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "f.json"]


def test_demo_output_dir_under_a_file(tmp_path):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    code, err = _run(["demo", "--output-dir", blocker / "x"])
    assert code == 1 and err.startswith("Error: ") and "afile" in err and "internal error" not in err
