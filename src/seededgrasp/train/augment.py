"""Training augmentation: one random yaw + xy shift for clouds, seed and grasp; point jitter."""

from __future__ import annotations

import dataclasses

import numpy as np

from seededgrasp.dataset.source import GraspSample
from seededgrasp.model.run_config import AugmentConfig


def rotation_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def augment(sample: GraspSample, cfg: AugmentConfig, rng: np.random.Generator) -> GraspSample:
    """The sample moved rigidly (about the world z axis, then shifted in xy), points jittered.

    The palm, hand rotation and normals move with the cloud; the seed stays the same cloud
    index, so the seed point moves (and jitters) with it.
    """
    rz = rotation_z(rng.uniform(-cfg.z_rotation, cfg.z_rotation))
    shift = np.r_[rng.uniform(-cfg.xy_shift, cfg.xy_shift, 2), 0.0]
    pts = sample.scene_points @ rz.T + shift
    if cfg.point_noise > 0:
        pts = pts + rng.normal(0.0, cfg.point_noise, pts.shape)
    return dataclasses.replace(
        sample,
        scene_points=pts,
        scene_normals=sample.scene_normals @ rz.T,
        palm_position=rz @ sample.palm_position + shift,
        hand_rotation=rz @ sample.hand_rotation,
    )
