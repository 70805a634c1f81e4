"""``build``: run a recipe's tasks stage by stage, resumably, on a backend.

Finished outputs are skipped, so rerunning the same command after a crash, a killed worker
or Ctrl-C does only what is missing. A failing task is recorded in ``_errors/`` and
reported; the other tasks go on, tasks that need its output wait for the next run.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as _dt
import fcntl
import os
import shutil
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from seededgrasp.dataset import schema
from seededgrasp.dataset.backends import make_backend
from seededgrasp.dataset.recipes import Recipe, stored_recipe
from seededgrasp.dataset.split import make_split
from seededgrasp.dataset.stats import read_json_object
from seededgrasp.dataset.store import ShardError, clean_tmp, shard_info
from seededgrasp.dataset.tasks import FILE_KINDS, Task, TaskResult, execute, plan, resolve
from seededgrasp.errors import SeededGraspError
from seededgrasp.io import save_config, write_json


@dataclass
class BuildReport:
    """What one build run did."""

    done: int = 0
    skipped: int = 0
    failed: list[tuple[str, str, str]] = field(default_factory=list)  # (kind, key, last line)
    blocked: list[tuple[str, str]] = field(default_factory=list)
    interrupted: list[tuple[str, str]] = field(default_factory=list)
    redone_corrupt: list[str] = field(default_factory=list)
    restored: int = 0  # mid-air shards written from the recipe's pin (dataset/pinned.py)

    @property
    def complete(self) -> bool:
        return not (self.failed or self.blocked or self.interrupted)

    def summary(self) -> str:
        lines = [f"{self.done} tasks done, {self.skipped} already finished"]
        if self.restored:
            lines.append(f"{self.restored} mid-air shards restored from the recipe's pin")
        if self.redone_corrupt:
            lines.append(
                f"{len(self.redone_corrupt)} corrupt shards were remade: "
                + ", ".join(self.redone_corrupt[:5])
            )
        for kind, key, err in self.failed[:20]:
            lines.append(f"FAILED {kind} {key}: {err}")
        if len(self.failed) > 20:
            lines.append(f"... and {len(self.failed) - 20} more failures (see _errors/)")
        if self.blocked:
            lines.append(f"{len(self.blocked)} tasks wait for failed inputs")
        if self.interrupted:
            lines.append(f"{len(self.interrupted)} tasks interrupted (a worker process died)")
        if not self.complete:
            lines.append("rerun the same command to retry the unfinished tasks")
        return "\n".join(lines)


def output_done(root: Path, task_kind: str, rel: str) -> bool:
    """Whether an output is finished (a shard with its completion metadata, or a file)."""
    p = root / rel
    if task_kind in FILE_KINDS or not rel.endswith(schema.SHARD_SUFFIX):
        return _file_done(p)
    try:
        shard_info(p)
        return True
    except ShardError:
        return False


def _file_done(p: Path) -> bool:
    """A file output is finished when it is there and, for an ``.npz``, its zip directory
    (written last) is whole: an empty or truncated scene file is made again. (`dataset
    verify` reads every array back.)"""
    if not p.is_file():
        return False
    if p.suffix != ".npz":
        return True
    try:
        with zipfile.ZipFile(p) as zf:
            return bool(zf.namelist())
    except (OSError, zipfile.BadZipFile):
        return False


def _error_path(root: Path, task: Task) -> Path:
    return root / schema.ERRORS_DIR / task.kind / (task.key.replace("/", "__") + ".json")


@contextlib.contextmanager
def _lock(root: Path) -> Iterator[None]:
    root.mkdir(parents=True, exist_ok=True)
    with open(root / ".build.lock", "w") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SeededGraspError(
                f"another build is running in {root}; wait for it or use another --out"
            ) from None
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _describe(recipe: Recipe) -> tuple[dict[str, Any], Any]:
    split = make_split(
        recipe.train_objects, recipe.eval_objects, recipe.train_scenes, recipe.eval_scenes
    )
    return {
        "format_version": schema.FORMAT_VERSION,
        "recipe": recipe.name,
        "recipe_config": recipe.to_dict(),
        "grippers": list(recipe.grippers),
        "splits": {
            s: {
                "object_set": split.set_name(s),
                "object_ids": list(split.objects(s)),
                "scenes": split.scenes(s),
            }
            for s in schema.SPLITS
        },
    }, split


def prepare(recipe: Recipe, root: Path) -> list[list[Task]]:
    """Write (or check) dataset.json, config.json and plan.json; return the stages."""
    import mujoco

    from seededgrasp.sim import check_same_physics

    desc, split = _describe(recipe)
    meta_file = root / schema.DATASET_FILE
    if meta_file.exists():
        old, problem = read_json_object(meta_file)
        if old is None:
            raise SeededGraspError(
                f"{meta_file} {problem}; it is not a dataset's description: move it away "
                "(then the build rewrites it) or build into a new --out"
            )
        if old.get("format_version") != schema.FORMAT_VERSION:
            raise SeededGraspError(
                f"{root} holds a dataset of format_version "
                f"{old.get('format_version')}; build into a new --out"
            )
        if stored_recipe(old.get("recipe_config")) != desc["recipe_config"]:
            a, b = stored_recipe(old.get("recipe_config")) or {}, desc["recipe_config"]
            diff = sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))
            raise SeededGraspError(
                f"{root} was built with another recipe (fields {diff} "
                "differ); rerun with the same settings or use a new --out"
            )
        check_same_physics(old.get("mujoco"), str(root), "build into a new --out")
    else:
        desc["mujoco"] = mujoco.__version__  # the physics of its scenes and transfer
        desc["created"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        write_json(meta_file, desc)
        save_config(recipe, root)
    stages = plan(recipe, split)
    write_json(
        root / schema.PLAN_FILE,
        {
            "format_version": schema.FORMAT_VERSION,
            "tasks": [
                {"kind": t.kind, "key": t.key, "output": t.output} for s in stages for t in s
            ],
        },
    )
    return stages


def build(
    recipe: Recipe,
    out: str | os.PathLike[str],
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
    progress: bool = True,
    pinned: bool = True,
) -> BuildReport:
    """Build (or finish building) the dataset of ``recipe`` in ``out``; with ``pinned``,
    mid-air shards come from the pin made with the same recipe when one ships."""
    root = Path(out).resolve()
    runner = make_backend(backend, workers, address)
    for kind in ("scene", "midair", "inscene"):
        resolve(getattr(recipe.tasks, kind))  # fail early, with a clear message
    report = BuildReport()
    with _lock(root):
        stages = prepare(recipe, root)
        clean_tmp(root)
        if pinned:
            from seededgrasp.dataset.pinned import restore_midair

            report.restored = restore_midair(recipe, root)
        with runner:
            for stage in stages:
                _run_stage(root, recipe, stage, runner, report, progress)
    return report


def _run_stage(
    root: Path, recipe: Recipe, stage: list[Task], runner: Any, report: BuildReport, progress: bool
) -> None:
    from tqdm import tqdm

    done: dict[str, bool] = {}

    def dep_done(rel: str) -> bool:
        if rel not in done:
            done[rel] = output_done(root, "", rel)
        return done[rel]

    todo: list[Task] = []
    for task in stage:
        if output_done(root, task.kind, task.output):
            report.skipped += 1
            continue
        p = root / task.output
        if p.is_dir():  # a shard folder that fails its metadata check
            shutil.rmtree(p, ignore_errors=True)
            report.redone_corrupt.append(task.output)
        if all(dep_done(d) for d in task.deps):
            todo.append(task)
        else:
            report.blocked.append((task.kind, task.key))
    if not todo:
        return
    fn_path = getattr(recipe.tasks, todo[0].kind)
    calls = [(t, str(root), recipe.seed, fn_path, recipe.chunk_rows) for t in todo]
    bar = tqdm(total=len(todo), desc=f"{todo[0].kind} tasks", disable=not progress, unit="task")
    for i, result in runner.map(execute, calls):
        _record(root, todo[i], result, report)
        bar.update(1)
    bar.close()


def _record(root: Path, task: Task, result: TaskResult | None, report: BuildReport) -> None:
    err_file = _error_path(root, task)
    if result is None and not output_done(root, task.kind, task.output):
        report.interrupted.append((task.kind, task.key))
        return
    # (no result but a finished shard: the pool broke after the worker wrote it)
    if result is None or result.ok:
        report.done += 1
        err_file.unlink(missing_ok=True)
        return
    last = result.error.strip().splitlines()[-1] if result.error.strip() else "unknown error"
    report.failed.append((task.kind, task.key, last))
    write_json(err_file, {"output": task.output, **dataclasses.asdict(result)})
