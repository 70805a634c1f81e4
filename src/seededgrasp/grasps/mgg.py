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

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.grasps.config import AXES
from seededgrasp.inputs import PLAIN_NAME_RULE, is_plain_name
from seededgrasp.io import write_text

MGG_NAMES = {
    "Allegro": "allegro",
    "franka_panda": "franka_panda",
    "robotiq_3finger": "robotiq_3finger",
}
"""MGG's gripper names -> ours (others are used as they are)."""
OURS_TO_MGG = {v: k for k, v in MGG_NAMES.items()}
_OWN_KEYS = (
    "gripper",
    "object_id",
    "object_ID",
    "pose",
    "dofs",
    "final_dofs",
    "result",
    "axis_results",
    "axes",
)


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
    final_dofs: np.ndarray | None = None  # (N, J) Isaac order: the closed hand, when recorded

    def __post_init__(self) -> None:
        if "final_dofs" in self.extra:  # built the old way, with final_dofs among the extras
            extra = dict(self.extra)
            final = extra.pop("final_dofs")
            self.extra = extra
            if self.final_dofs is None and final not in (None, []):
                self.final_dofs = np.asarray(final, np.float64)

    def __len__(self) -> int:
        return len(self.pose)


def our_name(mgg_name: str) -> str:
    return MGG_NAMES.get(mgg_name, mgg_name)


def mgg_name(name: str) -> str:
    return OURS_TO_MGG.get(name, name)


MIN_QUAT_NORM = 1e-6
"""Poses whose quaternion is shorter than this have no rotation and are refused."""


def plain_name(value: object, key: str, where: str) -> str:
    """``value`` if it is a plain name (:data:`seededgrasp.inputs.PLAIN_NAME`).

    Gripper and object ids become file and folder names (``midair/<gripper>/<object>.zarr``,
    ``<gripper>-<object>.json``): a ``/``, ``..`` or leading ``.`` could write elsewhere.
    """
    if not isinstance(value, str):
        raise SeededGraspError(f"{where}: {key!r} must be a string, not {_kind(value)}")
    if not is_plain_name(value):
        raise SeededGraspError(f"{where}: {key} {value!r} is not a plain name; {PLAIN_NAME_RULE}")
    return value


