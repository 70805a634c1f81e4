"""`seededgrasp predict` in a subprocess: JSON on stdout, and each bad input -> one line, exit 2."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from predict_helpers import BOX_HALF, box_on_table

from seededgrasp.seeders.label import top_centre_index
from seededgrasp.seeders.providers import PROVIDERS

# `predict` is registered in seededgrasp.cli by the coordinator; setdefault keeps this
# working before and after that line lands.
RUN = (
    "import sys; from seededgrasp import cli; "
    "cli.COMMANDS.setdefault('predict', ('seededgrasp.predict.cli', 'predict')); "
    "cli.main(sys.argv[1:])"
)


def predict(*args: str) -> subprocess.CompletedProcess:
    env = {
        k: v
        for k, v in os.environ.items()
        if not any(k in p.key_envs or k == p.url_env for p in PROVIDERS.values())
    }
    return subprocess.run(
        [sys.executable, "-c", RUN, "predict", *map(str, args)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )


def assert_one_line_error(r: subprocess.CompletedProcess, match: str) -> None:
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("error: ") and "Traceback" not in r.stderr
    assert match in lines[0], lines[0]


def test_json_output_and_file(checkpoint, scene, scene_file, tmp_path):
    p = scene.points[top_centre_index(scene, 2)]
    r = predict(
        "--scene",
        scene_file,
        "--prompt",
        "that one",
        "--gripper",
        "franka_panda",
        "--seeder",
        "point:" + ",".join(f"{v:.6f}" for v in p),
        "--checkpoint",
        checkpoint,
        "--k",
        6,
        "--top",
        4,
        "--json",
        "--out",
        tmp_path / "o.json",
    )
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out == json.loads((tmp_path / "o.json").read_text())
    assert out["gripper"] == "franka_panda" and len(out["grasps"]) == 4
    assert out["seed"]["object"] == scene.objects[2].id
    assert list(out["grasps"][0]["joints"]) == ["panda_finger_joint1", "panda_finger_joint2"]
    assert [g["rank"] for g in out["grasps"]] == [0, 1, 2, 3]


def test_refinement_flags_set_how_far_the_hand_opens(checkpoint, scene, scene_file):
    from seededgrasp import grippers

    p = scene.points[top_centre_index(scene, 2)]
    seeder = "point:" + ",".join(f"{v:.6f}" for v in p)
    base = ["--scene", scene_file, "--gripper", "allegro", "--seeder", seeder]
    base += ["--prompt", "it", "--checkpoint", checkpoint, "--k", 4, "--json"]
    joints = {}
    for fraction in (1.0, 0.0):
        r = predict(*base, "--refinement.open-fraction", fraction)
        assert r.returncode == 0, r.stderr
        out = json.loads(r.stdout)
        joints[fraction] = np.array([list(g["joints"].values()) for g in out["grasps"]])
    hand = grippers.load("allegro")
    np.testing.assert_allclose(joints[1.0], np.broadcast_to(hand.open_joints, joints[1.0].shape))
    assert np.abs(joints[0.0] - hand.open_joints).max() > 0.05  # the generator's own joints


@pytest.fixture(scope="module")
def clouds(tmp_path_factory):
    d = tmp_path_factory.mktemp("bad_clouds")
    good = box_on_table(seed=9)
    nan = good.copy()
    nan[5, 1] = np.nan
    np.save(d / "nan.npy", nan)
    np.save(d / "flat.npy", good[:, :2])
    np.save(d / "few.npy", good[:99])
    np.save(d / "good.npy", good)
    return d


@pytest.mark.parametrize(
    ("case", "match"),
    [
        ("gripper", "unknown gripper 'shadow_hand'"),
        ("nan", "NaN or inf"),
        ("shape", "must have shape (N, 3)"),
        ("few", "at least 100 needed"),
        ("vlm_key", "GEMINI_API_KEY"),
        ("off_object", "seed off every object"),
        ("refinement", "refinement open_fraction must be in [0, 1], got 2.0"),
    ],
)
def test_bad_input_is_one_line_exit_2(case, match, checkpoint, scene_file, clouds):
    base = ["--prompt", "the box", "--checkpoint", checkpoint, "--k", 2]
    top = f"point:0,0,{2 * BOX_HALF[2]}"
    args = {
        "gripper": ["--scene", clouds / "good.npy", "--gripper", "shadow_hand", "--seeder", top],
        "nan": ["--scene", clouds / "nan.npy", "--gripper", "allegro", "--seeder", top],
        "shape": ["--scene", clouds / "flat.npy", "--gripper", "allegro", "--seeder", top],
        "few": ["--scene", clouds / "few.npy", "--gripper", "allegro", "--seeder", top],
        "vlm_key": ["--scene", scene_file, "--gripper", "allegro", "--seeder", "vlm:gemini"],
        "off_object": [
            "--scene",
            clouds / "good.npy",
            "--gripper",
            "allegro",
            "--seeder",
            "point:0.15,0.15,0",
        ],
        "refinement": [
            *["--scene", clouds / "good.npy", "--gripper", "allegro", "--seeder", top],
            *["--refinement.open-fraction", 2],
        ],
    }[case]
    assert_one_line_error(predict(*base, *args), match)


def test_html_view_of_a_scene_file_and_of_a_users_cloud(
    checkpoint, scene, scene_file, clouds, tmp_path
):
    top = f"point:0,0,{2 * BOX_HALF[2]}"
    p = scene.points[top_centre_index(scene, 2)]
    inputs = {
        "scene": [scene_file, "point:" + ",".join(f"{v:.6f}" for v in p)],
        "cloud": [clouds / "good.npy", top],
    }
    for name, (path, seeder) in inputs.items():
        html, out = tmp_path / f"{name}.html", tmp_path / f"{name}.json"
        r = predict(
            *["--scene", path, "--gripper", "franka_panda", "--seeder", seeder],
            *["--prompt", "it", "--checkpoint", checkpoint, "--k", 3, "--top", 2],
            *["--out", out, "--html", html],
        )
        assert r.returncode == 0, r.stderr
        text = html.read_text()
        assert "plotly" in text.lower() and "rank 1 (" in text  # the cloud and both grasps
        saved = json.loads(out.read_text())
        assert saved["scene"] == str(path) and len(saved["grasps"]) == 2
        assert saved["timings_ms"]["scene"] > 0  # the preparation of the cloud is counted
    from seededgrasp.predict.cli import format_table

    def rows(out):  # the lines under the table's header
        lines = format_table(out).splitlines()
        return lines[[i for i, r in enumerate(lines) if "P(lift)" in r][0] + 1 :]

    assert all(r.split()[1] == "-" for r in rows(saved)[:2])  # no verifier ranked them
    saved["grasps"][0]["p_lift"] = 0.734
    assert rows(saved)[0].split()[1] == "0.734"
    saved["seed"]["explanation"] = "instruction matched 'box' (cosine 0.61)"
    assert format_table(saved).splitlines()[1] == "  why: instruction matched 'box' (cosine 0.61)"
    r = predict(
        *["--depth", clouds / "good.npy", "--intrinsics", clouds / "good.npy"],
        *["--bev-image", clouds / "good.npy", "--gripper", "allegro", "--checkpoint", checkpoint],
    )
    assert_one_line_error(r, "with --depth, give the registered colour image as --rgb")
