"""``evaluate`` on a small real dataset: report shape, resuming, errors, determinism, policies."""

from __future__ import annotations

import json

import numpy as np
import pytest

from seededgrasp.errors import SeededGraspError
from seededgrasp.evaluation import runner
from seededgrasp.evaluation.config import EvalConfig
from seededgrasp.evaluation.policies import ModelPolicy
from seededgrasp.evaluation.report import REPORT_JSON, REPORT_MD, REPORT_PNG
from seededgrasp.grasps.world import Grasp
from seededgrasp.model.checkpoint import checkpoint_sha256
from shared_helpers import tiny_checkpoint

N = 3


def cfg(data, out, **kw) -> EvalConfig:
    return EvalConfig(data=data, out=out, trials_per_scene=N, **kw)


def records(out) -> list[dict]:
    return sorted(
        (
            r
            for p in sorted((out / "records").rglob("*.json"))
            for r in json.loads(p.read_text()).get("trials", [])
        ),
        key=lambda r: (r["scene"], r["trial"]),
    )


def outcome(recs):
    return [(r["scene"], r["trial"], r["object"], r["success"], r["failure"]) for r in recs]


@pytest.fixture(scope="module")
def gt_run(mini_data, tmp_path_factory):
    out = tmp_path_factory.mktemp("gt_run")
    return out, runner.evaluate(cfg(mini_data, out), progress=False)


def test_ground_truth_report_has_the_documented_shape(gt_run):
    out, summary = gt_run
    e = summary["per_gripper"]["franka_panda"]
    assert e["trials"] == 2 * N  # two eval scenes, N trials each
    assert 0 <= e["successes"] <= e["trials"]
    assert e["rate"] == pytest.approx(e["successes"] / e["trials"])
    lo, hi = e["ci95"]
    assert 0 <= lo <= e["rate"] <= hi <= 1
    assert summary["mean_rate"] == pytest.approx(e["rate"])
    assert sum(summary["failures"].values()) == e["trials"] - e["successes"]
    assert summary["protocol"]["name"] == "lift"
    assert summary["protocol"]["max_penetration"] == 0.01
    on_disk = json.loads((out / REPORT_JSON).read_text())
    assert on_disk["per_gripper"] == json.loads(json.dumps(summary["per_gripper"]))
    assert (out / REPORT_PNG).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = (out / REPORT_MD).read_text()
    assert "| franka_panda | 6 |" in md and "max_penetration" in md
    objs = summary["per_object"]["franka_panda"]
    assert sum(o["trials"] for o in objs.values()) == e["trials"]
    recs = records(out)
    assert len(recs) == 2 * N and all(r["seeder"] == "none" for r in recs)
    assert summary["seeder"] == "none" and summary["policy"] == "ground-truth"
    assert all(r["failure"] is None if r["success"] else r["failure"] for r in recs)


def test_a_rerun_skips_finished_jobs_and_redoes_a_missing_one(mini_data, gt_run, monkeypatch):
    out, first = gt_run
    calls = []
    real = runner.run_job
    monkeypatch.setattr(runner, "run_job", lambda *a, **k: calls.append(a[1:]) or real(*a, **k))
    again = runner.evaluate(cfg(mini_data, out), progress=False)
    assert calls == []
    assert again["per_gripper"] == first["per_gripper"]
    before = outcome(records(out))
    (out / "records" / "franka_panda" / "eval" / "scene_00001.json").unlink()
    runner.evaluate(cfg(mini_data, out), progress=False)
    assert calls == [("franka_panda", "eval", "scene_00001")]
    assert outcome(records(out)) == before  # same seed, same trials


def test_other_settings_in_the_same_folder_are_refused(mini_data, gt_run):
    out, _ = gt_run
    with pytest.raises(SeededGraspError, match="trials_per_scene"):
        runner.evaluate(EvalConfig(data=mini_data, out=out, trials_per_scene=N + 1), progress=False)


