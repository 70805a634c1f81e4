"""A running grasp service on loopback (a free port, a thread) over a tiny checkpoint, and a
generated scene with its depth image rendered as a camera would give it."""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "predict"))
from predict_helpers import write_camera_files  # noqa: E402

import seededgrasp.scenes as scenes  # noqa: E402
from shared_helpers import procedural_scenes, tiny_checkpoint  # noqa: E402


@pytest.fixture(scope="session")
def checkpoint(tmp_path_factory) -> Path:
    return tiny_checkpoint(tmp_path_factory.mktemp("serve_ckpt") / "checkpoint.pt")


@pytest.fixture(scope="session")
def scene(tmp_path_factory):
    return scenes.load(procedural_scenes(tmp_path_factory.mktemp("serve_scene"), 1, 3, 3)[0])


@pytest.fixture(scope="session")
def camera_files(scene, tmp_path_factory):
    """The scene's BEV camera as a user's files: depth PNG (mm), camera_info, extrinsics, seg."""
    return write_camera_files(scene, tmp_path_factory.mktemp("serve_depth"))


@pytest.fixture(scope="session")
def server(checkpoint):
    """``seededgrasp serve``'s app under uvicorn in a thread; yields its URL."""
    import uvicorn

    from seededgrasp.serve.cli import ServeConfig, build, listen

    app = build(ServeConfig(checkpoint=checkpoint, max_body_mb=8))
    sock = listen("127.0.0.1", 0)
    port = sock.getsockname()[1]
    srv = uvicorn.Server(uvicorn.Config(app, log_level="error", access_log=False))
    thread = threading.Thread(target=srv.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    for _ in range(200):
        if srv.started:
            break
        time.sleep(0.05)
    assert srv.started, "the test server did not start"
    yield f"http://127.0.0.1:{port}"
    srv.should_exit = True
    thread.join(timeout=10)
