"""The learned verifier: features a robot has (rigid-motion invariant), AUC against a
brute-force count, learning a separable rule, file round trip and refusals, and the
predict seam ranking by its P(lift)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from seededgrasp.errors import SeededGraspError
from seededgrasp.grippers import load
from seededgrasp.model.checkpoint import checkpoint_sha256
from seededgrasp.model.verifier import CONTACT_FEATURES, VerifierConfig, VerifierNet
from seededgrasp.predict import SeededGrasp
from seededgrasp.predict.contacts import closing_contacts
from seededgrasp.predict.verify import (
    POINT_SEED,
    Features,
    Verifier,
    grasp_features,
    native_bf16,
)
from seededgrasp.predict.view import Poses, SceneView
from seededgrasp.train.verifier import (
    Labels,
    VerifierTrainConfig,
    fine_tune,
    fit_verifier,
    roc_auc,
    selection_metrics,
)

GRIPPERS = ("franka_panda", "robotiq_3finger", "allegro")


def _grasps(scene, hand, k, seed=0):
    rng = np.random.default_rng(seed)
    i = int(np.flatnonzero(scene.labels == 0)[0])
    palm = scene.points[i] + rng.normal(0, 0.02, (k, 3)) + [0, 0, 0.04]
    rot = Rotation.random(k, random_state=seed).as_matrix()
    lo, hi = hand.joint_limits.T
    joints = lo + rng.random((k, hand.num_joints)) * (hi - lo)
    return i, palm, rot, joints


def test_features_do_not_change_when_the_whole_scene_moves(scene):
    """Everything is measured in the palm frame or as distances: a rigid motion of cloud,
    normals, table, seed and grasp together leaves every feature as it was."""
    hand = load("robotiq_3finger")
    i, palm, rot, joints = _grasps(scene, hand, 5)
    args = (SceneView(scene.points, scene.normals, scene.table_plane), scene.points[i])
    f0 = grasp_features(
        hand, GRIPPERS, Poses(palm, rot, joints), *args, closing=(0.5, 1.0), contact_steps=4
    )
    R = Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_matrix()
    t = np.array([0.4, -1.0, 0.25])
    plane = np.asarray(scene.table_plane, np.float64)
    moved_plane = np.r_[R @ plane[:3], plane[3] - (R @ plane[:3]) @ t]
    f1 = grasp_features(
        hand,
        GRIPPERS,
        Poses(palm @ R.T + t, R @ rot, joints),
        SceneView(scene.points @ R.T + t, scene.normals @ R.T, moved_plane),
        scene.points[i] @ R.T + t,
        closing=(0.5, 1.0),
        contact_steps=4,
    )
    for k in Features.KEYS:
        np.testing.assert_allclose(getattr(f0, k), getattr(f1, k), atol=2e-4)
    assert f0.hand.shape == (5, 64, 6) and f0.patch.shape == (5, 128, 7)
    assert f0.closing.shape == (5, 2, 64, 6)  # the hand at 0.5 and 1.0 of the way closed
    assert f0.contact.shape == (5, 64, CONTACT_FEATURES)  # where the closing hand stops
    assert f0.extra.shape == (5, VerifierConfig().extra_dim)
    assert (f0.extra[:, -8:-5] == [0, 1, 0]).all()  # the gripper one-hot, then the contacts


def test_the_closing_sweep_is_the_hand_moved_toward_its_closed_joints(scene):
    """Each closing set is the hand's own features at joints that far from the grasp's
    toward the closed joints; the Panda's closed fingers meet at its centre line."""
    hand = load("franka_panda")
    i, palm, rot, _ = _grasps(scene, hand, 4)
    joints = np.broadcast_to(hand.open_joints, (4, hand.num_joints)).copy()
    args = (SceneView(scene.points, scene.normals, scene.table_plane), scene.points[i])
    f = grasp_features(hand, GRIPPERS, Poses(palm, rot, joints), *args, closing=(0.5, 1.0))
    for s, frac in enumerate((0.5, 1.0)):
        moved = joints + frac * (hand.closed_joints - joints)
        at = grasp_features(hand, GRIPPERS, Poses(palm, rot, moved), *args)
        np.testing.assert_allclose(f.closing[:, s], at.hand, atol=1e-6)
    assert f.closing.shape == (4, 2, 64, 6)
    # the fingers slide along hand-frame y: closing moves their points in toward y = 0
    width = [np.abs(x[..., 1]).mean() for x in (f.hand, f.closing[:, 0], f.closing[:, 1])]
    assert width[0] > width[1] > width[2]