def test_resuming_under_another_mujoco_is_refused(mini_data, gt_run, tmp_path):
    import shutil

    import mujoco

    out = tmp_path / "copy"
    shutil.copytree(gt_run[0], out)
    saved = json.loads((out / "config.json").read_text())
    assert saved["versions"]["mujoco"] == mujoco.__version__  # the physics of its trials
    (out / "config.json").write_text(json.dumps({**saved, "versions": {"mujoco": "0.0.1"}}))
    with pytest.raises(SeededGraspError, match=r"simulated with MuJoCo 0\.0\.1") as err:
        runner.evaluate(cfg(mini_data, out), progress=False)
    assert "install mujoco==0.0.1" in str(err.value) and "\n" not in str(err.value)


def test_an_unreadable_scene_is_reported_and_skipped(mini_copy, tmp_path):
    (mini_copy / "scenes" / "eval" / "scene_00000.npz").write_bytes(b"not a scene")
    summary = runner.evaluate(cfg(mini_copy, tmp_path / "out"), progress=False)
    assert summary["jobs"] == {"planned": 2, "done": 1, "errors": 1}
    assert summary["errors"][0]["scene"] == "eval/scene_00000"
    assert summary["per_gripper"]["franka_panda"]["trials"] == N
    assert "eval/scene_00000" in (tmp_path / "out" / REPORT_MD).read_text()


def test_two_workers_give_the_same_trials_as_one(mini_data, gt_run, tmp_path):
    out, _ = gt_run
    runner.evaluate(cfg(mini_data, tmp_path / "w2", workers=2), progress=False)
    assert outcome(records(tmp_path / "w2")) == outcome(records(out))


def test_scene_windows_are_shards_of_one_eval(mini_data, gt_run, tmp_path):
    out, first = gt_run
    shard = tmp_path / "shards"
    part = runner.evaluate(cfg(mini_data, shard, first_scene=1, max_scenes=1), progress=False)
    assert part["jobs"]["planned"] == 1
    assert {r["scene"] for r in records(shard)} == {"eval/scene_00001"}
    whole = runner.evaluate(cfg(mini_data, shard), progress=False)  # runs the other scene only
    assert outcome(records(shard)) == outcome(records(out))
    counts = [
        {k: s["per_gripper"]["franka_panda"][k] for k in ("trials", "successes")}
        for s in (whole, first)
    ]
    assert counts[0] == counts[1] and whole["failures"] == first["failures"]
    with pytest.raises(SeededGraspError, match="from --first-scene 2 on"):
        runner.evaluate(cfg(mini_data, tmp_path / "none", first_scene=2), progress=False)


def test_canonical_policy_uses_oracle_seeds_on_the_target(mini_data, tmp_path):
    summary = runner.evaluate(cfg(mini_data, tmp_path / "can", policy="canonical"), progress=False)
    recs = records(tmp_path / "can")
    assert len(recs) == 2 * N and summary["seed_on_target"] == 1.0
    for r in recs:
        assert r["seeder"] == "oracle" and r["seed"]["label"] == r["target"]
        # the canonical palm sits 6 cm from the seed point along its normal
        d = np.linalg.norm(np.subtract(r["grasp"]["palm_pos"], r["seed"]["point"]))
        assert d == pytest.approx(0.06, abs=1e-9)


def test_retrieval_only_answers_for_seen_objects(mini_data, tmp_path):
    unseen = runner.evaluate(
        cfg(mini_data, tmp_path / "r_eval", policy="retrieval"), progress=False
    )
    seen_ids = set(
        json.loads((mini_data / "dataset.json").read_text())["splits"]["train"]["object_ids"]
    )
    for r in records(tmp_path / "r_eval"):
        assert (r["skipped"] is None) == (r["object"] in seen_ids)
    assert unseen["skipped"] == sum(
        r["object"] not in seen_ids for r in records(tmp_path / "r_eval")
    )
    runner.evaluate(
        cfg(mini_data, tmp_path / "r_train", policy="retrieval", split="train"), progress=False
    )
    recs = records(tmp_path / "r_train")
    assert recs and all(r["skipped"] is None for r in recs)
    gt = runner.evaluate(cfg(mini_data, tmp_path / "gt_train", split="train"), progress=False)
    # on the training scene the nearest training grasp is a ground-truth grasp of the target
    assert gt["per_gripper"]["franka_panda"]["trials"] == len(recs)


