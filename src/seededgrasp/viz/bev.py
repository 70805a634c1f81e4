"""The bird's-eye image with the seed (and the top grasps' palm points) marked, as a PNG.

Drawn with Pillow at the BEV image's own resolution (optionally upscaled), so a marker sits
exactly on the pixel the seeder chose: the VLM convention (y, x) in 0..1000, pixel centres at
``(row + 0.5) / H * 1000`` (:mod:`seededgrasp.perception.pixels`).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from seededgrasp.errors import check
from seededgrasp.io import atomic_path

SEED_RGB = (255, 0, 255)
"""Seed marker colour (magenta: absent from the table and the catalog colours)."""
GRASP_RGB = (255, 220, 0)
"""Palm markers of the grasps (yellow), ranked 0.. by their number."""


def _to_px(yx: np.ndarray, h: int, w: int, scale: int) -> tuple[float, float]:
    """0..1000 (y, x) -> (x, y) image coordinates of the (upscaled) image."""
    y, x = float(yx[0]), float(yx[1])
    return x / 1000.0 * w * scale, y / 1000.0 * h * scale


def mark_bev(
    rgb: np.ndarray, seed_pixel=None, grasp_pixels=(), caption: str | None = None, scale: int = 2
) -> np.ndarray:
    """``rgb`` (H, W, 3) upscaled ``scale`` x, with a magenta ring + cross at ``seed_pixel``
    (y, x in 0..1000), numbered yellow dots at ``grasp_pixels`` and an optional caption band."""
    check(scale >= 1, f"scale must be >= 1, got {scale}")
    img = np.asarray(rgb)
    check(img.ndim == 3 and img.shape[2] == 3, f"BEV image must be (H, W, 3), got {img.shape}")
    h, w = img.shape[:2]
    im = Image.fromarray(img.astype(np.uint8)).resize((w * scale, h * scale), Image.NEAREST)
    draw = ImageDraw.Draw(im)
    r = 4 * scale
    for i, yx in enumerate(grasp_pixels):
        if yx is None:
            continue
        x, y = _to_px(np.asarray(yx), h, w, scale)
        draw.ellipse(
            (x - r / 2, y - r / 2, x + r / 2, y + r / 2), fill=GRASP_RGB, outline=(0, 0, 0)
        )
        draw.text((x + r, y - r), str(i), fill=GRASP_RGB, stroke_width=1, stroke_fill=(0, 0, 0))
    if seed_pixel is not None:
        x, y = _to_px(np.asarray(seed_pixel), h, w, scale)
        R = 3 * r
        draw.ellipse((x - R, y - R, x + R, y + R), outline=SEED_RGB, width=max(2, scale))
        draw.line((x - 2 * R, y, x - R / 2, y), fill=SEED_RGB, width=max(2, scale))
        draw.line((x + R / 2, y, x + 2 * R, y), fill=SEED_RGB, width=max(2, scale))
        draw.line((x, y - 2 * R, x, y - R / 2), fill=SEED_RGB, width=max(2, scale))
        draw.line((x, y + R / 2, x, y + 2 * R), fill=SEED_RGB, width=max(2, scale))
        draw.ellipse((x - 1.5, y - 1.5, x + 1.5, y + 1.5), fill=SEED_RGB)
    out = np.asarray(im)
    if caption:
        size = 11 * scale
        try:  # Pillow >= 10.1 with FreeType scales its built-in font
            font = ImageFont.load_default(size=size)
        except (TypeError, OSError):
            font = ImageFont.load_default()
        band = Image.new("RGB", (im.width, size + 10), (255, 255, 255))
        ImageDraw.Draw(band).text((6, 4), caption, fill=(0, 0, 0), font=font)
        out = np.concatenate([out, np.asarray(band)], axis=0)
    return out


def write_bev_png(
    path: str | os.PathLike[str],
    scene,
    seed=None,
    grasps=(),
    caption: str | None = None,
    scale: int = 2,
) -> Path:
    """Write ``scene``'s BEV image with ``seed`` (a Seed or (y, x) in 0..1000) and the palm
    points of ``grasps`` (predict JSON dicts or evaluation Grasps) marked; atomic."""
    seed_px = getattr(seed, "pixel", seed)
    palms = []
    for g in grasps:
        p = g["position"] if isinstance(g, dict) else getattr(g, "palm_pos", None)
        palms.append(None if p is None else scene.point_to_pixel(np.asarray(p, np.float64)))
    img = mark_bev(scene.bev_rgb, seed_px, palms, caption, scale)
    path = Path(path)
    with atomic_path(path) as tmp:
        Image.fromarray(img).save(tmp, format="PNG")
    return path
