"""Session fixtures: a tiny checkpoint, one generated scene, the loaded model."""

from __future__ import annotations

from pathlib import Path

import pytest

import seededgrasp.scenes as scenes
from seededgrasp.predict import SeededGrasp
from seededgrasp.scenes.drop import DropConfig
from seededgrasp.scenes.generate import GenerateConfig, SceneConfig, generate
from shared_helpers import tiny_checkpoint


@pytest.fixture(scope="session")
def checkpoint(tmp_path_factory) -> Path:
    return tiny_checkpoint(tmp_path_factory.mktemp("predict_ckpt") / "checkpoint.pt")


@pytest.fixture(scope="session")
def scene_file(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("predict_scene")
    generate(
        GenerateConfig(
            out=out,
            count=1,
            objects="procedural",
            seed=3,
            scene=SceneConfig(drop=DropConfig(min_objects=3, max_objects=3)),
        ),
        progress=False,
    )
    return scenes.list_dir(out)[0]


@pytest.fixture(scope="session")
def scene(scene_file):
    return scenes.load(scene_file)


@pytest.fixture(scope="session")
def model(checkpoint) -> SeededGrasp:
    """Unrefined (``refine=None``): these tests compare predict with the raw sampler."""
    return SeededGrasp.load(checkpoint, refine=None)
