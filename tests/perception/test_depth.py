"""Depth images as clouds: file formats, back-projection and the RANSAC table frame."""

import json

import numpy as np
import pytest
from PIL import Image
from scipy.spatial.transform import Rotation

from seededgrasp.errors import SeededGraspError
from seededgrasp.perception.depth import (
    Intrinsics,
    backproject,
    depth_cloud,
    read_depth,
    read_extrinsics,
    read_intrinsics,
    read_mask,
)

INTR = Intrinsics(fx=300.0, fy=310.0, cx=79.5, cy=59.5, width=160, height=120)


def render_plane_scene(T_table_cam: np.ndarray, box_h: float = 0.05) -> np.ndarray:
    """Depth (120, 160) of the plane z = 0 with a box top at z = box_h over |x|,|y| < 4 cm,
    seen by a camera at pose T_table_cam (table from camera), by ray casting."""
    rows, cols = np.mgrid[0:120, 0:160]
    rays = np.stack(
        [(cols - INTR.cx) / INTR.fx, (rows - INTR.cy) / INTR.fy, np.ones_like(cols, float)], -1
    )
    R, t = T_table_cam[:3, :3], T_table_cam[:3, 3]
    dirs = rays @ R.T  # table-frame ray directions (for z = 1 in the camera)
    depth = np.full(rows.shape, np.nan)
    for h, limit in ((box_h, 0.04), (0.0, np.inf)):
        s = (h - t[2]) / dirs[..., 2]  # camera-z depth of the hit (rays have z = 1)
        hit = t + s[..., None] * dirs
        inside = (np.abs(hit[..., 0]) < limit) & (np.abs(hit[..., 1]) < limit) & (s > 0)
        depth = np.where(np.isnan(depth) & inside, s, depth)
    return depth


def _camera(tilt_deg: float, height: float) -> np.ndarray:
    """Table from camera: the camera at `height`, looking down, tilted about its x axis."""
    down = np.diag([1.0, -1.0, -1.0])  # camera z down, y toward -y
    R = down @ Rotation.from_euler("x", tilt_deg, degrees=True).as_matrix()
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = [0.0, -height * np.tan(np.radians(tilt_deg)), height]
    return T


@pytest.mark.parametrize("tilt", [0.0, 25.0])
def test_the_table_frame_puts_the_table_at_zero_and_z_up(tilt):
    depth = render_plane_scene(_camera(tilt, 0.8))
    cloud = depth_cloud(depth, INTR)
    z = cloud.points[:, 2]
    assert cloud.frame == "table" and cloud.table_z == 0.0
    table = np.abs(z) < 0.003
    assert table.mean() > 0.6  # most of the view is table
    assert np.abs(z[table]).max() < 1e-6  # exact plane, found exactly
    box = z > 0.01
    np.testing.assert_allclose(z[box], 0.05, atol=1e-6)  # the box top 5 cm up
    # the camera is 0.8 m above the table, along the table normal
    cam = cloud.T_world_cam[:3, 3]
    assert cam[2] == pytest.approx(0.8, abs=1e-6)


def test_extrinsics_give_the_base_frame_exactly():
    T = _camera(25.0, 0.8)
    T[:3, 3] += [0.4, -0.1, 0.7]  # the table 0.7 m up in the robot base frame
    depth = render_plane_scene(_camera(25.0, 0.8))
    cloud = depth_cloud(depth, INTR, T)
    assert cloud.frame == "base"
    table = cloud.points[:, 2] < 0.7 + 1e-3
    np.testing.assert_allclose(cloud.points[table, 2], 0.7, atol=1e-9)


def test_backprojection_round_trips_pixels():
    depth = np.full((120, 160), 1.25)
    pts, px = backproject(depth, INTR)
    assert len(pts) == 120 * 160
    u = pts[:, 0] / pts[:, 2] * INTR.fx + INTR.cx
    v = pts[:, 1] / pts[:, 2] * INTR.fy + INTR.cy
    np.testing.assert_allclose(np.c_[v, u], px, atol=1e-9)
    with pytest.raises(SeededGraspError, match="160x120"):
        backproject(np.ones((10, 10)), INTR)