def test_an_old_verifier_config_has_no_closing_sweep_and_no_contacts():
    d = VerifierConfig().to_json()
    assert d["closing"] == [0.5, 1.0] and d["contact_steps"] == 8
    assert d["closing_path"] == "lift"
    del d["closing"], d["contact_steps"], d["closing_path"]  # saved before these fields
    old = VerifierConfig.from_json(d)
    assert old.closing == () and old.contact_steps == 0 and old.closing_path == "linear"
    assert old.extra_dim == VerifierConfig().extra_dim - 5  # no contact summary
    with pytest.raises(SeededGraspError, match="closing fractions"):
        VerifierConfig(closing=(0.0,))
    with pytest.raises(SeededGraspError, match="contact_steps must be >= 0, got -1"):
        VerifierConfig(contact_steps=-1)
    with pytest.raises(SeededGraspError, match="closing_path must be lift or linear"):
        VerifierConfig(closing_path="fast")


def test_one_shared_posing_gives_exactly_what_each_view_gives_alone(scene):
    """The grasp, its closing sweep and the closing contacts are posed once together (the
    sweep's 0.5 and 1.0 are contact steps 4 and 8): each view is bit for bit what it is
    when computed on its own, so sharing the work changes no trained verifier's input."""
    hand = load("allegro")
    i, palm, rot, joints = _grasps(scene, hand, 4)
    args = (SceneView(scene.points, scene.normals, scene.table_plane), scene.points[i])
    f = grasp_features(
        hand, GRIPPERS, Poses(palm, rot, joints), *args, closing=(0.5, 1.0), contact_steps=8
    )
    alone = grasp_features(hand, GRIPPERS, Poses(palm, rot, joints), *args)
    np.testing.assert_array_equal(f.hand, alone.hand)
    np.testing.assert_array_equal(f.patch, alone.patch)
    np.testing.assert_array_equal(f.extra[:, : alone.extra.shape[1]], alone.extra)
    for s, frac in enumerate((0.5, 1.0)):
        q = hand.closing_path(joints, [frac])[:, 0]
        np.testing.assert_array_equal(
            f.closing[:, s], grasp_features(hand, GRIPPERS, Poses(palm, rot, q), *args).hand
        )
    points, summary = closing_contacts(hand, Poses(palm, rot, joints), args[0], 64, POINT_SEED, 8)
    np.testing.assert_array_equal(f.contact, points.astype(np.float32))
    np.testing.assert_array_equal(f.extra[:, -5:], summary.astype(np.float32))
    assert f.contact[..., 6].any()  # some points touch: the contacts are not all empty


def test_the_allegros_closing_sweep_follows_the_lift_test_and_old_files_keep_theirs(scene):
    """ "lift" shows the hand at Gripper.closing_path's joints (every finger joint curls, as
    in the lift test); "linear", the path of verifiers saved before it, moves straight
    toward closed_joints, and so a loaded old verifier scores as it was trained."""
    hand = load("allegro")
    i, palm, rot, _ = _grasps(scene, hand, 3)
    joints = np.broadcast_to(hand.open_joints, (3, hand.num_joints)).copy()
    args = (SceneView(scene.points, scene.normals, scene.table_plane), scene.points[i])
    lift = grasp_features(hand, GRIPPERS, Poses(palm, rot, joints), *args, closing=(0.5,))
    old = grasp_features(
        hand, GRIPPERS, Poses(palm, rot, joints), *args, closing=(0.5,), closing_path="linear"
    )
    on_path = hand.closing_path(joints, [0.5])[:, 0]
    linear = joints + 0.5 * (hand.closed_joints - joints)
    for f, q in ((lift, on_path), (old, linear)):
        at = grasp_features(hand, GRIPPERS, Poses(palm, rot, q), *args)
        np.testing.assert_allclose(f.closing[:, 0], at.hand, atol=1e-6)
    assert not np.allclose(lift.closing, old.closing)


