"""Loading the built-in grippers: joints, limits, MGG order, open/closed values, errors."""

from __future__ import annotations

import numpy as np
import pytest
from gripper_helpers import JOINT_COUNTS

import seededgrasp.grippers as grippers
from seededgrasp.errors import SeededGraspError


def test_names_lists_the_builtins():
    assert grippers.names()[:3] == ["allegro", "franka_panda", "robotiq_3finger"]


def test_compiles_with_joint_count(gripper):
    n = JOINT_COUNTS[gripper.name]
    assert gripper.num_joints == n == gripper.model.njnt == gripper.model.nu
    assert len(gripper.joint_names) == n
    assert gripper.joint_limits.shape == (n, 2)
    assert (gripper.joint_limits[:, 0] < gripper.joint_limits[:, 1]).all()
    # the spec is a fresh editable copy that compiles to the same hand
    spec = gripper.spec()
    spec.worldbody.add_geom(size=[0.01, 0, 0])
    assert spec.compile().ngeom == gripper.model.ngeom + 1
    assert gripper.spec().compile().ngeom == gripper.model.ngeom


def test_open_and_closed_within_limits(gripper):
    lo, hi = gripper.joint_limits.T
    for q in (gripper.open_joints, gripper.closed_joints):
        assert q.shape == (gripper.num_joints,)
        assert ((q >= lo - 1e-12) & (q <= hi + 1e-12)).all()
    moving = gripper.close_dir != 0
    assert moving.any()
    assert not np.allclose(gripper.open_joints[moving], gripper.closed_joints[moving])
    np.testing.assert_array_equal(gripper.open_joints[~moving], gripper.closed_joints[~moving])


def test_allegro_open_value_outside_limits_is_clamped():
    g = grippers.load("allegro")
    j12 = g.joint_names.index("joint_12.0")
    raw = g.from_mgg(g.info.opened_dofs)[j12]
    assert raw == 0.0 < g.joint_limits[j12, 0]
    assert g.open_joints[j12] == pytest.approx(g.joint_limits[j12, 0])
    # the thumb's big MGG opening (1.16937, Isaac index 5) lands on joint_13.0, clamped at 1.163
    assert g.open_joints[g.joint_names.index("joint_13.0")] == pytest.approx(1.163)


def test_isaac_order_matches_the_readme():
    allegro = grippers.load("allegro")
    expected = [0, 12, 4, 8, 1, 13, 5, 9, 2, 14, 6, 10, 3, 15, 7, 11]
    assert [allegro.joint_names[i] for i in allegro.mgg_order] == [f"joint_{k}.0" for k in expected]
    robotiq = grippers.load("robotiq_3finger")
    names = [robotiq.joint_names[i] for i in robotiq.mgg_order]
    readme = ["scissor_b", "scissor_c", "j1_a", "j1_b", "j1_c", "j2_a", "j2_b", "j2_c"]
    readme += ["j3_a", "j3_b", "j3_c"]
    urdf = {
        "scissor_b": "RIQ_palm_RIQ_link_0_joint_b",
        "scissor_c": "RIQ_palm_RIQ_link_0_joint",
    }
    for f in "abc":
        urdf[f"j1_{f}"] = (
            "RIQ_palm_RIQ_link_1_joint_a" if f == "a" else f"RIQ_link_0_RIQ_link_1_joint_{f}"
        )
        urdf[f"j2_{f}"] = f"RIQ_link_1_RIQ_link_2_joint_{f}"
        urdf[f"j3_{f}"] = f"RIQ_link_2_RIQ_link_3_joint_{f}"
    assert names == [urdf[r] for r in readme]
    # MGG closes j1 and j2 of every finger and keeps scissors and j3 still
    closing = {robotiq.joint_names[i] for i in np.flatnonzero(robotiq.close_dir)}
    assert closing == {urdf[f"j{k}_{f}"] for k in (1, 2) for f in "abc"}


def test_mgg_round_trip(gripper):
    rng = np.random.default_rng(1)
    q = rng.normal(size=(4, gripper.num_joints))
    np.testing.assert_array_equal(gripper.from_mgg(gripper.to_mgg(q)), q)
    np.testing.assert_array_equal(gripper.to_mgg(gripper.from_mgg(q)), q)


