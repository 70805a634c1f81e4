"""MGG grasp files in and out of a dataset: one file per (gripper, object) <-> one mid-air
shard (the MGG format itself is :mod:`seededgrasp.grasps.mgg`)."""

from __future__ import annotations

import os
from pathlib import Path

from seededgrasp.dataset.schema import midair_path
from seededgrasp.dataset.store import find_shards, read_shard, shard_info, write_shard
from seededgrasp.grasps.mgg import from_midair, mgg_name, read_mgg, to_midair, write_mgg


def import_mgg(
    files: list[str | os.PathLike[str]], out: str | os.PathLike[str], gripper=None
) -> list[Path]:
    """Store MGG files as mid-air shards of the dataset folder ``out``; return the shards."""
    written = []
    for f in files:
        grasps = read_mgg(f)
        arrays = to_midair(grasps, gripper)
        rel = midair_path(grasps.gripper, grasps.object_id)
        meta = {
            "params": {"gripper": grasps.gripper, "object_id": grasps.object_id},
            "source": f"mgg:{Path(f).name}",
            "mgg_fields": sorted(grasps.extra),
        }
        info = write_shard(out, rel, "midair", f"{grasps.gripper}/{grasps.object_id}", arrays, meta)
        written.append(info.path)
    return written


def export_mgg(dir: str | os.PathLike[str], out: str | os.PathLike[str]) -> int:
    """Write the mid-air shards of the dataset folder ``dir`` as MGG JSON files
    (``<gripper>-<object>.json``) into ``out``; return how many."""
    n = 0
    for path in find_shards(dir, "midair"):
        info = shard_info(path)
        gripper, object_id = info.key.split("/", 1)
        write_mgg(
            Path(out) / f"{mgg_name(gripper)}-{object_id}.json",
            from_midair(read_shard(path), gripper, object_id),
        )
        n += 1
    return n
