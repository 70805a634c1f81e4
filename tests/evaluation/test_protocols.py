"""The lift and disturbance tests on a box: each failure kind, a good grasp, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from eval_helpers import BoxScene, top_down

from seededgrasp.errors import SeededGraspError
from seededgrasp.evaluation.config import DisturbanceConfig, LiftConfig
from seededgrasp.evaluation.protocols import (
    DisturbanceProtocol,
    LiftProtocol,
    make_protocol,
)
from seededgrasp.grasps.world import HandWorld

GOOD_HEIGHT = 0.13  # palm 3 cm above the box top: fingers reach ~1 cm down its sides


@pytest.fixture(scope="module")
def panda_world():
    return HandWorld(BoxScene([[0.0, 0.0, 0.05]]), "franka_panda")


def test_grasp_inside_the_object_fails_for_penetration(panda_world):
    out = LiftProtocol().run(panda_world, top_down(panda_world.gripper, (0, 0), 0.07), 0)
    assert out.failure == "initial_penetration"
    assert out.details["penetration"] > LiftConfig().max_penetration
    assert out.details["penetrated"] == "p01_red_box"


def test_hand_below_the_table_top_fails_for_penetration(panda_world):
    # beside the box, fingertips 2 cm into the table
    g = top_down(panda_world.gripper, (0.2, 0.0), 0.037 - 0.02)
    out = LiftProtocol().run(panda_world, g, 0)
    assert out.failure == "initial_penetration" and out.details["penetrated"] == "table"


def test_open_hand_far_from_everything_fails_with_no_contact(panda_world):
    out = LiftProtocol().run(panda_world, top_down(panda_world.gripper, (0, 0), 0.45), 0)
    assert not out.success and out.failure == "no_contact"
    assert out.details["touched_after_close"] == []


@pytest.mark.parametrize("gripper", ["franka_panda", "robotiq_3finger", "allegro"])
def test_known_good_top_grasp_on_a_box_lifts_it(gripper):
    world = HandWorld(BoxScene([[0.0, 0.0, 0.05]]), gripper)
    out = LiftProtocol().run(world, top_down(world.gripper, (0, 0), GOOD_HEIGHT), 0)
    assert out.success, out.details
    assert out.failure is None
    assert out.details["rise"] >= 0.28
    assert out.details["touched_after_lift"] == [0]
    # the box really is up there, in the hand, off the table
    assert world.object_positions()[0, 2] > 0.05 + 0.28
    assert not world.touches_table(0)


def test_same_grasp_gives_the_same_result_whatever_ran_before(panda_world):
    proto = LiftProtocol()
    good = top_down(panda_world.gripper, (0, 0), GOOD_HEIGHT)
    a = proto.run(panda_world, good, 0)
    proto.run(panda_world, top_down(panda_world.gripper, (0.01, 0.0), 0.12), 0)  # another
    b = proto.run(panda_world, good, 0)
    fresh = LiftProtocol().run(HandWorld(BoxScene([[0.0, 0.0, 0.05]]), "franka_panda"), good, 0)
    assert a.details == b.details == fresh.details
    assert a.success == b.success == fresh.success


def test_lifting_the_neighbour_is_reported_as_wrong_object():
    world = HandWorld(BoxScene([[0.0, 0.0, 0.05], [0.15, 0.0, 0.05]]), "franka_panda")
    good = top_down(world.gripper, (0, 0), GOOD_HEIGHT)
    assert LiftProtocol().run(world, good, 0).success
    out = LiftProtocol().run(world, good, 1)  # target: the other box
    assert out.failure == "wrong_object_lifted"
    assert out.details["lifted_instead"] == ["p01_red_box"]


def test_disturbance_passes_a_firm_grasp_and_fails_under_a_large_force(panda_world):
    good = top_down(panda_world.gripper, (0, 0), GOOD_HEIGHT)
    out = DisturbanceProtocol().run(panda_world, good, 0)
    assert out.success, out.details
    assert set(out.details["directions_passed"]) == {"-x", "+x", "-y", "+y", "-z", "+z"}
    mass = panda_world.object_mass(0)
    assert out.details["force"] == pytest.approx(0.5 * mass * 9.81)
    assert max(out.details["max_displacement"].values()) <= 0.02
    strong = DisturbanceProtocol(DisturbanceConfig(force_fraction=30.0)).run(panda_world, good, 0)
    assert strong.failure == "moved_under_force"
    assert not all(strong.details["directions_passed"].values())


def test_protocol_registry_and_parameters():
    p = make_protocol("disturbance", LiftConfig(lift_height=0.2))
    params = p.params()
    assert params["name"] == "disturbance" and params["lift"]["lift_height"] == 0.2
    assert make_protocol("lift").params()["max_penetration"] == 0.01
    with pytest.raises(SeededGraspError, match="valid names: disturbance, lift"):
        make_protocol("shake")


@pytest.mark.parametrize(
    "bad",
    [
        {"pregrasp": "closed"},
        {"max_penetration": -1.0},
        {"height_tolerance": 0.5},
        {"lift_time": 0.0},
    ],
)
def test_bad_lift_settings_are_refused(bad):
    with pytest.raises(SeededGraspError):
        LiftConfig(**bad)


def test_pregrasp_choice_decides_the_placed_joints(panda_world):
    g = panda_world.gripper
    shut = top_down(g, (0, 0), GOOD_HEIGHT, joints=np.zeros(g.num_joints))  # fingers closed
    # as its own pre-shape the closed hand starts inside the box top ...
    assert LiftProtocol().run(panda_world, shut, 0).failure == "initial_penetration"
    # ... placed open (pregrasp=open) it closes on the box and lifts it
    assert LiftProtocol(LiftConfig(pregrasp="open")).run(panda_world, shut, 0).success


def test_the_lift_test_meets_objects_with_the_filters_contact(panda_world):
    """The mid-air filter closes on stiff object contacts; the lift test must use the same,
    or a filtered grasp squeezes 1-2 cm deeper into a soft object here and slips."""
    from seededgrasp.grasps.filter import FilterConfig

    f, lift = FilterConfig(), LiftConfig()
    assert tuple(lift.object_solref) == f.object_solref
    assert tuple(lift.object_solimp) == f.object_solimp
    w = HandWorld(BoxScene([[0.0, 0.0, 0.05]]), "franka_panda")
    m = w.model
    objects = np.isin(m.geom_bodyid, w.object_bodies)
    hand = np.isin(m.geom_bodyid, w.hand_bodies)
    hand_solref = m.geom_solref[hand].copy()
    LiftProtocol().run(w, top_down(w.gripper, (0, 0), GOOD_HEIGHT), 0)
    np.testing.assert_allclose(m.geom_solref[objects], np.tile(f.object_solref, (objects.sum(), 1)))
    np.testing.assert_allclose(
        m.geom_solimp[objects][:, :3], np.tile(f.object_solimp, (objects.sum(), 1))
    )
    assert (m.geom_priority[objects] == 1).all()
    np.testing.assert_array_equal(m.geom_solref[hand], hand_solref)  # the hand is unchanged
    with pytest.raises(SeededGraspError, match="object_solimp"):
        LiftConfig(object_solimp=(0.99, 0.9, 0.001))
