"""Self-training on lifted samples: the split from every-sample eval folders, the fine-tune's
start (--init) and the one-line refusals."""

import dataclasses
import json
import shutil

import numpy as np
import pytest
import torch
from train_tiny_setup import tiny_config

from seededgrasp.errors import SeededGraspError
from seededgrasp.geometry import matrix_to_quat
from seededgrasp.grippers import load as load_gripper
from seededgrasp.model.checkpoint import load_checkpoint, sampling_weights
from seededgrasp.representation.vector import vector_to_pose
from seededgrasp.scenes.generate import GenerateConfig, generate
from seededgrasp.train.lifted import lifted_split
from seededgrasp.train.loop import build, init_weights, train
from shared_helpers import TINY_MODEL, refused, tiny_checkpoint

GRIPPER = "franka_panda"
# per trial: (seed index, outcome of each sample)
TRIALS = [(5, [True, False, True, False]), (40, [False, False, False]), (77, [False, True])]


def _grasps(rng, n, gripper):
    from scipy.spatial.transform import Rotation

    lo, hi = np.asarray(gripper.joint_limits).T
    rot = Rotation.random(n, random_state=rng).as_matrix()
    return rng.uniform(-0.1, 0.1, (n, 3)) + [0, 0, 0.1], rot, rng.uniform(lo, hi, (n, len(lo)))


def _label_folder(root, data, split="train", every_sample=True):
    """An every-sample eval folder as `seededgrasp eval` writes it: config.json and one record
    per (gripper, scene) with each trial's seed and tested samples."""
    g, rng = load_gripper(GRIPPER), np.random.default_rng(0)
    trials = []
    for i, (seed, outcome) in enumerate(TRIALS):
        palm, rot, joints = _grasps(rng, len(outcome), g)
        samples = [
            {
                "success": ok,
                "grasp": {
                    "palm_pos": p.tolist(),
                    "quat": matrix_to_quat(r).tolist(),
                    "joints": j.tolist(),
                },
            }
            for ok, p, r, j in zip(outcome, palm, rot, joints, strict=True)
        ]
        trials.append({"trial": i, "seed": {"index": seed}, "samples": samples})
    rec = {
        "gripper": GRIPPER,
        "split": split,
        "scene": "scene_00000",
        "status": "done",
        "trials": trials,
    }
    path = root / "records" / GRIPPER / split / "scene_00000.json"
    path.parent.mkdir(parents=True)
    path.write_text(json.dumps(rec))
    cfg = {"data": str(data), "split": split, "every_sample": every_sample, "checkpoint": "gen.pt"}
    (root / "config.json").write_text(json.dumps({"type": "EvalConfig", "config": cfg}))
    return root, trials


@pytest.fixture(scope="module")
def labelled(tmp_path_factory):
    """A dataset folder with one train scene and a label folder of three trials on it."""
    root = tmp_path_factory.mktemp("lifted")
    made = root / "made"
    generate(GenerateConfig(out=made, count=1, objects="procedural", seed=3), progress=False)
    data = root / "data"
    (data / "scenes" / "train").mkdir(parents=True)
    shutil.copy(made / "scene_00000.npz", data / "scenes" / "train" / "scene_00000.npz")
    folder, trials = _label_folder(root / "labels", data)
    return data, folder, trials


def _specs():
    _, specs, _ = build(tiny_config())
    return specs


def test_each_trial_becomes_a_group_of_its_lifting_samples_at_its_seed(labelled):
    data, folder, trials = labelled
    specs = _specs()
    split = lifted_split([folder], data, specs, TINY_MODEL.grippers, 16)
    lifted = [(t["seed"]["index"], [s for s in t["samples"] if s["success"]]) for t in trials]
    lifted = [(seed, ok) for seed, ok in lifted if ok]  # the trial without a lift is left out
    assert split.counts() == {GRIPPER: sum(len(ok) for _, ok in lifted)} == {GRIPPER: 3}
    assert split.group_len.tolist() == [len(ok) for _, ok in lifted]
    assert split.xyz.shape == (1, 2048, 3) and split.knn.shape == (1, 2048, 16)
    for q, (seed, ok) in enumerate(lifted):
        rows = range(int(split.group_start[q]), int(split.group_start[q] + split.group_len[q]))
        assert (split.seeds[list(rows)] == seed).all()  # every one of the 8 seed slots
        for r, s in zip(rows, ok, strict=True):  # the rows round-trip to the tested grasps
            vec = torch.cat([split.palm[r], split.euler[r], split.joints[r]]).double().numpy()
            palm, rot, joints = vector_to_pose(vec, np.zeros(3), specs[GRIPPER])
            np.testing.assert_allclose(palm, s["grasp"]["palm_pos"], atol=1e-5)
            np.testing.assert_allclose(
                matrix_to_quat(rot) * np.sign(matrix_to_quat(rot)[0]),
                np.asarray(s["grasp"]["quat"]) * np.sign(s["grasp"]["quat"][0]),
                atol=1e-5,
            )
            np.testing.assert_allclose(joints, s["grasp"]["joints"], atol=1e-5)


def test_lifted_split_refusals_are_one_line(labelled, tmp_path):
    data, folder, _ = labelled
    specs = _specs()

    def split_of(f, on=data, grippers=TINY_MODEL.grippers):
        return lifted_split([f], on, specs, grippers, 16)

    leak, _ = _label_folder(tmp_path / "eval", data, split="eval")
    assert "leak" in refused(split_of, leak, "eval-split trials")
    one, _ = _label_folder(tmp_path / "one", data, every_sample=False)
    refused(split_of, one, "not evaluated with --every-sample")
    refused(split_of, tmp_path / "nothing", "not an eval folder")
    other = tmp_path / "other"
    msg = refused(lambda f: split_of(f, on=other), folder, "was labelled on")
    assert f"--data {data}" in msg
    refused(lambda f: split_of(f, grippers=("allegro",)), folder, "no lifting samples of allegro")