def test_a_model_policy_is_any_predictor(mini_data, tmp_path):
    calls = []

    def far_away(scene, seed_index, gripper, k, seed):
        calls.append((seed_index, gripper, k))
        p = scene.points[seed_index] + np.array([0.0, 0.0, 0.5])
        return [Grasp(p, np.array([0.0, 1.0, 0.0, 0.0]), np.array([0.04, 0.04]))]

    c = cfg(mini_data, tmp_path / "model", policy="model", checkpoint=tmp_path / "unused")
    summary = runner.evaluate(c, policy=ModelPolicy(far_away), progress=False)
    assert len(calls) == 2 * N and all(g == "franka_panda" and k == 1 for _, g, k in calls)
    assert summary["per_gripper"]["franka_panda"]["successes"] == 0
    assert summary["failures"]["no_contact"] == 2 * N


def test_config_errors_name_the_flag(mini_data, tmp_path):
    with pytest.raises(SeededGraspError, match="--checkpoint"):
        EvalConfig(data=mini_data, out=tmp_path, policy="model")
    with pytest.raises(SeededGraspError, match="--policy"):
        EvalConfig(data=mini_data, out=tmp_path, policy="oracle")
    with pytest.raises(SeededGraspError, match="allegro"):
        runner.evaluate(EvalConfig(data=mini_data, out=tmp_path, gripper="allegro"), progress=False)
    with pytest.raises(SeededGraspError, match="not a dataset folder"):
        runner.evaluate(EvalConfig(data=tmp_path, out=tmp_path / "o"), progress=False)


class _Seed:
    def __init__(self, scene, label):
        self.index = int(np.flatnonzero(scene.labels == label)[0])
        self.point = scene.points[self.index]
        self.label = label
        self.pixel = (500.0, 500.0)
        self.seeder = "fake:first-object"
        self.raw = None


class _FirstObjectSeeder:
    """Always seeds object 0, whatever the instruction (so later targets are missed)."""

    instructions: list[str] = []

    def seed(self, scene, instruction, gripper=None, rng=None):
        self.instructions.append(instruction)
        return _Seed(scene, 0)


def test_other_seeders_come_from_the_seeders_package(mini_data, tmp_path, monkeypatch):
    import types

    from seededgrasp.evaluation import seeding

    fake = _FirstObjectSeeder()
    monkeypatch.setitem(
        __import__("sys").modules,
        "seededgrasp.seeders",
        types.SimpleNamespace(get=lambda spec: fake),
    )
    monkeypatch.setattr(seeding, "_seeders", {})
    summary = runner.evaluate(
        cfg(mini_data, tmp_path / "lab", policy="canonical", seeder="label"), progress=False
    )
    recs = records(tmp_path / "lab")
    assert all(r["seeder"] == "label" and r["seed"]["seeder"] == "fake:first-object" for r in recs)
    assert [r["seed_on_target"] for r in recs] == [r["target"] == 0 for r in recs]
    assert summary["seed_on_target"] == pytest.approx(np.mean([r["target"] == 0 for r in recs]))
    assert len(fake.instructions) == len(recs)  # instruction = the target's name
    assert set(fake.instructions) <= {
        "red box",
        "blue can",
        "green ball",
        "yellow capsule",
        "white mug",
        "orange bowl",
        "purple cube",
        "wooden plank",
        "hammer",
        "dumbbell",
        "bottle",
        "black tube",
    }


