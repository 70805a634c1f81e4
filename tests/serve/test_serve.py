"""The grasp service over real HTTP on loopback: the same answers as ``seededgrasp predict``,
depth in -> a 4x4 grasp in the base frame, every bad request a 4xx line, still serving."""

from __future__ import annotations

import json
import math
import urllib.error
import urllib.request

import numpy as np
import pytest

from seededgrasp.errors import SeededGraspError
from seededgrasp.perception.depth import read_depth
from seededgrasp.predict.cli import PredictArgs, run
from seededgrasp.serve import GraspClient
from seededgrasp.serve.cli import ServeConfig
from seededgrasp.serve.protocol import decode_array, encode_array


def test_health_and_metadata(server, checkpoint):
    c = GraspClient(server)
    assert c.health()["status"] == "ok"
    meta = c.metadata()
    import seededgrasp.grippers as grippers

    for name in ("franka_panda", "robotiq_3finger", "allegro"):
        assert meta["grippers"][name]["joint_names"] == list(grippers.load(name).joint_names)
    assert set(meta["frames"]) >= {"base", "camera", "T_root", "T_pregrasp"}
    assert len(meta["model"]["sha256"]) == 64
    schema = json.loads(urllib.request.urlopen(server + "/openapi.json").read())
    assert "/predict" in schema["paths"]


@pytest.mark.parametrize(
    "a",
    [
        np.arange(12, dtype=np.float32).reshape(4, 3),
        np.array([[1, 2], [3, 4]], dtype=np.uint16),
        np.zeros((2, 0, 3)),
        np.array([True, False]),
    ],
)
def test_arrays_round_trip_exactly(a):
    b = decode_array(json.loads(json.dumps(encode_array(a))), "x")
    assert b.dtype == a.dtype and b.shape == a.shape
    np.testing.assert_array_equal(a, b)


def test_a_cloud_request_answers_what_predict_answers(server, scene, checkpoint, tmp_path):
    np.save(tmp_path / "cloud.npy", scene.points)
    target = scene.points[np.flatnonzero(scene.labels == 1)[0]]
    seeder = "point:" + ",".join(f"{v:.6f}" for v in target)
    cli = run(
        PredictArgs(
            gripper="allegro", scene=tmp_path / "cloud.npy", seeder=seeder,
            checkpoint=checkpoint, k=6, top=3, seed=4,
        )
    )  # fmt: skip
    c = GraspClient(server)
    for cloud in (scene.points, scene.points.tolist()):  # encoded and as a plain list
        if isinstance(cloud, list):
            body = {"gripper": "allegro", "cloud": cloud, "seeder": seeder, "k": 6, "top": 3}
            out = c._call("/predict", {**body, "seed": 4})
        else:
            out = c.predict("allegro", cloud=cloud, seeder=seeder, k=6, top=3, seed=4)
        assert len(out["grasps"]) == 3
        for a, b in zip(cli["grasps"], out["grasps"], strict=True):
            np.testing.assert_allclose(a["T_root"], b["T_root"], atol=1e-9)
            assert a["joints"] == b["joints"]
    # top (default 5) is capped at k, as predict's --top: k = 2 without a top answers 2
    few = c.predict("allegro", cloud=scene.points, seeder=seeder, k=2, seed=4)
    assert len(few["grasps"]) == 2


