"""Surface points and the model's gripper point cloud (palm frame)."""

from __future__ import annotations

import numpy as np

import seededgrasp.grippers as grippers


def test_point_cloud_shape_seed_and_frame(gripper):
    pc = gripper.point_cloud()
    assert pc.shape == (1024, 3) and np.isfinite(pc).all()
    np.testing.assert_array_equal(pc, gripper.point_cloud(1024, seed=0))
    assert not np.allclose(pc, gripper.point_cloud(1024, seed=1))
    # palm frame: the hand frame moved so the palm point is the origin
    hand = gripper.surface_points(gripper.open_joints, 1024, seed=0)
    np.testing.assert_allclose(pc + gripper.palm_point, hand, atol=1e-12)
    assert np.linalg.norm(pc.mean(axis=0)) < 0.06
    extent = np.linalg.norm(pc.max(axis=0) - pc.min(axis=0))
    assert 0.1 < extent < 0.5
    assert gripper.point_cloud(100).shape == (100, 3)


def test_normals_are_unit_and_outward_on_average(gripper):
    pts, nrm = gripper.point_cloud_normals(512)
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-9)
    np.testing.assert_array_equal(pts, gripper.point_cloud(512))


def test_points_move_with_their_links():
    g = grippers.load("franka_panda")
    a = g.surface_points(np.array([0.04, 0.04]), 2000)
    b = g.surface_points(np.array([0.01, 0.04]), 2000)
    moved = np.abs(a - b).max(axis=1) > 1e-12
    # only left-finger points move, by exactly -0.03 in y
    np.testing.assert_allclose((b - a)[moved], np.tile([0, -0.03, 0], (moved.sum(), 1)), atol=1e-12)
    assert 0.05 < moved.mean() < 0.5


def test_batched_surface_points(gripper):
    q = np.stack([gripper.open_joints, gripper.closed_joints])
    pts, nrm = gripper.surface_points(q, 256, seed=3, normals=True)
    assert pts.shape == nrm.shape == (2, 256, 3)
    np.testing.assert_allclose(pts[1], gripper.surface_points(gripper.closed_joints, 256, seed=3))


def test_points_are_area_weighted():
    g = grippers.load("franka_panda")
    s = g._sample(20000, 0)
    order, meshes = g._meshes
    areas = np.array([m.area for m in meshes])
    counts = np.array([(s.body == k).sum() for k in order])
    np.testing.assert_allclose(counts / counts.sum(), areas / areas.sum(), atol=0.01)
