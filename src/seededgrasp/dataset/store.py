"""Shards: one Zarr v3 group per finished unit of work, committed atomically, self-checking.

A shard is written into a temporary folder beside its final place and renamed into place
only when every array and the metadata are on disk, so an interrupted writer leaves no
half-written shard under the final name. The metadata (the group's attributes, written
last) hold ``format_version``, the row count and a SHA-256 of every array; chunks carry a
CRC32C. A shard that was truncated, altered or lost a file fails :func:`read_shard` with a
:class:`ShardError` naming its path instead of being read as zeros.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import shutil
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from seededgrasp.dataset.schema import (
    FORMAT_VERSION,
    SHARD_SUFFIX,
    TMP_PREFIX,
    coerce_arrays,
    validate_arrays,
)
from seededgrasp.errors import SeededGraspError

DEFAULT_CHUNK_ROWS = 4096


class ShardError(SeededGraspError):
    """A shard on disk is corrupt, truncated, unfinished or of another format version."""

    def __init__(self, path: str | os.PathLike[str], reason: str) -> None:
        self.path = Path(path)
        self.reason = reason
        super().__init__(
            f"corrupt shard {self.path}: {reason}; delete it and rerun the build to remake it"
        )


@dataclass(frozen=True)
class ShardInfo:
    """A shard's metadata without its arrays."""

    path: Path
    kind: str
    key: str
    rows: int
    meta: dict[str, Any]


def array_digest(a: np.ndarray) -> str:
    """SHA-256 of an array's dtype, shape and little-endian C-order bytes."""
    a = np.ascontiguousarray(a)
    if a.dtype.byteorder == ">":
        a = a.astype(a.dtype.newbyteorder("<"))
    h = hashlib.sha256(f"{a.dtype.str}|{a.shape}|".encode())
    h.update(a.tobytes())
    return h.hexdigest()


def _codecs():
    from zarr.codecs import BloscCodec, Crc32cCodec

    return [BloscCodec(cname="zstd", clevel=3, shuffle="shuffle"), Crc32cCodec()]


