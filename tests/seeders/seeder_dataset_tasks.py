"""Cheap task functions for a real-scene dataset in the oracle test: real scene files (the
shipped scene task), stand-in mid-air grasps, and in-scene grasps whose 8 seeds are cloud
points of their target object (as the real transfer step makes them)."""

from __future__ import annotations

import numpy as np

import seededgrasp.scenes as scenes

JOINTS = {"franka_panda": 2, "robotiq_3finger": 11, "allegro": 16}


def midair(task, ctx) -> dict[str, np.ndarray]:
    n, j = 4, JOINTS[task.params["gripper"]]
    pose = np.tile([0.0, 0, 0.1, 1, 0, 0, 0], (n, 1))
    return {
        "pose": pose,
        "joints": np.zeros((n, j)),
        "axis_pass": np.ones((n, 6), bool),
        "passed": np.ones(n, bool),
    }


def inscene(task, ctx) -> dict[str, np.ndarray]:
    scene = scenes.load(ctx.scene_file())
    j = JOINTS[task.params["gripper"]]
    rows = []
    for obj in scene.objects:
        idx = np.flatnonzero(scene.labels == obj.label)
        if len(idx) >= 8:
            rows.append((obj.label, ctx.rng.choice(idx, 8, replace=False)))
    n = len(rows)
    return {
        "object_index": np.array([r[0] for r in rows], np.int16),
        "palm_pos": np.zeros((n, 3)),
        "quat": np.tile([1.0, 0, 0, 0], (n, 1)),
        "joints": np.zeros((n, j)),
        "approach_angle": np.ones(n, np.float32),
        "min_link_height": np.full(n, 0.01, np.float32),
        "max_penetration": np.zeros(n, np.float32),
        "seeds": np.stack([r[1] for r in rows]).astype(np.int32),
    }
