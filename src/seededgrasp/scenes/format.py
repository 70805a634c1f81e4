"""The scene file: one ``.npz`` per scene (versioned), its writer, loader and validation.

Arrays are stored uncompressed-in-spirit but deflated, with fixed zip timestamps so the same
scene gives the same bytes; the metadata is a UTF-8 JSON document in the ``meta`` array.
The layout is documented in docs/scenes.md; bump ``SCHEMA_VERSION`` on any change.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from pathlib import Path

import numpy as np

from seededgrasp.errors import SeededGraspError
from seededgrasp.io import atomic_path

SCHEMA_VERSION = 1
FORMAT_NAME = "seededgrasp-scene"
SUFFIX = ".npz"
PREFIX = "scene_"

# name -> (dtype, shape with symbolic sizes: N points, K objects, H/W BEV, h/w side views)
ARRAYS: dict[str, tuple[str, tuple[str | int, ...]]] = {
    "points": ("float32", ("N", 3)),
    "normals": ("float32", ("N", 3)),
    "curvature": ("float32", ("N",)),
    "labels": ("int16", ("N",)),
    "point_view": ("int8", ("N",)),
    "bev_rgb": ("uint8", ("H", "W", 3)),
    "bev_depth": ("float32", ("H", "W")),
    "bev_labels": ("int16", ("H", "W")),
    "view_rgb": ("uint8", (4, "h", "w", 3)),
    "cam_K": ("float64", (5, 3, 3)),
    "cam_T": ("float64", (5, 4, 4)),
    "object_poses": ("float64", ("K", 4, 4)),
}
META_KEYS = (
    "schema_version",
    "format",
    "seed",
    "index",
    "object_set",
    "objects",
    "table",
    "cameras",
    "num_points",
)


def scene_name(index: int) -> str:
    return f"{PREFIX}{index:05d}{SUFFIX}"


def write_scene(path: str | os.PathLike[str], arrays: dict[str, np.ndarray], meta: dict) -> Path:
    """Write one scene atomically; same inputs give the same bytes (fixed zip timestamps)."""
    meta = {"schema_version": SCHEMA_VERSION, "format": FORMAT_NAME, **meta}
    payload = dict(arrays)
    payload["meta"] = np.frombuffer(json.dumps(meta, sort_keys=True).encode(), np.uint8)
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(payload):
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.ascontiguousarray(payload[name]), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, buf.getvalue())
    return Path(path)


def _fail(path: Path, what: str) -> SeededGraspError:
    return SeededGraspError(f"scene file {path}: {what}")


def read_scene(path: str | os.PathLike[str]) -> tuple[dict[str, np.ndarray], dict]:
    """Arrays and metadata of a scene file, validated (one-line error on anything wrong)."""
    path = Path(path)
    if not path.is_file():
        raise SeededGraspError(
            f"scene file {path} does not exist; list a folder with "
            "seededgrasp.scenes.list_dir or `seededgrasp scenes generate` first"
        )
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except Exception as exc:  # noqa: BLE001 - any unreadable file is the user's to fix
        raise _fail(
            path, f"is not a readable .npz ({type(exc).__name__}: {exc}); regenerate it"
        ) from None
    if "meta" not in arrays:
        raise _fail(path, "has no 'meta' entry; it is not a SeededGrasp scene")
    try:
        meta = json.loads(arrays.pop("meta").tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _fail(path, f"has unreadable metadata ({exc}); regenerate it") from None
    version = meta.get("schema_version")
    if version != SCHEMA_VERSION:
        raise _fail(
            path,
            f"has schema_version {version!r}, this SeededGrasp reads version "
            f"{SCHEMA_VERSION}; regenerate the scene or use a matching release",
        )
    missing = [k for k in META_KEYS if k not in meta]
    if missing:
        raise _fail(path, f"metadata lacks {', '.join(missing)}; regenerate it")
    validate_arrays(arrays, meta, path)
    return arrays, meta


def validate_arrays(arrays: dict[str, np.ndarray], meta: dict, path: Path) -> None:
    """Every array present, with its dtype, consistent shapes, finite values, sane labels."""
    missing = [k for k in ARRAYS if k not in arrays]
    if missing:
        raise _fail(path, f"lacks array(s) {', '.join(missing)}; regenerate it")
    sizes: dict[str, int] = {"N": int(meta["num_points"]), "K": len(meta["objects"])}
    for name, (dtype, shape) in ARRAYS.items():
        arr = arrays[name]
        if arr.dtype != np.dtype(dtype):
            raise _fail(path, f"array {name} has dtype {arr.dtype}, expected {dtype}")
        if arr.ndim != len(shape):
            raise _fail(path, f"array {name} has shape {arr.shape}, expected {len(shape)} dims")
        for dim, want in zip(arr.shape, shape, strict=True):
            if isinstance(want, str):
                want = sizes.setdefault(want, dim)
            if dim != want:
                raise _fail(
                    path, f"array {name} has shape {arr.shape}; sizes do not match the other arrays"
                )
        if arr.dtype.kind == "f" and not np.isfinite(arr).all():
            raise _fail(
                path,
                f"array {name} has {int((~np.isfinite(arr)).sum())} NaN/inf values; regenerate it",
            )
    norms = np.linalg.norm(arrays["normals"], axis=1)
    if np.abs(norms - 1).max() > 1e-3:
        raise _fail(path, "normals are not unit length; regenerate it")
    labels = arrays["labels"]
    if labels.min() < -1 or labels.max() >= sizes["K"]:
        raise _fail(
            path, f"labels span {labels.min()}..{labels.max()}, expected -1..{sizes['K'] - 1}"
        )


def list_dir(folder: str | os.PathLike[str]) -> list[Path]:
    """The scene files of ``folder`` (``scene_*.npz``), sorted by index."""
    folder = Path(folder)
    if not folder.is_dir():
        raise SeededGraspError(f"scene folder {folder} does not exist")
    return sorted(p for p in folder.glob(f"{PREFIX}*{SUFFIX}") if p.is_file())
