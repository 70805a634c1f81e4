"""The scene file: one ``.npz`` per scene (versioned), its writer, loader and validation.

Arrays are stored uncompressed-in-spirit but deflated, with fixed zip timestamps so the same
scene gives the same bytes; the metadata is a UTF-8 JSON document in the ``meta`` array.
The layout is documented in docs/scenes.md; bump ``SCHEMA_VERSION`` on any change.
"""

from __future__ import annotations

import io
import json
import os
import struct
import zipfile
import zlib
from pathlib import Path

import numpy as np

from seededgrasp.errors import SeededGraspError, missing_path
from seededgrasp.inputs import is_number
from seededgrasp.io import atomic_path
from seededgrasp.labels import TABLE
from seededgrasp.perception.cameras import BEV_NAME, VIEW_NAMES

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
        why = missing_path(path, "file")
        fix = (
            "give one scene_XXXXX.npz inside it"
            if path.is_dir()
            else "list a folder with seededgrasp.scenes.list_dir or run "
            "`seededgrasp scenes generate` first"
        )
        raise SeededGraspError(f"scene file {path} {why}; {fix}")
    if not zipfile.is_zipfile(path):
        if _head(path, 2) == b"PK":
            raise _fail(path, "is a truncated .npz (its zip directory is missing); regenerate it")
        raise _fail(
            path,
            f"is not a .npz archive ({_what_it_is(path)}); a scene comes from "
            "`seededgrasp scenes generate`, your own cloud goes to `seededgrasp predict "
            "--scene CLOUD.ply|.pcd|.npy`",
        )
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except _DAMAGED as exc:
        raise _fail(
            path, f"is a truncated or damaged .npz ({type(exc).__name__}: {exc}); regenerate it"
        ) from None
    odd = sorted(k for k, v in arrays.items() if not isinstance(v, np.ndarray))
    if odd:
        raise _fail(path, f"holds entries that are not arrays ({', '.join(odd)}); regenerate it")
    if "meta" not in arrays:
        raise _fail(path, "has no 'meta' entry; it is not a SeededGrasp scene")
    try:
        meta = json.loads(arrays.pop("meta").tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _fail(path, f"has unreadable metadata ({exc}); regenerate it") from None
    if not isinstance(meta, dict):
        raise _fail(
            path,
            f"has metadata that are a JSON {type(meta).__name__}, not an object; regenerate it",
        )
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
    validate_meta(meta, path)
    validate_arrays(arrays, meta, path)
    return arrays, meta


def scene_ok(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a complete, valid scene file (read back, not just named)."""
    try:
        read_scene(path)
    except SeededGraspError:
        return False
    return True


# what np.load raises on a damaged archive: bad zip records, bad deflate data, bad headers
_DAMAGED = (
    OSError,
    ValueError,
    EOFError,
    KeyError,
    NotImplementedError,
    RuntimeError,  # e.g. a flipped bit marks an entry as encrypted
    zipfile.BadZipFile,
    zlib.error,
    struct.error,
)


def _head(path: Path, n: int) -> bytes:
    with open(path, "rb") as fh:
        return fh.read(n)


def _what_it_is(path: Path) -> str:
    size = path.stat().st_size
    if size == 0:
        return "the file is empty"
    head = _head(path, 64)
    if head.startswith(b"\x93NUMPY"):
        return "it is a single .npy array"
    if head.startswith(b"ply"):
        return "it is a .ply file"
    return f"{size} bytes that are not a zip archive"


def _numbers(v: object, n: int) -> bool:
    return isinstance(v, list) and len(v) == n and all(is_number(x) for x in v)


OBJECT_KEYS = ("id", "name", "description", "rgb", "pos", "quat")
CAMERA_NAMES = (*VIEW_NAMES, BEV_NAME)


def validate_meta(meta: dict, path: Path) -> None:
    """The metadata's fields have the types :class:`~seededgrasp.scenes.Scene` reads."""
    for k in ("seed", "index", "num_points"):
        v = meta[k]
        if not isinstance(v, int) or isinstance(v, bool):
            raise _fail(path, f"metadata field {k!r} is {v!r}, not an integer; regenerate it")
    if meta["num_points"] < 1:
        raise _fail(path, f"holds no points (num_points={meta['num_points']}); regenerate it")
    if not isinstance(meta["object_set"], str):
        raise _fail(path, "metadata field 'object_set' is not a name; regenerate it")
    objects = meta["objects"]
    if not isinstance(objects, list) or not objects:
        raise _fail(path, "metadata lists no objects ('objects' is empty or not a list)")
    for i, o in enumerate(objects):
        if not isinstance(o, dict) or any(k not in o for k in OBJECT_KEYS):
            raise _fail(path, f"object {i} of the metadata lacks one of {', '.join(OBJECT_KEYS)}")
        if not (
            _numbers(o["rgb"], 3) and _numbers(o["pos"], 3) and _numbers(o["quat"], 4)
        ) or not all(isinstance(o[k], str) for k in ("id", "name", "description")):
            raise _fail(path, f"object {i} of the metadata has fields of the wrong type")
    table = meta["table"]
    if not isinstance(table, dict) or not _numbers(table.get("plane"), 4):
        raise _fail(path, "metadata 'table' has no plane [a, b, c, d]; regenerate it")
    cams = meta["cameras"]
    if not isinstance(cams, list) or not all(isinstance(c, dict) for c in cams):
        raise _fail(path, "metadata 'cameras' is not a list of cameras; regenerate it")
    names = tuple(c.get("name") for c in cams)
    if names != CAMERA_NAMES:
        raise _fail(
            path,
            f"has cameras {list(names)}, expected {list(CAMERA_NAMES)} (4 views + BEV); "
            "regenerate it",
        )
    for c in cams:
        w, h = c.get("width"), c.get("height")
        if not (isinstance(w, int) and isinstance(h, int) and w >= 1 and h >= 1):
            raise _fail(path, f"camera {c['name']} has no valid width/height; regenerate it")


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
    if labels.min() < TABLE or labels.max() >= sizes["K"]:
        raise _fail(
            path, f"labels span {labels.min()}..{labels.max()}, expected {TABLE}..{sizes['K'] - 1}"
        )


def list_dir(folder: str | os.PathLike[str]) -> list[Path]:
    """The scene files of ``folder`` (``scene_*.npz``), sorted by index."""
    folder = Path(folder)
    if not folder.is_dir():
        raise SeededGraspError(
            f"scene folder {folder} {missing_path(folder, 'folder')}; give the folder "
            "`seededgrasp scenes generate --out` wrote"
        )
    return sorted(p for p in folder.glob(f"{PREFIX}*{SUFFIX}") if p.is_file())
