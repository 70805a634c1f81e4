"""The method's Table 1 for a dataset folder, plus what is corrupt, failed or unfinished.

Per gripper: grasps synthesized (rows of its mid-air shards), filtered (of those, passed
the physics filter), in-scene train and in-scene eval (rows of its in-scene shards).
With ``verify`` every array is read back and checked against its SHA-256.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from seededgrasp.dataset import schema
from seededgrasp.dataset.store import ShardError, find_shards, read_shard, shard_info
from seededgrasp.errors import SeededGraspError

COLUMNS = ("synthesized", "filtered", "in_scene_train", "in_scene_eval")


def _load_json(path: Path) -> dict[str, Any] | None:
    if not path.is_file():
        return None
    try:
        return json.loads(path.read_text())
    except ValueError:
        return None


def dataset_stats(root: str | os.PathLike[str], verify: bool = True) -> dict[str, Any]:
    """Counts per gripper and split, with the problem shards listed by path."""
    base = Path(root)
    if not base.is_dir():
        raise SeededGraspError(f"dataset folder {base} does not exist")
    desc = _load_json(base / schema.DATASET_FILE)
    planned = _load_json(base / schema.PLAN_FILE)
    if desc is None and not find_shards(base):
        raise SeededGraspError(
            f"{base} is not a dataset folder (no {schema.DATASET_FILE}, "
            "no shards); build one with `seededgrasp dataset build`"
        )
    grippers: dict[str, dict[str, int]] = {}
    for g in (desc or {}).get("grippers", []):
        grippers[g] = dict.fromkeys(COLUMNS, 0)
    corrupt: list[dict[str, str]] = []
    seen: set[str] = set()
    for path in find_shards(base):
        rel = path.relative_to(base).as_posix()
        try:
            info = shard_info(path)
            names = None if verify else (["passed"] if info.kind == "midair" else [])
            arrays = read_shard(path, names=names, verify=verify)
        except ShardError as exc:
            corrupt.append({"path": str(path), "reason": exc.reason})
            continue
        seen.add(rel)
        meta = info.meta.get("params", {})
        gripper = meta.get("gripper") or info.key.split("/")[0]
        row = grippers.setdefault(gripper, dict.fromkeys(COLUMNS, 0))
        if info.kind == "midair":
            row["synthesized"] += info.rows
            row["filtered"] += int(np.count_nonzero(arrays["passed"]))
        elif info.kind == "inscene":
            split = meta.get("split") or info.key.split("/")[1]
            row[f"in_scene_{split}"] += info.rows
    scenes = {}
    for split in schema.SPLITS:
        d = base / "scenes" / split
        scenes[split] = (
            len([p for p in d.glob("*") if p.is_file() and not p.name.startswith(".")])
            if d.is_dir()
            else 0
        )
    unfinished = []
    if planned:
        corrupt_rel = {Path(c["path"]).relative_to(base).as_posix() for c in corrupt}
        for t in planned.get("tasks", []):
            out = t["output"]
            done = (base / out).is_file() if not out.endswith(schema.SHARD_SUFFIX) else out in seen
            if not done and out not in corrupt_rel:
                unfinished.append(out)
    failed = []
    err_dir = base / schema.ERRORS_DIR
    if err_dir.is_dir():
        for f in sorted(err_dir.rglob("*.json")):
            e = _load_json(f) or {}
            lines = str(e.get("error", "")).strip().splitlines()
            failed.append(
                {
                    "kind": e.get("kind", "?"),
                    "key": e.get("key", f.stem),
                    "error": lines[-1] if lines else "",
                }
            )
    totals = {c: sum(r[c] for r in grippers.values()) for c in COLUMNS}
    rc = (desc or {}).get("recipe_config", {})
    base_n = rc.get("synthesis", {}).get("per_object")
    by = rc.get("per_object_by_gripper", {}) or {}
    candidates = {g: by.get(g, base_n) for g in grippers} if base_n is not None else {}
    return {
        "format_version": schema.FORMAT_VERSION,
        "recipe": (desc or {}).get("recipe"),
        "grippers": grippers,
        "totals": totals,
        "candidates_per_object": candidates,  # mid-air candidates per (object, gripper) built
        "scenes": scenes,
        "planned_scenes": {
            s: (desc or {}).get("splits", {}).get(s, {}).get("scenes", 0) for s in schema.SPLITS
        },
        "corrupt": corrupt,
        "unfinished": unfinished,
        "failed": failed,
        "verified": verify,
    }


REMAKE_CORRUPT = (
    "to remake the CORRUPT shards, delete them and rerun `seededgrasp dataset build` "
    "with the same settings"
)


def format_table(stats: dict[str, Any]) -> str:
    """Table 1 as text, then scenes and any problems."""
    heads = ("gripper", *COLUMNS)
    rows = [(g, *(f"{r[c]:,}" for c in COLUMNS)) for g, r in stats["grippers"].items()]
    rows.append(("total", *(f"{stats['totals'][c]:,}" for c in COLUMNS)))
    widths = [max(len(str(x[i])) for x in [heads, *rows]) for i in range(len(heads))]

    def fmt(r) -> str:
        return "  ".join(
            str(v).ljust(w) if i == 0 else str(v).rjust(w)
            for i, (v, w) in enumerate(zip(r, widths, strict=True))
        )

    out = [fmt(heads), fmt(["-" * w for w in widths]), *map(fmt, rows)]
    sc, pl = stats["scenes"], stats["planned_scenes"]
    out.append("")
    out.append("scenes: " + ", ".join(f"{s} {sc[s]}/{pl.get(s, 0)}" for s in schema.SPLITS))
    for c in stats["corrupt"]:
        out.append(f"CORRUPT {c['path']}: {c['reason']}")
    if stats["corrupt"]:
        out.append(REMAKE_CORRUPT)
    for f in stats["failed"]:
        out.append(f"FAILED {f['kind']} {f['key']}: {f['error']}")
    if stats["unfinished"]:
        out.append(
            f"{len(stats['unfinished'])} planned outputs unfinished (rerun the build), "
            f"e.g. {stats['unfinished'][0]}"
        )
    return "\n".join(out)