def test_a_fine_tune_starts_from_the_init_checkpoints_sampling_weights(labelled, tmp_path):
    data, folder, _ = labelled
    init = tiny_checkpoint(tmp_path / "gen.pt")
    cfg = tiny_config(init=str(init), lifted=(str(folder),), grasps_per_scene=2, steps=2)
    net, specs, _ = build(cfg)
    norm = init_weights(net, cfg, specs)
    assert norm.state_dict() == load_checkpoint(init)["normalizer"]
    want = sampling_weights(load_checkpoint(init))
    assert all(torch.equal(v, want[k]) for k, v in net.state_dict().items())
    wider = tiny_config(init=str(init), model=dataclasses.replace(TINY_MODEL, hidden=32))
    w_net, w_specs, _ = build(wider)
    with pytest.raises(Exception, match="another network") as err:
        init_weights(w_net, wider, w_specs)
    assert "\n" not in str(err.value)

    result = train(cfg, str(data), tmp_path / "run", progress=False)
    assert result.end_step == 2 and all(np.isfinite(result.losses))
    saved = json.loads((tmp_path / "run" / "config.json").read_text())["config"]
    assert saved["init"] == str(init) and saved["lifted"] == [str(folder)]
    # it trained from the init weights: two small steps away from them, not a fresh start
    trained = load_checkpoint(tmp_path / "run" / "checkpoint.pt")["model"]
    fresh = build(tiny_config(seed=1))[0].state_dict()

    def dist(w):
        return sum((w[k] - want[k]).abs().sum().item() for k in want if want[k].is_floating_point())

    assert 0 < dist(trained) < 0.1 * dist(fresh)
    with pytest.raises(Exception, match="packed split already"):
        train(cfg, str(tmp_path / "x.npz"), tmp_path / "run2", progress=False)


def test_a_fine_tune_may_serve_other_grippers_rows_carried_by_name(tmp_path):
    """--init with --grippers: the per-gripper rows follow their names; a new gripper starts
    with its own cloud and the mean of the init's queries; every other weight is the init's."""
    from seededgrasp.model.grippers import PER_GRIPPER
    from seededgrasp.representation.spec import gripper_spec

    init = tiny_checkpoint(tmp_path / "gen.pt")
    want = sampling_weights(load_checkpoint(init))
    panda = gripper_spec("franka_panda", TINY_MODEL.gripper_points)
    specs = {
        "allegro": gripper_spec("allegro", TINY_MODEL.gripper_points),
        "my_hand": dataclasses.replace(panda, name="my_hand"),  # a gripper new to the model
    }
    model = dataclasses.replace(TINY_MODEL, grippers=("allegro", "my_hand"))
    cfg = tiny_config(init=str(init), model=model, seed=3)
    net, _, _ = build(cfg, specs)
    fresh = {k: v.clone() for k, v in net.state_dict().items()}
    norm = init_weights(net, cfg, specs)
    got = net.state_dict()
    a = TINY_MODEL.grippers.index("allegro")
    for k in PER_GRIPPER:
        assert torch.equal(got[k][0], want[k][a]), k  # the allegro's row, moved from row 2
    for k in PER_GRIPPER[1:]:  # the new hand's cloud, normals, curvature, graph: its own
        assert torch.equal(got[k][1], fresh[k][1]), k
    torch.testing.assert_close(got["gripper_query"][1], want["gripper_query"].mean(0))
    assert all(torch.equal(v, want[k]) for k, v in got.items() if k not in PER_GRIPPER)
    saved = load_checkpoint(init)["normalizer"]
    assert norm.lower["allegro"].tolist() == saved["lower"]["allegro"]
    assert list(norm.lower) == ["allegro", "my_hand"]


def test_lifted_top_keeps_the_lifts_the_verifier_scores_highest(labelled, tmp_path):
    from seededgrasp.model.run_config import TrainConfig
    from seededgrasp.model.verifier import VerifierConfig, VerifierNet
    from seededgrasp.predict.verify import Verifier
    from seededgrasp.predict.view import SceneView
    from seededgrasp.scenes import load
    from seededgrasp.train.verifier import record_grasps

    data, folder, trials = labelled
    specs = _specs()
    torch.manual_seed(0)
    path = Verifier(VerifierNet(VerifierConfig()), None).save(tmp_path / "v.pt")
    split = lifted_split([folder], data, specs, TINY_MODEL.grippers, 16, top=1, verifier=path)
    assert split.group_len.tolist() == [1, 1]  # trial 0's two lifts -> its best; trial 2's one
    ok = [s for s in trials[0]["samples"] if s["success"]]
    scene = load(data / "scenes" / "train" / "scene_00000.npz")
    p = Verifier.load(path).score(
        load_gripper(GRIPPER),
        record_grasps(ok),
        SceneView.of(scene),
        scene.points[trials[0]["seed"]["index"]],
    )
    assert p[0] != p[1]
    r = int(split.group_start[0])
    vec = torch.cat([split.palm[r], split.euler[r], split.joints[r]]).double().numpy()
    palm, _, _ = vector_to_pose(vec, np.zeros(3), specs[GRIPPER])
    np.testing.assert_allclose(palm, ok[int(np.argmax(p))]["grasp"]["palm_pos"], atol=1e-5)
    with pytest.raises(SeededGraspError, match="--lifted-verifier"):
        TrainConfig(lifted_top=2)
