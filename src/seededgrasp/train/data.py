"""The uniform sampler the trainer draws with, and opening a split by name.

:func:`draw_sample` picks a gripper, a scene, an object and a grasp uniformly at each level
of a :class:`~seededgrasp.dataset.source.GraspSource`, then one of the 8 seeds;
:func:`open_source` opens ``synthetic`` or a dataset folder.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from seededgrasp.dataset.schema import SPLITS
from seededgrasp.dataset.source import NUM_SEEDS, GraspSample, GraspSource
from seededgrasp.errors import SeededGraspError
from seededgrasp.representation.spec import GRIPPER_NAMES


def draw_sample(source: GraspSource, rng: np.random.Generator) -> GraspSample:
    """Uniform over grippers, then scenes, then objects, then grasps; one of the 8 seeds."""
    grippers = source.grippers()
    gripper = grippers[int(rng.integers(len(grippers)))]
    scenes = source.scenes(gripper)
    scene = scenes[int(rng.integers(len(scenes)))]
    objects = source.objects(gripper, scene)
    obj = objects[int(rng.integers(len(objects)))]
    block = source.grasps(gripper, scene, obj)
    return block.sample(int(rng.integers(len(block))), int(rng.integers(NUM_SEEDS)))


def open_source(
    data: str, split: str, seed: int = 0, grippers: tuple[str, ...] | None = None
) -> GraspSource:
    """``synthetic`` (procedural scenes with grasps of ``grippers``, default the built-ins)
    or a dataset folder read by :func:`seededgrasp.dataset.grasp_source`."""
    if split not in SPLITS:
        raise SeededGraspError(f"unknown split {split!r}; valid: {', '.join(SPLITS)}")
    if data == "synthetic":
        from seededgrasp.train.synthetic import SyntheticSource

        return SyntheticSource(split=split, seed=seed, grippers=grippers or GRIPPER_NAMES)
    path = Path(data)
    if not path.is_dir():
        what = "a file" if path.exists() else "not there"
        raise SeededGraspError(
            f"--data {data!r} is neither 'synthetic' nor a dataset folder ({what}); give "
            "the folder `seededgrasp dataset build --out` wrote, a packed .npz or synthetic"
        )
    from seededgrasp.dataset import grasp_source

    source = grasp_source(path, split)
    if not isinstance(source, GraspSource):
        raise SeededGraspError(f"the dataset reader returned no GraspSource for {path}")
    if split == "train" and not source.grippers():
        raise SeededGraspError(
            f"the train split of {path} holds no grasps (no train scenes, or its in-scene "
            "stage did not finish: see `seededgrasp dataset stats`); build it with "
            "--train-scenes >= 1, or train on --data synthetic"
        )
    return source