def test_depth_to_a_4x4_base_frame_grasp_in_one_request(server, scene, camera_files, checkpoint):
    """The issue's user path: a depth image, intrinsics, the camera pose and a target mask
    -> grasps in the base frame (the scene's own frame), equal to predict --depth's; the
    camera frame maps back through the camera pose."""
    from PIL import Image

    cam = scene.bev_camera
    depth = read_depth(camera_files / "depth.png")
    seg = np.asarray(Image.open(camera_files / "seg.png"))
    intr = {"fx": cam.K[0, 0], "fy": cam.K[1, 1], "cx": cam.K[0, 2], "cy": cam.K[1, 2]}
    c = GraspClient(server)
    base = dict(depth=depth, intrinsics=intr, extrinsics=cam.T_world_cam, mask=seg, mask_id=1)
    out = c.predict("franka_panda", **base, k=4, top=2)
    assert out["frame"] == "base"
    obj = scene.points[scene.labels == 0]
    assert np.min(np.linalg.norm(obj - out["seed"]["point"], axis=1)) < 0.01
    cli = run(
        PredictArgs(
            gripper="franka_panda", depth=camera_files / "depth.png",
            intrinsics=camera_files / "camera_info.json",
            extrinsics=camera_files / "extrinsics.json", mask=camera_files / "seg.png",
            mask_id=1, seeder="label", checkpoint=checkpoint, k=4, top=2,
        )
    )  # fmt: skip
    for a, b in zip(cli["grasps"], out["grasps"], strict=True):
        np.testing.assert_allclose(a["T_root"], b["T_root"], atol=1e-9)
    in_cam = c.predict("franka_panda", **base, k=4, top=2, frame="camera")
    assert in_cam["frame"] == "camera"
    T = np.asarray(in_cam["T_world_cam"])
    for a, b in zip(out["grasps"], in_cam["grasps"], strict=True):
        np.testing.assert_allclose(T @ np.asarray(b["T_root"]), a["T_root"], atol=1e-9)
    # a point seed in the camera frame (the output frame) is the same seed point
    Ti = np.linalg.inv(T)
    spec = "point:" + ",".join(f"{v:.6f}" for v in Ti[:3, :3] @ out["seed"]["point"] + Ti[:3, 3])
    nomask = {k: v for k, v in base.items() if k not in ("mask", "mask_id")}
    pt = c.predict("franka_panda", **nomask, seeder=spec, k=4, top=2, frame="camera")
    np.testing.assert_allclose(pt["seed"]["point"], in_cam["seed"]["point"], atol=1e-6)


def _post(url: str, data: bytes, content_type: str = "application/json") -> tuple[int, dict]:
    req = urllib.request.Request(url, data=data, headers={"content-type": content_type})
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as exc:
        return exc.code, json.loads(exc.read())


CLOUD = np.random.default_rng(0).uniform(-0.2, 0.2, (400, 3)).tolist()
BAD = {
    "not json": b"{gripper: allegro",
    "a list body": b"[1, 2]",
    "no gripper": json.dumps({"cloud": CLOUD, "seeder": "point:0,0,0"}).encode(),
    "unknown gripper": json.dumps({"gripper": "hand9", "cloud": CLOUD, "seeder": "point:0,0,0"}).encode(),
    "unknown field": json.dumps({"gripper": "allegro", "cloud": CLOUD, "seed_pt": 1}).encode(),
    "cloud and depth": json.dumps({"gripper": "allegro", "cloud": CLOUD, "depth": [[1.0]]}).encode(),
    "ragged cloud": json.dumps({"gripper": "allegro", "cloud": [[0, 0, 0], [1, 2]], "seeder": "point:0,0,0"}).encode(),
    "bad base64": json.dumps({"gripper": "allegro", "cloud": {"dtype": "float32", "shape": [2, 3], "b64": "@@"}, "seeder": "point:0,0,0"}).encode(),
    "wrong byte count": json.dumps({"gripper": "allegro", "cloud": {"dtype": "float32", "shape": [9, 3], "b64": "AAAA"}, "seeder": "point:0,0,0"}).encode(),
    "pickle dtype": json.dumps({"gripper": "allegro", "cloud": {"dtype": "object", "shape": [1], "b64": "AAAA"}, "seeder": "point:0,0,0"}).encode(),
    "NaN in cloud": json.dumps({"gripper": "allegro", "cloud": [[math.nan, 0, 0]] * 200, "seeder": "point:0,0,0"}).encode(),
    "k = 0": json.dumps({"gripper": "allegro", "cloud": CLOUD, "seeder": "point:0,0,0", "k": 0}).encode(),
    "k not int": json.dumps({"gripper": "allegro", "cloud": CLOUD, "seeder": "point:0,0,0", "k": "32"}).encode(),
    "no seeder": json.dumps({"gripper": "allegro", "cloud": CLOUD}).encode(),
    "bad seeder": json.dumps({"gripper": "allegro", "cloud": CLOUD, "seeder": "point:a,b"}).encode(),
    "depth without intrinsics": json.dumps({"gripper": "allegro", "depth": [[0.5] * 8] * 8, "seeder": "point:0,0,0"}).encode(),
    "bad intrinsics": json.dumps({"gripper": "allegro", "depth": [[0.5] * 8] * 8, "intrinsics": {"fx": "a"}, "seeder": "point:0,0,0"}).encode(),
    "camera frame for a cloud": json.dumps({"gripper": "allegro", "cloud": CLOUD, "seeder": "point:0,0,0", "frame": "camera"}).encode(),
    "units inch": json.dumps({"gripper": "allegro", "cloud": CLOUD, "seeder": "point:0,0,0", "units": "inch"}).encode(),
    "a cloud in mm": json.dumps({"gripper": "allegro", "cloud": (np.asarray(CLOUD) * 1000).tolist(), "seeder": "point:0,0,0"}).encode(),
    "extrinsics 3x3": json.dumps({"gripper": "allegro", "depth": [[0.5] * 8] * 8, "intrinsics": {"fx": 1, "fy": 1, "cx": 4, "cy": 4}, "extrinsics": np.eye(3).tolist(), "seeder": "point:0,0,0"}).encode(),
}  # fmt: skip


