"""The demo end to end on small sizes: scene, instruction, seed, grasps (model or the labelled
canonical fallback), lift test, BEV image, HTML view and the JSON summary."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from seededgrasp.demo import DemoConfig, default_instruction, format_summary, run_demo
from seededgrasp.errors import SeededGraspError
from seededgrasp.evaluation.protocols import FAILURE_KINDS
from seededgrasp.pretrained import default as dm
from seededgrasp.viz.bev import SEED_RGB
from seededgrasp.viz.html import PLOT_DIV_ID


@pytest.fixture
def no_default_model(monkeypatch, tmp_path):
    monkeypatch.delenv(dm.ENV_VAR, raising=False)
    monkeypatch.delenv(dm.URL_ENV, raising=False)
    monkeypatch.setattr(dm, "HERE", tmp_path / "no_pkg")
    monkeypatch.setattr(dm, "cache_dir", lambda: tmp_path / "no_cache")
    for key in ("GEMINI_API_KEY", "GOOGLE_API_KEY", "OPENAI_API_KEY"):
        monkeypatch.delenv(key, raising=False)


@pytest.fixture(scope="module")
def demo_ckpt(tmp_path_factory):
    from shared_helpers import tiny_checkpoint

    return tiny_checkpoint(tmp_path_factory.mktemp("demo_ckpt") / "checkpoint.pt")


def _check_files(out, summary):
    saved = json.loads((out / "summary.json").read_text())
    assert saved == json.loads(json.dumps(summary))
    assert json.loads((out / "config.json").read_text())["config"]["gripper"] == summary["gripper"]
    img = np.asarray(Image.open(out / "bev_seed.png").convert("RGB"))
    assert img.std() > 10 and (img == np.array(SEED_RGB, np.uint8)).all(-1).sum() > 50
    html = (out / "scene_3d.html").read_text()
    assert f'id="{PLOT_DIV_ID}"' in html and "Plotly.newPlot" in html
    for g in summary["grasps"]:
        assert isinstance(g["lift"]["success"], bool)
        assert g["lift"]["failure"] in (None, *FAILURE_KINDS)
        assert (g["lift"]["failure"] is None) == g["lift"]["success"]


def test_demo_without_a_model_uses_the_labelled_canonical_grasp(no_default_model, tmp_path, capsys):
    out = tmp_path / "demo"
    summary = run_demo(DemoConfig(out=out, objects="procedural", num_objects=3, lift=2))
    err = capsys.readouterr().err
    assert "[7/7]" in err and "no trained model" in err and "NOT model predictions" in err
    assert (
        summary["model"]["available"] is False
        and "seededgrasp train" in summary["model"]["message"]
    )
    assert summary["grasp_source"] == "canonical" and "NOT model" in summary["grasp_note"]
    assert len(summary["grasps"]) == 1 and summary["grasps"][0]["source"] == "canonical"
    # the default instruction names a scene object and the label seeder finds it
    assert summary["instruction_source"].startswith("default") and summary["seed_on_target"]
    assert summary["seeder"] == "label" and summary["seed"]["seeder"].startswith("label")
    # canonical = palm on the seed normal at the 6 cm standoff, open hand
    from seededgrasp import grippers, scenes

    scene = scenes.load(summary["scene"])
    s = summary["seed"]
    g = summary["grasps"][0]
    np.testing.assert_allclose(
        g["position"], np.array(s["point"]) + 0.06 * scene.normals[s["index"]], atol=1e-9
    )
    hand = grippers.load("allegro")
    np.testing.assert_allclose([g["joints"][n] for n in hand.joint_names], hand.open_joints)
    assert summary["success"] == g["lift"]["success"]
    _check_files(out, summary)


def test_demo_with_a_model_prompt_and_gripper(no_default_model, demo_ckpt, tmp_path):
    first = run_demo(
        DemoConfig(
            out=tmp_path / "a",
            objects="procedural",
            num_objects=3,
            checkpoint=demo_ckpt,
            gripper="franka_panda",
            k=8,
            lift=2,
        ),
        progress=False,
    )
    scene_file = first["scene"]
    import seededgrasp.scenes as scenes

    scene = scenes.load(scene_file)
    _, label = default_instruction(scene, 0)
    other = next(o for o in scene.objects if o.label != label)
    out = tmp_path / "b"
    summary = run_demo(
        DemoConfig(
            out=out,
            scene=scene_file,
            prompt=f"the {other.name}",
            checkpoint=demo_ckpt,
            gripper="franka_panda",
            k=8,
            lift=2,
        ),
        progress=False,
    )
    assert summary["instruction"] == f"the {other.name}" and summary["instruction_source"] == "user"
    assert summary["seed"]["object"] == other.id and summary["target"]["id"] == other.id
    assert summary["model"]["available"] and summary["grasp_source"] == "model"
    assert [g["rank"] for g in summary["grasps"]] == [0, 1]
    assert summary["grasps"][0]["score"] >= summary["grasps"][1]["score"]
    assert all(len(g["joints"]) == 2 for g in summary["grasps"])
    assert summary["successes"] == sum(g["lift"]["success"] for g in summary["grasps"])
    _check_files(out, summary)
    # the terminal lines show the number the grasps were ordered by
    geometric = format_summary(summary)
    assert f"score {summary['grasps'][0]['score']:+.3f}" in geometric and "P(lift)" not in geometric
    ranked = {**summary["grasps"][0], "ranked_by": "verifier", "p_lift": 0.7177}
    assert "P(lift) 0.72" in format_summary({**summary, "grasps": [ranked]})


def test_demo_cli_bad_gripper_is_one_line_exit_2(tmp_path):
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "seededgrasp.cli",
            "demo",
            "--out",
            str(tmp_path / "d"),
            "--gripper",
            "nope",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2 and res.stderr.strip().count("\n") == 0
    assert res.stderr.startswith("error:") and "franka_panda" in res.stderr


def _tree(folder):
    return {p.relative_to(folder): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.mark.parametrize("content", ['{"type": "TrainConfig", "config": {}}', "[1]", "garbage"])
def test_demo_refuses_a_folder_holding_another_commands_config(tmp_path, content):
    """Validate first, write last: nothing in the folder is touched (issue 16, class 3)."""
    out = tmp_path / "run"
    out.mkdir()
    (out / "config.json").write_text(content)
    before = _tree(out)
    with pytest.raises(SeededGraspError, match="holds the config.json of another command"):
        run_demo(DemoConfig(out=out, gripper="franka_panda"), progress=False)
    assert _tree(out) == before


def test_demo_keeps_its_config_when_the_scene_folder_holds_other_settings(tmp_path):
    out = tmp_path / "d"
    (out / "scenes").mkdir(parents=True)
    old = json.dumps({"type": "DemoConfig", "config": {"seed": 5}})
    (out / "config.json").write_text(old)
    (out / "scenes" / "config.json").write_text(json.dumps({"config": {"seed": 5}}))
    before = _tree(out)
    with pytest.raises(SeededGraspError, match="holds scenes made with other settings"):
        run_demo(DemoConfig(out=out, gripper="franka_panda", objects="procedural"), progress=False)
    assert _tree(out) == before


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [("seed", -1, "--seed must be >= 0"), ("k", 0, "k must be >= 1"), ("lift", 0, "lift")],
)
def test_demo_counts_are_bounded(field, value, match):
    with pytest.raises(SeededGraspError, match=match):
        DemoConfig(**{field: value})
