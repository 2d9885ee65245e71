"""Offscreen pictures of the scene (MuJoCo's renderer, headless through EGL or OSMesa).

``render_scene`` tries the backend named by ``MUJOCO_GL`` first, then EGL, then OSMesa, and
raises one SimulationError line when none works. ``write_png`` needs no imaging library.
"""

from __future__ import annotations

import os
import struct
import zlib
from pathlib import Path

import mujoco
import numpy as np

from ..errors import SimulationError

_CTX: dict = {}
# the label drawn on each ``validate --snapshot`` panel (names as run_validation gives them)
SNAPSHOT_LABELS = {"contact": "at contact", "after_burn1": "after burn 1"}


def _gl_context(width: int, height: int):
    if "ctx" in _CTX:
        return _CTX["ctx"]
    order = []
    env = os.environ.get("MUJOCO_GL", "").strip().lower()
    if env in ("egl", "osmesa"):
        order.append(env)
    order += [b for b in ("egl", "osmesa") if b not in order]
    errors = []
    for backend in order:
        try:
            if backend == "egl":
                from mujoco.egl import GLContext
            else:
                from mujoco.osmesa import GLContext
            ctx = GLContext(width, height)
            ctx.make_current()
            _CTX["ctx"] = ctx
            _CTX["backend"] = backend
            return ctx
        except Exception as e:  # ImportError, RuntimeError, OpenGL errors: try the next backend
            errors.append(f"{backend}: {type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}")
    raise SimulationError("no OpenGL backend for --snapshot (tried " + "; ".join(errors) + "); "
                          "install EGL or OSMesa (Mesa) or set MUJOCO_GL")


def check_gl() -> str:
    """The OpenGL backend that works here ("egl" or "osmesa"); SimulationError if none."""
    _gl_context(64, 64)
    return _CTX["backend"]


def render_scene(model: mujoco.MjModel, data: mujoco.MjData, size: float, width: int = 640, height: int = 480,
                 azimuth: float = 135.0, elevation: float = -25.0, label: str | None = None) -> np.ndarray:
    """(height, width, 3) uint8 picture of the scene, camera looking at the debris from ~2 sizes;
    ``label``: text in the top left corner (MuJoCo's overlay font)."""
    _gl_context(width, height)
    con = _CTX.get(("con", id(model)))
    if con is None:
        con = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        _CTX[("con", id(model))] = con
    mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, con)
    scn = mujoco.MjvScene(model, maxgeom=2000)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = data.xpos[1]
    cam.distance = 1.6 * size
    cam.azimuth = azimuth
    cam.elevation = elevation
    opt = mujoco.MjvOption()
    mujoco.mjv_updateScene(model, data, opt, None, cam, mujoco.mjtCatBit.mjCAT_ALL, scn)
    vp = mujoco.MjrRect(0, 0, width, height)
    mujoco.mjr_render(vp, scn, con)
    if label:
        mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_BIG, mujoco.mjtGridPos.mjGRID_TOPLEFT, vp, str(label), "", con)
    rgb = np.zeros((height, width, 3), np.uint8)
    mujoco.mjr_readPixels(rgb, None, vp, con)
    return np.flipud(rgb).copy()


def side_by_side(images, gap: int = 8) -> np.ndarray:
    """Images (h, w, 3) in a row with a white gap."""
    h = max(im.shape[0] for im in images)
    parts = []
    for k, im in enumerate(images):
        if k:
            parts.append(np.full((h, gap, 3), 255, np.uint8))
        pad = np.zeros((h, im.shape[1], 3), np.uint8)
        pad[: im.shape[0]] = im
        parts.append(pad)
    return np.concatenate(parts, axis=1)


def png_bytes(rgb: np.ndarray) -> bytes:
    """Encode (h, w, 3) uint8 as PNG."""
    rgb = np.ascontiguousarray(rgb, np.uint8)
    h, w, _ = rgb.shape
    raw = b"".join(b"\x00" + rgb[y].tobytes() for y in range(h))

    def chunk(tag: bytes, payload: bytes) -> bytes:
        return struct.pack(">I", len(payload)) + tag + payload + struct.pack(">I", zlib.crc32(tag + payload) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))


def write_png(path: str | Path, rgb: np.ndarray) -> None:
    from ..io import write_atomic

    write_atomic(path, png_bytes(rgb))
