"""A gripper of your own, end to end: a folder gripper (docs/grippers.md), a dataset of its
grasps, the shipped-style model fine-tuned to serve it (--init + --grippers), and predict."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import tyro
from train_tiny_setup import tiny_config

from seededgrasp.errors import SeededGraspError
from seededgrasp.model.checkpoint import load_checkpoint
from shared_helpers import TINY_MODEL, panda_folder, tiny_checkpoint


@pytest.fixture(scope="module")
def my_hand_data(tmp_path_factory):
    """A folder gripper `my_hand` (the Panda's URDF under another name) registered through
    $SEEDEDGRASP_GRIPPERS, and a tiny dataset of its grasps built by the real chain."""
    from seededgrasp.dataset.recipes import tiny
    from seededgrasp.dataset.runner import build

    base = tmp_path_factory.mktemp("byog")
    panda_folder(base / "grippers" / "my_hand", opened_dofs=[0.04, 0.04])
    mp = pytest.MonkeyPatch()
    mp.setenv("SEEDEDGRASP_GRIPPERS", str(base / "grippers"))
    recipe = dataclasses.replace(tiny(), grippers=("my_hand",), train_scenes=2, eval_scenes=1)
    recipe = dataclasses.replace(
        recipe, synthesis=dataclasses.replace(recipe.synthesis, per_object=8)
    )
    report = build(recipe, base / "data", backend="inline", progress=False)
    assert report.complete, report.summary()
    yield base / "data"
    mp.undo()


def test_train_names_the_flag_when_the_model_does_not_serve_the_datas_gripper(my_hand_data):
    from seededgrasp.train.cli import TrainArgs, main

    args = ["--data", str(my_hand_data), "--out", str(my_hand_data.parent / "r0")]
    with pytest.raises(SeededGraspError, match="--grippers my_hand") as err:
        main(tyro.cli(TrainArgs, args=[*args, "--steps", "1", "--no-progress"]))
    assert "\n" not in str(err.value)


def test_a_model_fine_tuned_for_a_new_gripper_predicts_its_grasps(my_hand_data, tmp_path):
    from seededgrasp import SeededGrasp, grippers, scenes
    from seededgrasp.train.loop import train

    init = tiny_checkpoint(tmp_path / "gen.pt")  # serves the three built-ins
    model = dataclasses.replace(TINY_MODEL, grippers=("franka_panda", "my_hand"))
    cfg = tiny_config(init=str(init), model=model, steps=2, grasps_per_scene=2)
    result = train(cfg, str(my_hand_data), tmp_path / "run", progress=False)
    assert result.end_step == 2 and all(np.isfinite(result.losses))
    ckpt = load_checkpoint(tmp_path / "run" / "checkpoint.pt")
    assert tuple(ckpt["config"]["model"]["grippers"]) == ("franka_panda", "my_hand")
    assert set(ckpt["grippers"]) == {"franka_panda", "my_hand"}

    scene = scenes.load(sorted((my_hand_data / "scenes" / "eval").glob("*.npz"))[0])
    obj = int(np.flatnonzero(scene.labels >= 0)[0])
    point = ",".join(f"{v:.4f}" for v in scene.points[obj])
    pred = SeededGrasp.load(tmp_path / "run").predict(
        scene, "", "my_hand", k=4, seeder=f"point:{point}", seed=0
    )
    hand = grippers.load("my_hand")
    assert len(pred.grasps) == 4 and pred.gripper == "my_hand"
    assert pred.joint_names == list(hand.joint_names)
    lo, hi = np.asarray(hand.joint_limits).T
    for g in pred.grasps:
        q = np.asarray([g["joints"][n] for n in hand.joint_names])
        assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)
        assert np.all(np.isfinite(g["position"]))
    with pytest.raises(SeededGraspError, match="not 'allegro'"):
        SeededGrasp.load(tmp_path / "run").predict(scene, "", "allegro", k=1, seeder="label")


def test_synthetic_data_has_grasps_of_the_models_grippers(my_hand_data, tmp_path):
    from seededgrasp.train.loop import train

    model = dataclasses.replace(TINY_MODEL, grippers=("my_hand",))
    result = train(tiny_config(model=model, steps=1), "synthetic", tmp_path / "run", progress=False)
    assert result.end_step == 1 and np.isfinite(result.losses[0])


def test_export_serves_a_new_gripper_with_no_training(my_hand_data, tmp_path, capsys):
    """`seededgrasp export-model --grippers`: the built-ins keep their rows, the new hand
    gets its cloud and the mean query, and predict serves it."""
    import torch

    from seededgrasp import SeededGrasp, scenes
    from seededgrasp.pretrained.export import main as export

    init = tiny_checkpoint(tmp_path / "gen.pt")
    out = tmp_path / "served.pt"
    export(init, out, grippers=("franka_panda", "my_hand"))
    assert "grippers franka_panda, my_hand" in capsys.readouterr().out
    was, now = load_checkpoint(init), load_checkpoint(out)
    q0, q1 = was["model"]["gripper_query"], now["model"]["gripper_query"]
    assert torch.equal(q1[0], q0[TINY_MODEL.grippers.index("franka_panda")])
    torch.testing.assert_close(q1[1], q0.mean(0))
    assert now["extra"]["grippers_from"] == list(TINY_MODEL.grippers)
    scene = scenes.load(sorted((my_hand_data / "scenes" / "eval").glob("*.npz"))[0])
    obj = int(np.flatnonzero(scene.labels >= 0)[0])
    seeder = "point:" + ",".join(f"{v:.4f}" for v in scene.points[obj])
    pred = SeededGrasp.load(out).predict(scene, "", "my_hand", k=2, seeder=seeder)
    assert len(pred.grasps) == 2
    with pytest.raises(SeededGraspError, match="unknown gripper 'no_such_hand'"):
        export(init, tmp_path / "bad.pt", grippers=("franka_panda", "no_such_hand"))
    with pytest.raises(SeededGraspError, match="list each gripper once"):
        export(init, tmp_path / "bad.pt", grippers=("allegro", "allegro"))
    assert not (tmp_path / "bad.pt").exists()
