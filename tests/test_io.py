"""Atomic writes leave either the old file or the new one, never a partial one."""

from __future__ import annotations

import json

import pytest

from seededgrasp import io
from seededgrasp.errors import SeededGraspError
from shared_helpers import SmallConfig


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


def test_save_config_round_trips_values(tmp_path):
    import mujoco  # imported before the save: its release is recorded

    import seededgrasp

    path = io.save_config(SmallConfig(name="run"), tmp_path)
    data = json.loads(path.read_text())
    assert data["type"] == "SmallConfig"
    assert data["config"] == {"name": "run", "out": "/tmp/o", "sizes": [1, 2], "nested": {"k": 0.5}}
    # the releases that made the output, of the packages this process has imported
    assert data["versions"]["mujoco"] == mujoco.__version__
    assert data["versions"]["seededgrasp"] == seededgrasp.__version__


def test_atomic_write_uses_umask_mode(tmp_path):
    import os

    path = io.write_text(tmp_path / "m.txt", "x")
    mask = os.umask(0)
    os.umask(mask)
    assert (path.stat().st_mode & 0o777) == (0o666 & ~mask)


def _npy_cases(tmp_path):
    import numpy as np

    good = tmp_path / "good.npy"
    np.save(good, np.arange(6.0).reshape(2, 3))
    raw = good.read_bytes()
    cases = {
        "empty": (b"", "is empty"),
        "text": (b"0.1 0.2 0.3\n0.4 0.5 0.6\n", "no NumPy header"),
        "ply": (b"ply\nformat ascii 1.0\n", "no NumPy header"),
        "truncated": (raw[: len(raw) - 8], "damaged"),
        "header only": (raw[:20], "damaged"),
    }
    obj = tmp_path / "obj.npy"
    np.save(obj, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    cases["pickled"] = (obj.read_bytes(), "pickled data")
    return good, cases


def test_read_npy_names_what_the_file_is(tmp_path):
    import numpy as np

    good, cases = _npy_cases(tmp_path)
    np.testing.assert_array_equal(io.read_npy(good), np.arange(6.0).reshape(2, 3))
    for name, (data, match) in cases.items():
        p = tmp_path / f"{name.replace(' ', '_')}.npy"
        p.write_bytes(data)
        with pytest.raises(SeededGraspError, match=match) as e:
            io.read_npy(p)
        assert str(p) in str(e.value) and "\n" not in str(e.value), name
