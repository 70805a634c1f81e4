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
from seededgrasp.errors import SeededGraspError, missing_path

COLUMNS = ("synthesized", "filtered", "in_scene_train", "in_scene_eval")


def _load_json(path: Path) -> dict[str, Any] | None:
    return read_json_object(path)[0]


def read_json_object(path: Path) -> tuple[dict[str, Any] | None, str | None]:
    """``(document, None)``, or ``(None, what is wrong)`` for a missing, unreadable or
    non-object JSON file: a check never takes a bad file for a missing one."""
    if not path.is_file():
        return None, f"{missing_path(path, 'file')}"
    try:
        doc = json.loads(path.read_text())
    except UnicodeDecodeError:
        return None, "is not text (a JSON file was expected)"
    except ValueError as exc:
        return None, f"is not valid JSON ({exc})"
    if not isinstance(doc, dict):
        return None, f"holds a JSON {type(doc).__name__}, not an object"
    return doc, None


def _metadata_problems(
    base: Path, desc: dict | None, desc_err: str | None, plan: dict | None, plan_err: str | None
) -> list[dict[str, str]]:
    """dataset.json and plan.json read back: missing, garbage, another format version."""
    fix = "rerun `seededgrasp dataset build` with the same settings to rewrite it"
    out = []
    for name, doc, err in (
        (schema.DATASET_FILE, desc, desc_err),
        (schema.PLAN_FILE, plan, plan_err),
    ):
        path = base / name
        if err is not None:
            out.append({"path": str(path), "reason": f"{err}; {fix}"})
        elif doc.get("format_version") != schema.FORMAT_VERSION:
            out.append(
                {
                    "path": str(path),
                    "reason": f"format_version {doc.get('format_version')!r}, this reader "
                    f"knows {schema.FORMAT_VERSION}; use a matching release",
                }
            )
    if desc is not None:
        for key, kind in (("grippers", list), ("splits", dict), ("recipe_config", dict)):
            if not isinstance(desc.get(key), kind):
                out.append(
                    {
                        "path": str(base / schema.DATASET_FILE),
                        "reason": f"{key!r} is missing or not a {kind.__name__}; {fix}",
                    }
                )
    return out


def _scene_check(desc: dict | None):
    """How to read a scene file back: the scenes package's reader for the shipped scene
    task, else (a recipe with its own scene task, or no readable dataset.json to say which)
    that the file is a readable .npz."""
    from seededgrasp.dataset.recipes import TaskFunctions

    if desc is None:
        return read_npz
    tasks = (desc.get("recipe_config") or {}).get("tasks") or {}
    if tasks.get("scene", TaskFunctions().scene) == TaskFunctions().scene:
        from seededgrasp.scenes.format import read_scene

        return read_scene
    return read_npz


def read_npz(path: Path) -> None:
    """Read every array of an .npz (no pickle); a SeededGraspError if any is unreadable."""
    import zipfile
    import zlib

    if not zipfile.is_zipfile(path):
        size = path.stat().st_size
        raise SeededGraspError(
            f"{path} is not an .npz archive ("
            + ("empty" if size == 0 else f"{size} bytes without a whole zip directory")
            + ")"
        )
    try:
        with np.load(path, allow_pickle=False) as z:
            for k in z.files:
                z[k]
    except (
        OSError,
        ValueError,
        EOFError,
        KeyError,
        RuntimeError,
        zipfile.BadZipFile,
        zlib.error,
    ) as exc:
        raise SeededGraspError(
            f"{path} is not a readable .npz ({type(exc).__name__}: {exc})"
        ) from None


def _scene_problems(base: Path, desc: dict | None, progress: bool = False) -> list[dict[str, str]]:
    from tqdm import tqdm

    check_scene = _scene_check(desc)
    out = []
    for split in schema.SPLITS:
        d = base / "scenes" / split
        if not d.is_dir():
            continue
        files = [p for p in sorted(d.glob("*.npz")) if not p.name.startswith(".")]
        for p in tqdm(
            files, desc=f"scenes/{split}", unit="scene", disable=None if progress else True
        ):
            try:
                check_scene(p)
            except SeededGraspError as exc:
                reason = str(exc).removeprefix(f"scene file {p}: ").removeprefix(f"{p} ")
                out.append({"path": str(p), "reason": reason})
    return out


def dataset_stats(
    root: str | os.PathLike[str], verify: bool = True, progress: bool = False
) -> dict[str, Any]:
    """Counts per gripper and split, with the problem shards listed by path; ``progress``
    shows a bar per pass on a terminal (reading every array back of the default dataset takes
    minutes)."""
    from tqdm import tqdm

    base = Path(root)
    if not base.is_dir():
        raise SeededGraspError(
            f"dataset folder {base} {missing_path(base, 'folder')}; give the folder "
            "`seededgrasp dataset build --out` wrote"
        )
    desc, desc_err = read_json_object(base / schema.DATASET_FILE)
    planned, plan_err = read_json_object(base / schema.PLAN_FILE)
    if desc is None and not find_shards(base) and not (base / "scenes").is_dir():
        raise SeededGraspError(
            f"{base} is not a dataset folder (no {schema.DATASET_FILE}, "
            "no shards); build one with `seededgrasp dataset build`"
        )
    metadata = _metadata_problems(base, desc, desc_err, planned, plan_err)
    bad_meta = {m["path"] for m in metadata}
    if str(base / schema.DATASET_FILE) in bad_meta:
        desc = None  # counts from a file that failed its check would mislead
    if str(base / schema.PLAN_FILE) in bad_meta:
        planned = None
    grippers: dict[str, dict[str, int]] = {}
    for g in (desc or {}).get("grippers", []):
        grippers[g] = dict.fromkeys(COLUMNS, 0)
    corrupt: list[dict[str, str]] = []
    seen: set[str] = set()
    shards = find_shards(base)
    for path in tqdm(shards, desc="shards", unit="shard", disable=None if progress else True):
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
    if verify:
        corrupt += _scene_problems(base, desc, progress)
    unfinished = []
    if planned:
        corrupt_rel = {Path(c["path"]).relative_to(base).as_posix() for c in corrupt}
        tasks = planned.get("tasks")
        for t in tasks if isinstance(tasks, list) else []:
            out = t.get("output") if isinstance(t, dict) else None
            if not isinstance(out, str):
                continue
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
        "metadata": metadata,
        "corrupt": corrupt,
        "unfinished": unfinished,
        "failed": failed,
        "verified": verify,
    }


REMAKE_CORRUPT = (
    "to remake the CORRUPT shards and scene files, delete them and rerun "
    "`seededgrasp dataset build` with the same settings"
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
    for m in stats.get("metadata", []):
        out.append(f"BAD {m['path']}: {m['reason']}")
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
