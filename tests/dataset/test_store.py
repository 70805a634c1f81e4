"""Shards: round trip, atomic commit (also when the writer is killed), corruption detected."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from seededgrasp.dataset import schema
from seededgrasp.dataset.store import (
    ShardError,
    clean_tmp,
    find_shards,
    read_shard,
    shard_info,
    verify_shard,
    write_shard,
)
from seededgrasp.errors import SeededGraspError


def midair_arrays(n: int = 50, j: int = 16, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    axis = rng.random((n, 6)) < 0.8
    return {
        "pose": rng.normal(size=(n, 7)),
        "joints": rng.normal(size=(n, j)),
        "axis_pass": axis,
        "passed": axis.all(1),
    }


REL = schema.midair_path("allegro", "obj")


def test_round_trip_keeps_every_value_and_dtype(tmp_path):
    a = midair_arrays()
    a["index"] = np.arange(50, dtype=np.int32)  # extra arrays are kept too
    info = write_shard(
        tmp_path, REL, "midair", "allegro/obj", a, {"params": {"x": 1}}, chunk_rows=16
    )
    assert info.rows == 50 and info.path == tmp_path / REL
    back = read_shard(info.path)
    assert sorted(back) == sorted(a)
    for k in a:
        assert back[k].dtype == np.asarray(a[k]).dtype
        np.testing.assert_array_equal(back[k], a[k])
    meta = shard_info(info.path)
    assert (meta.kind, meta.key, meta.rows, meta.meta) == (
        "midair",
        "allegro/obj",
        50,
        {"params": {"x": 1}},
    )
    # a Zarr v3 sharded array: one shard file holding 4 chunks of 16 rows
    doc = json.loads((info.path / "pose" / "zarr.json").read_text())
    assert doc["zarr_format"] == 3 and doc["codecs"][0]["name"] == "sharding_indexed"
    assert doc["codecs"][0]["configuration"]["chunk_shape"] == [16, 7]
    assert json.loads((info.path / "zarr.json").read_text())["attributes"]["format_version"] == 1


def test_empty_shard_round_trips(tmp_path):
    a = {k: v[:0] for k, v in midair_arrays().items()}
    info = write_shard(tmp_path, REL, "midair", "k", a)
    back = read_shard(info.path)
    assert info.rows == 0 and back["joints"].shape == (0, 16) and back["passed"].shape == (0,)


def test_rewrite_replaces_the_old_shard(tmp_path):
    write_shard(tmp_path, REL, "midair", "k", midair_arrays(seed=0))
    b = midair_arrays(n=7, seed=1)
    write_shard(tmp_path, REL, "midair", "k", b)
    np.testing.assert_array_equal(read_shard(tmp_path / REL)["pose"], b["pose"])
    assert [p.name for p in (tmp_path / REL).parent.iterdir()] == ["obj.zarr"]


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda a: a.pop("passed"), "lacks arrays"),
        (lambda a: a.update(pose=a["pose"][:, :6]), "expected (N, 7)"),
        (lambda a: a.update(joints=a["joints"][:10]), "rows"),
        (lambda a: a.update(pose=a["pose"][0]), "expected (N, 7)"),
    ],
)
def test_schema_violations_are_refused(tmp_path, change, message):
    a = midair_arrays()
    change(a)
    with pytest.raises(SeededGraspError, match=message.replace("(", r"\(").replace(")", r"\)")):
        write_shard(tmp_path, REL, "midair", "k", a)
    assert not (tmp_path / REL).exists()


def test_failed_write_leaves_no_shard(tmp_path):
    a = midair_arrays()
    bad = dict(a)
    bad["zz_last"] = np.array([object()] * 50)  # zarr cannot store it: fails mid-write
    with pytest.raises(Exception):  # noqa: B017 - any error from the writer
        write_shard(tmp_path, REL, "midair", "k", bad)
    assert not (tmp_path / REL).exists()
    assert list((tmp_path / REL).parent.iterdir()) == []


def test_killed_writer_leaves_no_half_shard_and_tmp_is_cleaned(tmp_path):
    # a separate process whose writer dies (os._exit) after its second array
    script = textwrap.dedent(f"""
        import os, numpy as np, zarr.core.group as zg
        import seededgrasp.dataset.store as st
        real = zg.Group.create_array
        calls = []
        def dying(self, *a, **k):
            calls.append(1)
            if len(calls) == 3:
                os._exit(9)
            return real(self, *a, **k)
        zg.Group.create_array = dying
        rng = np.random.default_rng(0)
        axis = rng.random((20, 6)) < 0.5
        st.write_shard({str(tmp_path)!r}, {REL!r}, "midair", "k",
                       dict(pose=rng.random((20, 7)), joints=rng.random((20, 2)),
                            axis_pass=axis, passed=axis.all(1)))
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert proc.returncode == 9, proc.stderr
    folder = (tmp_path / REL).parent
    leftovers = list(folder.iterdir())
    assert not (tmp_path / REL).exists()
    assert len(leftovers) == 1 and leftovers[0].name.startswith(schema.TMP_PREFIX)
    assert find_shards(tmp_path) == []  # the reader never sees it
    assert clean_tmp(tmp_path) == leftovers
    assert list(folder.iterdir()) == []


