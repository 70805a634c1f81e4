"""Biased sampling and the BEV pixel <-> point mapping on synthetic data with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from seededgrasp.errors import SeededGraspError
from seededgrasp.labels import TABLE
from seededgrasp.perception.cameras import Camera, intrinsics
from seededgrasp.perception.fusion import SceneCloudConfig, biased_sample, thin
from seededgrasp.perception.pixels import (
    pixel_index,
    pixel_to_point,
    point_to_pixel,
    unproject_pixel,
)


def _table_and_block():
    g = np.linspace(-0.3, 0.3, 121)
    xx, yy = np.meshgrid(g, g)
    table = np.stack([xx.ravel(), yy.ravel(), np.zeros(xx.size)], axis=1)
    rng = np.random.default_rng(1)
    block = rng.uniform([-0.03, -0.03, 0.0], [0.03, 0.03, 0.06], size=(3000, 3))
    pts = np.concatenate([table, block])
    labels = np.concatenate([np.full(len(table), TABLE), np.zeros(len(block))]).astype(np.int16)
    return pts, labels


@pytest.mark.parametrize("fraction", [0.0, 0.1, 0.5])
def test_biased_sample_table_share_is_the_config_value(fraction):
    pts, labels = _table_and_block()
    idx = biased_sample(pts, labels, 400, fraction, seed=0)
    assert len(idx) == 400 and len(np.unique(idx)) == 400
    assert (labels[idx] == TABLE).sum() == round(fraction * 400)


def test_biased_sample_tops_up_when_one_side_is_short():
    pts, labels = _table_and_block()
    few = np.concatenate([np.flatnonzero(labels == TABLE), np.flatnonzero(labels == 0)[:50]])
    idx = biased_sample(pts[few], labels[few], 400, 0.1, seed=0)
    assert len(idx) == 400
    assert (labels[few][idx] == 0).sum() == 50  # all object points, the rest from the table


def test_biased_sample_is_deterministic():
    pts, labels = _table_and_block()
    a = biased_sample(pts, labels, 300, 0.2, seed=5)
    b = biased_sample(pts, labels, 300, 0.2, seed=5)
    np.testing.assert_array_equal(a, b)


def test_thin_keeps_table_only_near_objects():
    pts, labels = _table_and_block()
    keep = thin(pts, labels, voxel=0.003, table_margin=0.05)
    tab = pts[keep][labels[keep] == TABLE]
    assert len(tab) > 0
    # the block spans |x|,|y| <= 0.03, so kept table points are within 0.08 of the centre
    assert np.abs(tab[:, :2]).max() <= 0.03 + 0.05 + 1e-9
    assert (labels[keep] == 0).sum() > 1000


def test_cloud_config_validation():
    with pytest.raises(SeededGraspError, match="table_fraction"):
        SceneCloudConfig(table_fraction=1.5)
    with pytest.raises(SeededGraspError, match="num_points"):
        SceneCloudConfig(num_points=0)


def _bev_camera(size=200, height=1.0, fovy=33.4):
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking down: image right = +x, image up = +y
    T[:3, 3] = [0.0, 0.0, height]
    return Camera("bev", size, size, intrinsics(size, size, fovy), T)


def test_point_to_pixel_orientation_and_centre():
    cam = _bev_camera()
    yx = point_to_pixel(np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.0]]), cam)
    np.testing.assert_allclose(yx[0], [500.0, 500.0], atol=1e-9)
    assert yx[1, 1] > 500 and yx[1, 0] == pytest.approx(500)  # +x goes right
    assert yx[2, 0] < 500 and yx[2, 1] == pytest.approx(500)  # +y goes up


def test_unproject_then_project_round_trip():
    cam = _bev_camera()
    depth = np.full((cam.height, cam.width), 0.9, np.float32)  # a plane 10 cm above the table
    depth[:, :20] = 0.0  # background on the left: falls back to the table plane
    rng = np.random.default_rng(0)
    for y, x in rng.uniform(0, 1000, size=(50, 2)):
        p = unproject_pixel(y, x, cam, depth)
        row, col = pixel_index(y, x, cam.height, cam.width)
        assert p[2] == pytest.approx(0.0 if col < 20 else 0.1, abs=1e-6)  # float32 depth
        np.testing.assert_allclose(point_to_pixel(p, cam), [y, x], atol=1e-6)


def test_pixel_to_point_snaps_to_the_label_seen():
    cam = _bev_camera()
    depth = np.full((cam.height, cam.width), 1.0, np.float32)
    seen = np.full((cam.height, cam.width), TABLE, np.int16)
    seen[90:110, 90:110] = 0  # object 0 in the middle of the image
    points = np.array([[0.0, 0.0, 0.05], [0.002, 0.0, 0.0], [0.2, 0.2, 0.0]])
    labels = np.array([0, TABLE, TABLE], np.int16)
    hit = pixel_to_point(500, 500, cam, depth, seen, points, labels)
    assert hit.label == 0 and hit.index == 0  # the table point is nearer, but the object is seen
    off = pixel_to_point(100, 900, cam, depth, seen, points, labels)
    assert off.label == TABLE and off.index == 2


@pytest.mark.parametrize("yx", [(-1, 10), (10, 1000.5), (float("nan"), 3)])
def test_pixel_outside_range_refused(yx):
    cam = _bev_camera()
    depth = np.ones((cam.height, cam.width), np.float32)
    with pytest.raises(SeededGraspError, match="0..1000"):
        unproject_pixel(*yx, cam, depth)