@pytest.mark.parametrize(
    "name, text",
    [
        ("a.json", json.dumps({"fx": 300, "fy": 310, "cx": 79.5, "cy": 59.5})),
        ("ros1.yaml", "width: 160\nheight: 120\nK: [300, 0, 79.5, 0, 310, 59.5, 0, 0, 1]\n"),
        ("ros2.json", json.dumps({"k": [300, 0, 79.5, 0, 310, 59.5, 0, 0, 1], "width": 160})),
        (
            "calib.yml",
            "image_width: 160\nimage_height: 120\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
            "  data: [300, 0, 79.5, 0, 310, 59.5, 0, 0, 1]\n",
        ),
    ],
)
def test_intrinsics_formats(tmp_path, name, text):
    (tmp_path / name).write_text(text)
    k = read_intrinsics(tmp_path / name)
    assert (k.fx, k.fy, k.cx, k.cy) == (300, 310, 79.5, 59.5)


@pytest.mark.parametrize(
    "text, match",
    [
        ("{", "not valid JSON"),
        ("[1, 2]", "mapping"),
        (json.dumps({"fx": 1}), "needs fx, fy, cx, cy"),
        (json.dumps({"K": [1, 2, 3]}), "9 numbers"),
        (json.dumps({"fx": -1, "fy": 1, "cx": 0, "cy": 0}), "must be > 0"),
        (json.dumps({"fx": "a", "fy": 1, "cx": 0, "cy": 0}), "must be numbers"),
    ],
)
def test_bad_intrinsics_are_one_line_errors(tmp_path, text, match):
    (tmp_path / "k.json").write_text(text)
    with pytest.raises(SeededGraspError, match=match):
        read_intrinsics(tmp_path / "k.json")


def test_an_image_given_as_intrinsics_is_a_one_line_error(tmp_path):
    Image.fromarray(np.zeros((4, 4), np.uint8)).save(tmp_path / "bev.png")  # a binary file
    with pytest.raises(SeededGraspError, match="is not a text file") as err:
        read_intrinsics(tmp_path / "bev.png")
    assert "\n" not in str(err.value) and "JSON or YAML" in str(err.value)


def test_depth_files(tmp_path):
    mm = np.array([[0, 1000], [1500, 65535]], np.uint16)
    Image.fromarray(mm).save(tmp_path / "d.png")
    d = read_depth(tmp_path / "d.png")
    assert np.isnan(d[0, 0]) and d[0, 1] == 1.0 and d[1, 0] == 1.5
    np.save(tmp_path / "d.npy", np.array([[0.5, -1.0], [np.inf, 2.0]], np.float32))
    d = read_depth(tmp_path / "d.npy")
    assert d[0, 0] == 0.5 and np.isnan(d[0, 1]) and np.isnan(d[1, 0])
    Image.fromarray(np.zeros((4, 4), np.uint8)).save(tmp_path / "gray.png")
    with pytest.raises(SeededGraspError, match="16-bit"):
        read_depth(tmp_path / "gray.png")
    np.save(tmp_path / "int.npy", np.zeros((4, 4), np.int64))
    with pytest.raises(SeededGraspError, match="float array in metres"):
        read_depth(tmp_path / "int.npy")
    with pytest.raises(SeededGraspError, match=r"\.png \(mm\) or a float \.npy"):
        read_depth(tmp_path / "k.json" if (tmp_path / "k.json").write_text("{}") else None)


def test_extrinsics_must_be_a_rigid_motion(tmp_path):
    T = np.eye(4)
    T[:3, 3] = [1, 2, 3]
    (tmp_path / "ok.json").write_text(json.dumps({"T_base_cam": T.tolist()}))
    np.testing.assert_array_equal(read_extrinsics(tmp_path / "ok.json"), T)
    T[0, 0] = 2.0
    (tmp_path / "bad.json").write_text(json.dumps(T.tolist()))
    with pytest.raises(SeededGraspError, match="not a rotation"):
        read_extrinsics(tmp_path / "bad.json")


def test_masks_by_id(tmp_path):
    seg = np.zeros((120, 160), np.uint8)
    seg[10:20, 30:40] = 3
    Image.fromarray(seg).save(tmp_path / "seg.png")
    assert read_mask(tmp_path / "seg.png", (120, 160), 3).sum() == 100
    with pytest.raises(SeededGraspError, match="no pixel has id 4"):
        read_mask(tmp_path / "seg.png", (120, 160), 4)
