"""`seededgrasp train --data synthetic --config cpu-small --out RUN --steps N [--resume]`."""

import json

import pytest
import tyro

from seededgrasp.errors import SeededGraspError
from seededgrasp.model.checkpoint import load_checkpoint
from seededgrasp.train.cli import TrainArgs, main


def test_cli_trains_resumes_and_validates(tmp_path, capsys):
    run = tmp_path / "run"
    args = [
        "--data",
        "synthetic",
        "--config",
        "cpu-small",
        "--out",
        str(run),
        "--batch-size",
        "2",
        "--no-progress",
    ]
    main(tyro.cli(TrainArgs, args=args + ["--steps", "1", "--val-every", "0"]))
    assert load_checkpoint(run)["step"] == 1
    main(tyro.cli(TrainArgs, args=args + ["--steps", "2", "--resume"]))
    ckpt = load_checkpoint(run)
    assert ckpt["step"] == 2 and ckpt["config"]["preset"] == "cpu-small"
    assert ckpt["config"]["model"]["point_dim"] == 128
    assert ckpt["config"]["ema_decay"] == 0.999 and ckpt["ema"]["updates"] == 2  # EMA resumed
    saved = json.loads((run / "config.json").read_text())
    assert saved["config"]["steps"] == 2 and saved["config"]["batch_size"] == 2
    out = capsys.readouterr().out
    assert "trained steps 1..2" in out and "trans_err" in out  # validation at the end


def test_cli_rejects_unknown_data(tmp_path):
    with pytest.raises(SeededGraspError, match="neither 'synthetic'"):
        main(TrainArgs(data=str(tmp_path / "nope"), out=tmp_path / "run", steps=1, progress=False))
    with pytest.raises(SeededGraspError, match="--ema-decay must be in"):
        main(
            TrainArgs(
                data="synthetic", out=tmp_path / "run", steps=1, ema_decay=1.0, progress=False
            )
        )
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize(
    "flags,changed",
    [
        (["--no-gripper-query"], {"use_gripper_query": False}),
        (["--no-gripper-cloud"], {"use_gripper_cloud": False}),
        (["--scene-origin", "seed"], {"scene_origin": "seed"}),
        (["--seed-tokens", "64"], {"seed_tokens": 64}),
    ],
)
def test_cli_ablation_flags_train_the_ablated_model(tmp_path, flags, changed):
    run = tmp_path / "run"
    args = ["--data", "synthetic", "--out", str(run), "--batch-size", "2", "--steps", "1"]
    main(tyro.cli(TrainArgs, args=args + ["--val-every", "0", "--no-progress", *flags]))
    model = load_checkpoint(run)["config"]["model"]
    assert model["point_dim"] == 128  # still the cpu-small widths
    method = {
        "use_gripper_query": True,
        "use_gripper_cloud": True,
        "scene_origin": "world",
        "seed_tokens": 16,
    }
    assert {k: model[k] for k in method} == {**method, **changed}
    from seededgrasp.model.checkpoint import build_net
    from seededgrasp.model.checkpoint import load_checkpoint as lc

    net = build_net(lc(run))
    assert net.cfg.robot_tokens == 3 - (not model["use_gripper_query"]) - 2 * (
        not model["use_gripper_cloud"]
    )
    assert net.cfg.scene_origin == model["scene_origin"]
    assert net.cfg.scene_tokens == 2 + model["seed_tokens"]
    assert net.cond_pos.shape[1] == net.cfg.robot_tokens + net.cfg.scene_tokens


def test_cli_target_options_reach_the_saved_config(tmp_path):
    run = tmp_path / "run"
    args = ["--data", "synthetic", "--out", str(run), "--batch-size", "2", "--steps", "1"]
    args += ["--val-every", "0", "--no-progress", "--half-turn-grippers", "franka_panda"]
    target = ["--target-open", "0.2", "--target-backoff", "0.005", "--target-grippers", "allegro"]
    main(tyro.cli(TrainArgs, args=args + target))
    cfg = load_checkpoint(run)["config"]
    assert list(cfg["half_turn_grippers"]) == ["franka_panda"]
    assert cfg["target_open"] == 0.2 and cfg["target_backoff"] == 0.005
    assert list(cfg["target_grippers"]) == ["allegro"]
    with pytest.raises(SeededGraspError, match="--target-open must be in"):
        main(tyro.cli(TrainArgs, args=args[:3] + [str(tmp_path / "r2"), "--target-open", "2"]))


def test_cli_grippers_flag_sets_the_models_grippers(tmp_path, recwarn):
    run = tmp_path / "run"
    args = ["--data", "synthetic", "--out", str(run), "--batch-size", "2", "--steps", "1"]
    flags = ["--val-every", "0", "--no-progress", "--grippers", "allegro", "franka_panda"]
    main(tyro.cli(TrainArgs, args=args + flags))
    ckpt = load_checkpoint(run)
    assert tuple(ckpt["config"]["model"]["grippers"]) == ("allegro", "franka_panda")
    assert ckpt["model"]["gripper_query"].shape[0] == 2  # one query each
    assert not [w for w in recwarn if "left out" in str(w.message)]  # synthetic: those two


def test_the_torchrun_entry_point_keeps_the_command_line_contract(tmp_path):
    """`torchrun -m seededgrasp.train.cli ...` runs each rank as `seededgrasp train`: a
    mistake is one `error:` line and exit 2, not a Python exit message or traceback."""
    import subprocess
    import sys

    out = tmp_path / "run"
    p = subprocess.run(
        [sys.executable, "-m", "seededgrasp.train.cli", "--data", "nodata", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    err = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(err) == 1 and err[0].startswith("error: --data 'nodata'")
    assert not out.exists()
