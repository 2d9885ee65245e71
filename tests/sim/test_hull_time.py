"""The report's sim.hull_s: the CoACD time of a cold cache, apart from the simulation's."""

from __future__ import annotations

import numpy as np
import pytest

from graspdebris.sim.validate import prepare

from validate_support import l_prism, make_plan

pytestmark = pytest.mark.sim

# three contacts on the L-prism's outer faces (prepare only places agents: no force closure needed)
POS = np.array([[2.0, 0.5, 0.5], [0.0, 1.0, 0.5], [1.0, 0.0, 0.5]])
NRM = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def test_hull_time_cold_then_cached(tmp_path, monkeypatch, cube_path):
    monkeypatch.setenv("GRASPDEBRIS_CACHE", str(tmp_path / "cache"))
    l_prism(tmp_path / "l.stl")
    plan, cfg = make_plan(tmp_path / "l.stl", POS, NRM)
    cold = prepare(plan, 0, cfg)
    assert cold.hulls.method == "coacd" and not cold.hulls.cached
    assert cold.hull_s > 0.0
    warm = prepare(plan, 0, cfg)
    assert warm.hulls.cached and warm.hull_s == 0.0
    # a convex mesh is its own hull: no decomposition time
    plan_c, cfg_c = make_plan(cube_path, np.array([[1.0, 0, 0], [-1.0, 0, 0]]), np.array([[1.0, 0, 0], [-1.0, 0, 0]]))
    assert prepare(plan_c, 0, cfg_c).hull_s == 0.0
