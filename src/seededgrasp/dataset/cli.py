"""``seededgrasp dataset build|stats|verify``: make a dataset, print its Table 1, check it."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Annotated, Literal

import tyro


def build(
    out: Path,
    recipe: Literal["tiny", "default", "paper"] = "default",
    workers: int = 1,
    backend: Literal["local", "ray"] = "local",
    ray_address: str | None = None,
    seed: int | None = None,
    train_scenes: int | None = None,
    eval_scenes: int | None = None,
    per_object: int | None = None,
    grippers: tuple[str, ...] | None = None,
    train_objects: str | None = None,
    eval_objects: str | None = None,
    quiet: bool = False,
    pinned: bool = True,
) -> None:
    """Build (or finish building) a dataset: scenes, mid-air grasps, in-scene grasps.

    Args:
        out: Dataset folder (rerunning the same command finishes an interrupted build).
        recipe: Named recipe (sizes and settings; see docs/dataset.md).
        workers: Worker processes (local) or CPUs of the local Ray instance.
        backend: Where tasks run: a local process pool or Ray (optional extra).
        ray_address: Address of a running Ray cluster (default: start a local instance).
        seed: Override the recipe's root seed.
        train_scenes: Override the number of train scenes.
        eval_scenes: Override the number of eval scenes.
        per_object: Override the mid-air candidates per (object, gripper).
        grippers: Override the grippers (names or gripper folders).
        train_objects: Object set of the train scenes: a set name or a folder of your own
            objects with catalog.json (docs/objects.md); default: the recipe's.
        eval_objects: Object set of the eval scenes (unseen objects: disjoint from the train
            set); default: the recipe's.
        quiet: No progress bars.
        pinned: Take the mid-air grasps from the pin shipped for this exact recipe
            (`--no-pinned`: synthesize them; docs/dataset.md).
    """
    from seededgrasp.dataset.recipes import get_recipe
    from seededgrasp.dataset.runner import build as run_build

    chosen = get_recipe(
        recipe,
        seed=seed,
        train_scenes=train_scenes,
        eval_scenes=eval_scenes,
        per_object=per_object,
        grippers=grippers,
        train_objects=train_objects,
        eval_objects=eval_objects,
    )
    start = time.perf_counter()
    report = run_build(
        chosen,
        out,
        workers=workers,
        backend=backend,
        address=ray_address,
        progress=not quiet,
        pinned=pinned,
    )
    print(report.summary())
    print(f"wall time {time.perf_counter() - start:.1f} s; dataset in {out}")
    if not report.complete:
        sys.exit(1)


def stats(
    dir: Annotated[Path, tyro.conf.Positional],
    json_: Annotated[bool, tyro.conf.arg(name="json")] = False,
    quick: bool = False,
) -> None:
    """Print the method's Table 1 for a dataset, and any corrupt or unfinished shards.

    Args:
        dir: Dataset folder.
        json_: Print JSON instead of a table.
        quick: Check metadata only (skip reading every array back against its checksum).
    """
    from seededgrasp.dataset.stats import dataset_stats, format_table

    s = dataset_stats(dir, verify=not quick, progress=not json_)
    print(json.dumps(s, indent=2) if json_ else format_table(s))


def verify(dir: Annotated[Path, tyro.conf.Positional]) -> None:
    """Read dataset.json, plan.json, every scene file and every shard back and check them;
    one line per problem, exit 1 if anything is bad, corrupt, failed or unfinished.

    Args:
        dir: Dataset folder.
    """
    from seededgrasp.dataset.stats import REMAKE_CORRUPT, dataset_stats

    s = dataset_stats(dir, verify=True, progress=True)
    for m in s["metadata"]:
        print(f"BAD {m['path']}: {m['reason']}")
    for c in s["corrupt"]:
        print(f"CORRUPT {c['path']}: {c['reason']}")
    if s["corrupt"]:
        print(REMAKE_CORRUPT)
    for f in s["failed"]:
        print(f"FAILED {f['kind']} {f['key']}: {f['error']}")
    for u in s["unfinished"]:
        print(f"UNFINISHED {u}")
    bad = len(s["metadata"]) + len(s["corrupt"]) + len(s["unfinished"]) + len(s["failed"])
    n_scenes = sum(s["scenes"].values())
    print(
        f"ok: dataset.json, plan.json, {n_scenes} scene files and every shard check out"
        if not bad
        else f"{bad} problems found"
    )
    if bad:
        sys.exit(1)


COMMANDS = {"build": build, "stats": stats, "verify": verify}
