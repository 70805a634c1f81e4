"""The marked BEV image: markers exactly where the seed and the palms project."""

from __future__ import annotations

import numpy as np
from PIL import Image

from seededgrasp.viz import mark_bev, write_bev_png
from seededgrasp.viz.bev import GRASP_RGB, SEED_RGB


def _centroid(img: np.ndarray, rgb) -> np.ndarray:
    rows, cols = np.nonzero((img == np.array(rgb, np.uint8)).all(-1))
    assert len(rows), f"no {rgb} pixels"
    return np.array([rows.mean(), cols.mean()])


def test_seed_marker_is_centred_on_the_pixel():
    grey = np.full((200, 300, 3), 128, np.uint8)
    img = mark_bev(grey, (250.0, 750.0), scale=2)
    assert img.shape == (400, 600, 3)
    np.testing.assert_allclose(_centroid(img, SEED_RGB), [0.25 * 400, 0.75 * 600], atol=1.5)
    assert (img[:150, :300] == 128).all()  # far from the marker the image is untouched
    dots = mark_bev(grey, None, [(500.0, 100.0)], scale=1)
    assert not (dots == np.array(SEED_RGB, np.uint8)).all(-1).any()
    np.testing.assert_allclose(_centroid(dots, GRASP_RGB), [100, 30], atol=1.5)


def test_caption_adds_a_band():
    grey = np.full((64, 64, 3), 128, np.uint8)
    img = mark_bev(grey, None, caption="the red mug", scale=2)
    assert img.shape[0] > 128 and img.shape[1] == 128
    band = img[128:]
    assert (band == 255).mean() > 0.5 and (band < 100).any()  # white band with dark text


def test_written_png_marks_the_scene_seed(viz_scene, viz_seed, viz_grasp, tmp_path):
    path = write_bev_png(tmp_path / "bev.png", viz_scene, viz_seed, [viz_grasp], scale=2)
    img = np.asarray(Image.open(path).convert("RGB"))
    h, w = viz_scene.bev_rgb.shape[:2]
    assert img.shape == (2 * h, 2 * w, 3)
    y, x = viz_seed.pixel
    np.testing.assert_allclose(
        _centroid(img, SEED_RGB), [y / 1000 * 2 * h, x / 1000 * 2 * w], atol=2.0
    )
    palm_yx = viz_scene.point_to_pixel(viz_grasp.palm_pos)
    rows, cols = np.nonzero((img == np.array(GRASP_RGB, np.uint8)).all(-1))
    near = np.hypot(rows - palm_yx[0] / 1000 * 2 * h, cols - palm_yx[1] / 1000 * 2 * w) < 10
    assert near.sum() > 10
