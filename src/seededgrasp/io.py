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


def _jsonable(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if hasattr(obj, "tolist"):  # numpy arrays and scalars
        return obj.tolist()
    return obj


def write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    return write_text(path, json.dumps(_jsonable(obj), indent=2, sort_keys=False) + "\n")


VERSIONED = ("seededgrasp", "mujoco", "torch", "numpy")
"""Packages whose release changes what a run computes (MuJoCo's physics, above all:
docs/dataset.md, "Which MuJoCo")."""


def versions() -> dict[str, str]:
    """The releases of :data:`VERSIONED` that this process has imported (none is imported
    here, so recording them costs nothing)."""
    import sys

    return {n: str(sys.modules[n].__version__) for n in VERSIONED if n in sys.modules}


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


def check_resume(
    cfg: Any,
    out_dir: str | os.PathLike[str],
    what: str,
    ignore: tuple[str, ...] = (),
    only: tuple[str, ...] | None = None,
    upgrade: Any = None,
) -> None:
    """Refuse to add to ``out_dir`` when the config saved there (:func:`save_config`) is not
    ``cfg``: any field but ``ignore`` differs (with ``only``: any of those fields), or the
    output was simulated under another MuJoCo release. ``upgrade(old)`` fills in fields of
    folders written before they existed. Nothing saved yet: nothing to compare."""
    path = Path(out_dir) / "config.json"
    if not path.is_file():
        return
    try:
        saved = json.loads(path.read_text())
        old = dict(saved.get("config", {}))
    except (ValueError, AttributeError):
        raise SeededGraspError(
            f"{path} is not a config this project wrote (unreadable JSON); use a new --out "
            "folder, or delete the folder to start over"
        ) from None
    recorded = saved.get("versions", {}).get("mujoco")
    if recorded is not None:  # lazily: only outputs of a simulation record a MuJoCo release
        from seededgrasp.sim import check_same_physics

        check_same_physics(recorded, str(out_dir), "use a new --out")
    new = json.loads(json.dumps(_jsonable(cfg), default=str))  # as save_config wrote it
    if upgrade is not None:
        upgrade(old)
    keys = set(old) | set(new) if only is None else set(only)
    changed = sorted(k for k in keys - set(ignore) if old.get(k) != new.get(k))
    if changed:
        raise SeededGraspError(
            f"{out_dir} holds {what} with other settings ({', '.join(changed)} differ; see its "
            "config.json); use a new --out folder or the same settings to resume"
        )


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
