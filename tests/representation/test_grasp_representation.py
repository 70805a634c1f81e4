"""Grasp vector, Euler convention, wrap-around, normalisation and the canonical grasp."""

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from seededgrasp.errors import SeededGraspError
from seededgrasp.representation import (
    GRIPPER_NAMES,
    ROT,
    GraspNormalizer,
    align_rotation,
    canonical_grasp,
    flow_target,
    gripper_spec,
    pose_to_vector,
    vector_to_pose,
    wrap_angle,
)


@pytest.fixture(scope="module")
def specs():
    return {g: gripper_spec(g, 128) for g in GRIPPER_NAMES}


def test_wrap_angle_range_numpy_and_torch():
    a = np.linspace(-10, 10, 1001)
    w = wrap_angle(a)
    assert (w > -np.pi).all() and (w <= np.pi + 1e-12).all()
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)
    assert wrap_angle(np.pi) == pytest.approx(np.pi) and wrap_angle(-np.pi) == pytest.approx(np.pi)
    np.testing.assert_allclose(wrap_angle(torch.tensor(a)).numpy(), w, atol=1e-12)


@pytest.mark.parametrize("gripper", GRIPPER_NAMES)
def test_align_rotation_maps_z_to_approach(specs, gripper):
    spec = specs[gripper]
    A = align_rotation(spec.approach_axis)
    np.testing.assert_allclose(A @ [0, 0, 1.0], spec.approach_axis, atol=1e-12)
    np.testing.assert_allclose(A.T @ A, np.eye(3), atol=1e-12)


@pytest.mark.parametrize("gripper", GRIPPER_NAMES)
def test_pose_vector_round_trip(specs, gripper):
    spec = specs[gripper]
    rng = np.random.default_rng(1)
    rot = Rotation.random(20, random_state=2).as_matrix()
    palm = rng.uniform(-0.3, 0.3, (20, 3))
    seed = rng.uniform(-0.3, 0.3, (20, 3))
    lo, hi = spec.joint_limits.T
    joints = rng.uniform(lo, hi, (20, spec.num_joints))
    vec = pose_to_vector(palm, rot, joints, seed, spec)
    assert vec.shape == (20, 22)
    np.testing.assert_allclose(vec[:, :3], palm - seed)
    assert (vec[:, 6 + spec.num_joints :] == 0).all()
    p2, r2, j2 = vector_to_pose(vec, seed, spec)
    np.testing.assert_allclose(p2, palm, atol=1e-12)
    np.testing.assert_allclose(r2, rot, atol=1e-9)
    np.testing.assert_allclose(j2, joints)


@pytest.mark.parametrize("gripper", GRIPPER_NAMES)
def test_normalisation_round_trip_and_bounds(specs, gripper):
    spec = specs[gripper]
    norm = GraspNormalizer.for_grippers(list(specs.values()), trans_bound=0.15)
    rng = np.random.default_rng(3)
    lo, hi = norm.lower[gripper], norm.upper[gripper]
    raw = rng.uniform(lo, hi, (50, 22))
    x = norm.normalize(raw, gripper)
    assert (np.abs(x) <= 1 + 1e-12).all()
    np.testing.assert_allclose(norm.denormalize(x, gripper), raw, atol=1e-12)
    j = spec.num_joints
    np.testing.assert_allclose(norm.normalize(lo, gripper)[6 : 6 + j], -1.0)
    np.testing.assert_allclose(norm.normalize(hi, gripper)[6 : 6 + j], 1.0)
    np.testing.assert_allclose(
        norm.normalize(np.zeros(22), gripper)[6 + j :], 0.0
    )  # padding stays 0
    assert norm.masks[gripper].sum() == j
    back = GraspNormalizer.from_state_dict(norm.state_dict())
    np.testing.assert_allclose(back.normalize(raw, gripper), x)


def test_unknown_gripper_bounds_raise(specs):
    norm = GraspNormalizer.for_grippers([specs["allegro"]])
    with pytest.raises(SeededGraspError, match="franka_panda"):
        norm.normalize(np.zeros(22), "franka_panda")


@pytest.mark.parametrize("gripper", GRIPPER_NAMES)
def test_flow_target_takes_the_short_way_and_keeps_the_rotation(specs, gripper):
    spec = specs[gripper]
    norm = GraspNormalizer.for_grippers([spec])
    raw0, raw1 = np.zeros(22), np.zeros(22)
    raw0[ROT] = [np.pi - 0.05, 0.3, -np.pi + 0.1]
    raw1[ROT] = [-np.pi + 0.05, 0.3, np.pi - 0.1]  # 0.1 and 0.2 rad away across the cut
    x0, x1 = norm.normalize(raw0, gripper), norm.normalize(raw1, gripper)
    x1w = flow_target(x0, x1, norm.angle_period(gripper))
    d = norm.denormalize(x1w, gripper)[ROT] - raw0[ROT]
    np.testing.assert_allclose(d, [0.1, 0.0, -0.2], atol=1e-12)
    r1 = Rotation.from_euler("xyz", raw1[ROT]).as_matrix()
    r1w = Rotation.from_euler("xyz", norm.denormalize(x1w, gripper)[ROT]).as_matrix()
    np.testing.assert_allclose(r1w, r1, atol=1e-12)


@pytest.mark.parametrize("gripper", GRIPPER_NAMES)
def test_canonical_grasp_faces_the_seed(specs, gripper):
    spec = specs[gripper]
    seed, normal = np.array([0.1, -0.2, 0.05]), np.array([0.3, 0.0, 1.0])
    palm, rot, joints = canonical_grasp(seed, normal, spec, standoff=0.06)
    n = normal / np.linalg.norm(normal)
    np.testing.assert_allclose(palm, seed + 0.06 * n, atol=1e-12)
    np.testing.assert_allclose(rot @ spec.approach_axis, -n, atol=1e-12)  # approach toward seed
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(joints, spec.open_joints)
    assert (joints >= spec.joint_limits[:, 0]).all() and (joints <= spec.joint_limits[:, 1]).all()
    # a top-down canonical grasp has pitch 0: far from the Euler singularity at +-pi/2
    _, rot_down, _ = canonical_grasp(seed, np.array([0, 0, 1.0]), spec, 0.06)
    vec = pose_to_vector(seed, rot_down, joints, seed, spec)
    assert abs(vec[4]) < 1e-9
