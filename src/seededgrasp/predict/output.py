"""The grasp as a robot takes it: the one JSON form, 4x4 poses, a pre-grasp, frames, .npz.

Per grasp (docs/predict.md, "Output"): ``position`` (the palm point) and ``quaternion``
[w, x, y, z] (output frame from hand frame), ``T_root`` (4x4 pose of the gripper's URDF root
link, what an arm's flange/tool transform starts from), ``T_palm`` (the same rotation at
the palm point), ``approach`` (unit vector the hand closes along), ``T_pregrasp`` (the root
pose backed off ``pregrasp_m`` along the approach: move there first, open, then go
straight in), the ``pregrasp_joints`` (the gripper's open joints) and ``joints`` by name.
:func:`transform_grasps` re-expresses all of them in another frame (the camera's);
:func:`write_grasps_npz` writes the same as (M, 4, 4) arrays.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from seededgrasp.errors import check
from seededgrasp.geometry import matrix_to_quat, quat_to_matrix
from seededgrasp.io import atomic_path

PREGRASP_M = 0.10
"""Default pre-grasp standoff (m) along the approach axis, as GraspGen / Contact-GraspNet
pipelines use (about 10 cm)."""

POSE_KEYS = ("T_root", "T_palm", "T_pregrasp")


def root_pose(palm: np.ndarray, rot: np.ndarray, palm_point: np.ndarray) -> np.ndarray:
    """(..., 4, 4) poses of the URDF root link from palm points (..., 3), rotations (..., 3, 3)
    and the gripper's palm point in its root frame: origin = palm - R @ palm_point."""
    palm, rot = np.asarray(palm, np.float64), np.asarray(rot, np.float64)
    T = np.zeros(palm.shape[:-1] + (4, 4))
    T[..., :3, :3] = rot
    T[..., :3, 3] = palm - np.einsum("...ij,j->...i", rot, np.asarray(palm_point, np.float64))
    T[..., 3, 3] = 1.0
    return T


def grasp_json(hand, batch, rank: int, pregrasp_m: float = PREGRASP_M) -> dict[str, Any]:
    """Grasp ``rank`` of a :class:`~seededgrasp.predict.pipeline.GraspBatch`: the project's one
    JSON form of a grasp (module docstring), with ``score``, the ``stage`` that made it and
    the ranking's checks."""
    check(pregrasp_m >= 0, f"the pre-grasp standoff must be >= 0 m, got {pregrasp_m}")
    i = rank
    rot = np.asarray(batch.rot[i], np.float64)
    palm = np.asarray(batch.palm[i], np.float64)
    T_root = root_pose(palm, rot, hand.palm_point)
    T_palm = T_root.copy()
    T_palm[:3, 3] = palm
    approach = rot @ np.asarray(hand.approach_axis, np.float64)
    T_pre = T_root.copy()
    T_pre[:3, 3] -= pregrasp_m * approach
    names = list(hand.joint_names)
    return {
        "rank": rank,
        "sample": int(batch.sample[i]),
        "stage": batch.stage,
        "position": [float(v) for v in palm],
        "quaternion": [float(v) for v in batch.quat[i]],
        "joints": {n: float(v) for n, v in zip(names, batch.joints[i], strict=True)},
        "T_root": T_root.tolist(),
        "T_palm": T_palm.tolist(),
        "approach": approach.tolist(),
        "T_pregrasp": T_pre.tolist(),
        "pregrasp_m": float(pregrasp_m),
        "pregrasp_joints": {n: float(v) for n, v in zip(names, hand.open_joints, strict=True)},
        "score": float(batch.ranking.score[i]),
        "ranked_by": batch.ranked_by,
        **({} if batch.p_lift is None else {"p_lift": float(batch.p_lift[i])}),
        **({"backoff_m": float(batch.backoff[i])} if batch.stage == "refined" else {}),
        **batch.ranking.checks(i),
    }


def transform_grasps(grasps: list[dict], T: np.ndarray) -> list[dict]:
    """The grasps' poses, points and vectors re-expressed by the 4x4 ``T`` (new from old)."""
    T = np.asarray(T, np.float64)
    check(T.shape == (4, 4), f"a frame transform is 4x4, got {T.shape}")
    R, t = T[:3, :3], T[:3, 3]
    out = []
    for g in grasps:
        new = dict(g)
        new["position"] = (R @ np.asarray(g["position"], np.float64) + t).tolist()
        rot = R @ quat_to_matrix(np.asarray(g["quaternion"], np.float64))
        new["quaternion"] = matrix_to_quat(rot).tolist()
        for key in POSE_KEYS:
            if key in g:
                new[key] = (T @ np.asarray(g[key], np.float64)).tolist()
        if "approach" in g:
            new["approach"] = (R @ np.asarray(g["approach"], np.float64)).tolist()
        out.append(new)
    return out


def grasp_arrays(out: dict) -> dict[str, np.ndarray]:
    """A prediction's JSON dict as arrays: (M, 4, 4) poses, (M, 3) positions/approaches,
    (M, 4) quaternions, (M, J) joints in ``joint_names`` order, (M,) scores and checks."""
    grasps, names = out["grasps"], list(out["joint_names"])
    m = len(grasps)

    def stack(key: str, shape: tuple[int, ...]) -> np.ndarray:
        return np.asarray([g[key] for g in grasps], np.float64).reshape((m, *shape))

    arrays = {
        "T_root": stack("T_root", (4, 4)),
        "T_palm": stack("T_palm", (4, 4)),
        "T_pregrasp": stack("T_pregrasp", (4, 4)),
        "position": stack("position", (3,)),
        "quaternion": stack("quaternion", (4,)),
        "approach": stack("approach", (3,)),
        "joints": np.asarray([[g["joints"][n] for n in names] for g in grasps]).reshape(m, -1),
        "pregrasp_joints": np.asarray(
            [[g["pregrasp_joints"][n] for n in names] for g in grasps]
        ).reshape(m, -1),
        "score": stack("score", ()),
        "collision_free": np.asarray([bool(g["collision_free"]) for g in grasps], bool),
        "joint_names": np.asarray(names, dtype=str),
        "gripper": np.asarray(out["gripper"], dtype=str),
        "frame": np.asarray(out.get("frame", "world"), dtype=str),
        "seed_point": np.asarray(out["seed"]["point"], np.float64),
    }
    return arrays


def write_grasps_npz(path: str | os.PathLike[str], out: dict) -> Path:
    """Write :func:`grasp_arrays` of a prediction as an uncompressed .npz, atomically; loads
    with ``np.load(path)`` (no pickle)."""
    arrays = grasp_arrays(out)
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        np.savez(f, **arrays)
    return Path(path)