def _write_group(
    folder: Path, arrays: dict[str, np.ndarray], attrs: dict[str, Any], chunk_rows: int
) -> None:
    import zarr

    group = zarr.open_group(store=str(folder), mode="w")
    for name, a in arrays.items():
        rows = a.shape[0]
        chunk = max(1, min(chunk_rows, rows))
        n_chunks = max(1, -(-rows // chunk))
        tail = tuple(max(1, d) for d in a.shape[1:])
        arr = group.create_array(
            name,
            shape=a.shape,
            dtype=a.dtype,
            chunks=(chunk, *tail),
            shards=(chunk * n_chunks, *tail),
            compressors=_codecs(),
            fill_value=0,
        )
        if a.size:
            arr[...] = a
    # the metadata go last: a group without them is never complete
    group.attrs.update(attrs)


def write_shard(
    root: str | os.PathLike[str],
    rel: str,
    kind: str,
    key: str,
    arrays: dict[str, np.ndarray],
    meta: dict[str, Any] | None = None,
    chunk_rows: int = DEFAULT_CHUNK_ROWS,
) -> ShardInfo:
    """Validate and write ``arrays`` as the shard ``root/rel``, atomically (replacing any)."""
    final = Path(root) / rel
    check_name = final.name
    if not check_name.endswith(SHARD_SUFFIX):
        raise ValueError(f"shard paths end with {SHARD_SUFFIX}: {rel}")
    rows = validate_arrays(kind, arrays, str(final))
    arrays = coerce_arrays(kind, arrays)
    attrs = {
        "format_version": FORMAT_VERSION,
        "kind": kind,
        "key": key,
        "rows": rows,
        "arrays": {
            n: {"dtype": a.dtype.str, "shape": list(a.shape), "sha256": array_digest(a)}
            for n, a in arrays.items()
        },
        "meta": json.loads(json.dumps(meta or {})),
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "complete": True,
    }
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.parent / f"{TMP_PREFIX}{check_name}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    try:
        _write_group(tmp, arrays, attrs, chunk_rows)
        if final.exists():
            old = final.parent / f"{TMP_PREFIX}old-{check_name}-{uuid.uuid4().hex[:8]}"
            os.rename(final, old)
            os.rename(tmp, final)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.rename(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return ShardInfo(final, kind, key, rows, attrs["meta"])


def _read_attrs(path: Path) -> dict[str, Any]:
    meta_file = path / "zarr.json"
    if not meta_file.is_file():
        raise ShardError(path, "no zarr.json (not a finished shard)")
    try:
        doc = json.loads(meta_file.read_text())
    except (OSError, ValueError) as exc:
        raise ShardError(path, f"unreadable zarr.json ({exc})") from None
    attrs = doc.get("attributes") or {}
    if not attrs.get("complete"):
        raise ShardError(path, "no completion marker in its metadata")
    version = attrs.get("format_version")
    if version != FORMAT_VERSION:
        raise ShardError(path, f"format_version {version!r}, this reader knows {FORMAT_VERSION}")
    for k in ("kind", "key", "rows", "arrays"):
        if k not in attrs:
            raise ShardError(path, f"metadata lack {k!r}")
    return attrs


def shard_info(path: str | os.PathLike[str]) -> ShardInfo:
    """The shard's metadata (cheap: no array is read). Raises :class:`ShardError`."""
    p = Path(path)
    a = _read_attrs(p)
    for name, spec in a["arrays"].items():
        if not (p / name / "zarr.json").is_file():
            raise ShardError(p, f"array {name!r} is missing")
        if spec["shape"][:1] != [a["rows"]]:
            raise ShardError(p, f"array {name!r} has shape {spec['shape']}, rows={a['rows']}")
    return ShardInfo(p, a["kind"], a["key"], int(a["rows"]), a.get("meta", {}))


def read_shard(
    path: str | os.PathLike[str], names: list[str] | None = None, verify: bool = True
) -> dict[str, np.ndarray]:
    """The arrays of a shard (all, or ``names``), checked against the stored SHA-256."""
    import zarr

    p = Path(path)
    attrs = _read_attrs(p)
    specs = attrs["arrays"]
    wanted = list(specs) if names is None else names
    try:
        group = zarr.open_group(store=str(p), mode="r")
    except Exception as exc:  # noqa: BLE001 - any zarr failure means a broken shard
        raise ShardError(p, f"cannot open ({type(exc).__name__}: {exc})") from None
    out: dict[str, np.ndarray] = {}
    for name in wanted:
        if name not in specs:
            raise SeededGraspError(f"shard {p} has no array {name!r}; arrays: {', '.join(specs)}")
        spec = specs[name]
        try:
            arr = group[name]
            if list(arr.shape) != spec["shape"]:
                raise ShardError(
                    p, f"array {name!r} has shape {list(arr.shape)}, metadata say {spec['shape']}"
                )
            data = np.asarray(arr[...])
        except ShardError:
            raise
        except Exception as exc:  # noqa: BLE001
            raise ShardError(
                p, f"array {name!r} unreadable ({type(exc).__name__}: {str(exc)[:120]})"
            ) from None
        if data.dtype.str != spec["dtype"]:
            data = data.astype(spec["dtype"])
        if verify and array_digest(data) != spec["sha256"]:
            raise ShardError(
                p, f"array {name!r} does not match its checksum (truncated or altered)"
            )
        out[name] = data
    return out


def verify_shard(path: str | os.PathLike[str]) -> ShardInfo:
    """Read every array of a shard and check it; raise :class:`ShardError` if anything is off."""
    info = shard_info(path)
    read_shard(path, verify=True)
    return info


def find_shards(root: str | os.PathLike[str], sub: str = "") -> list[Path]:
    """Every finished-looking shard folder under ``root/sub`` (temporary folders skipped)."""
    base = Path(root) / sub
    if not base.is_dir():
        return []
    found = []
    for dirpath, dirnames, _ in os.walk(base):
        keep = []
        for d in sorted(dirnames):
            if d.startswith(TMP_PREFIX):
                continue
            if d.endswith(SHARD_SUFFIX):
                found.append(Path(dirpath) / d)
            else:
                keep.append(d)
        dirnames[:] = keep
    return sorted(found)


def clean_tmp(root: str | os.PathLike[str]) -> list[Path]:
    """Remove temporary folders/files left by interrupted writers; return what was removed."""
    removed = []
    base = Path(root)
    if not base.is_dir():
        return removed
    for dirpath, dirnames, filenames in os.walk(base):
        for d in list(dirnames):
            if d.startswith(TMP_PREFIX):
                shutil.rmtree(Path(dirpath) / d, ignore_errors=True)
                removed.append(Path(dirpath) / d)
                dirnames.remove(d)
        for f in filenames:
            if f.startswith(TMP_PREFIX) or (f.startswith(".") and f.endswith(".tmp")):
                (Path(dirpath) / f).unlink(missing_ok=True)
                removed.append(Path(dirpath) / f)
    return removed
