"""Session fixtures: a tiny checkpoint, one generated scene, the loaded model."""

from __future__ import annotations

from pathlib import Path

import pytest

import seededgrasp.scenes as scenes
from seededgrasp.predict import SeededGrasp
from shared_helpers import procedural_scenes, tiny_checkpoint


@pytest.fixture(scope="session")
def checkpoint(tmp_path_factory) -> Path:
    return tiny_checkpoint(tmp_path_factory.mktemp("predict_ckpt") / "checkpoint.pt")


@pytest.fixture(scope="session")
def scene_file(tmp_path_factory) -> Path:
    return procedural_scenes(tmp_path_factory.mktemp("predict_scene"), 1, 3, 3)[0]


@pytest.fixture(scope="session")
def scene(scene_file):
    return scenes.load(scene_file)


@pytest.fixture(scope="session")
def model(checkpoint) -> SeededGrasp:
    """Unrefined (``refine=None``): these tests compare predict with the raw sampler."""
    return SeededGrasp.load(checkpoint, refine=None)
