"""MultiGripperGrasp (MGG) grasp files: read, write, and convert to / from mid-air arrays
(storing them as a dataset's shards is :mod:`seededgrasp.dataset.mgg`).

One JSON file per (gripper, object), as MGG's ``isaac_sim_grasping`` toolkit reads and
writes them (its ``docs/grasp_data_format.md``):

- ``gripper`` (MGG's name: ``Allegro``, ``franka_panda``, ``robotiq_3finger``, ...),
  ``object_id`` (MGG's loader key; ``object_ID`` is read too),
- ``pose``: one ``[x, y, z, qw, qx, qy, qz]`` per grasp, the gripper in the object frame,
- ``dofs``: joint values per grasp in **Isaac Sim's order** (breadth first over the
  kinematic tree, not the URDF's); ``final_dofs`` the values when the hand had closed,
- ``result``: per grasp, passed (1) / failed (0), or a list of per-test values,
- optional: ``test_type``, ``test_duration``, ``result_time``, ``controller``, ``runtime``,
  ``physics_dt``, ``timestamp``, ``fall_time``, ``slip_time``, ``graspit_dofs``, ... (kept
  and written back unchanged).

We add ``axis_results`` (six flags per grasp, :data:`seededgrasp.grasps.config.AXES`
order) and ``axes``; MGG's tools ignore keys they don't know. Joint orders are converted
with the gripper layer (``Gripper.from_mgg`` / ``to_mgg``).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from seededgrasp.errors import SeededGraspError
from seededgrasp.grasps.config import AXES
from seededgrasp.io import write_text

MGG_NAMES = {
    "Allegro": "allegro",
    "franka_panda": "franka_panda",
    "robotiq_3finger": "robotiq_3finger",
}
"""MGG's gripper names -> ours (others are used as they are)."""
OURS_TO_MGG = {v: k for k, v in MGG_NAMES.items()}
_OWN_KEYS = ("gripper", "object_id", "object_ID", "pose", "dofs", "result", "axis_results", "axes")


@dataclass
class MggGrasps:
    """The grasps of one MGG file. ``dofs`` stay in MGG's (Isaac) joint order."""

    gripper: str  # our gripper name
    object_id: str
    pose: np.ndarray  # (N, 7) x y z qw qx qy qz, gripper in the object frame
    dofs: np.ndarray  # (N, J) Isaac order
    passed: np.ndarray  # (N,) bool
    axis_pass: np.ndarray | None = None  # (N, 6) bool, AXES order, when known
    extra: dict[str, Any] = field(default_factory=dict)  # every other field, as read

    def __len__(self) -> int:
        return len(self.pose)


def our_name(mgg_name: str) -> str:
    return MGG_NAMES.get(mgg_name, mgg_name)


def mgg_name(name: str) -> str:
    return OURS_TO_MGG.get(name, name)


def _array(doc: dict, key: str, path: Path, width: int | None = None) -> np.ndarray:
    try:
        a = np.asarray(doc[key], dtype=np.float64)
    except (TypeError, ValueError):
        raise SeededGraspError(f"MGG file {path}: {key!r} must be a list of number lists") from None
    if a.ndim == 1 and a.size == 0:
        a = a.reshape(0, width or 0)
    if a.ndim != 2 or (width is not None and a.shape[1] != width):
        want = f"(N, {width})" if width else "(N, J)"
        raise SeededGraspError(f"MGG file {path}: {key!r} has shape {a.shape}, expected {want}")
    if not np.isfinite(a).all():
        raise SeededGraspError(f"MGG file {path}: {key!r} holds NaN or infinite values")
    return a