def test_an_unknown_seeder_fails_before_any_trial(mini_data, tmp_path, monkeypatch):
    from seededgrasp.evaluation import seeding

    monkeypatch.setattr(seeding, "_seeders", {})
    with pytest.raises(SeededGraspError, match="unknown VLM provider"):
        runner.evaluate(
            cfg(mini_data, tmp_path / "x", policy="canonical", seeder="vlm:claude"), progress=False
        )
    assert not (tmp_path / "x" / "records").exists()


def test_model_policy_from_a_checkpoint(mini_data, tmp_path):
    """An untrained tiny network saved as a checkpoint: the tool loads and samples it."""
    from seededgrasp.representation.spec import gripper_spec

    ckpt = tiny_checkpoint(tmp_path / "ckpt.pt")
    runs = [
        runner.evaluate(
            cfg(mini_data, tmp_path / f"m{i}", policy="model", checkpoint=ckpt, max_scenes=1),
            progress=False,
        )
        for i in range(2)
    ]
    recs = records(tmp_path / "m0")
    assert len(recs) == N and runs[0]["failures"] == runs[1]["failures"]
    assert [r["grasp"] for r in recs] == [r["grasp"] for r in records(tmp_path / "m1")]
    assert outcome(recs) == outcome(records(tmp_path / "m1"))
    lo, hi = gripper_spec("franka_panda").joint_limits.T
    for r in recs:
        j = np.asarray(r["grasp"]["joints"])
        assert j.shape == (2,) and (j >= lo - 1e-9).all() and (j <= hi + 1e-9).all()
        assert np.linalg.norm(r["grasp"]["quat"]) == pytest.approx(1.0)
        assert r["failure"] in (None, *runs[0]["failures"])


def test_a_resume_refuses_a_model_replaced_at_the_same_path(mini_data, tmp_path):
    """The records name their generator by its file's SHA-256, not by its path: a model
    retrained into the same file is refused on resume; a folder from before the SHA-256 was
    recorded resumes with the model given."""
    ckpt = tiny_checkpoint(tmp_path / "ckpt.pt")
    c = dict(policy="model", checkpoint=ckpt, max_scenes=1)
    out = tmp_path / "m"
    runner.evaluate(cfg(mini_data, out, **c), progress=False)
    saved = json.loads((out / "config.json").read_text())
    assert saved["config"]["checkpoint_sha256"] == checkpoint_sha256(ckpt)
    before = records(out)
    tiny_checkpoint(ckpt, seed=1)  # retrained in place
    with pytest.raises(SeededGraspError, match="checkpoint_sha256 differ"):
        runner.evaluate(cfg(mini_data, out, **c), progress=False)
    assert records(out) == before
    del saved["config"]["checkpoint_sha256"]  # written before the field existed
    (out / "config.json").write_text(json.dumps(saved))
    for path in (out / "records").rglob("*.json"):  # ... and records carried no digest
        rec = json.loads(path.read_text())
        del rec["settings"]
        path.write_text(json.dumps(rec))
    runner.evaluate(cfg(mini_data, out, **c), progress=False)
    assert records(out) == before


def test_an_unreadable_checkpoint_fails_before_the_output_folder_exists(mini_data, tmp_path):
    bad = tmp_path / "trunc.pt"
    bad.write_bytes(b"not a checkpoint")
    out = tmp_path / "e"
    with pytest.raises(SeededGraspError, match="not a readable checkpoint"):
        runner.evaluate(
            EvalConfig(data=mini_data, out=out, policy="model", checkpoint=bad), progress=False
        )
    assert not out.exists()