@pytest.mark.parametrize("name", list(BAD))
def test_a_bad_request_is_one_4xx_line_and_the_server_keeps_serving(server, name):
    status, body = _post(server + "/predict", BAD[name])
    assert 400 <= status < 500, (status, body)
    assert isinstance(body["error"], str) and body["error"] and "\n" not in body["error"]
    assert "Traceback" not in body["error"]
    assert GraspClient(server).health()["status"] == "ok"


def test_an_oversized_body_is_refused_before_it_is_read(server):
    """A Content-Length over the limit gets 413 without the body being sent at all."""
    import socket
    from urllib.parse import urlparse

    u = urlparse(server)
    with socket.create_connection((u.hostname, u.port), timeout=30) as s:
        s.sendall(
            b"POST /predict HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
            b"Content-Length: 999999999\r\n\r\n"
        )
        reply = b""
        while not reply.endswith(b"}"):  # headers and the JSON body may come apart
            chunk = s.recv(4096)
            if not chunk:
                break
            reply += chunk
        reply = reply.decode()
    assert reply.startswith("HTTP/1.1 413") and "over 8388608 bytes" in reply
    assert GraspClient(server).health()["status"] == "ok"


def test_a_streamed_body_is_cut_at_the_limit():
    """Without a Content-Length, the limit holds while the body streams in (ASGI level)."""
    import asyncio

    from seededgrasp.serve.app import BodyLimit

    reached, sent = [], []

    async def app(scope, receive, send):
        reached.append(await receive())

    async def receive():
        return {"type": "http.request", "body": b"x" * 400, "more_body": True}

    async def send(msg):
        sent.append(msg)

    asyncio.run(BodyLimit(app, 1000)({"type": "http", "headers": []}, receive, send))
    assert not reached and sent[0]["status"] == 413

    chunks = iter([b"ab", b"cd"])

    async def receive_small():
        c = next(chunks)
        return {"type": "http.request", "body": c, "more_body": c == b"ab"}

    asyncio.run(BodyLimit(app, 1000)({"type": "http", "headers": []}, receive_small, send))
    assert reached == [{"type": "http.request", "body": b"abcd", "more_body": False}]


def test_the_client_names_the_server_error_and_a_missing_server():
    with pytest.raises(SeededGraspError, match="no grasp service at http://127.0.0.1:9"):
        GraspClient("http://127.0.0.1:9", timeout_s=2).health()


def test_the_client_raises_the_servers_message(server):
    with pytest.raises(SeededGraspError, match="answered 400: .*allegro"):
        GraspClient(server).predict("hand9", cloud=np.asarray(CLOUD), seeder="point:0,0,0")


@pytest.mark.parametrize(
    "kw,match",
    [
        ({"host": "0.0.0.0"}, "not a loopback"),
        ({"host": "192.168.1.4"}, "allow-remote"),
        ({"port": 70000}, "--port"),
        ({"max_body_mb": 0}, "--max-body-mb"),
        ({"threads": 0}, "--threads"),
    ],
)
def test_serve_config_refuses(kw, match):
    with pytest.raises(SeededGraspError, match=match):
        ServeConfig(**kw)
    assert ServeConfig(host="0.0.0.0", allow_remote=True).host == "0.0.0.0"