def test_palm_point_approach_axis_and_contact_links(gripper):
    palm = {
        "franka_panda": (0, 0, 0.066),
        "robotiq_3finger": (0, 0.05, 0),
        "allegro": (0.0125, 0, 0.01),
    }
    axis = {"franka_panda": (0, 0, 1), "robotiq_3finger": (0, 1, 0), "allegro": (1, 0, 0)}
    np.testing.assert_allclose(gripper.palm_point, palm[gripper.name], atol=1e-12)
    np.testing.assert_array_equal(gripper.approach_axis, axis[gripper.name])
    bodies = {gripper.model.body(b).name for b in range(gripper.model.nbody)}
    assert set(gripper.contact_links) <= bodies
    assert len(gripper.contact_links) >= gripper.contact_threshold


def test_allegro_contact_names_map_isaac_spelling():
    g = grippers.load("allegro")
    assert "link_0.0" in g.contact_links and "link_15.0" in g.contact_links
    assert "link_1.0" not in g.contact_links  # MGG leaves it out


def test_inertia_from_collision_geometry(gripper):
    m = gripper.model
    for b in range(1, m.nbody):
        if m.body_geomnum[b]:
            assert m.body_mass[b] > 1e-3
            assert m.body_inertia[b].min() > 1e-8
    if gripper.name == "robotiq_3finger":  # the URDF says 0.02 kg with ~1e-9 inertia
        assert m.body_mass[m.body("RIQ_palm").id] > 0.3


def test_unknown_gripper_lists_valid_names():
    with pytest.raises(SeededGraspError, match="unknown gripper 'ur5e'.*allegro.*franka_panda"):
        grippers.load("ur5e")


def test_load_is_cached():
    assert grippers.load("franka_panda") is grippers.load("franka_panda")


def test_the_closing_path_moves_each_joint_at_its_own_rate_to_its_limit(gripper):
    """Joint j's target moves |transfer_close_dir_j| x its range per unit time toward its
    limit and stops there; fractions are of the time the slowest joint needs."""
    q0 = gripper.open_joints[None]
    d = gripper.transfer_close_dir
    lo, hi = gripper.joint_limits.T
    path = gripper.closing_path(q0, [0.0, 0.25, 0.5, 1.0])[0]  # (4, J)
    np.testing.assert_allclose(path[0], q0[0])
    goal = np.where(d > 0, hi, np.where(d < 0, lo, q0[0]))
    np.testing.assert_allclose(path[-1], goal, atol=1e-12)
    rate = np.abs(d) * (hi - lo)
    t_end = np.max(np.abs(goal - q0[0])[d != 0] / rate[d != 0])
    for row, f in zip(path[1:], (0.25, 0.5, 1.0), strict=True):
        free = np.clip(q0[0] + np.sign(d) * rate * f * t_end, lo, hi)
        np.testing.assert_allclose(row, free, atol=1e-12)
    # one joint vector, as fk takes it: (S, J)
    np.testing.assert_array_equal(gripper.closing_path(q0[0], [0.0, 0.25, 0.5, 1.0]), path)
    with pytest.raises(SeededGraspError, match=r"joints must have shape"):
        gripper.closing_path(q0[:, :-1], [0.5])
    assert np.all(np.abs(path[1] - q0[0]) <= np.abs(path[2] - q0[0]) + 1e-12)  # monotone


def test_the_allegros_closing_curls_every_finger_joint_not_only_the_knuckle():
    """What the lift test does (transfer_close_dir) and the old linear sweep did not."""
    allegro = grippers.load("allegro")
    q = allegro.closing_path(allegro.open_joints[None], [0.5])[0, 0]
    for finger in range(3):
        flex = [4 * finger + 1, 4 * finger + 2, 4 * finger + 3]
        assert np.all(q[flex] - allegro.open_joints[flex] > 0.3)
    linear = allegro.open_joints + 0.5 * (allegro.closed_joints - allegro.open_joints)
    assert np.allclose(linear[[2, 3, 6, 7]], allegro.open_joints[[2, 3, 6, 7]])  # stayed open
