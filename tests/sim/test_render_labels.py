"""Snapshot panels carry their label (drawn with MuJoCo's overlay font, no imaging library)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

pytestmark = pytest.mark.sim

XML = """<mujoco><worldbody><light pos="0 0 3"/><body name="debris"><freejoint/>
<geom type="box" size="0.5 0.5 0.5" rgba="0.7 0.7 0.7 1"/></body></worldbody></mujoco>"""


def _gl() -> bool:
    try:
        from graspdebris.sim.render import check_gl

        check_gl()
        return True
    except Exception:
        return False


@pytest.mark.skipif(not _gl(), reason="no OpenGL backend (EGL/OSMesa) here")
def test_label_is_drawn_top_left_only():
    from graspdebris.sim.render import SNAPSHOT_LABELS, render_scene

    m = mujoco.MjModel.from_xml_string(XML)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    plain = render_scene(m, d, 1.7)
    lab = render_scene(m, d, 1.7, label=SNAPSHOT_LABELS["after_burn1"])
    assert lab.shape == plain.shape == (480, 640, 3)
    diff = np.any(lab != plain, axis=2)
    rows, cols = np.nonzero(diff)
    assert diff.sum() > 50  # the text is there
    assert rows.max() < 80 and cols.max() < 320  # ... in the top left corner only
    assert SNAPSHOT_LABELS == {"contact": "at contact", "after_burn1": "after burn 1"}
