"""The demo runs on built-in defaults and writes a non-blank picture and a summary."""

from __future__ import annotations

import json

import numpy as np
from PIL import Image

from seededgrasp.demo import DemoConfig, run_demo


def test_demo_writes_picture_and_summary(tmp_path):
    out = tmp_path / "demo"
    summary = run_demo(DemoConfig(out=out, objects="procedural", num_objects=3, width=160,
                                  height=120), progress=False)
    assert [g["joints"] for g in summary["grippers"]] == [2, 11, 16]
    assert summary["cloud"]["points"] == 2048 and summary["cloud"]["fraction_on_table"] < 0.5
    img = np.asarray(Image.open(out / "grippers.png"))
    assert img.shape == (120, 160, 3) and img.std() > 10
    assert np.asarray(Image.open(out / "scene.png")).std() > 10
    saved = json.loads((out / "summary.json").read_text())
    assert len(saved["objects"]) == 3 and all(o["position"][2] > -0.01 for o in saved["objects"])
    assert json.loads((out / "config.json").read_text())["config"]["num_objects"] == 3
