"""A VLM seeder on a user's cloud with a BEV image, through the local fake provider server."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from predict_helpers import BOX_HALF, bev_camera, box_on_table

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "seeders"))
from fake_vlm import FakeVLM  # noqa: E402  (the seeders' 127.0.0.1 stand-in for the APIs)

from seededgrasp.predict.cloud import prepare_cloud  # noqa: E402


def test_vlm_seed_on_a_user_cloud_keeps_the_raw_answer(model):
    cam = bev_camera()
    sc = prepare_cloud(
        box_on_table(seed=11), bev_rgb=np.zeros((cam.height, cam.width, 3), np.uint8), camera=cam
    )
    y, x = sc.point_to_pixel(np.array([0.0, 0.0, 2 * BOX_HALF[2]]))
    text = json.dumps(
        {"1": {"object": "box", "coords": [round(y), round(x)], "explanation": "flat top"}}
    )
    with FakeVLM() as srv:
        srv.script = [text]
        pred = model.predict(
            sc,
            "the box",
            "franka_panda",
            k=3,
            seeder="vlm:gemini",
            seeder_options={"api_key": "k", "base_url": srv.url},
        )
        assert len(srv.requests) == 1
    out = pred.to_json()
    assert out["seed"]["raw"] == text
    assert out["seed"]["object"] == "cluster0"
    assert out["seed"]["pixel"] == [round(y), round(x)]
    assert abs(out["seed"]["point"][2] - 2 * BOX_HALF[2]) < 1e-9
    assert len(out["grasps"]) == 3
