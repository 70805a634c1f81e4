"""Helpers every test folder may import (tests/ is on the path through its conftest): the
tiny model size, a tiny untrained checkpoint, the one-line refusal check and a folder
gripper made from the Panda."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pytest

from seededgrasp.errors import SeededGraspError
from seededgrasp.model.config import ModelConfig

TINY_MODEL = ModelConfig(
    scene_points=256,
    gripper_points=128,
    edge_channels=(8, 8),
    point_dim=16,
    hidden=16,
    depth=1,
    heads=2,
    time_freq_dim=16,
)


def tiny_checkpoint(path: Path, seed: int = 0) -> Path:
    """An untrained tiny model saved as a real checkpoint (weights do not matter here;
    ``seed``: its initial weights, so another seed is another generator)."""
    from seededgrasp.model.checkpoint import save_checkpoint
    from seededgrasp.model.run_config import TrainConfig
    from seededgrasp.train.loop import build

    cfg = TrainConfig(
        preset="tiny",
        model=TINY_MODEL,
        batch_size=4,
        steps=1,
        warmup_steps=1,
        val_every=0,
        seed=seed,
    )
    net, specs, norm = build(cfg)
    return save_checkpoint(path, net, None, cfg, norm, specs, 0)


def refused(loader, path: Path, match: str) -> str:
    """``loader(path)`` fails with a one-line SeededGraspError naming ``path``; the message."""
    with pytest.raises(SeededGraspError, match=match) as err:
        loader(path)
    msg = str(err.value)
    assert "\n" not in msg and str(path) in msg
    return msg


def procedural_scenes(
    out: Path, count: int, seed: int, objects: int | tuple[int, int]
) -> list[Path]:
    """``count`` generated scenes of procedural objects (``objects``: how many per scene, or a
    (min, max) range) in ``out``; their files in order."""
    import seededgrasp.scenes as scenes
    from seededgrasp.scenes.drop import DropConfig
    from seededgrasp.scenes.generate import GenerateConfig, SceneConfig, generate

    lo, hi = (objects, objects) if isinstance(objects, int) else objects
    drop = DropConfig(min_objects=lo, max_objects=hi)
    cfg = GenerateConfig(
        out=out, count=count, objects="procedural", seed=seed, scene=SceneConfig(drop=drop)
    )
    generate(cfg, progress=False)
    return scenes.list_dir(out)


@dataclass
class SmallConfig:
    """A config of each JSON kind save_config handles (text, path, tuple, nested dict)."""

    name: str = "x"
    out: Path = Path("/tmp/o")
    sizes: tuple[int, ...] = (1, 2)
    nested: dict = field(default_factory=lambda: {"k": 0.5})


PANDA_JSON = {
    "urdf": "franka_panda.urdf",
    "EF_axis": 3,
    "contact_names": ["panda_hand", "panda_leftfinger", "panda_rightfinger"],
    "contact_th": 2,
    "opened_dofs": [0.03, 0.05],
    "palm_pose": [0, 0, -0.07, 1, 0, 0, 0],
    "close_dir": [-1, -1],
    "transfer_close_dir": [-2, -2],
}
"""A gripper.json for the Panda's URDF (docs/grippers.md, "Adding a gripper without code")."""


def panda_folder(folder: Path, **fields) -> Path:
    """A folder gripper at ``folder`` (named after it): the Panda's URDF and meshes with
    :data:`PANDA_JSON` (``fields`` override it)."""
    import json
    import shutil

    from seededgrasp.assets import root

    src = root() / "grippers" / "franka_panda"
    shutil.copytree(src / "meshes", folder / "meshes")
    shutil.copy(src / "franka_panda.urdf", folder)
    (folder / "gripper.json").write_text(json.dumps({**PANDA_JSON, **fields}))
    return folder
