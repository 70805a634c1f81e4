"""Two procedural scenes made once per session, and a fake VLM server per test."""

from __future__ import annotations

from pathlib import Path

import pytest
from fake_vlm import FakeVLM

import seededgrasp.scenes as scenes
from shared_helpers import procedural_scenes


@pytest.fixture(scope="session")
def scene_files(tmp_path_factory) -> list[Path]:
    return procedural_scenes(tmp_path_factory.mktemp("seeder_scenes"), 2, 7, (4, 8))


@pytest.fixture(scope="session")
def two_scenes(scene_files):
    return [scenes.load(p) for p in scene_files]


@pytest.fixture
def scene(two_scenes):
    return two_scenes[0]


@pytest.fixture
def fake():
    with FakeVLM() as srv:
        yield srv
