"""The palm error's leave-one-out floor against hand-computed cases."""

import numpy as np
import pytest

from seededgrasp.dataset.source import SceneGrasps
from seededgrasp.train.validate import palm_error_floor


def block(palms: list[list[float]], seeds: list[int]) -> SceneGrasps:
    """A group whose grasp i has all 8 seeds at cloud point ``seeds[i]`` (points on x)."""
    pts = np.zeros((16, 3))
    pts[:, 0] = np.arange(16) * 0.01  # 1 cm apart
    m = len(palms)
    return SceneGrasps(
        "franka_panda",
        pts,
        np.tile([0.0, 0.0, 1.0], (16, 1)),
        np.zeros(16),
        np.asarray(palms, float),
        np.tile(np.eye(3), (m, 1, 1)),
        np.zeros((m, 2)),
        np.repeat(np.asarray(seeds)[:, None], 8, axis=1),
    )


def test_floor_is_the_mean_nearest_other_palm_of_the_seeds_targets():
    palms = [[0, 0, 0.1], [0.01, 0, 0.1], [0.03, 0, 0.1], [0.031, 0, 0.1]]
    # grasps 0-2 have their seeds at point 0; grasp 3's seed is 5 cm away: not a target of
    # point 0's condition, but still a neighbour (it is 1 mm from grasp 2)
    b = block(palms, [0, 0, 0, 5])
    assert palm_error_floor(b, 0, 0.005) == pytest.approx((0.01 + 0.01 + 0.001) / 3)
    # at grasp 3's seed only grasp 3 is a target
    assert palm_error_floor(b, 5, 0.005) == pytest.approx(0.001)
    # seeds within the radius count: point 1 is 1 cm from point 0
    b = block(palms, [0, 1, 0, 5])
    assert palm_error_floor(b, 0, 0.005) == pytest.approx((0.01 + 0.001) / 2)
    assert palm_error_floor(b, 0, 0.011) == pytest.approx((0.01 + 0.01 + 0.001) / 3)


def test_floor_is_undefined_for_a_single_grasp_or_no_target():
    assert np.isnan(palm_error_floor(block([[0, 0, 0.1]], [0]), 0, 0.005))
    assert np.isnan(palm_error_floor(block([[0, 0, 0.1], [0.02, 0, 0.1]], [0, 0]), 9, 0.005))
