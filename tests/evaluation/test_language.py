"""The language test: prompts files, scenes holding the target, recognition and success."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from seededgrasp.cli import main
from seededgrasp.errors import SeededGraspError
from seededgrasp.evaluation.config import LanguageConfig
from seededgrasp.evaluation.language import (
    LANGUAGE_JSON,
    evaluate_language,
    read_prompts,
    resolve_prompts,
    run_prompt,
    scene_ids,
    shipped_prompts,
)
from seededgrasp.objects import load_set
from seededgrasp.rng import rng_for

PROMPTS = {
    "prompts": [
        {"target": "p01_red_box", "kind": "easy", "text": "pick up the red box"},
        {"target": "p05_white_mug", "kind": "difficult", "text": "what I drink coffee from"},
    ]
}


class NameSeeder:
    """Seeds the object whose catalog name occurs in the text, else the first non-target."""

    def seed(self, scene, text, gripper=None, rng=None):
        named = [o.label for o in scene.objects if o.name in text]
        label = (
            named[0] if named else next(o.label for o in scene.objects if o.id != "p05_white_mug")
        )
        on = np.flatnonzero(scene.labels == label)

        class S:
            index = int(on[0])
            seeder = "names"

        return S()


def test_shipped_prompts_cover_both_sets_and_kinds():
    for name in ("ycb-train", "ycb-eval", "procedural"):
        ids = set(load_set(name).ids)
        prompts = read_prompts(shipped_prompts(name), ids)
        assert {p["target"] for p in prompts} == ids  # every object of the set
        for kind in ("easy", "difficult"):
            assert {p["target"] for p in prompts if p["kind"] == kind} == ids
        texts = [p["text"] for p in prompts]
        assert len(set(texts)) == len(texts)
    assert len(read_prompts(shipped_prompts("ycb-eval"))) == 2 * len(load_set("ycb-eval"))
    assert resolve_prompts("ycb-eval") == shipped_prompts("ycb-eval")  # a bare name
    with pytest.raises(SeededGraspError, match="shipped: ycb-train"):
        resolve_prompts("ycb-nothing")


@pytest.mark.parametrize(
    "doc, match",
    [
        (
            {"prompts": [{"target": "p01_red_box", "kind": "hard", "text": "x"}]},
            "easy or difficult",
        ),
        ({"prompts": [{"target": "nope", "kind": "easy", "text": "x"}]}, "not in the object set"),
        ({"prompts": [{"target": "p01_red_box", "kind": "easy"}]}, "'text'"),
        ({"prompts": []}, "no prompts"),
        ([1, 2], "list 'prompts'"),
    ],
)
def test_bad_prompts_files_are_refused(tmp_path, doc, match):
    f = tmp_path / "p.json"
    f.write_text(json.dumps(doc))
    with pytest.raises(SeededGraspError, match=match):
        read_prompts(f, set(load_set("procedural").ids))
    f.write_text("{not json")
    with pytest.raises(SeededGraspError, match="not valid JSON"):
        read_prompts(f)


def test_scenes_hold_the_target_among_seeded_distractors():
    ids = load_set("procedural").ids
    for j in range(20):
        a = scene_ids("p05_white_mug", ids, (2, 4), rng_for(0, "language-objects", 3, j))
        assert a == scene_ids("p05_white_mug", ids, (2, 4), rng_for(0, "language-objects", 3, j))
        assert a[0] == "p05_white_mug" and "p05_white_mug" not in a[1:]
        assert 2 <= len(a) - 1 <= 4 and len(set(a)) == len(a)


def _cfg(tmp_path, **kw) -> LanguageConfig:
    f = tmp_path / "prompts.json"
    f.write_text(json.dumps(PROMPTS))
    return LanguageConfig(
        prompts=f,
        out=tmp_path / "out",
        objects="procedural",
        distractors=(1, 2),
        **{"gripper": "franka_panda", **kw},
    )


def test_recognition_and_success_per_kind(tmp_path):
    cfg = _cfg(tmp_path)
    summary = evaluate_language(cfg, seeder=NameSeeder(), progress=False)
    assert summary["easy"]["recognition"] == 1.0 and summary["easy"]["pairs"] == 1
    assert summary["difficult"]["recognition"] == 0.0
    assert summary["difficult"]["recognised"] == 0 and summary["difficult"]["success"] == 0.0
    assert summary["overall"]["recognition"] == 0.5 and summary["overall"]["pairs"] == 2
    on_disk = json.loads((cfg.out / LANGUAGE_JSON).read_text())
    assert set(on_disk) >= {"easy", "difficult", "overall", "protocol"}
    recs = [json.loads(p.read_text()) for p in sorted((cfg.out / "records").glob("*.json"))]
    assert [r["recognised"] for r in recs] == [True, False]
    assert recs[1]["seed_object"] != "p05_white_mug" and "grasp" not in recs[1]
    assert "grasp" in recs[0]  # only a recognised prompt is grasped
    assert summary["easy"]["grasped"] == int(recs[0]["success"])
    # resumable: a rerun with the same settings redoes nothing; other settings are refused
    mtimes = [p.stat().st_mtime_ns for p in sorted((cfg.out / "scenes").glob("*.npz"))]
    evaluate_language(cfg, seeder=NameSeeder(), progress=False)
    assert [p.stat().st_mtime_ns for p in sorted((cfg.out / "scenes").glob("*.npz"))] == mtimes
    with pytest.raises(SeededGraspError, match="seed"):
        evaluate_language(_cfg(tmp_path, seed=5), seeder=NameSeeder(), progress=False)


def test_oracle_seeds_always_land_on_the_target(tmp_path):
    cfg = _cfg(tmp_path, seeder="oracle")
    summary = evaluate_language(cfg, progress=False)
    assert summary["overall"]["recognition"] == 1.0
    assert summary["overall"]["recognised"] == 2


def test_two_workers_record_what_one_does(tmp_path):
    """The pool path (each worker checks the settings once, then runs its pairs) writes the
    records the inline path writes."""
    keys = ("prompt", "scene", "recognised", "seed_object", "success", "failure")
    recs = {}
    for workers in (1, 2):
        (tmp_path / str(workers)).mkdir()
        cfg = _cfg(tmp_path / str(workers), seeder="oracle", workers=workers)
        evaluate_language(cfg, progress=False)
        recs[workers] = [
            {k: json.loads(p.read_text()).get(k) for k in keys}
            for p in sorted((cfg.out / "records").glob("*.json"))
        ]
    assert len(recs[1]) == 2 and recs[1] == recs[2]


def test_a_verifier_file_is_for_the_model_policy(tmp_path):
    with pytest.raises(SeededGraspError, match="use it with --policy model"):
        _cfg(tmp_path, verifier="v.pt")
    assert _cfg(tmp_path, verifier="none").policy == "canonical"


@pytest.mark.parametrize(
    "flags, match",
    [
        (["--gripper", "nope"], "unknown gripper 'nope'; valid names: allegro, franka_panda"),
        (["--policy", "model", "--checkpoint", "nope.pt"], "nope.pt (does not exist); train one"),
        (["--seeder", "bogus"], "unknown seeder 'bogus'; valid: pixel:Y,X"),
        (["--seeder", "vlm:gemini"], "vlm:gemini needs an API key: set GEMINI_API_KEY"),
    ],
    ids=["gripper", "checkpoint", "seeder", "api-key"],
)
def test_settings_that_fail_every_record_are_refused_before_anything_is_written(
    tmp_path, capsys, monkeypatch, flags, match
):
    for key in ("GEMINI_API_KEY", "GOOGLE_API_KEY"):
        monkeypatch.delenv(key, raising=False)
    prompts = tmp_path / "prompts.json"
    prompts.write_text(json.dumps(PROMPTS))
    out = tmp_path / "out"
    argv = ["eval-language", "--prompts", str(prompts), "--objects", "procedural"]
    with pytest.raises(SystemExit) as code:
        main([*argv, "--out", str(out), *flags])
    err = capsys.readouterr().err.strip().splitlines()
    assert code.value.code == 2 and len(err) == 1 and err[0].startswith("error: ")
    assert match in err[0]
    assert not out.exists()  # no config.json, no scene built, no record, no report


def test_a_settings_error_is_no_record_of_a_pair(tmp_path):
    """run_prompt (a worker's job) raises what is wrong with the settings; it writes no
    error record that a report would count as one failed pair."""
    cfg = _cfg(tmp_path, gripper="nope")
    with pytest.raises(SeededGraspError, match="unknown gripper 'nope'"):
        run_prompt(cfg, 0, PROMPTS["prompts"][0], 0)
    cfg = _cfg(tmp_path, policy="model", checkpoint=tmp_path / "nope.pt")
    with pytest.raises(SeededGraspError, match="no checkpoint at"):
        run_prompt(cfg, 0, PROMPTS["prompts"][0], 0)
    assert not (cfg.out / "records").exists()


def test_a_folder_made_with_a_bad_gripper_is_refused_before_anything_is_added(tmp_path):
    """A folder from before the settings were checked (config.json and one error record per
    pair): the rerun names the gripper and adds no scene, record or report."""
    from seededgrasp.io import save_config, write_json

    cfg = _cfg(tmp_path, gripper="nope", seeder="oracle")
    save_config(cfg, cfg.out)
    write_json(cfg.out / "records" / "prompt_0000_00.json", {"status": "error", "error": "x"})
    before = {p: p.read_bytes() for p in cfg.out.rglob("*") if p.is_file()}
    with pytest.raises(SeededGraspError, match="unknown gripper 'nope'"):
        evaluate_language(cfg, progress=False)
    assert {p: p.read_bytes() for p in cfg.out.rglob("*") if p.is_file()} == before


def test_a_resume_names_the_objects_folder_and_its_catalog(tmp_path, monkeypatch):
    """``--objects-dir`` is recorded resolved with its catalog's SHA-256: the same folder
    resumes from anywhere; the same name typed elsewhere, or an edited catalog, is refused."""
    from seededgrasp.assets import root

    ycb = root() / "objects" / "ycb"
    catalog = json.loads((ycb / "catalog.json").read_text())
    ids = ("061_foam_brick", "005_tomato_soup_can")
    for where in ("here", "there"):
        folder = tmp_path / where / "objs"
        folder.mkdir(parents=True)
        (folder / "catalog.json").write_text(json.dumps({k: catalog[k] for k in ids}))
        for oid in ids:
            (folder / oid).symlink_to(ycb / oid)
    prompts = tmp_path / "prompts.json"
    prompts.write_text(
        json.dumps({"prompts": [{"target": ids[0], "kind": "easy", "text": "the foam brick"}]})
    )
    here = tmp_path / "here" / "objs"

    def run(objects_dir):
        cfg = LanguageConfig(
            prompts=prompts,
            out=tmp_path / "out",
            objects_dir=objects_dir,
            distractors=(1, 1),
            seeder="oracle",
        )
        return evaluate_language(cfg, progress=False)

    monkeypatch.chdir(tmp_path / "here")
    run(Path("objs"))
    saved = json.loads((tmp_path / "out" / "config.json").read_text())["config"]
    assert saved["objects_dir"] == str(here.resolve()) and len(saved["objects_sha256"]) == 64
    monkeypatch.chdir(tmp_path / "there")
    assert run(here)["overall"]["pairs"] == 1  # the same folder by its absolute path
    with pytest.raises(SeededGraspError, match="objects_dir differ"):
        run(Path("objs"))  # the same name, another folder
    edited = {k: catalog[k] for k in ids}
    edited[ids[0]]["description"] = "a sponge"
    (here / "catalog.json").write_text(json.dumps(edited))
    with pytest.raises(SeededGraspError, match="objects_sha256 differ"):
        run(here)