def test_visible_targets_need_no_ground_truth(mini_data, tmp_path):
    """``--targets visible``: every object with enough cloud points is a target, seeded by
    the label seeder, even where the dataset has no in-scene grasps for the gripper."""
    from seededgrasp.evaluation.trials import VISIBLE_POINTS
    from seededgrasp.scenes import load

    c = cfg(mini_data, tmp_path / "vis", policy="canonical", seeder="label", targets="visible")
    runner.evaluate(c, progress=False)
    recs = records(tmp_path / "vis")
    for name in ("scene_00000", "scene_00001"):
        scene = load(mini_data / "scenes" / "eval" / f"{name}.npz")
        labels, counts = np.unique(scene.labels, return_counts=True)
        want = {
            int(k) for k, n in zip(labels, counts, strict=True) if k >= 0 and n >= VISIBLE_POINTS
        }
        got = {r["target"] for r in recs if r["scene"] == f"eval/{name}"}
        assert got <= want and len(got) == min(N, len(want))
        assert all(r["seed_on_target"] for r in recs if r["scene"] == f"eval/{name}")
    with pytest.raises(SeededGraspError, match="--targets visible"):
        cfg(mini_data, tmp_path / "x", policy="canonical", targets="visible")  # oracle seeds


def test_objects_narrow_the_targets_and_scenes_without_them_give_none(
    mini_data, mini_copy, gt_run, tmp_path
):
    """``--objects``: only those ids are targets (every trial of a scene goes to them); a
    scene without them records why it has no trials; an id not in the split is refused."""
    out, _ = gt_run
    by_scene: dict[str, set[str]] = {}
    for r in records(out):
        by_scene.setdefault(r["scene"], set()).add(r["object"])
    only = sorted(by_scene["eval/scene_00000"])[0]
    summary = runner.evaluate(cfg(mini_data, tmp_path / "one", objects=(only,)), progress=False)
    recs = records(tmp_path / "one")
    assert recs and {r["object"] for r in recs} == {only}
    for scene in by_scene:
        n = sum(r["scene"] == scene for r in recs)
        assert n == (N if only in by_scene[scene] else 0)
    if not all(only in objs for objs in by_scene.values()):
        notes = [
            json.loads(p.read_text())["note"]
            for p in (tmp_path / "one" / "records").rglob("*.json")
        ]
        assert f"no franka_panda ground-truth grasps on {only} in this scene" in notes
    assert summary["objects"] == [only]
    assert f"Targets: only {only}." in (tmp_path / "one" / REPORT_MD).read_text()
    desc = json.loads((mini_copy / "dataset.json").read_text())
    desc["splits"]["eval"]["object_ids"] = sorted(set().union(*by_scene.values()))
    (mini_copy / "dataset.json").write_text(json.dumps(desc))
    with pytest.raises(SeededGraspError, match="no_such_thing not in the eval split") as err:
        runner.evaluate(cfg(mini_copy, tmp_path / "typo", objects=("no_such_thing",)))
    assert only in str(err.value) and not (tmp_path / "typo").exists()


def test_a_folder_from_before_objects_still_resumes(mini_data, gt_run, tmp_path, monkeypatch):
    import shutil

    out = tmp_path / "old"
    shutil.copytree(gt_run[0], out)
    saved = json.loads((out / "config.json").read_text())
    del saved["config"]["objects"]
    (out / "config.json").write_text(json.dumps(saved))
    calls = []
    real = runner.run_job
    monkeypatch.setattr(runner, "run_job", lambda *a, **k: calls.append(a[1:]) or real(*a, **k))
    again = runner.evaluate(cfg(mini_data, out), progress=False)  # not refused: resumed
    assert calls == [] and again["per_gripper"]["franka_panda"]["trials"] == 2 * N


def test_a_seeder_for_the_ground_truth_policy_is_refused_not_ignored(mini_data, tmp_path):
    """The ground-truth row has no seed point: a --seeder there (even a bogus one) would be
    silently unused, so the report would not be what was asked for."""
    for seeder in ("label", "bogus"):
        with pytest.raises(SeededGraspError, match=f"--seeder {seeder} is unused by --policy gr"):
            cfg(mini_data, tmp_path / "g", seeder=seeder)
    assert cfg(mini_data, tmp_path / "g", policy="canonical", seeder="label").seeder == "label"


