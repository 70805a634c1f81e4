"""`dataset verify` reads what it vouches for, a build never trusts a file by its name, and
`train` on a dataset without train grasps is one error line (issue 16, classes 3 and 5)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from dataset_helpers import standin_recipe

from seededgrasp.cli import main
from seededgrasp.dataset import open_dataset, schema
from seededgrasp.dataset.runner import build
from seededgrasp.dataset.stats import dataset_stats

sys.path.insert(0, str(Path(__file__).parents[1] / "scenes"))
from scene_fixtures import write_tiny  # noqa: E402

GARBAGE = [b"", b"{", b"not json", b"[1, 2]", b"null", b"\xff\xfe\x00", b'"text"']


def _cli(capsys, *argv: str) -> tuple[int, list[str], list[str]]:
    with pytest.raises(SystemExit) as code:
        main(list(argv))
    cap = capsys.readouterr()
    return code.value.code, cap.out.strip().splitlines(), cap.err.strip().splitlines()


def test_an_untouched_dataset_verifies(built, capsys):
    code, out, _ = _cli(capsys, "dataset", "verify", str(built))
    assert code == 0 and out[-1].startswith("ok: dataset.json, plan.json, 5 scene files")


def test_missing_dataset_json_is_a_problem(built_copy, capsys):
    (built_copy / schema.DATASET_FILE).unlink()
    code, out, _ = _cli(capsys, "dataset", "verify", str(built_copy))
    assert code == 1
    assert out[0] == f"BAD {built_copy / schema.DATASET_FILE}: does not exist; " + (
        "rerun `seededgrasp dataset build` with the same settings to rewrite it"
    )
    assert out[-1] == "1 problems found"


@pytest.mark.parametrize("name", [schema.DATASET_FILE, schema.PLAN_FILE])
@pytest.mark.parametrize("content", GARBAGE)
def test_garbage_metadata_is_one_line_per_file(built_copy, capsys, name, content):
    (built_copy / name).write_bytes(content)
    code, out, err = _cli(capsys, "dataset", "verify", str(built_copy))
    assert code == 1 and not err
    bad = [line for line in out if line.startswith("BAD ")]
    assert len(bad) == 1 and bad[0].startswith(f"BAD {built_copy / name}: ")


@pytest.mark.parametrize(
    "doc",
    [
        {"format_version": 99},
        {"format_version": 1, "grippers": "allegro", "splits": {}, "recipe_config": {}},
    ],
)
def test_dataset_json_of_another_version_or_shape(built_copy, capsys, doc):
    (built_copy / schema.DATASET_FILE).write_text(json.dumps(doc))
    code, out, _ = _cli(capsys, "dataset", "verify", str(built_copy))
    assert code == 1 and any(line.startswith("BAD ") for line in out)


@pytest.mark.parametrize("cut", ["empty", "half", "one byte short"])
def test_truncated_scene_files_fail_verify_and_are_remade(built_copy, capsys, cut):
    scene = built_copy / schema.scene_path("train", "scene_00001")
    good = scene.read_bytes()
    scene.write_bytes(
        {"empty": b"", "half": good[: len(good) // 2], "one byte short": good[:-1]}[cut]
    )
    code, out, _ = _cli(capsys, "dataset", "verify", str(built_copy))
    assert code == 1 and any(line.startswith(f"CORRUPT {scene}: ") for line in out)
    # a rerun of the build does not trust the name: it makes the scene again, the same bytes
    report = build(standin_recipe(), built_copy, backend="inline", progress=False)
    assert report.complete and report.done == 1 and scene.read_bytes() == good
    assert dataset_stats(built_copy)["corrupt"] == []


def test_build_refuses_a_garbage_dataset_json_without_writing(built_copy, capsys):
    (built_copy / schema.DATASET_FILE).write_text("[]")
    before = sorted(p.name for p in built_copy.iterdir())
    code, _, err = _cli(
        capsys, "dataset", "build", "--out", str(built_copy), "--recipe", "tiny", "--quiet"
    )
    assert code == 2 and len(err) == 1 and "holds a JSON list, not an object" in err[0]
    assert sorted(p.name for p in built_copy.iterdir()) == before
    with pytest.raises(Exception, match="holds a JSON list"):
        open_dataset(built_copy)


def test_real_scene_files_are_read_with_the_scene_reader(tmp_path, capsys):
    """A dataset made by the shipped scene task: verify loads each scene (metadata too)."""
    root = tmp_path / "ds"
    desc = {"format_version": 1, "grippers": [], "splits": {}, "recipe_config": {}}
    (root / "scenes" / "train").mkdir(parents=True)
    (root / schema.DATASET_FILE).write_text(json.dumps(desc))
    (root / schema.PLAN_FILE).write_text(json.dumps({"format_version": 1, "tasks": []}))
    write_tiny(root / schema.scene_path("train", "scene_00000"))
    bad = write_tiny(root / schema.scene_path("train", "scene_00001"), meta={"cameras": []})
    code, out, _ = _cli(capsys, "dataset", "verify", str(root))
    assert code == 1
    corrupt = [line for line in out if line.startswith("CORRUPT ")]
    assert len(corrupt) == 1 and corrupt[0].startswith(f"CORRUPT {bad}: has cameras []")


def test_dataset_folder_that_is_a_file(tmp_path, capsys):
    f = tmp_path / "ds"
    f.write_text("x")
    code, _, err = _cli(capsys, "dataset", "verify", str(f))
    assert code == 2 and err == [
        f"error: dataset folder {f} is a file, not a folder; give the folder "
        "`seededgrasp dataset build --out` wrote"
    ]


def test_train_on_a_dataset_without_train_scenes(tmp_path, capsys):
    root = tmp_path / "ds"
    report = build(
        standin_recipe(train_scenes=0, eval_scenes=1, grippers=("franka_panda",)),
        root,
        backend="inline",
        progress=False,
    )
    assert report.complete
    run = tmp_path / "run"
    code, _, err = _cli(capsys, "train", "--data", str(root), "--out", str(run), "--steps", "1")
    assert code == 2 and len(err) == 1
    assert "holds no grasps" in err[0] and "--train-scenes >= 1" in err[0]
    assert not run.exists()
