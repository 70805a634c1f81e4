"""Physics: a floating hand is stable, follows its mocap body, and its colliders collide."""

from __future__ import annotations

import mujoco
import numpy as np
from gripper_helpers import box_world

import seededgrasp.grippers as grippers


def test_floating_hand_is_stable_and_follows_mocap(gripper):
    world = mujoco.MjSpec()
    world.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
    hand = grippers.attach_floating(gripper, world, "h/", pos=(0, 0, 0.4))
    model = world.compile()
    assert model.opt.timestep == 0.002 and model.opt.impratio == 10
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    data = mujoco.MjData(model)
    hand.set_joints(model, data, gripper.open_joints)
    base = model.body(hand.base).id
    for _ in range(200):  # gravity on: the weld and gravity compensation hold the hand
        mujoco.mj_step(model, data)
    assert np.isfinite(data.qpos).all()
    np.testing.assert_allclose(data.xpos[base], [0, 0, 0.4], atol=2e-3)
    np.testing.assert_allclose(hand.joints_of(data, model), gripper.open_joints, atol=0.03)
    # move the mocap body 5 cm sideways: the hand follows
    data.mocap_pos[hand.bind(model)["mocap"]] = [0.05, 0, 0.4]
    for _ in range(300):
        mujoco.mj_step(model, data)
    np.testing.assert_allclose(data.xpos[base], [0.05, 0, 0.4], atol=3e-3)


def test_panda_stops_at_a_4cm_box():
    g = grippers.load("franka_panda")
    model, data, hand, box = box_world(g, [0.04, 0.04, 0.04], [0, 0, 0.105])
    result = grippers.close_fingers(model, data, hand, [box])
    assert result.ready
    assert set(result.touching) == {"h/panda_leftfinger", "h/panda_rightfinger"}
    assert abs(result.joints.sum() - 0.04) < 0.003  # finger gap ~= box width


def test_panda_closes_fully_without_a_box():
    g = grippers.load("franka_panda")
    model, data, hand, box = box_world(g, [0.01, 0.01, 0.01], [0, 0, 0.3])  # out of reach
    result = grippers.close_fingers(model, data, hand, [box])
    assert not result.ready and result.touching == []
    assert result.joints.sum() < 0.002


def test_robotiq_visual_meshes_collide_with_a_box():
    g = grippers.load("robotiq_3finger")
    model, data, hand, box = box_world(g, [0.06, 0.06, 0.06], [0, 0.1, 0])
    result = grippers.close_fingers(model, data, hand, [box])
    assert result.ready and len(result.touching) >= g.contact_threshold
    fingers = {name[-1] for name in result.touching if "link_3" in name or "link_2" in name}
    assert fingers == {"a", "b", "c"}
    # the fingers stopped at the box instead of closing through it
    closed = g.closed_joints
    j2 = [g.joint_names.index(f"RIQ_link_1_RIQ_link_2_joint_{f}") for f in "abc"]
    assert (result.joints[j2] < closed[j2] - 0.3).all()


def test_allegro_wraps_a_box():
    g = grippers.load("allegro")
    model, data, hand, box = box_world(g, [0.04, 0.1, 0.06], [0.04, 0, 0.0])
    result = grippers.close_fingers(model, data, hand, [box])
    assert result.ready and len(result.touching) >= g.contact_threshold
    assert np.isfinite(data.qpos).all()


def test_the_closing_path_ends_where_the_lift_tests_closing_does_in_free_air(gripper):
    """With nothing to touch, close_fingers drives every moving joint to its limit along
    transfer_close_dir and leaves the others: the end of Gripper.closing_path."""
    model, data, hand, _ = box_world(gripper, [0.01, 0.01, 0.01], [0.0, 0.0, 1.0])  # 1 m off
    result = grippers.close_fingers(model, data, hand, [], max_time=3.0)
    end = gripper.closing_path(gripper.open_joints[None], [1.0])[0, 0]
    moving = gripper.transfer_close_dir != 0
    np.testing.assert_allclose(result.joints[moving], end[moving], atol=0.06)
    np.testing.assert_allclose(end[~moving], gripper.open_joints[~moving])