def test_the_command_says_which_jobs_failed_and_fails_when_all_did(
    mini_data, tmp_path, capsys, monkeypatch
):
    """A job that fails is skipped with its error in the records; the command names it on
    stderr, and when every job failed it exits 2 rather than print a table of 0 trials."""
    from seededgrasp.cli import main

    def boom(*args, **kwargs):
        raise SeededGraspError("unknown object set 'myobj_eval'")

    monkeypatch.setattr(runner, "run_trials", boom)
    argv = ["eval", "--data", str(mini_data), "--out", str(tmp_path / "e"), "--max-scenes", "1"]
    with pytest.raises(SystemExit) as code:
        main([*argv, "--policy", "canonical", "--gripper", "franka_panda"])
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if "eval:" not in ln]
    assert code.value.code == 2 and len(err) == 2, err
    assert "1 job(s) failed and were skipped" in err[0] and "myobj_eval" in err[0]
    assert err[1].startswith("error: every job failed") and "myobj_eval" in err[1]
    report = (tmp_path / "e" / "report.md").read_text()  # the report says the same
    assert "myobj_eval" in report and "| franka_panda | 0 | 0 | - | - |" in report  # no rate


def test_records_made_with_other_settings_are_refused_not_counted(mini_data, tmp_path):
    """Each record carries a digest of the settings: a shard's records copied into a folder
    of other settings (or written there by a racing run) are refused, not reported as this
    run's; records from before the digest count as the folder's."""
    import shutil

    one = dict(policy="canonical", gripper="franka_panda", max_scenes=1)
    a, b = tmp_path / "a", tmp_path / "b"
    runner.evaluate(cfg(mini_data, a, **one), progress=False)
    runner.evaluate(cfg(mini_data, b, seed=9, **one), progress=False)
    (rec,) = (b / "records").rglob("*.json")
    mine = a / rec.relative_to(b)
    kept = mine.read_bytes()
    shutil.copy(rec, mine)  # `cp` of another shard's record over this folder's
    with pytest.raises(SeededGraspError, match="1 record.s. in .* other settings"):
        runner.evaluate(cfg(mini_data, a, **one), progress=False)
    old = json.loads(kept)
    assert old.pop("settings") == runner.settings_key(cfg(mini_data, a, **one))
    mine.write_text(json.dumps(old))  # as written before records carried the digest
    again = runner.evaluate(cfg(mini_data, a, **one), progress=False)
    assert again["jobs"] == {"planned": 1, "done": 1, "errors": 0}
    # a window's report says it is one (shards overwrite each other's report.json)
    assert again["window"] == {"first_scene": 0, "scenes": 1, "of": 2}
    assert "Scenes 1-1 of the split's 2 only" in (a / "report.md").read_text()


def test_the_verifier_precision_is_saved_as_chosen_and_keys_the_records_unless_float32(
    mini_data, tmp_path
):
    """An eval saves the precision its verifier ran in ("auto" made concrete; float32 where
    no verifier ranks: other policies, one raw sample, --verifier none). Records of a
    bfloat16 run are another run's; float32 is left out of the digest, so folders written
    before the field existed still resume."""
    from dataclasses import replace

    from seededgrasp.io import settings_digest
    from seededgrasp.predict.verify import native_bf16

    base = cfg(mini_data, tmp_path / "a", policy="canonical", verifier_precision="bfloat16")
    assert base.verifier_precision == "float32"  # no verifier ranks a canonical grasp
    ck = tmp_path / "model.pt"
    ranked = cfg(mini_data, tmp_path / "b", policy="model", checkpoint=ck, samples=8)
    assert ranked.verifier_precision == ("bfloat16" if native_bf16() else "float32")
    r32 = replace(ranked, verifier_precision="float32")
    before = settings_digest(r32, (*runner._NOT_RESULTS, "verifier_precision"))
    assert runner.settings_key(r32) == before
    assert runner.settings_key(replace(r32, verifier_precision="bfloat16")) != before
    for other in (dict(samples=1), dict(samples=8, verifier="none")):
        one = cfg(mini_data, tmp_path / "c", policy="model", checkpoint=ck, **other)
        assert one.verifier_precision == "float32"