def read_mgg(path: str | os.PathLike[str]) -> MggGrasps:
    """Read and validate one MGG grasp file."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text())
    except OSError as exc:
        raise SeededGraspError(f"cannot read MGG file {p}: {exc.strerror}") from None
    except ValueError as exc:
        raise SeededGraspError(f"MGG file {p} is not valid JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise SeededGraspError(
            f"MGG file {p}: expected a JSON object with gripper, object_id, pose, dofs"
        )
    missing = [k for k in ("gripper", "pose", "dofs") if k not in doc]
    if "object_id" not in doc and "object_ID" not in doc:
        missing.append("object_id")
    if missing:
        raise SeededGraspError(f"MGG file {p} lacks {missing}")
    pose = _array(doc, "pose", p, 7)
    n = len(pose)
    dofs = _array(doc, "dofs", p)
    if len(dofs) != n:
        raise SeededGraspError(f"MGG file {p}: {n} poses but {len(dofs)} dofs rows")
    axis = None
    if "axis_results" in doc:
        axis = np.asarray(doc["axis_results"], dtype=bool).reshape(-1, len(AXES))
    if "result" in doc:
        res = doc["result"]
        if len(res) != n:
            raise SeededGraspError(f"MGG file {p}: {n} poses but {len(res)} results")
        if n and isinstance(res[0], (list, tuple)):
            per_test = np.asarray(res, dtype=np.float64) > 0.5
            passed = per_test.all(axis=1)
            if axis is None and per_test.shape[1] == len(AXES):
                axis = per_test
        else:
            passed = np.asarray(res, dtype=np.float64).reshape(n) > 0.5
    else:
        passed = np.ones(n, dtype=bool)  # no test results: taken as given (documented)
    if axis is not None and axis.shape != (n, len(AXES)):
        raise SeededGraspError(f"MGG file {p}: axis_results must be {n} x {len(AXES)} flags")
    extra = {k: v for k, v in doc.items() if k not in _OWN_KEYS}
    object_id = str(doc.get("object_id", doc.get("object_ID")))
    return MggGrasps(our_name(str(doc["gripper"])), object_id, pose, dofs, passed, axis, extra)


def write_mgg(path: str | os.PathLike[str], grasps: MggGrasps) -> Path:
    """Write ``grasps`` as an MGG file (atomically); :func:`read_mgg` gives them back."""
    n = len(grasps)
    doc: dict[str, Any] = dict(grasps.extra)
    doc.update(
        {
            "gripper": mgg_name(grasps.gripper),
            "object_id": grasps.object_id,
            "pose": np.asarray(grasps.pose, np.float64).reshape(n, 7).tolist(),
            "dofs": np.asarray(grasps.dofs, np.float64).reshape(n, -1).tolist(),
            "result": [int(b) for b in np.asarray(grasps.passed, bool).reshape(n)],
        }
    )
    if grasps.axis_pass is not None:
        doc["axes"] = list(AXES)
        doc["axis_results"] = np.asarray(grasps.axis_pass, bool).reshape(n, len(AXES)).tolist()
    return write_text(path, json.dumps(doc) + "\n")


def _gripper(name: str):
    from seededgrasp.grippers import load

    return load(name)


def to_midair(grasps: MggGrasps, gripper=None) -> dict[str, np.ndarray]:
    """Mid-air shard arrays (joints in our order) from MGG grasps.

    The joints are ``final_dofs`` (the closed hand) when the file has them, else ``dofs``.
    """
    g = gripper or _gripper(grasps.gripper)
    dofs = grasps.dofs
    final = grasps.extra.get("final_dofs")
    if final is not None:
        f = np.asarray(final, dtype=np.float64)
        if f.shape == dofs.shape and np.isfinite(f).all() and np.abs(f).sum() > 0:
            dofs = f
    axis = grasps.axis_pass
    if axis is None:
        axis = np.repeat(grasps.passed[:, None], len(AXES), axis=1)
    return {
        "pose": grasps.pose,
        "joints": g.from_mgg(dofs),
        "axis_pass": axis,
        "passed": np.asarray(grasps.passed, bool),
    }


def from_midair(
    arrays: dict[str, np.ndarray], gripper_name: str, object_id: str, gripper=None
) -> MggGrasps:
    """MGG grasps (Isaac joint order) from mid-air shard arrays."""
    g = gripper or _gripper(gripper_name)
    dofs = g.to_mgg(arrays["joints"])
    return MggGrasps(
        gripper_name,
        object_id,
        np.asarray(arrays["pose"], np.float64),
        dofs,
        np.asarray(arrays["passed"], bool),
        np.asarray(arrays["axis_pass"], bool),
        {"test_type": "axes_forces", "final_dofs": dofs.tolist()},
    )
