"""predict from a depth image rendered from one of our scenes: the answer is checked against
the scene's own frame (extrinsics = the camera's true pose; without them, the table frame)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from predict_helpers import write_camera_files

from seededgrasp.perception.depth import depth_cloud, read_depth, read_intrinsics
from seededgrasp.predict.cli import PredictArgs, run


@pytest.fixture(scope="module")
def camera_files(scene, tmp_path_factory):
    return write_camera_files(scene, tmp_path_factory.mktemp("depth_input"))


def test_depth_with_extrinsics_lands_on_the_scene_cloud(scene, camera_files):
    cloud = depth_cloud(
        read_depth(camera_files / "depth.png"),
        read_intrinsics(camera_files / "camera_info.json"),
        scene.bev_camera.T_world_cam,
    )
    # the objects' depth points lie on the scene's own (fused) cloud, the rest on the table
    # plane z = 0 of the scene frame (the image sees more table than the cloud keeps)
    from scipy.spatial import cKDTree

    up = cloud.points[:, 2] > 0.005
    assert up.any()
    dist = cKDTree(scene.points).query(cloud.points[up])[0]
    assert np.median(dist) < 0.01
    assert np.mean(np.abs(cloud.points[~up, 2]) < 1e-3) > 0.99  # (object bottoms aside)


def test_predict_from_depth_in_base_table_and_camera_frames(scene, checkpoint, camera_files):
    obj = np.flatnonzero(scene.labels == 0)
    target = scene.points[obj[np.argmax(scene.points[obj, 2])]]
    base = dict(
        gripper="franka_panda",
        depth=camera_files / "depth.png",
        intrinsics=camera_files / "camera_info.json",
        checkpoint=checkpoint,
        k=4,
        top=4,
    )
    seeder = "point:" + ",".join(f"{v:.6f}" for v in target)
    out = run(PredictArgs(**base, extrinsics=camera_files / "extrinsics.json", seeder=seeder))
    assert out["frame"] == "base"
    assert np.linalg.norm(np.asarray(out["seed"]["point"]) - target) < 0.01
    for g in out["grasps"]:
        assert np.linalg.norm(np.asarray(g["position"]) - target) < 0.15
    # the same grasps in the camera frame, the seed point given in that frame too (the
    # output frame), mapped back by the camera pose
    T_cam = np.linalg.inv(scene.bev_camera.T_world_cam)
    in_cam = "point:" + ",".join(f"{v:.6f}" for v in T_cam[:3, :3] @ target + T_cam[:3, 3])
    cam = run(
        PredictArgs(
            **base, extrinsics=camera_files / "extrinsics.json", seeder=in_cam, frame="camera"
        )
    )
    T = np.asarray(cam["T_world_cam"])
    np.testing.assert_allclose(T, scene.bev_camera.T_world_cam, atol=1e-12)
    assert cam["frame"] == "camera"
    np.testing.assert_allclose(T[:3, :3] @ cam["seed"]["point"] + T[:3, 3], out["seed"]["point"])
    for a, b in zip(out["grasps"], cam["grasps"], strict=True):
        np.testing.assert_allclose(T[:3, :3] @ b["position"] + T[:3, 3], a["position"], atol=1e-9)
        for key in ("T_root", "T_palm", "T_pregrasp"):  # camera-frame poses map back exactly
            np.testing.assert_allclose(T @ np.asarray(b[key]), a[key], atol=1e-9)
        np.testing.assert_allclose(T[:3, :3] @ b["approach"], a["approach"], atol=1e-9)
    # without extrinsics: the RANSAC table frame, z up from the table: the object's top
    # point keeps its height above the table
    masked = run(PredictArgs(**base, mask=camera_files / "seg.png", mask_id=1, seeder="label"))
    assert masked["frame"] == "table"
    assert masked["seed"]["seeder"].startswith("point:")
    height = masked["seed"]["point"][2]
    top = scene.points[obj, 2].max()
    assert 0.0 < height <= top + 0.01


def test_depth_flags_need_each_other(checkpoint, camera_files):
    from seededgrasp.errors import SeededGraspError

    with pytest.raises(SeededGraspError, match="--intrinsics"):
        run(PredictArgs(gripper="allegro", depth=camera_files / "depth.png", checkpoint=checkpoint))
    with pytest.raises(SeededGraspError, match="either --scene"):
        run(PredictArgs(gripper="allegro", checkpoint=checkpoint))
    with pytest.raises(SeededGraspError, match="--mask-id N picks a segment of --mask"):
        run(
            PredictArgs(
                gripper="allegro",
                depth=camera_files / "depth.png",
                intrinsics=camera_files / "camera_info.json",
                mask_id=3,
                checkpoint=checkpoint,
            )
        )


def test_depth_to_a_4x4_grasp_in_the_base_frame_in_one_command(
    scene, checkpoint, camera_files, tmp_path
):
    """The issue's user path, through the installed CLI: depth + intrinsics + extrinsics +
    a mask -> (M, 4, 4) root poses in the base frame (here the scene's own frame), and the
    same prediction as an offline 3D view."""
    import subprocess
    import sys

    out, html = tmp_path / "grasps.npz", tmp_path / "view.html"
    cmd = [
        sys.executable,
        "-m",
        "seededgrasp.cli",
        "predict",
        "--depth",
        str(camera_files / "depth.png"),
        "--intrinsics",
        str(camera_files / "camera_info.json"),
        "--extrinsics",
        str(camera_files / "extrinsics.json"),
        "--mask",
        str(camera_files / "seg.png"),
        "--mask-id",
        "1",
        "--seeder",
        "label",
        "--gripper",
        "franka_panda",
        "--checkpoint",
        str(checkpoint),
        "--k",
        "4",
        "--top",
        "2",
        "--out",
        str(out),
        "--html",
        str(html),
    ]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    with np.load(out, allow_pickle=False) as z:
        assert str(z["frame"]) == "base"
        T = z["T_root"]
        assert T.shape == (2, 4, 4)
        np.testing.assert_allclose(T[:, 3], np.tile([0, 0, 0, 1.0], (2, 1)))
        # the seed is on object 0 (mask id 1) of the scene, in the scene's own frame
        obj = scene.points[scene.labels == 0]
        assert np.min(np.linalg.norm(obj - z["seed_point"], axis=1)) < 0.01
        assert np.all(np.linalg.norm(z["position"] - z["seed_point"], axis=1) < 0.15)
    text = html.read_text()
    assert "seededgrasp-scene" in text and "franka_panda rank 0" in text


def test_depth_rgb_and_an_instruction_to_base_frame_grasps(
    scene, checkpoint, camera_files, tmp_path
):
    """Depth + intrinsics + extrinsics + the colour image + an instruction, one command: a
    VLM (the local 127.0.0.1 stand-in for Gemini's API) points at object 0 in the colour
    image; the pixel maps back through the depth onto that object in the base frame."""
    import subprocess
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "seeders"))
    from fake_vlm import FakeVLM

    rows, cols = np.nonzero(scene.bev_labels == 0)
    h, w = scene.bev_labels.shape
    i = np.argmin((rows - rows.mean()) ** 2 + (cols - cols.mean()) ** 2)  # a pixel on it
    ny, nx = 1000 * (rows[i] + 0.5) / h, 1000 * (cols[i] + 0.5) / w
    answer = json.dumps(
        {"1": {"object": "it", "coords": [round(ny), round(nx)], "explanation": "top"}}
    )
    out = tmp_path / "grasps.npz"
    with FakeVLM() as srv:
        srv.script = [answer]
        cmd = [sys.executable, "-m", "seededgrasp.cli", "predict",
               "--depth", str(camera_files / "depth.png"),
               "--intrinsics", str(camera_files / "camera_info.json"),
               "--extrinsics", str(camera_files / "extrinsics.json"),
               "--rgb", str(camera_files / "rgb.png"), "--prompt", "the object in the middle",
               "--seeder", "vlm:gemini", "--base-url", srv.url, "--api-key", "k",
               "--gripper", "franka_panda", "--checkpoint", str(checkpoint), "--k", "4",
               "--top", "2", "--out", str(out)]  # fmt: skip
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
        assert len(srv.requests) == 1
    assert r.returncode == 0, r.stderr
    with np.load(out, allow_pickle=False) as z:
        assert str(z["frame"]) == "base" and z["T_root"].shape == (2, 4, 4)
        obj = scene.points[scene.labels == 0]
        assert np.min(np.linalg.norm(obj - z["seed_point"], axis=1)) < 0.015