def test_a_depth_request_with_an_instruction_seeds_through_the_vlm(scene, camera_files, checkpoint):
    """Depth + colour image + an instruction: the VLM (the local 127.0.0.1 stand-in for
    Gemini's API, configured on the server side) points at object 0; the grasps come back
    in the base frame, seeded on that object."""
    import sys
    from pathlib import Path

    from PIL import Image

    from seededgrasp.predict.pipeline import SeededGrasp
    from seededgrasp.serve.protocol import answer

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "seeders"))
    from fake_vlm import FakeVLM

    cam = scene.bev_camera
    rows, cols = np.nonzero(scene.bev_labels == 0)
    h, w = scene.bev_labels.shape
    i = np.argmin((rows - rows.mean()) ** 2 + (cols - cols.mean()) ** 2)
    coords = [round(1000 * (rows[i] + 0.5) / h), round(1000 * (cols[i] + 0.5) / w)]
    req = {
        "gripper": "franka_panda",
        "depth": encode_array(read_depth(camera_files / "depth.png")),
        "intrinsics": {"fx": cam.K[0, 0], "fy": cam.K[1, 1], "cx": cam.K[0, 2], "cy": cam.K[1, 2]},
        "extrinsics": encode_array(cam.T_world_cam),
        "rgb": encode_array(np.asarray(Image.fromarray(scene.bev_rgb))),
        "instruction": "the object in the middle",
        "seeder": "vlm:gemini",
        "k": 4,
        "top": 2,
    }
    with FakeVLM() as srv:
        srv.script = [json.dumps({"1": {"object": "it", "coords": coords, "explanation": "x"}})]
        out = answer(SeededGrasp.load(checkpoint), req, {"base_url": srv.url, "api_key": "k"})
        assert len(srv.requests) == 1
    assert out["frame"] == "base" and np.asarray(out["grasps"][0]["T_root"]).shape == (4, 4)
    obj = scene.points[scene.labels == 0]
    assert np.min(np.linalg.norm(obj - out["seed"]["point"], axis=1)) < 0.015


def test_a_table_error_names_the_requests_field(checkpoint):
    """A segmented box alone (no table in the cloud): the one-line refusal names the
    request's table_z as the fix, not the command line's --table-z."""
    from seededgrasp.predict.pipeline import SeededGrasp
    from seededgrasp.serve.protocol import answer

    rng = np.random.default_rng(4)
    box = np.c_[rng.uniform(-0.04, 0.04, (3000, 2)), np.full(3000, 0.06)]
    req = {"gripper": "franka_panda", "cloud": box.tolist(), "seeder": "point:0,0,0.06"}
    with pytest.raises(SeededGraspError, match="request's table_z") as err:
        answer(SeededGrasp.load(checkpoint), req)
    assert "--table-z" not in str(err.value) and "\n" not in str(err.value)


def test_an_unknown_gripper_is_named_before_a_bad_cloud(checkpoint):
    """Two mistakes in one request: the gripper is checked first, as docs/predict.md lists."""
    from seededgrasp.predict.pipeline import SeededGrasp
    from seededgrasp.serve.protocol import answer

    req = {"gripper": "hand9", "cloud": [[math.nan, 0.0, 0.0]] * 200, "seeder": "point:0,0,0"}
    with pytest.raises(SeededGraspError, match="hand9"):
        answer(SeededGrasp.load(checkpoint), req)


def test_serve_on_port_0_prints_the_port_it_listens_on_and_a_busy_port_is_one_line(
    checkpoint, tmp_path
):
    """`seededgrasp serve --port 0` picks a free port and prints that one (not 0), and
    answers there; a port already taken is refused in one line, before the model loads."""
    import os
    import re
    import subprocess
    import sys
    import time

    from seededgrasp.serve.cli import listen

    cmd = [sys.executable, "-m", "seededgrasp.cli", "serve", "--checkpoint", str(checkpoint)]
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    p = subprocess.Popen([*cmd, "--port", "0"], env=env, stdout=subprocess.PIPE, text=True)
    try:
        line = p.stdout.readline()
        found = re.match(r"seededgrasp serve: http://127\.0\.0\.1:(\d+) ", line)
        assert found and int(found[1]) > 0, line
        client = GraspClient(f"http://127.0.0.1:{found[1]}", timeout_s=30)
        for _ in range(100):  # the line comes just before uvicorn starts serving
            try:
                assert client.health()["status"] == "ok"
                break
            except SeededGraspError:
                time.sleep(0.1)
        else:
            raise AssertionError("no answer on the printed port")
    finally:
        p.terminate()
        p.wait(timeout=30)
    busy = listen("127.0.0.1", 0)
    port = busy.getsockname()[1]
    busy.listen()
    try:
        r = subprocess.run(
            [*cmd, "--port", str(port)], env=env, capture_output=True, text=True, timeout=60
        )
    finally:
        busy.close()
    assert r.returncode == 2 and r.stdout == "", r.stderr
    assert r.stderr.startswith(f"error: cannot listen on 127.0.0.1:{port} (")
    assert "give another --port" in r.stderr and r.stderr.count("\n") == 1
