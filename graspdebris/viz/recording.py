"""Writing a Rerun recording atomically (every recorder goes through here)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable

import rerun as rr


def write_recording(path, fill: Callable, application_id: str = "graspdebris", blueprint=None) -> None:
    """Create a recording, let ``fill(rec)`` log into it, then rename it onto ``path``.

    Nothing is left at ``path`` (or beside it) when ``fill`` raises.
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    os.close(fd)
    try:
        rec = rr.RecordingStream(application_id)
        if blueprint is None:
            rec.save(tmp)
        else:
            rec.save(tmp, default_blueprint=blueprint)
        fill(rec)
        rec.flush()
        rec.disconnect()
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a finished file gets the usual mode
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
