"""The command functions through tyro, as `seededgrasp eval` / `eval-language` will call them."""

from __future__ import annotations

import json

import tyro

from seededgrasp.cli import _unprefixed
from seededgrasp.evaluation.cli import main_eval, main_language


def test_eval_flags_and_json_output(mini_data, tmp_path, capsys):
    out = tmp_path / "out"
    tyro.cli(
        _unprefixed(main_eval),
        args=[
            "--data",
            str(mini_data),
            "--out",
            str(out),
            "--policy",
            "ground-truth",
            "--gripper",
            "franka_panda",
            "--trials-per-scene",
            "1",
            "--json",
            "--lift.max-penetration",
            "0.02",
            "--max-scenes",
            "1",
        ],
    )
    report = json.loads(capsys.readouterr().out)
    assert report["per_gripper"]["franka_panda"]["trials"] == 1
    assert set(report["per_gripper"]["franka_panda"]) >= {"trials", "successes", "rate", "ci95"}
    assert report["protocol"]["max_penetration"] == 0.02
    assert "mean_rate" in report
    saved = json.loads((out / "config.json").read_text())["config"]
    assert saved["lift"]["max_penetration"] == 0.02 and saved["trials_per_scene"] == 1


def test_language_flags(tmp_path, capsys):
    prompts = tmp_path / "p.json"
    prompts.write_text(
        json.dumps(
            {
                "prompts": [
                    {"target": "p02_blue_can", "kind": "easy", "text": "the blue can"},
                    {
                        "target": "p07_purple_cube",
                        "kind": "difficult",
                        "text": "a block with six faces",
                    },
                ]
            }
        )
    )
    tyro.cli(
        _unprefixed(main_language),
        args=[
            "--prompts",
            str(prompts),
            "--objects",
            "procedural",
            "--out",
            str(tmp_path / "o"),
            "--seeder",
            "oracle",
            "--gripper",
            "franka_panda",
            "--distractors",
            "0",
            "1",
            "--scenes-per-prompt",
            "1",
            "--json",
        ],
        prog="seededgrasp eval-language",
    )
    report = json.loads(capsys.readouterr().out)
    assert set(report) == {"easy", "difficult", "overall"}
    assert report["overall"]["pairs"] == 2 and report["overall"]["recognition"] == 1.0