def _chunk_file(shard: Path, name: str) -> Path:
    files = [p for p in (shard / name).rglob("*") if p.is_file() and p.name != "zarr.json"]
    assert len(files) == 1
    return files[0]


def _flip(f: Path) -> None:
    b = bytearray(f.read_bytes())
    b[len(b) // 3] ^= 0xFF
    f.write_bytes(bytes(b))


def _truncate(f: Path) -> None:
    f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])


def _delete(f: Path) -> None:
    f.unlink()


def _zero_fill(f: Path) -> None:
    f.write_bytes(b"\0" * f.stat().st_size)


@pytest.mark.parametrize("damage", [_flip, _truncate, _delete, _zero_fill])
@pytest.mark.parametrize("name", ["pose", "passed"])
def test_damaged_array_is_detected_with_its_path(tmp_path, damage, name):
    info = write_shard(tmp_path, REL, "midair", "k", midair_arrays())
    damage(_chunk_file(info.path, name))
    with pytest.raises(ShardError) as err:
        verify_shard(info.path)
    assert err.value.path == info.path and str(info.path) in str(err.value)
    assert name in err.value.reason


def test_metadata_problems_are_detected(tmp_path):
    info = write_shard(tmp_path, REL, "midair", "k", midair_arrays())
    meta = info.path / "zarr.json"
    doc = json.loads(meta.read_text())

    doc["attributes"]["format_version"] = 99
    meta.write_text(json.dumps(doc))
    with pytest.raises(ShardError, match="format_version 99"):
        shard_info(info.path)

    doc["attributes"]["format_version"] = 1
    del doc["attributes"]["complete"]
    meta.write_text(json.dumps(doc))
    with pytest.raises(ShardError, match="completion marker"):
        shard_info(info.path)

    meta.write_text(json.dumps(doc)[:40])
    with pytest.raises(ShardError, match="unreadable"):
        shard_info(info.path)

    meta.unlink()
    with pytest.raises(ShardError, match="no zarr.json"):
        read_shard(info.path)


def test_missing_array_folder_is_detected(tmp_path):
    import shutil

    info = write_shard(tmp_path, REL, "midair", "k", midair_arrays())
    shutil.rmtree(info.path / "joints")
    with pytest.raises(ShardError, match="'joints' is missing"):
        shard_info(info.path)


def test_find_shards_skips_temporary_folders(tmp_path):
    write_shard(tmp_path, REL, "midair", "k", midair_arrays())
    (tmp_path / "midair" / "allegro" / f"{schema.TMP_PREFIX}x.zarr-1").mkdir()
    os.makedirs(tmp_path / "inscene" / "allegro" / "train")
    assert find_shards(tmp_path) == [tmp_path / REL]
