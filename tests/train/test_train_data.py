"""Data protocol, synthetic scenes, uniform sampling, augmentation and batch building."""

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from seededgrasp.dataset.source import GraspSource, SceneGrasps
from seededgrasp.errors import SeededGraspError
from seededgrasp.model.config import FlowConfig
from seededgrasp.model.run_config import AugmentConfig
from seededgrasp.representation import GraspNormalizer, gripper_spec, pose_to_vector, vector_to_pose
from seededgrasp.train.augment import augment
from seededgrasp.train.batch import make_batch
from seededgrasp.train.data import draw_sample, open_source


def test_synthetic_source_follows_the_protocol(tiny_source):
    assert isinstance(tiny_source, GraspSource)
    g = tiny_source.grippers()
    assert g == ["franka_panda", "robotiq_3finger", "allegro"]
    scene = tiny_source.scenes("allegro")[0]
    obj = tiny_source.objects("allegro", scene)[0]
    block = tiny_source.grasps("allegro", scene, obj)
    assert block.scene_points.shape == (256, 3) and block.joints.shape[1] == 16
    # seeds are the 8 points of the target object nearest each palm
    label = tiny_source._scene(scene)["label"]
    obj_pts = np.flatnonzero(label == 0)
    for palm, seeds in zip(block.palm_positions, block.seed_indices, strict=True):
        assert set(seeds) <= set(obj_pts) and len(set(seeds)) == 8
        d = np.linalg.norm(block.scene_points[obj_pts] - palm, axis=1)
        assert (
            np.linalg.norm(block.scene_points[seeds] - palm, axis=1).max() <= np.sort(d)[7] + 1e-12
        )
    assert np.isclose(np.linalg.norm(block.scene_normals, axis=1), 1).all()
    again = type(tiny_source)("train", seed=0, cfg=tiny_source.cfg).grasps("allegro", scene, obj)
    np.testing.assert_array_equal(again.scene_points, block.scene_points)  # deterministic


def test_scene_grasps_validates_shapes():
    with pytest.raises(SeededGraspError, match="seed_indices"):
        SceneGrasps(
            "allegro",
            np.zeros((10, 3)),
            np.zeros((10, 3)),
            np.zeros(10),
            np.zeros((2, 3)),
            np.zeros((2, 3, 3)),
            np.zeros((2, 16)),
            np.zeros((2, 7), int),
        )


def test_draw_is_uniform_over_grippers(tiny_source):
    rng = np.random.default_rng(0)
    names = [draw_sample(tiny_source, rng).gripper for _ in range(600)]
    counts = np.array([names.count(g) for g in tiny_source.grippers()])
    assert (np.abs(counts - 200) < 45).all()


def test_open_source_errors(tmp_path):
    with pytest.raises(SeededGraspError, match="synthetic"):
        open_source(str(tmp_path / "missing"), "train")
    with pytest.raises(SeededGraspError, match="split"):
        open_source("synthetic", "test")
    with pytest.raises(SeededGraspError):
        open_source(str(tmp_path), "train")  # a folder that is no dataset


def test_augmentation_moves_everything_together(tiny_source):
    s = draw_sample(tiny_source, np.random.default_rng(1))
    a = augment(s, AugmentConfig(point_noise=0.0), np.random.default_rng(2))
    spec = gripper_spec(s.gripper, 128)
    p0, p1 = s.scene_points[s.seed_index], a.scene_points[a.seed_index]
    v0 = pose_to_vector(s.palm_position, s.hand_rotation, s.joints, p0, spec)
    v1 = pose_to_vector(a.palm_position, a.hand_rotation, a.joints, p1, spec)
    # find the yaw from the cloud, check the grasp moved by the same rigid motion
    R, _ = Rotation.align_vectors(
        a.scene_points - a.scene_points.mean(0), s.scene_points - s.scene_points.mean(0)
    )
    np.testing.assert_allclose(R.as_matrix() @ v0[:3], v1[:3], atol=1e-9)
    np.testing.assert_allclose(R.as_matrix() @ s.hand_rotation, a.hand_rotation, atol=1e-9)
    np.testing.assert_allclose(a.scene_normals, s.scene_normals @ R.as_matrix().T, atol=1e-9)
    assert abs(R.as_matrix()[2, 2] - 1) < 1e-9  # a pure yaw
    noisy = augment(
        s, AugmentConfig(z_rotation=0, xy_shift=0, point_noise=0.01), np.random.default_rng(2)
    )
    assert 0.007 < np.std(noisy.scene_points - s.scene_points) < 0.013


def test_batch_pairs_are_canonical_start_and_ground_truth(tiny_source):
    rng = np.random.default_rng(3)
    samples = [draw_sample(tiny_source, rng) for _ in range(6)]
    specs = {g: gripper_spec(g, 128) for g in tiny_source.grippers()}
    norm = GraspNormalizer.for_grippers(list(specs.values()))
    flow = FlowConfig(x0_noise=0.0)
    names = tuple(tiny_source.grippers())
    b = make_batch(samples, specs, names, norm, flow, None, np.random.default_rng(4), knn=16)
    assert b["x0"].shape == (6, 22) and b["scene_knn"].shape == (6, 256, 16)
    for i, s in enumerate(samples):
        spec = specs[s.gripper]
        seed = s.scene_points[s.seed_index]
        raw = norm.denormalize(b["x1"][i].double().numpy(), s.gripper)
        palm, rot, joints = vector_to_pose(raw, seed, spec)
        np.testing.assert_allclose(palm, s.palm_position, atol=1e-6)
        np.testing.assert_allclose(rot, s.hand_rotation, atol=1e-5)  # after the angle unwrap
        np.testing.assert_allclose(joints, s.joints, atol=1e-5)
        raw0 = norm.denormalize(b["x0"][i].double().numpy(), s.gripper)
        palm0, rot0, _ = vector_to_pose(raw0, seed, spec)
        n = s.scene_normals[s.seed_index]
        np.testing.assert_allclose(palm0, seed + flow.standoff * n, atol=1e-6)
        np.testing.assert_allclose(rot0 @ spec.approach_axis, -n, atol=1e-5)
    assert not b["drop"].any() or flow.cond_drop_prob > 0
    drops = (
        make_batch(
            samples * 50,
            specs,
            names,
            norm,
            dataclasses.replace(flow, cond_drop_prob=0.5),
            None,
            np.random.default_rng(5),
        )["drop"]
        .float()
        .mean()
    )
    assert 0.4 < drops < 0.6
