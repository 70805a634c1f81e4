"""The dataset's versioned on-disk schema: folder layout and the arrays of each shard kind
(the arrays themselves are defined where they are made, :mod:`seededgrasp.grasps.arrays`).

See docs/dataset.md. Every shard records ``format_version``; readers refuse other versions.
"""

from __future__ import annotations

import numpy as np

from seededgrasp.errors import SeededGraspError
from seededgrasp.grasps.arrays import INSCENE_FIELDS, MIDAIR_FIELDS, Field

FORMAT_VERSION = 1
DATASET_FILE = "dataset.json"
PLAN_FILE = "plan.json"
SPLITS = ("train", "eval")
SHARD_SUFFIX = ".zarr"
TMP_PREFIX = ".tmp-"
ERRORS_DIR = "_errors"


SHARD_FIELDS: dict[str, dict[str, Field]] = {"midair": MIDAIR_FIELDS, "inscene": INSCENE_FIELDS}


def midair_path(gripper: str, object_id: str) -> str:
    """Relative path of the mid-air shard of ``(gripper, object)``."""
    return f"midair/{gripper}/{object_id}{SHARD_SUFFIX}"


def inscene_path(gripper: str, split: str, scene: str) -> str:
    """Relative path of the in-scene shard of ``(scene, gripper)``."""
    return f"inscene/{gripper}/{split}/{scene}{SHARD_SUFFIX}"


def scene_path(split: str, scene: str) -> str:
    """Relative path of a scene file (the scenes package's own format)."""
    return f"scenes/{split}/{scene}.npz"


def scene_name(index: int) -> str:
    return f"scene_{index:05d}"


def validate_arrays(kind: str, arrays: dict[str, np.ndarray], where: str) -> int:
    """Check ``arrays`` against the schema of ``kind``; return the row count.

    Extra arrays are allowed (stored as given) as long as they share the row count.
    """
    if kind not in SHARD_FIELDS:
        raise SeededGraspError(
            f"unknown shard kind {kind!r}; valid kinds: {', '.join(SHARD_FIELDS)}"
        )
    fields = SHARD_FIELDS[kind]
    missing = [n for n in fields if n not in arrays]
    if missing:
        raise SeededGraspError(f"{where}: {kind} shard lacks arrays {missing}")
    rows: int | None = None
    dims: dict[str, int] = {}
    for name, value in arrays.items():
        a = np.asarray(value)
        if a.ndim == 0:
            raise SeededGraspError(f"{where}: array {name!r} must have a row axis")
        if rows is None:
            rows = a.shape[0]
        if a.shape[0] != rows:
            raise SeededGraspError(
                f"{where}: array {name!r} has {a.shape[0]} rows, others have {rows}"
            )
        f = fields.get(name)
        if f is None:
            continue
        if np.dtype(f.dtype) != a.dtype and not np.can_cast(a.dtype, f.dtype, "same_kind"):
            raise SeededGraspError(f"{where}: array {name!r} is {a.dtype}, expected {f.dtype}")
        if len(a.shape) - 1 != len(f.tail):
            raise SeededGraspError(
                f"{where}: array {name!r} has shape {a.shape}, expected (N, {', '.join(map(str, f.tail))})"
            )
        for want, got in zip(f.tail, a.shape[1:], strict=True):
            if isinstance(want, str):
                if dims.setdefault(want, got) != got:
                    raise SeededGraspError(
                        f"{where}: array {name!r} has {want}={got}, "
                        f"another array has {want}={dims[want]}"
                    )
            elif want != got:
                raise SeededGraspError(
                    f"{where}: array {name!r} has shape {a.shape}, expected "
                    f"(N, {', '.join(map(str, f.tail))})"
                )
    return int(rows or 0)


def coerce_arrays(kind: str, arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The arrays cast to the schema dtypes, C-contiguous (what the store writes)."""
    fields = SHARD_FIELDS[kind]
    out = {}
    for name, value in arrays.items():
        a = np.asarray(value)
        if name in fields:
            a = a.astype(fields[name].dtype, copy=False)
        out[name] = np.ascontiguousarray(a)
    return out
