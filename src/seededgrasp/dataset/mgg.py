"""MGG grasp files in and out of a dataset: one file per (gripper, object) <-> one mid-air
shard (the MGG format itself is :mod:`seededgrasp.grasps.mgg`)."""

from __future__ import annotations

import os
from pathlib import Path

from seededgrasp.dataset.schema import midair_path
from seededgrasp.dataset.store import find_shards, read_shard, shard_info, write_shard
from seededgrasp.errors import SeededGraspError, check, missing_path
from seededgrasp.grasps.mgg import (
    from_midair,
    mgg_name,
    plain_name,
    read_mgg,
    to_midair,
    write_mgg,
)


def import_mgg(
    files: list[str | os.PathLike[str]], out: str | os.PathLike[str], gripper=None
) -> list[Path]:
    """Store MGG files as mid-air shards of the dataset folder ``out``; return the shards.

    Each file is read and checked before its shard is written; a file that fails stops the
    import with a one-line error naming it (the shards written before it stay, complete).
    """
    check(
        len(files) > 0,
        "no MGG files given; name one or more: seededgrasp grasps import-mgg FILE.json... --out DIR",
    )
    written = []
    seen: dict[str, Path] = {}
    for f in files:
        grasps = read_mgg(f)
        plain_name(grasps.gripper, "gripper", f"MGG file {f}")  # it names a folder here
        key = f"{grasps.gripper}/{grasps.object_id}"
        if key in seen:
            raise SeededGraspError(
                f"MGG files {seen[key]} and {f} both hold {key}; import only one of them "
                "(the second would replace the first's shard)"
            )
        seen[key] = Path(f)
        try:
            arrays = to_midair(grasps, gripper)
        except SeededGraspError as exc:  # e.g. an unknown gripper, a wrong joint count
            raise SeededGraspError(f"MGG file {f}: {exc}") from None
        rel = midair_path(grasps.gripper, grasps.object_id)
        meta = {
            "params": {"gripper": grasps.gripper, "object_id": grasps.object_id},
            "source": f"mgg:{Path(f).name}",
            "mgg_fields": sorted(grasps.extra),
        }
        info = write_shard(out, rel, "midair", key, arrays, meta)
        written.append(info.path)
    return written


def export_mgg(dir: str | os.PathLike[str], out: str | os.PathLike[str]) -> int:
    """Write the mid-air shards of the dataset folder ``dir`` as MGG JSON files
    (``<gripper>-<object>.json``) into ``out``; return how many (at least one)."""
    check(Path(dir).is_dir(), f"dataset folder {dir} {missing_path(dir, 'folder')}")
    shards = find_shards(dir, "midair")
    check(
        bool(shards),
        f"{dir} holds no mid-air grasp shards (midair/<gripper>/<object>.zarr); give a dataset "
        "folder made by `seededgrasp dataset build` or `seededgrasp grasps import-mgg`",
    )
    for path in shards:
        info = shard_info(path)
        where = f"shard {path}"
        check(
            info.kind == "midair" and "/" in info.key,
            f"{where} has kind {info.kind!r} and key {info.key!r}; expected a midair shard "
            "keyed <gripper>/<object>",
        )
        gripper, object_id = info.key.split("/", 1)
        plain_name(gripper, "gripper", where)
        plain_name(object_id, "object_id", where)
        arrays = read_shard(path)
        try:
            grasps = from_midair(arrays, gripper, object_id)
        except SeededGraspError as exc:  # e.g. a gripper this install does not know
            raise SeededGraspError(f"{where}: {exc}") from None
        write_mgg(Path(out) / f"{mgg_name(gripper)}-{object_id}.json", grasps)
    return len(shards)
