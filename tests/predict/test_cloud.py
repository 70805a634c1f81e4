"""A user's own cloud: read (.npy/.ply), checked, FPS to 2048, normals, table, objects, BEV."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh
from predict_helpers import BOX_HALF, bev_camera, box_on_table

from seededgrasp.errors import SeededGraspError
from seededgrasp.predict.cloud import (
    CloudConfig,
    estimate_table_z,
    load_cloud,
    prepare_cloud,
    read_camera,
    read_points,
)
from seededgrasp.seeders.simple import PixelSeeder, PointSeeder


def _check_box_scene(sc, table_z=0.0):
    assert sc.points.shape == (2048, 3) and sc.normals.shape == (2048, 3)
    assert sc.curvature.shape == (2048,) and sc.labels.shape == (2048,)
    np.testing.assert_allclose(np.linalg.norm(sc.normals, axis=1), 1.0, atol=1e-9)
    assert (sc.curvature >= 0).all() and (sc.curvature <= 1 / 3 + 1e-12).all()
    assert sc.table_plane[3] == pytest.approx(-table_z, abs=1e-3)
    z = sc.points[:, 2] - table_z
    on_table = z <= CloudConfig().table_band
    assert (sc.labels[on_table] == -1).all() and (sc.labels[~on_table] == 0).all()
    assert len(sc.objects) == 1
    share = on_table.mean()  # the table share of generated scenes, not FPS's area share
    assert share == pytest.approx(CloudConfig().table_fraction, abs=0.01)
    # flat regions (the table, the box top) get normals pointing up, curvature ~ 0
    top = (np.abs(z - 2 * BOX_HALF[2]) < 1e-5) & (np.abs(sc.points[:, :2]) < 0.02).all(axis=1)
    flat = on_table & (np.linalg.norm(sc.points[:, :2], axis=1) > 0.1)
    for mask in (top, flat):
        assert mask.sum() > 10
        assert (sc.normals[mask, 2] > 0.99).all()
        assert np.median(sc.curvature[mask]) < 1e-6


def test_npy_cloud_is_resampled_with_normals(tmp_path):
    raw = box_on_table(seed=2)
    path = tmp_path / "mine.npy"
    np.save(path, raw)
    sc = load_cloud(path)
    _check_box_scene(sc)
    # the 2048 points are input points, spread out (FPS): no duplicates
    assert len(np.unique(sc.points, axis=0)) == 2048
    d = np.min(np.linalg.norm(raw[:, None] - sc.points[None, :200], axis=2), axis=0)
    np.testing.assert_allclose(d, 0.0, atol=1e-12)


def test_ply_cloud_and_an_estimated_table_height(tmp_path):
    raw = box_on_table(seed=3, table_z=0.72)  # a table at 72 cm, not at z = 0
    path = tmp_path / "mine.ply"
    trimesh.PointCloud(raw).export(path)
    sc = load_cloud(path)
    _check_box_scene(sc, table_z=0.72)
    given = load_cloud(path, CloudConfig(table_z=0.72))
    assert given.table_plane[3] == -0.72


@pytest.mark.parametrize("encoding", ["ascii", "binary", "binary_compressed"])
def test_pcd_cloud_reads_the_same_points(tmp_path, encoding):
    """A PCL .pcd file (as ROS / PCL tools write it) gives the points it holds, with any
    extra fields (here intensity) ignored."""
    from pypcd4 import Encoding, PointCloud

    raw = box_on_table(seed=5).astype(np.float32)
    data = np.column_stack([raw, np.arange(len(raw), dtype=np.float32)])
    pc = PointCloud.from_points(
        data, ("x", "y", "z", "intensity"), (np.float32, np.float32, np.float32, np.float32)
    )
    path = tmp_path / "mine.pcd"
    pc.save(path, encoding=getattr(Encoding, encoding.upper()))
    # binary encodings are exact; ascii keeps PCL's printed precision
    np.testing.assert_allclose(read_points(path), raw, atol=1e-6 if encoding == "ascii" else 0)
    _check_box_scene(load_cloud(path))


def test_a_pcd_without_xyz_or_unreadable_is_one_line(tmp_path):
    from pypcd4 import PointCloud

    pc = PointCloud.from_points(np.zeros((5, 2), np.float32), ("a", "b"), (np.float32, np.float32))
    pc.save(tmp_path / "ab.pcd")
    with pytest.raises(SeededGraspError, match="has no x, y, z field"):
        read_points(tmp_path / "ab.pcd")
    (tmp_path / "junk.pcd").write_bytes(b"VERSION 0.7\nFIELDS x\n\x00\x01garbage")
    with pytest.raises(SeededGraspError, match="not a readable .pcd file"):
        read_points(tmp_path / "junk.pcd")


def test_a_cloud_in_other_units_is_refused_with_the_fix_or_scaled():
    raw = box_on_table(seed=6)
    with pytest.raises(SeededGraspError, match="pass --units mm"):
        prepare_cloud(raw * 1000)
    with pytest.raises(SeededGraspError, match="pass --units cm"):
        prepare_cloud(raw * 100 + [0, 0, 300.0])
    with pytest.raises(SeededGraspError, match="crop it to the table"):
        prepare_cloud(raw * 1e9)
    with pytest.raises(SeededGraspError, match="spans only"):
        prepare_cloud(raw * 1e-3)
    a = prepare_cloud(raw)
    b = prepare_cloud(raw * 1000, CloudConfig(units="mm"))
    np.testing.assert_allclose(b.points, a.points, atol=1e-12)
    np.testing.assert_array_equal(b.labels, a.labels)
    with pytest.raises(SeededGraspError, match="units must be one of"):
        CloudConfig(units="inch")


def test_point_seeder_on_a_user_cloud_refuses_the_table():
    sc = prepare_cloud(box_on_table(seed=4))
    s = PointSeeder([0.0, 0.0, 0.1]).seed(sc)
    assert s.label == 0 and s.object == "cluster0"
    assert np.linalg.norm(s.point - [0, 0, 0.1]) < 0.02
    with pytest.raises(SeededGraspError, match="seed off every object"):
        PointSeeder([0.15, 0.15, 0.0]).seed(sc)


def test_bev_image_and_camera_map_pixels_to_points(tmp_path):
    cam = bev_camera()
    img = np.zeros((cam.height, cam.width, 3), np.uint8)
    np.save(tmp_path / "bev.npy", img)
    (tmp_path / "cam.json").write_text(
        json.dumps({"K": cam.K.tolist(), "T_world_cam": cam.T_world_cam.tolist()})
    )
    np.save(tmp_path / "c.npy", box_on_table(seed=5))
    sc = load_cloud(
        tmp_path / "c.npy", bev_image=tmp_path / "bev.npy", camera=tmp_path / "cam.json"
    )
    y, x = sc.point_to_pixel(np.array([0.01, -0.01, 2 * BOX_HALF[2]]))
    s = PixelSeeder(y, x).seed(sc)
    assert s.label == 0
    assert abs(s.point[2] - 2 * BOX_HALF[2]) < 1e-9  # on the top face, seen from above
    assert np.linalg.norm(s.point[:2] - [0.01, -0.01]) < 0.015
    assert sc.bev_labels[int(y / 1000 * cam.height), int(x / 1000 * cam.width)] == 0
    ty, tx = sc.point_to_pixel(np.array([0.15, 0.15, 0.0]))
    with pytest.raises(SeededGraspError, match="seed off every object"):
        PixelSeeder(ty, tx).seed(sc)


@pytest.mark.parametrize(
    ("arr", "match"),
    [
        (np.full((500, 3), np.nan), "NaN or inf"),
        (np.zeros((500, 2)), r"shape \(N, 3\)"),
        (np.random.default_rng(0).random((99, 3)), "at least 100"),
    ],
)
def test_bad_clouds_are_refused(arr, match):
    with pytest.raises(SeededGraspError, match=match):
        prepare_cloud(arr)


def test_missing_camera_or_image_is_refused(tmp_path):
    np.save(tmp_path / "c.npy", box_on_table())
    with pytest.raises(SeededGraspError, match="needs the BEV image it took"):
        load_cloud(tmp_path / "c.npy", camera=tmp_path / "cam.json")
    with pytest.raises(SeededGraspError, match="a cloud must be"):
        (tmp_path / "c.xyz").write_text("1 2 3")
        load_cloud(tmp_path / "c.xyz")
    cam = bev_camera()
    T = cam.T_world_cam.copy()
    T[:3, :3] *= 2.0  # a scaled rotation: not a camera pose
    (tmp_path / "cam.json").write_text(json.dumps({"K": cam.K.tolist(), "T_world_cam": T.tolist()}))
    with pytest.raises(SeededGraspError, match="is not a rigid motion"):
        read_camera(tmp_path / "cam.json", cam.width, cam.height)


def _with_floor(cloud: np.ndarray, z: float = -0.75, n: int = 6000) -> np.ndarray:
    rng = np.random.default_rng(3)  # a room's floor below the table, wider than it
    return np.concatenate([cloud, np.c_[rng.uniform(-0.5, 0.5, (n, 2)), np.full(n, z)]])


def _box_seen_from_above() -> np.ndarray:
    """A segmented box as a top-down camera sees it: its top face, a few side points."""
    rng = np.random.default_rng(4)
    top = np.c_[rng.uniform(-0.04, 0.04, (3000, 2)), np.full(3000, 0.06)]
    side = np.c_[np.full(100, 0.04), rng.uniform(-0.04, 0.04, 100), rng.uniform(0, 0.06, 100)]
    return np.concatenate([top, side])


@pytest.mark.parametrize(
    ("case", "match"),
    [
        ("floor", "50% of its points lie over 3 cm below the table found at z = 0.000"),
        ("box_only", "stand above the table found at z = 0.060"),
        ("table_z_low", "above the table given as --table-z"),
        ("table_z_high", "below the table given as --table-z"),
    ],
)
def test_a_table_the_objects_cannot_stand_on_is_refused_with_the_fix(case, match):
    scene = box_on_table(seed=2)
    cloud, cfg = {
        "floor": (_with_floor(scene), CloudConfig()),
        "box_only": (_box_seen_from_above(), CloudConfig()),  # a segmented object alone
        "table_z_low": (scene + [0, 0, 0.75], CloudConfig(table_z=0.0)),
        "table_z_high": (scene, CloudConfig(table_z=2 * BOX_HALF[2])),
    }[case]
    with pytest.raises(SeededGraspError, match=match) as err:
        prepare_cloud(cloud, cfg)
    msg = str(err.value)
    assert "\n" not in msg and ("--table-z" in msg)
    assert prepare_cloud(scene).table_plane[3] == pytest.approx(0.0, abs=0.003)  # as it is


def test_a_floor_is_not_taken_for_the_table():
    """A camera tilted over a table sees the floor beyond it: here 39 % of the points, most
    of the cloud's lower half. The table is the lowest dense plane with the objects within
    0.6 m above it, so it is found at 0 (not at the floor's -0.75) and the floor is dropped."""
    rng = np.random.default_rng(7)
    table = np.c_[rng.uniform(-0.4, 0.4, (18000, 2)), np.zeros(18000)]
    box = box_on_table(n_table=0, n_box=600, seed=8)
    floor = np.c_[rng.uniform(-1.5, 1.5, (12000, 1)), rng.uniform(0.6, 3.0, (12000, 1))]
    cloud = np.concatenate([table, box, np.c_[floor, np.full(12000, -0.75)]])
    assert np.mean(cloud[:, 2] < -0.5) > 0.35  # the floor holds most of the lower half
    assert estimate_table_z(cloud) == pytest.approx(0.0, abs=0.002)
    scene = prepare_cloud(cloud)
    assert scene.table_plane[3] == pytest.approx(0.0, abs=0.002)
    assert scene.points[:, 2].min() >= -0.03 and (scene.labels >= 0).sum() > 100


def test_a_floor_seen_past_the_tables_edge_is_dropped_not_refused():
    """A tilted depth camera sees some floor beyond the table: a small share of the pixels
    but a large area, most of the points after thinning. Those points are dropped; only a
    cloud mostly below its table is refused, naming the table's source and its fix."""
    rng = np.random.default_rng(5)
    table = np.c_[rng.uniform(-0.4, 0.4, (20000, 2)), np.zeros(20000)]
    box = box_on_table(n_table=0, n_box=5000, seed=6)
    far = np.c_[rng.uniform(-1.5, 1.5, (6000, 1)), rng.uniform(0.6, 3.0, (6000, 1))]
    floor = np.c_[far, np.full(6000, -0.75)]  # 19 % of the points, 90 % of the area
    scene = prepare_cloud(np.concatenate([table, box, floor]), CloudConfig(table_z=0.0))
    assert scene.points[:, 2].min() >= -0.03 and (scene.labels >= 0).sum() > 1000
    mostly_floor = np.concatenate([table[:2000], box, np.repeat(floor, 3, axis=0)])
    with pytest.raises(SeededGraspError, match="below the table of the RANSAC table frame") as e:
        prepare_cloud(mostly_floor, CloudConfig(table_z=0.0), table_source="ransac")
    assert "--extrinsics" in str(e.value) and "\n" not in str(e.value)


def test_a_cloud_without_a_camera_gets_outward_normals_on_every_face():
    """A box on a table, no camera: its side faces' normals point out of the box (so the
    penetration check sees a gripper beside the box as outside it), its top's and the
    table's point up; with a viewpoint (a depth camera) every normal faces it instead."""
    sc = prepare_cloud(box_on_table(seed=9))
    box = sc.labels >= 0
    p, n = sc.points[box], sc.normals[box]
    side = np.abs(n[:, 2]) < 0.5
    assert side.sum() > 200
    radial = p[side, :2] / np.linalg.norm(p[side, :2], axis=1, keepdims=True)
    assert np.mean(np.einsum("ni,ni->n", n[side, :2], radial) > 0) > 0.97
    assert np.all(n[~side, 2] > 0) and np.all(sc.normals[~box, 2] > 0)
    eye = np.array([0.5, 0.0, 0.5])
    seen = prepare_cloud(box_on_table(seed=9), viewpoint=eye)
    assert np.all(np.einsum("ni,ni->n", seen.normals, eye - seen.points) > 0)
