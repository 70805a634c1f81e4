"""Headless MuJoCo rendering: RGB and depth from one pass, then a segmentation pass.

``mujoco.Renderer`` (MuJoCo 4.0.1) reads either colour or depth per ``render()`` call and
creates a new GL context per instance, so this module drives the same low-level calls
(``mjr_render`` + one ``mjr_readPixels`` for colour and depth together) with one GL
context per process, reused by every scene; only the model-specific ``MjrContext`` is made
per model. Shadows and reflections are off. The depth conversion is the one in
``mujoco.Renderer`` (reversed-Z buffer -> metric z-depth).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

_GL: mujoco.GLContext | None = None
_GL_SIZE = (1280, 960)

BACKGROUND = -1


def gl_context() -> mujoco.GLContext:
    """The process-wide offscreen GL context (made on first use; creating one is slow)."""
    global _GL
    if _GL is None:
        _GL = mujoco.GLContext(*_GL_SIZE)
    _GL.make_current()
    return _GL


@dataclass
class Frame:
    """One camera's images: ``rgb`` (H, W, 3) uint8, ``depth`` (H, W) float32 z-depth in metres
    (0 where nothing was hit), ``geom`` (H, W) int32 geom id per pixel (-1 background)."""

    rgb: np.ndarray
    depth: np.ndarray
    geom: np.ndarray


class SceneRenderer:
    """Renders the fixed cameras of one compiled model. Call :meth:`close` (or use ``with``)."""

    def __init__(self, model: mujoco.MjModel, max_geom: int = 10000) -> None:
        gl_context()
        self.model = model
        self._ctx = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_50)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._ctx)
        self._ctx.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR  # as mujoco.Renderer
        self._scene = mujoco.MjvScene(model, maxgeom=max_geom)
        self._opt = mujoco.MjvOption()
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        flags = self._scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = False
        extent = model.stat.extent
        self.near = float(model.vis.map.znear * extent)
        self.far = float(model.vis.map.zfar * extent)

    def __enter__(self) -> SceneRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._ctx is not None:
            gl_context()
            self._ctx.free()
            self._ctx = None

    def _depth_to_metric(self, raw: np.ndarray) -> np.ndarray:
        # Same float32 steps as mujoco.Renderer for a perspective camera in reversed-Z mode.
        zfar, znear = np.float32(self.far), np.float32(self.near)
        c_coef = -(zfar + znear) / (zfar - znear)
        d_coef = -(np.float32(2) * zfar * znear) / (zfar - znear)
        c_coef = np.float32(-0.5) * c_coef - np.float32(0.5)
        d_coef = np.float32(-0.5) * d_coef
        with np.errstate(divide="ignore"):
            depth = (d_coef / (raw.astype(np.float64) + c_coef)).astype(np.float32)
        return depth

    def render(self, data: mujoco.MjData, camera: str, segmentation: bool = True) -> Frame:
        """RGB + depth of fixed camera ``camera`` (one pass), and geom ids (a second, flat pass)."""
        cid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if cid < 0:
            raise ValueError(f"no camera named {camera!r}")
        width, height = (int(v) for v in self.model.cam_resolution[cid])
        rect = mujoco.MjrRect(0, 0, width, height)
        self._cam.fixedcamid = cid
        gl_context()
        mujoco.mjv_updateScene(
            self.model, data, self._opt, None, self._cam, mujoco.mjtCatBit.mjCAT_ALL, self._scene
        )
        rgb = np.empty((height, width, 3), np.uint8)
        raw = np.empty((height, width), np.float32)
        mujoco.mjr_render(rect, self._scene, self._ctx)
        mujoco.mjr_readPixels(rgb, raw, rect, self._ctx)
        rgb = np.flipud(rgb)
        depth = np.flipud(self._depth_to_metric(raw))
        background = depth >= np.float32(0.999 * self.far)
        depth[background] = 0.0
        geom = np.full((height, width), BACKGROUND, np.int32)
        if segmentation:
            geom = self._segment(rect)
            geom[background] = BACKGROUND
        return Frame(np.ascontiguousarray(rgb), np.ascontiguousarray(depth), geom)

    def _segment(self, rect: mujoco.MjrRect) -> np.ndarray:
        """Geom id per pixel from an ID-colour pass over the scene already updated."""
        flags = self._scene.flags
        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
        flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
        try:
            buf = np.empty((rect.height, rect.width, 3), np.uint8)
            mujoco.mjr_render(rect, self._scene, self._ctx)
            mujoco.mjr_readPixels(buf, None, rect, self._ctx)
        finally:
            flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = False
            flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = False
        buf = np.flipud(buf).astype(np.int64)
        segid = buf[..., 0] + buf[..., 1] * 256 + buf[..., 2] * 65536
        n = self._scene.ngeom
        lut = np.full(n + 2, BACKGROUND, np.int32)
        for i in range(n):
            g = self._scene.geoms[i]
            if g.segid >= 0 and g.objtype == mujoco.mjtObj.mjOBJ_GEOM:
                lut[g.segid + 1] = g.objid
        segid = np.clip(segid, 0, n + 1)
        return lut[segid]
