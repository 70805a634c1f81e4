"""Atomic file writes and saving the resolved config next to every output."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from seededgrasp.errors import SeededGraspError


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` only on success.

    An interrupted write leaves no partial file under the final name.
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        if tmp_path.exists():  # mkstemp makes 0600 files; give the usual umask mode
            os.chmod(tmp_path, 0o666 & ~_umask())
        os.replace(tmp_path, final)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def png_path(path: str | os.PathLike[str]) -> Path:
    """``path`` if it names a .png file, else a one-line error (PNG bytes in a .txt help no one)."""
    out = Path(path)
    if out.suffix.lower() != ".png":
        raise SeededGraspError(f"{out}: this writes a PNG image; give a path ending in .png")
    return out


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    return write_bytes(path, text.encode())


def jsonable(obj: Any) -> Any:
    """``obj`` as plain JSON types, as :func:`write_json` writes it (dataclasses as dicts,
    paths as strings, arrays as lists)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if hasattr(obj, "tolist"):  # numpy arrays and scalars
        return obj.tolist()
    return obj


def as_saved(cfg: Any) -> dict[str, Any]:
    """``cfg``'s fields as :func:`save_config` writes them (plain JSON values): what a
    saved config is compared with."""
    return json.loads(json.dumps(jsonable(cfg), default=str))


def changed_fields(
    old: dict[str, Any],
    new: dict[str, Any],
    ignore: tuple[str, ...] = (),
    only: tuple[str, ...] | None = None,
) -> list[str]:
    """The fields (sorted) whose values differ between two saved configs, but ``ignore``
    (with ``only``: among those fields alone); a field one of them lacks counts as None."""
    keys = set(old) | set(new) if only is None else set(only)
    return sorted(k for k in keys - set(ignore) if old.get(k) != new.get(k))


def settings_digest(cfg: Any, ignore: tuple[str, ...] = ()) -> str:
    """A 16-hex digest of ``cfg``'s fields but ``ignore``, as :func:`write_json` writes
    them: stored in each output (an eval record, a scene file), so one copied in from
    another run, or written by a run racing this one with other settings, is told apart."""
    import hashlib

    d = {k: v for k, v in as_saved(cfg).items() if k not in ignore}
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


def write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    return write_text(path, json.dumps(jsonable(obj), indent=2, sort_keys=False) + "\n")


VERSIONED = ("seededgrasp", "mujoco", "torch", "numpy")
"""Packages whose release changes what a run computes (MuJoCo's physics, above all:
docs/dataset.md, "Which MuJoCo")."""


def versions() -> dict[str, str]:
    """The releases of :data:`VERSIONED` that this process has imported (none is imported
    here, so recording them costs nothing)."""
    import sys

    return {n: str(sys.modules[n].__version__) for n in VERSIONED if n in sys.modules}


def sha256_file(path: str | os.PathLike[str], chunk: int = 1 << 20) -> str:
    """SHA-256 hex digest of a file, read in chunks: the one pin of every file the project
    compares (asset, checkpoint, verifier, object catalog)."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(chunk):
            h.update(block)
    return h.hexdigest()


def save_config(cfg: Any, out_dir: str | os.PathLike[str], name: str = "config.json") -> Path:
    """Write the resolved config (a dataclass) as JSON into ``out_dir``, with the releases
    (:func:`versions`) that made the output."""
    payload = {
        "type": type(cfg).__qualname__,
        "module": type(cfg).__module__,
        "config": cfg,
        "versions": versions(),
    }
    return write_json(Path(out_dir) / name, payload)


def read_npy(path: str | os.PathLike[str]) -> Any:
    """A numeric ``.npy`` array (never unpickled), or one line naming what the file is:
    not an .npy at all, Python objects (pickled), or truncated."""
    import numpy as np

    from seededgrasp.errors import SeededGraspError

    path = Path(path)
    with open(path, "rb") as f:
        head = f.read(6)
    if head != b"\x93NUMPY":
        kind = "empty" if not head else "not an .npy array (no NumPy header)"
        raise SeededGraspError(f"{path} is {kind}; save an (N, 3) array with numpy.save")
    try:
        return np.load(path, allow_pickle=False)
    except ValueError as exc:
        if "pickle" in str(exc).lower() or "object" in str(exc).lower():
            raise SeededGraspError(
                f"{path} holds Python objects (pickled data), which are never loaded; "
                "save a numeric array"
            ) from None
        raise SeededGraspError(f"{path} is a damaged .npy array ({exc})") from None
    except (OSError, EOFError) as exc:
        raise SeededGraspError(f"{path} is a damaged or truncated .npy array ({exc})") from None
