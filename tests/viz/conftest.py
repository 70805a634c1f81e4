"""Session fixtures: one small generated scene and a seed on one of its objects."""

from __future__ import annotations

import numpy as np
import pytest

import seededgrasp.scenes as scenes
from shared_helpers import procedural_scenes


@pytest.fixture(scope="session")
def viz_scene(tmp_path_factory):
    return scenes.load(procedural_scenes(tmp_path_factory.mktemp("viz_scene"), 1, 5, 3)[0])


@pytest.fixture(scope="session")
def viz_seed(viz_scene):
    """A seed on the top of object 0 (the point with the highest z among its points)."""
    from seededgrasp.seeders.base import make_seed

    idx = np.flatnonzero(viz_scene.labels == 0)
    return make_seed(viz_scene, int(idx[np.argmax(viz_scene.points[idx, 2])]), "test")


@pytest.fixture(scope="session")
def viz_grasp(viz_scene, viz_seed):
    """The canonical grasp of the Allegro hand at the seed (an evaluation Grasp)."""
    from seededgrasp.grasps.world import Grasp
    from seededgrasp.representation import canonical_grasp, gripper_spec

    palm, rot, joints = canonical_grasp(
        viz_seed.point, viz_scene.normals[viz_seed.index], gripper_spec("allegro"), 0.06
    )
    return Grasp.from_rotation(palm, rot, joints)