def _kind(value: object) -> str:
    """``value``'s JSON type in words, for messages."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"a boolean ({value})"
    if isinstance(value, (int, float)):
        return f"a number ({value})"
    if isinstance(value, str):
        return f"a string ({value[:40]!r})"
    if isinstance(value, dict):
        return "an object"
    return "a list" if isinstance(value, list) else type(value).__name__


def _numbers(
    value: object, key: str, path: Path, ndim: int, kinds: str = "iuf", want: str = ""
) -> np.ndarray:
    """``value`` as a float array of ``ndim`` axes whose elements are JSON numbers (``kinds``:
    numpy dtype kinds allowed; ``"b"`` admits true/false) and finite; else a one-line error."""
    want = want or ("a list of numbers" if ndim == 1 else "a list of number lists")
    where = f"MGG file {path}: {key!r}"
    if not isinstance(value, list):
        raise SeededGraspError(f"{where} must be {want}, not {_kind(value)}")
    try:
        a = np.asarray(value)
    except ValueError:
        raise SeededGraspError(f"{where} must be {want}; its rows differ in length") from None
    if a.ndim == 1 and a.size == 0:
        a = a.reshape((0,) * ndim)
    if a.size and a.dtype.kind not in kinds:
        raise SeededGraspError(f"{where} must be {want}; it holds {_element(a)}")
    if a.ndim != ndim:
        raise SeededGraspError(f"{where} must be {want}; it has shape {a.shape}")
    a = a.astype(np.float64)
    if not np.isfinite(a).all():
        raise SeededGraspError(f"{where} holds NaN or infinite values; give finite numbers")
    return a


def _element(a: np.ndarray) -> str:
    """What a numpy array that should hold numbers holds instead, in words."""
    if a.dtype.kind == "b":
        return "true/false values"
    if a.dtype.kind in "US":
        return f"strings (e.g. {str(a.flat[0])!r})"
    return "null, strings, objects or nested lists"


def _array(doc: dict, key: str, path: Path, width: int | None = None) -> np.ndarray:
    """``doc[key]`` as an (N, width) float array (any width >= 1 when ``width`` is None)."""
    a = _numbers(doc[key], key, path, 2)
    if a.shape == (0, 0):
        a = a.reshape(0, width or 0)
    if (width is not None and a.shape[1] != width) or (len(a) and a.shape[1] == 0):
        want = f"(N, {width})" if width else "(N, J) with J >= 1"
        raise SeededGraspError(f"MGG file {path}: {key!r} has shape {a.shape}, expected {want}")
    return a


def _check_quaternions(pose: np.ndarray, path: Path) -> None:
    norm = np.linalg.norm(pose[:, 3:7], axis=1)
    bad = np.flatnonzero(norm < MIN_QUAT_NORM)
    if len(bad):
        raise SeededGraspError(
            f"MGG file {path}: 'pose' has {len(bad)} of {len(pose)} quaternions (qw qx qy qz) "
            f"of norm below {MIN_QUAT_NORM:g} (first: grasp {bad[0]}); give a unit quaternion each"
        )


def _flags(value: object, n: int, path: Path) -> np.ndarray:
    """``axis_results``: ``n`` rows of one true/false (or 1/0) flag per axis test."""
    want = f"{n} rows of {len(AXES)} true/false flags ({' '.join(AXES)})"
    a = _numbers(value, "axis_results", path, 2, "biuf", want)
    if a.shape != (n, len(AXES)) and not (n == 0 and a.size == 0):
        raise SeededGraspError(
            f"MGG file {path}: 'axis_results' has shape {a.shape}, expected {want}"
        )
    if not np.isin(a, (0.0, 1.0)).all():
        raise SeededGraspError(f"MGG file {path}: 'axis_results' must hold only true/false or 1/0")
    return a.reshape(n, len(AXES)) > 0.5


def _results(value: object, n: int, path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """``result``: passed per grasp, and the per-test flags when there are six per grasp."""
    want = "one 1/0 (passed/failed) or one non-empty list of per-test values per grasp"
    if not isinstance(value, list):
        raise SeededGraspError(f"MGG file {path}: 'result' must be {want}, not {_kind(value)}")
    if len(value) != n:
        raise SeededGraspError(f"MGG file {path}: {n} poses but {len(value)} results")
    if not n:
        return np.zeros(0, bool), None
    rows = [isinstance(r, list) for r in value]
    if not any(rows):
        return _numbers(value, "result", path, 1, "biuf", want) > 0.5, None
    if not all(rows):
        raise SeededGraspError(
            f"MGG file {path}: 'result' mixes numbers and lists; give every grasp a 1/0 "
            "or every grasp a list of per-test values"
        )
    a = _numbers(value, "result", path, 2, "biuf", want)
    if a.shape[1] == 0:
        raise SeededGraspError(
            f"MGG file {path}: 'result' holds empty lists (no tests, so no verdict); "
            "give each grasp its per-test values (1 passed, 0 failed) or one 1/0"
        )
    per_test = a > 0.5
    return per_test.all(axis=1), per_test if a.shape[1] == len(AXES) else None


def read_mgg(path: str | os.PathLike[str]) -> MggGrasps:
    """Read and validate one MGG grasp file (every field we use: type, shape, finite)."""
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
    where = f"MGG file {p}"
    if not isinstance(doc["gripper"], str) or not doc["gripper"]:
        raise SeededGraspError(
            f"{where}: 'gripper' must be a gripper name (e.g. 'franka_panda'), "
            f"not {_kind(doc['gripper'])}"
        )
    gripper = our_name(doc["gripper"])  # a name, or a gripper folder (checked on import)
    id_key = "object_id" if "object_id" in doc else "object_ID"
    object_id = plain_name(doc[id_key], id_key, where)
    pose = _array(doc, "pose", p, 7)
    _check_quaternions(pose, p)
    n = len(pose)
    dofs = _array(doc, "dofs", p)
    if len(dofs) != n:
        raise SeededGraspError(f"MGG file {p}: {n} poses but {len(dofs)} dofs rows")
    final = None
    if doc.get("final_dofs") not in (None, []):
        final = _array(doc, "final_dofs", p)
        if final.shape != dofs.shape:
            raise SeededGraspError(
                f"MGG file {p}: 'final_dofs' has shape {final.shape}, expected {dofs.shape} "
                "like 'dofs' (one row of joint values per grasp)"
            )
    if "axes" in doc and doc["axes"] != list(AXES):
        raise SeededGraspError(
            f"MGG file {p}: 'axes' must be {list(AXES)} (the order of 'axis_results')"
        )
    axis = _flags(doc["axis_results"], n, p) if "axis_results" in doc else None
    if "result" in doc:
        passed, per_test = _results(doc["result"], n, p)
        axis = per_test if axis is None else axis
    else:
        passed = np.ones(n, dtype=bool)  # no test results: taken as given (documented)
    extra = {k: v for k, v in doc.items() if k not in _OWN_KEYS}
    return MggGrasps(gripper, object_id, pose, dofs, passed, axis, extra, final)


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
    if grasps.final_dofs is not None:
        doc["final_dofs"] = np.asarray(grasps.final_dofs, np.float64).reshape(n, -1).tolist()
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
    check(
        dofs.ndim == 2 and dofs.shape[1] == g.num_joints,
        f"'dofs' has shape {dofs.shape}, but gripper {grasps.gripper} has {g.num_joints} "
        "joints; give one value per joint for each grasp, in Isaac Sim's order",
    )
    if grasps.final_dofs is not None:
        final = np.asarray(grasps.final_dofs, np.float64)
        check(
            final.shape == dofs.shape,
            f"'final_dofs' has shape {final.shape}; give one row per grasp like 'dofs' "
            f"{dofs.shape}, or none",
        )
        check(np.isfinite(final).all(), "'final_dofs' holds NaN or infinite values")
        if np.abs(final).sum() > 0:  # all zeros: the closed hand was not recorded
            dofs = final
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
        {"test_type": "axes_forces"},
        dofs,
    )
