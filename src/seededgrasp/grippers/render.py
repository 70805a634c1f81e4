"""Pictures of a hand open and closed, rendered headless with ``mujoco.Renderer`` (EGL).

Imported only by the CLI (and on demand): creating a renderer needs an OpenGL context.
Shadows are off (they cost ~4x on software EGL). Columns: open, closed; rows: views.
"""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.grippers.gripper import Gripper
from seededgrasp.io import atomic_path, png_path

# (azimuth, elevation) in degrees of the free camera, one row of the picture each
VIEWS = ((135.0, -25.0), (45.0, -60.0))
MIN_SIZE, MAX_SIZE = 16, 2048
"""Pixels of one view, each side: the labels need room; the framebuffer is made to fit."""


def check_size(width: int, height: int) -> None:
    """Refuse a view size outside ``MIN_SIZE..MAX_SIZE`` pixels, naming the flag."""
    for flag, value in (("--width", width), ("--height", height)):
        check(
            MIN_SIZE <= value <= MAX_SIZE,
            f"{flag} {value} is outside {MIN_SIZE}..{MAX_SIZE} (pixels of one view); "
            f"give a size in that range",
        )


def _camera(center: np.ndarray, distance: float, azimuth: float, elevation: float):
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = center
    cam.distance = distance
    cam.azimuth = azimuth
    cam.elevation = elevation
    return cam


def _scene_model(gripper: Gripper, width: int, height: int) -> mujoco.MjModel:
    """The hand with a light grey gradient background and a light from the camera side, and
    an offscreen framebuffer of at least ``width`` x ``height``."""
    spec = gripper.spec()
    spec.visual.global_.offwidth = max(spec.visual.global_.offwidth, width)
    spec.visual.global_.offheight = max(spec.visual.global_.offheight, height)
    spec.compiler.discardvisual = False  # else the URDF setting drops the skybox texture
    spec.add_texture(
        name="sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        rgb1=[0.95, 0.95, 0.97],
        rgb2=[0.75, 0.78, 0.82],
        width=64,
        height=64,
    )
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.7, 0.7, 0.7]
    spec.worldbody.add_light(pos=[0, 0, 1.0], dir=[0, 0, -1], diffuse=[0.5, 0.5, 0.5])
    for g in spec.geoms:
        g.rgba = [0.45, 0.55, 0.7, 1.0]
    return spec.compile()


def render_open_closed(
    gripper: Gripper, width: int = 320, height: int = 240, views=VIEWS
) -> np.ndarray:
    """An RGB image (rows = views, columns = open | closed) of ``gripper``, uint8; each view
    ``width`` x ``height`` pixels, in ``MIN_SIZE..MAX_SIZE``."""
    check_size(width, height)
    model = _scene_model(gripper, width, height)
    data = mujoco.MjData(model)
    # frame both configurations with the same camera so that they compare
    both = gripper.surface_points(np.stack([gripper.open_joints, gripper.closed_joints]), 2048)
    lo, hi = both.reshape(-1, 3).min(0), both.reshape(-1, 3).max(0)
    center, distance = (lo + hi) / 2, 1.2 * float(np.linalg.norm(hi - lo)) + 0.02
    option = mujoco.MjvOption()
    try:
        renderer = mujoco.Renderer(model, height=height, width=width)
    except ValueError as exc:  # a size the framebuffer does not take: not a missing library
        raise SeededGraspError(
            f"cannot render {width}x{height} views: {exc}; the maximum is {MAX_SIZE} pixels a side"
        ) from exc
    except Exception as exc:  # no OpenGL: say what to install
        raise SeededGraspError(
            f"cannot create a MuJoCo renderer (MUJOCO_GL={os.environ.get('MUJOCO_GL')}): {exc}; "
            "install libegl1 and libgl1-mesa-dri (Debian) for headless rendering"
        ) from exc
    rows = []
    try:
        for az, el in views:
            row = []
            for q in (gripper.open_joints, gripper.closed_joints):
                data.qpos[:] = q
                mujoco.mj_kinematics(model, data)
                renderer.update_scene(data, _camera(center, distance, az, el), option)
                renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
                row.append(renderer.render().copy())
            rows.append(np.concatenate(row, axis=1))
    finally:
        renderer.close()
    return _label(np.concatenate(rows, axis=0), gripper.name, width, height)


def _label(image: np.ndarray, name: str, width: int, height: int) -> np.ndarray:
    """Write 'open' / 'closed' (and the gripper name) in the corner of each cell."""
    from PIL import Image, ImageDraw

    pil = Image.fromarray(image)
    draw = ImageDraw.Draw(pil)
    for r in range(image.shape[0] // height):
        for c, word in enumerate(("open", "closed")):
            draw.text((c * width + 6, r * height + 4), f"{name}: {word}", fill=(20, 20, 30))
    return np.asarray(pil)


def save_png(image: np.ndarray, path: str | os.PathLike[str]) -> Path:
    """Write ``image`` as PNG atomically."""
    from PIL import Image

    out = png_path(path)
    with atomic_path(out) as tmp:
        Image.fromarray(image).save(tmp, format="PNG")
    return out
