"""Scenes generated once per session: two procedural scenes and one from a few YCB objects."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from seededgrasp.assets import root
from seededgrasp.scenes.drop import DropConfig
from seededgrasp.scenes.generate import GenerateConfig, SceneConfig, generate

YCB_IDS = ("005_tomato_soup_can", "025_mug", "061_foam_brick")


def scene_cfg(**drop) -> SceneConfig:
    return SceneConfig(drop=DropConfig(**{"min_objects": 4, "max_objects": 8, **drop}))


@pytest.fixture(name="scene_cfg")
def scene_cfg_fixture():
    """The scene settings of the session scenes (4-8 objects), drop fields overridable."""
    return scene_cfg


@pytest.fixture
def ycb_ids() -> tuple[str, ...]:
    return YCB_IDS


@pytest.fixture(scope="session")
def proc_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("proc")
    generate(
        GenerateConfig(out=out, count=2, objects="procedural", seed=7, scene=scene_cfg()),
        progress=False,
    )
    return out


@pytest.fixture(scope="session")
def ycb_dir(tmp_path_factory) -> Path:
    """A user folder (catalog.json + links to three YCB objects) used through --objects-dir."""
    ycb = root() / "objects" / "ycb"
    folder = tmp_path_factory.mktemp("ycb_objects")
    catalog = json.loads((ycb / "catalog.json").read_text())
    (folder / "catalog.json").write_text(json.dumps({k: catalog[k] for k in YCB_IDS}))
    for oid in YCB_IDS:
        (folder / oid).symlink_to(ycb / oid)
    out = tmp_path_factory.mktemp("ycb_scenes")
    generate(
        GenerateConfig(
            out=out,
            count=1,
            objects_dir=folder,
            seed=3,
            scene=scene_cfg(min_objects=3, max_objects=3),
        ),
        progress=False,
    )
    return out
