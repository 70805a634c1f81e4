"""Two procedural scenes made once per session, and a fake VLM server per test."""

from __future__ import annotations

from pathlib import Path

import pytest
from fake_vlm import FakeVLM

import seededgrasp.scenes as scenes
from seededgrasp.scenes.drop import DropConfig
from seededgrasp.scenes.generate import GenerateConfig, SceneConfig, generate


@pytest.fixture(scope="session")
def scene_files(tmp_path_factory) -> list[Path]:
    out = tmp_path_factory.mktemp("seeder_scenes")
    generate(
        GenerateConfig(
            out=out,
            count=2,
            objects="procedural",
            seed=7,
            scene=SceneConfig(drop=DropConfig(min_objects=4, max_objects=8)),
        ),
        progress=False,
    )
    return scenes.list_dir(out)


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
