"""Every count a command takes is bounded where it is parsed: the config dataclasses'
checks refuse it with one line naming the flag (issue 16, class 5)."""

from __future__ import annotations

import pytest

from seededgrasp.cli import main
from seededgrasp.errors import SeededGraspError


def _configs():
    from seededgrasp.dataset.recipes import Recipe
    from seededgrasp.demo import DemoConfig
    from seededgrasp.evaluation.config import EvalConfig, LanguageConfig
    from seededgrasp.grasps.synthesize import SynthesizeArgs
    from seededgrasp.model.run_config import TrainConfig
    from seededgrasp.scenes.generate import GenerateConfig
    from seededgrasp.seeders.cli import RunArgs
    from seededgrasp.seeders.providers import Settings

    ev = {"data": "d", "out": "o"}
    syn = {"gripper": "allegro", "objects": "procedural", "out": "o"}
    return [
        (GenerateConfig, {"out": "o", "count": 0}, "--count must be >= 1"),
        (GenerateConfig, {"out": "o", "workers": 0}, "--workers must be >= 1"),
        (GenerateConfig, {"out": "o", "seed": -1}, "--seed must be >= 0"),
        (Recipe, {"seed": -1}, "--seed must be >= 0"),
        (Recipe, {"train_scenes": -1}, "scene counts must be >= 0"),
        (Recipe, {"train_scenes": 0, "eval_scenes": 0}, "at least one scene"),
        (TrainConfig, {"seed": -5}, "--seed must be >= 0"),
        (TrainConfig, {"steps": 0}, "--steps must be >= 1"),
        (TrainConfig, {"batch_size": 0}, "--batch-size must be >= 1"),
        (TrainConfig, {"grasps_per_scene": 0}, "--grasps-per-scene must be >= 1"),
        (TrainConfig, {"lr": float("nan")}, "--lr must be a number > 0, got nan"),
        (EvalConfig, {**ev, "seed": -1}, "--seed must be >= 0"),
        (EvalConfig, {**ev, "samples": 0}, "--samples must be >= 1"),
        (EvalConfig, {**ev, "workers": 0}, "--workers must be >= 1"),
        (EvalConfig, {**ev, "trials_per_scene": 0}, "--trials-per-scene must be >= 1"),
        (EvalConfig, {**ev, "max_scenes": 0}, "--max-scenes must be >= 1"),
        (EvalConfig, {**ev, "standoff": -0.1}, "--standoff must be >= 0"),
        (LanguageConfig, {"prompts": "p", "out": "o", "seed": -1}, "--seed must be >= 0"),
        (LanguageConfig, {"prompts": "p", "out": "o", "workers": 0}, "--workers must be >= 1"),
        (SynthesizeArgs, {**syn, "seed": -1}, "--seed must be >= 0"),
        (SynthesizeArgs, {**syn, "per_object": 0}, "--per-object must be >= 1"),
        (SynthesizeArgs, {**syn, "workers": 0}, "--workers must be >= 1"),
        (RunArgs, {"scene": "s", "prompt": "p", "seed": -1}, "--seed must be >= 0"),
        (RunArgs, {"scene": "s", "prompt": "p", "sample": -1}, "--sample must be >= 0"),
        (Settings, {"timeout_s": 0}, "--timeout-s must be a number > 0"),
        (Settings, {"retries": -1}, "retries must be in 0..10"),
        (DemoConfig, {"seed": -1}, "--seed must be >= 0"),
        (DemoConfig, {"k": 0}, "k must be >= 1"),
        (DemoConfig, {"num_objects": 0}, "num_objects must be 1..10"),
    ]


CASES = _configs()


@pytest.mark.parametrize(
    ("cls", "kw", "match"),
    CASES,
    ids=[f"{c.__name__}-{next(iter(k.items()))}" for c, k, _ in CASES],
)
def test_config_checks_refuse_out_of_range_counts(cls, kw, match):
    with pytest.raises(SeededGraspError, match=match) as err:
        cls(**kw)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    "argv",
    [
        ["scenes", "generate", "--out", "{o}", "--count", "0"],
        ["scenes", "generate", "--out", "{o}", "--seed", "-1"],
        ["scenes", "generate", "--out", "{o}", "--workers", "0"],
        ["dataset", "build", "--out", "{o}", "--recipe", "tiny", "--workers", "0"],
        ["dataset", "build", "--out", "{o}", "--recipe", "tiny", "--seed", "-1"],
        ["dataset", "build", "--out", "{o}", "--recipe", "tiny", "--train-scenes", "-1"],
        ["dataset", "build", "--out", "{o}", "--recipe", "tiny", "--per-object", "0"],
        ["train", "--data", "synthetic", "--out", "{o}", "--seed", "-1"],
        ["train", "--data", "synthetic", "--out", "{o}", "--steps", "0"],
        ["train", "--data", "synthetic", "--out", "{o}", "--batch-size", "0"],
        ["demo", "--out", "{o}", "--seed", "-2"],
        ["demo", "--out", "{o}", "--k", "0"],
    ],
)
def test_cli_counts_are_one_error_line_and_nothing_written(tmp_path, capsys, argv):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as code:
        main([a.format(o=out) for a in argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code.value.code == 2 and len(err) == 1 and err[0].startswith("error: ")
    assert not out.exists()
