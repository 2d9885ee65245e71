"""Writing a Rerun recording atomically (every recorder goes through here)."""

from __future__ import annotations

from typing import Callable

import rerun as rr

from ..io import atomic_output


def write_recording(path, fill: Callable, application_id: str = "graspdebris", blueprint=None) -> None:
    """Create a recording, let ``fill(rec)`` log into it, then rename it onto ``path``.

    Nothing is left at ``path`` (or beside it) when ``fill`` raises.
    """
    with atomic_output(path) as tmp:
        rec = rr.RecordingStream(application_id)
        if blueprint is None:
            rec.save(tmp)
        else:
            rec.save(tmp, default_blueprint=blueprint)
        fill(rec)
        rec.flush()
        rec.disconnect()
