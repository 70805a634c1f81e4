"""The 6-axis physics filter: open hands drop the object, firm grasps hold it."""

from __future__ import annotations

import numpy as np
import pytest
from grasp_helpers import BALL, BOX, CAN, enclosing_pose, panda_on_box_pose

import seededgrasp.grippers as grippers
from seededgrasp.errors import SeededGraspError
from seededgrasp.grasps.config import AXES, SynthesisConfig
from seededgrasp.grasps.filter import FilterConfig, GraspSim


@pytest.fixture(scope="module")
def panda_box():
    return GraspSim(grippers.load("franka_panda"), BOX)


def test_panda_firm_grasp_on_a_box_passes_all_six(panda_box):
    pos, quat = panda_on_box_pose(panda_box.gripper)
    t = panda_box.trial(pos, quat)
    assert t.started and t.closed
    assert t.axis_pass.tolist() == [True] * 6 and t.passed
    assert abs(t.joints.sum() - 0.04) < 0.004  # finger gap ~= the 4 cm box
    # stored pose: hand in the object frame after closing, a unit quaternion, near the start
    assert abs(np.linalg.norm(t.pose[3:]) - 1) < 1e-9
    assert np.linalg.norm(t.pose[:3] - pos) < 0.01


def test_open_fingers_drop_the_object(panda_box):
    pos, quat = panda_on_box_pose(panda_box.gripper)
    assert panda_box.starts_free(pos, quat)
    flags, _ = panda_box.axis_tests()  # hand left open: nothing holds the box
    assert not flags.all()
    # pulled out of the open side (-x / +x of the hand's free directions) or away from the palm
    for axis in ("-y", "+y", "-z"):
        assert not flags[AXES.index(axis)], axis


def test_hand_starting_inside_the_object_is_rejected(panda_box):
    g = panda_box.gripper
    pos, quat = panda_on_box_pose(g, inset=0.06)  # palm sunk into the box
    assert not panda_box.starts_free(pos, quat)
    t = panda_box.trial(pos, quat)
    assert not t.started and not t.closed and not t.passed
    np.testing.assert_array_equal(t.joints, g.open_joints)


@pytest.mark.parametrize("name", ["robotiq_3finger", "allegro"])
@pytest.mark.parametrize("obj", [BALL, CAN], ids=["ball", "can"])
def test_multifinger_hands_wrapping_hold(name, obj):
    g = grippers.load(name)
    sim = GraspSim(g, obj)
    radius = obj.collision[0].size[0]
    t = sim.trial(*enclosing_pose(g, radius))
    assert t.started and t.closed and t.passed
    # and the same hand left open lets go
    assert sim.starts_free(*enclosing_pose(g, radius))
    flags, _ = sim.axis_tests()
    assert not flags.all()


def test_tolerance_decides(panda_box):
    """A tiny tolerance fails a grasp that passes at MGG's 2 cm (the object always creeps)."""
    g = panda_box.gripper
    strict = GraspSim(g, BOX, SynthesisConfig(axis_tolerance=1e-6), FilterConfig())
    t = strict.trial(*panda_on_box_pose(g))
    assert t.closed and not t.axis_pass.any()


def test_config_validation():
    with pytest.raises(SeededGraspError, match="rotation_tolerance"):
        FilterConfig(rotation_tolerance=0)
    with pytest.raises(SeededGraspError, match="object_solimp"):
        FilterConfig(object_solimp=(0.9, 0.5, 0.001))
