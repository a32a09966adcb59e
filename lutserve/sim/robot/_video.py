"""Offscreen frames of a walk and their GIF."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from lutgen import InputError

from ._spec import RobotError

__all__ = ["renderer", "write_gif"]


def renderer(m: Any, size: tuple[int, int]) -> tuple[Any, Any]:
    """An offscreen renderer and a camera that follows the pelvis."""
    import mujoco

    try:
        renderer = mujoco.Renderer(m, int(size[0]), int(size[1]))
    except Exception as exc:  # noqa: BLE001 - GL errors come from several libraries
        gl = os.environ.get("MUJOCO_GL", "unset")
        raise RobotError(f"cannot render offscreen (MUJOCO_GL={gl}): {exc}; set MUJOCO_GL=egl "
                         "and install EGL (apt-get install libegl1 libgl1-mesa-dri)") from None
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.azimuth, cam.elevation = 2.6, 135.0, -12.0
    return renderer, cam


def write_gif(frames: list[tuple[float, np.ndarray]], path: str | Path) -> Path:
    """Frames (:attr:`RobotRun.frames`) as an animated GIF at their own
    pace (Pillow); a gap between two pushes' windows is kept as one frame."""
    from PIL import Image

    if not frames:
        raise InputError("no frames to write (the walk ended before the first one)")
    ts = [f[0] for f in frames]
    ms = [max(20, int(round(1000 * min(b - a, 0.2))))
          for a, b in zip(ts, ts[1:], strict=False)] + [500]
    imgs = [Image.fromarray(f[1]) for f in frames]
    out = Path(path)
    imgs[0].save(out, save_all=True, append_images=imgs[1:], duration=ms, loop=0,
                 optimize=False)
    return out
