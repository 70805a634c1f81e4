"""Atomic writes leave either the old file or the new one, never a partial one."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from seededgrasp import io


def test_atomic_write_replaces_and_leaves_no_temp(tmp_path):
    target = tmp_path / "sub" / "a.txt"
    io.write_text(target, "one")
    io.write_text(target, "two")
    assert target.read_text() == "two"
    assert [p.name for p in target.parent.iterdir()] == ["a.txt"]


def test_interrupted_write_keeps_old_content(tmp_path):
    target = tmp_path / "a.bin"
    io.write_bytes(target, b"old")
    with pytest.raises(RuntimeError):
        with io.atomic_path(target) as tmp:
            tmp.write_bytes(b"half-writ")
            raise RuntimeError("crash mid-write")
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.bin"]


@dataclass
class _Cfg:
    name: str = "x"
    out: Path = Path("/tmp/o")
    sizes: tuple[int, ...] = (1, 2)
    nested: dict = field(default_factory=lambda: {"k": 0.5})


def test_save_config_round_trips_values(tmp_path):
    path = io.save_config(_Cfg(name="run"), tmp_path)
    data = json.loads(path.read_text())
    assert data["type"] == "_Cfg"
    assert data["config"] == {"name": "run", "out": "/tmp/o", "sizes": [1, 2], "nested": {"k": 0.5}}


def test_atomic_write_uses_umask_mode(tmp_path):
    import os

    path = io.write_text(tmp_path / "m.txt", "x")
    mask = os.umask(0)
    os.umask(mask)
    assert (path.stat().st_mode & 0o777) == (0o666 & ~mask)