def test_roc_auc_counts_the_ordered_pairs():
    rng = np.random.default_rng(0)
    score = rng.integers(0, 5, 60).astype(float)  # ties on purpose
    label = rng.random(60) < 0.3
    pos, neg = score[label], score[~label]
    brute = np.mean([(p > n) + 0.5 * (p == n) for p in pos for n in neg])
    assert roc_auc(score, label) == pytest.approx(brute)
    assert roc_auc(score, np.zeros(60, bool)) is None


def _synthetic(n, seed, rule="hand"):
    """Random features; a grasp lifts iff its hand points are not deep in the cloud (or,
    ``rule="closing"``, iff its closed hand reaches into it; ``rule="contact"``, iff one of
    its closing contacts has a large value in the touch column)."""
    steps = 8 if rule == "contact" else 0  # the contact input only where the rule needs it
    cfg = VerifierConfig(hand_points=8, patch_points=8, width=16, head=16, contact_steps=steps)
    rng = np.random.default_rng(seed)
    hand = rng.normal(0, 1, (n, 8, 6)).astype(np.float32)
    patch = rng.normal(0, 1, (n, 8, 7)).astype(np.float32)
    extra = rng.normal(0, 1, (n, cfg.extra_dim)).astype(np.float32)
    closing = rng.normal(0, 1, (n, 2, 8, 6)).astype(np.float32)
    contact = rng.normal(0, 1, (n, 8 if steps else 0, 9)).astype(np.float32)
    ok = hand[:, :, 3].max(axis=1) < 1.2
    if rule == "closing":  # lifts iff the closed hand reaches the cloud somewhere
        ok = closing[:, 1, :, 3].max(axis=1) > 1.2
    if rule == "contact":
        ok = contact[:, :, 6].max(axis=1) > 1.2
    trial = np.arange(n) // 8
    f = Features(hand, patch, extra, closing, contact)
    return cfg, Labels(f, ok, trial, trial // 4, np.arange(n) % 8)


@pytest.mark.parametrize(("rule", "epochs"), [("hand", 25), ("closing", 25), ("contact", 60)])
def test_fit_learns_a_separable_rule_and_picks_better_than_rank_zero(rule, epochs):
    """(The contact rule is learned more slowly: 0.76 AUC at 25 epochs, 0.99 at 60.)"""
    cfg, labels = _synthetic(1600, 0, rule)
    net, log = fit_verifier(
        labels, VerifierNet(cfg), VerifierTrainConfig(epochs=epochs, lr=3e-3), progress=False
    )
    _, test = _synthetic(800, 1, rule)
    v = Verifier(net, "abc")
    m = selection_metrics(v.score_features(test.features), test)
    assert m["roc_auc"] > 0.9
    assert m["top1_success"] > m["raw_success"] + 0.2
    assert log["val_scenes"] > 0 and len(log["epochs"]) == epochs


def test_a_verifier_file_round_trips_and_refuses_another_generator(tmp_path):
    cfg, labels = _synthetic(64, 2)
    v = Verifier(VerifierNet(cfg), "a" * 64, {"trained_grippers": ["allegro"]})
    path = v.save(tmp_path / "verifier.pt")
    back = Verifier.load(path, "a" * 64)
    np.testing.assert_array_equal(
        v.score_features(labels.features), back.score_features(labels.features)
    )
    assert back.knows("allegro") and not back.knows("franka_panda")
    with pytest.raises(SeededGraspError, match="trained for generator"):
        Verifier.load(path, "b" * 64)
    bad = tmp_path / "bad.pt"
    bad.write_bytes(path.read_bytes()[:100])
    with pytest.raises(SeededGraspError, match="cannot be read"):
        Verifier.load(bad)
    with pytest.raises(SeededGraspError, match="does not exist"):
        Verifier.load(tmp_path / "none.pt")


def test_a_net_scoped_to_one_gripper_counts_only_for_its_grasps(tmp_path):
    """net_grippers: the third net scores the Allegro's grasps only. Each grasp's P(lift) is
    the sigmoid of the mean logit of the nets that score its gripper (read from the
    features' one-hot); the scopes round-trip through the file."""
    import torch

    from seededgrasp.model.verifier import GLOBAL_FEATURES, MAX_JOINTS

    cfg, labels = _synthetic(48, 3)
    f = labels.features
    start = GLOBAL_FEATURES + MAX_JOINTS
    f.extra[:, start : start + 3] = 0.0
    which = np.arange(48) % 3  # rows of the three grippers, interleaved
    f.extra[np.arange(48), start + which] = 1.0
    torch.manual_seed(0)
    nets = [VerifierNet(cfg) for _ in range(3)]
    v = Verifier(nets, "a" * 64, None, [None, None, ("allegro",)])
    assert v.members("allegro") == [0, 1, 2] and v.members("franka_panda") == [0, 1]
    x = [torch.from_numpy(getattr(f, k)) for k in Features.KEYS]
    with torch.inference_mode():
        logits = torch.stack([n(*x) for n in nets]).numpy()  # (3, 48)
    want = np.where(which == 2, logits.mean(0), logits[:2].mean(0))
    got = v.score_features(f)
    np.testing.assert_allclose(got, 1 / (1 + np.exp(-want)), rtol=1e-5)
    pair = Verifier(nets[:2], "a" * 64)  # without the third net: the others' scores
    # to float32 rounding: a batch of 32 rows may take another matmul kernel than 48 (seen
    # on an Intel Xeon: 1 ulp); the third net counting would move them by ~1e-2
    np.testing.assert_allclose(got[which < 2], pair.score_features(f[which < 2]), rtol=1e-6)
    back = Verifier.load(v.save(tmp_path / "scoped.pt"), "a" * 64)
    assert back.net_grippers == [None, None, ("allegro",)]
    np.testing.assert_array_equal(back.score_features(f), got)
    only = Verifier(nets[2:], "a" * 64, None, [("allegro",)])
    assert only.knows("allegro") and not only.knows("franka_panda")
    with pytest.raises(SeededGraspError, match="verifier's grippers are"):
        Verifier(nets[:1], "a" * 64, None, [("pandas",)])
    with pytest.raises(SeededGraspError, match="one per net"):
        Verifier(nets[:2], "a" * 64, None, [None])


def test_the_seam_ranks_by_p_lift_for_the_grippers_it_knows(checkpoint, scene, tmp_path):
    import torch

    torch.manual_seed(0)
    v = Verifier(
        VerifierNet(VerifierConfig()),
        checkpoint_sha256(checkpoint),
        {"trained_grippers": ["allegro"]},
    )
    path = v.save(tmp_path / "v.pt")
    model = SeededGrasp.load(checkpoint, verifier=path, verifier_precision="float32")  # as v
    i = int(np.flatnonzero(scene.labels == 0)[0])
    b = model.grasps_at(scene, i, "allegro", k=8, seed=1)
    assert b.ranked_by == "verifier" and np.all(np.diff(b.p_lift) <= 0)
    again = v.score(
        load("allegro"), Poses(b.palm, b.rot, b.joints), SceneView.of(scene), scene.points[i]
    )
    np.testing.assert_allclose(again, b.p_lift, rtol=1e-5)
    plain = SeededGrasp.load(checkpoint, verifier=None).grasps_at(scene, i, "allegro", k=8, seed=1)
    assert plain.ranked_by == "geometry" and plain.p_lift is None
    assert sorted(plain.sample) == sorted(b.sample)  # the same draw, another order
    other = model.grasps_at(scene, i, "franka_panda", k=4, seed=1)  # not trained on it
    assert other.ranked_by == "geometry"
    out = model.predict(scene, scene.objects[0].name, "allegro", k=8, seeder="label")
    assert out.grasps[0]["ranked_by"] == "verifier" and 0 <= out.grasps[0]["p_lift"] <= 1


def test_auto_never_loads_a_verifier_for_another_generator(checkpoint, tmp_path, monkeypatch):
    import seededgrasp.pretrained.default as dm
    from seededgrasp.pretrained.verifier import VERIFIER_ENV, default_verifier

    monkeypatch.delenv(VERIFIER_ENV, raising=False)
    monkeypatch.setattr(dm, "HERE", tmp_path)
    monkeypatch.setattr(dm, "cache_dir", lambda: tmp_path / "cache")
    v = Verifier(VerifierNet(VerifierConfig()), checkpoint_sha256(checkpoint))
    f = v.save(tmp_path / "verifier.pt")
    import json

    from seededgrasp.io import sha256_file

    pin = {
        "file": "verifier.pt",
        "size": f.stat().st_size,
        "sha256": sha256_file(f),
        "generator_sha256": v.generator_sha256,
    }
    (tmp_path / "verifier.json").write_text(json.dumps(pin))
    assert default_verifier(v.generator_sha256) == f
    assert default_verifier("0" * 64) is None  # another generator: geometric ranking
    assert SeededGrasp.load(checkpoint).verifier is not None  # auto finds it
    monkeypatch.setenv(VERIFIER_ENV, "none")
    assert SeededGrasp.load(checkpoint).verifier is None
    monkeypatch.delenv(VERIFIER_ENV)
    f.write_bytes(f.read_bytes()[:-8] + b"tampered")
    with pytest.raises(SeededGraspError, match="does not match"):
        default_verifier(v.generator_sha256)


def test_listwise_loss_is_minus_log_the_mass_on_the_lifting_samples():
    import torch

    from seededgrasp.train.verifier import listwise_loss

    logits = torch.tensor([0.0, 1.0, 2.0, 5.0, -1.0])
    y = torch.tensor([1.0, 0.0, 1.0, 0.0, 0.0])
    p1 = np.exp([0.0, 1.0, 2.0]) / np.exp([0.0, 1.0, 2.0]).sum()
    want = -np.log(p1[0] + p1[2])  # the second trial has no lifting sample: left out
    assert float(listwise_loss(logits, y, [3, 2])) == pytest.approx(want, rel=1e-6)
    assert float(listwise_loss(logits[3:], y[3:], [2])) == 0.0


def test_selection_metrics_say_what_the_top1_misses_fail_by_and_on_which_objects():
    """Three trials of four samples: the score picks sample 0 of each. Trial 0 (a clamp)
    picks a slip though sample 1 lifts, trial 1 (a clamp) a lift, trial 2 (a can) a
    no-contact among samples none of which lift."""
    cfg, labels = _synthetic(12, 4)
    labels.success[:] = [0, 1, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0]
    labels.trial[:] = np.repeat([0, 1, 2], 4)
    labels.failure.extend(["slipped_during_lift", None, "no_contact", "no_contact"])
    labels.failure.extend([None, "no_contact", "no_contact", "no_contact"])
    labels.failure.extend(["no_contact", "slipped_during_lift", "no_contact", "no_contact"])
    labels.target.extend(["clamp"] * 8 + ["can"] * 4)
    score = np.tile([1.0, 0.5, 0.2, 0.1], 3)
    m = selection_metrics(score, labels)
    assert m["top1_success"] == pytest.approx(1 / 3)
    miss = m["top1_misses"]
    assert miss["misses"] == 2
    assert miss["failures"] == {"slipped_during_lift": 1, "no_contact": 1}
    # [object, misses, trials, trials with a lifting sample], most misses first, then by name
    assert miss["objects"] == [["can", 1, 1, 0], ["clamp", 1, 2, 2]]
    labels.target.clear()  # labels without targets (synthetic, or old): no such entry
    assert "top1_misses" not in selection_metrics(score, labels)


def _for(labels: Labels, gripper: str) -> Labels:
    labels.gripper = [gripper] * len(labels)
    return labels


def test_a_fine_tune_learns_new_labels_with_the_nets_that_score_them():
    """A verifier fitted on one rule, fine-tuned on Allegro labels of another: the net that
    scores every gripper learns the new rule, the Panda-only net is left bit for bit, and
    the file keeps its scopes. (AUC after 40 epochs: 0.99 from three initial seeds.)"""
    import torch

    torch.manual_seed(0)  # the nets' initial weights, whatever ran before
    cfg, old = _synthetic(1600, 0, "hand")
    a, _ = fit_verifier(old, VerifierNet(cfg), VerifierTrainConfig(epochs=10), progress=False)
    b = VerifierNet(cfg)
    start = Verifier([a, b], "a" * 64, {"trained_grippers": ["franka_panda"], "samples": 1600},
                     [None, ("franka_panda",)])  # fmt: skip
    _, new = _synthetic(1600, 4, "closing")
    _, test = _synthetic(800, 5, "closing")
    before = roc_auc(start._score(test.features, [0], 256), test.success)
    tuned = fine_tune(
        start, _for(new, "allegro"), VerifierTrainConfig(epochs=40, lr=3e-3), progress=False
    )
    after = roc_auc(tuned._score(test.features, [0], 256), test.success)
    assert before < 0.7 < 0.9 < after
    assert tuned.net_grippers == [None, ("franka_panda",)]
    for k, v in b.state_dict().items():
        assert tuned.nets[1].state_dict()[k].equal(v)
    assert [n["tuned"] for n in tuned.info["nets"]] == [True, False]
    assert tuned.info["trained_grippers"] == ["allegro", "franka_panda"]
    assert tuned.info["samples"] == 3200 and tuned.info["fine_tune_samples"] == 1600
    with pytest.raises(SeededGraspError, match="no net of the verifier scores robotiq"):
        fine_tune(Verifier([b], "a" * 64, None, [("allegro",)]), _for(new, "robotiq_3finger"),
                  VerifierTrainConfig(epochs=1), progress=False)  # fmt: skip


def test_a_fine_tune_keeps_the_start_when_no_epoch_beats_it_held_out():
    """An absurd learning rate wrecks every epoch: the held-out AUC of the start (epoch 0)
    stays the best, so the net comes back as it went in."""
    import torch

    torch.manual_seed(0)
    cfg, old = _synthetic(1600, 0, "hand")
    fit = VerifierTrainConfig(epochs=25, lr=3e-3)
    a, _ = fit_verifier(old, VerifierNet(cfg), fit, progress=False)
    start = Verifier([a], "a" * 64, {"samples": 1600})
    state = {k: v.clone() for k, v in a.state_dict().items()}
    _, more = _synthetic(800, 6, "hand")
    tuned = fine_tune(
        start, _for(more, "allegro"), VerifierTrainConfig(epochs=2, lr=50.0), progress=False
    )
    log = tuned.info["nets"][0]
    assert log["best_epoch"] == 0 and log["epochs"][0]["roc_auc"] > 0.9
    assert all(e["roc_auc"] < log["epochs"][0]["roc_auc"] for e in log["epochs"][1:])
    for k, v in state.items():
        assert tuned.nets[0].state_dict()[k].equal(v)


def test_bfloat16_nets_score_close_to_float32_and_the_setting_round_trips(tmp_path):
    """precision="bfloat16" runs the nets under autocast: P(lift) moves by bfloat16 rounding
    only (it does move: the nets did run in bfloat16), float32 (a Verifier's default) is the
    nets' own logits, "auto" is bfloat16 where the CPU has it natively, and a bad name is
    one line listing the valid ones."""
    import torch

    cfg, labels = _synthetic(96, 4)
    f = labels.features
    torch.manual_seed(1)
    nets = [VerifierNet(cfg) for _ in range(2)]
    x = [torch.from_numpy(getattr(f, k)) for k in Features.KEYS]
    with torch.inference_mode():
        want = torch.sigmoid(torch.stack([n(*x) for n in nets]).mean(0)).numpy()
    v32 = Verifier(nets, "a" * 64)
    assert v32.precision == "float32"
    np.testing.assert_array_equal(v32.score_features(f), want.astype(np.float64))
    path = v32.save(tmp_path / "verifier.pt")
    v16 = Verifier.load(path, "a" * 64, precision="bfloat16")
    assert v16.precision == "bfloat16"
    p16 = v16.score_features(f)
    gap = np.abs(p16 - want)
    assert 0 < gap.max() < 0.02, gap.max()
    assert np.corrcoef(p16, want)[0, 1] > 0.99
    with pytest.raises(SeededGraspError, match="must be one of auto, float32, bfloat16"):
        Verifier(nets, "a" * 64, precision="float16")
    auto = Verifier(nets, "a" * 64, precision="auto")  # made concrete for this CPU
    assert auto.precision == ("bfloat16" if native_bf16() else "float32")
    np.testing.assert_array_equal(
        auto.score_features(f), (v16 if native_bf16() else v32).score_features(f)
    )
