"""The build as tasks: a task is ``(kind, key, params)``; its function returns arrays.

Kinds, in the order they run (each stage needs the one before it):

- ``scene``  (key ``train/scene_00012``): writes one scene file itself (the scenes
  package's format), atomically, at ``ctx.output_path``; returns ``None``.
- ``midair`` (key ``allegro/025_mug``): returns the mid-air arrays of one (gripper, object)
  (``grasps.arrays.MIDAIR_FIELDS``); the worker commits them as a shard.
- ``inscene`` (key ``allegro/train/scene_00012``): returns the in-scene arrays of one
  (scene, gripper) (``grasps.arrays.INSCENE_FIELDS``).

A task function is ``fn(task: Task, ctx: TaskContext) -> dict[str, np.ndarray] | None``
(or ``(arrays, extra_meta)``). Its only randomness is ``ctx.rng``, seeded from
``(recipe seed, kind, key)``, so a shard is the same whichever worker or backend makes it.
"""

from __future__ import annotations

import dataclasses
import importlib
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from seededgrasp.dataset import schema
from seededgrasp.dataset.recipes import Recipe
from seededgrasp.dataset.split import Split, base_set, make_split
from seededgrasp.errors import SeededGraspError
from seededgrasp.rng import rng_for, stable_hash

KINDS = ("scene", "midair", "inscene")
FILE_KINDS = ("scene",)  # these write their own output file; the others return arrays


@dataclass(frozen=True)
class Task:
    """One unit of work with one output (a scene file or a shard)."""

    kind: str
    key: str
    output: str
    """Output path relative to the dataset folder."""
    params: dict[str, Any] = field(default_factory=dict)
    deps: tuple[str, ...] = ()
    """Outputs (relative paths) that must exist before this task runs."""


@dataclass
class TaskContext:
    """What a task function gets besides its task: where to write, its RNG, inputs."""

    root: Path
    seed: int
    task: Task

    @property
    def rng(self) -> np.random.Generator:
        """A fresh generator from ``(recipe seed, kind, key)``: same stream on every call."""
        return rng_for(self.seed, self.task.kind, self.task.key)

    @property
    def task_seed(self) -> int:
        """A 64-bit integer seed from ``(recipe seed, kind, key)`` for code that wants one."""
        return stable_hash(self.seed, self.task.kind, self.task.key)

    @property
    def output_path(self) -> Path:
        return self.root / self.task.output

    def midair(self, gripper: str, object_id: str) -> dict[str, np.ndarray]:
        """The (checked) mid-air arrays of ``(gripper, object)``."""
        from seededgrasp.dataset.store import read_shard

        return read_shard(self.root / schema.midair_path(gripper, object_id))

    def scene_file(self) -> Path:
        """The scene file an in-scene task works on."""
        return self.root / self.task.params["scene_file"]


@dataclass(frozen=True)
class TaskResult:
    """What a worker sends back (the arrays themselves stay on disk)."""

    kind: str
    key: str
    ok: bool
    rows: int = 0
    seconds: float = 0.0
    error: str = ""


def resolve(path: str) -> Callable[..., Any]:
    """Import ``"package.module:function"``; a clear error when it is not there."""
    module_name, _, attr = path.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise SeededGraspError(
            f"task function {path} is not available ({exc}); install or "
            "write it, or point the recipe's tasks at another function"
        ) from None
    fn = getattr(module, attr, None)
    if not callable(fn):
        raise SeededGraspError(
            f"task function {path}: module {module_name} has no function {attr!r}"
        )
    return fn


def execute(task: Task, root: str, seed: int, fn_path: str, chunk_rows: int) -> TaskResult:
    """Run one task in a worker and commit its output; never raises for task errors."""
    from seededgrasp.dataset.store import write_shard

    start = time.perf_counter()
    root_path = Path(root)
    try:
        fn = resolve(fn_path)
        ctx = TaskContext(root_path, seed, task)
        out = fn(task, ctx)
        if task.kind in FILE_KINDS:
            if not ctx.output_path.is_file():
                raise RuntimeError(f"{fn_path} returned without writing {ctx.output_path}")
            rows = 1
        else:
            extra: dict[str, Any] = {}
            if isinstance(out, tuple):
                out, extra = out
            if not isinstance(out, dict):
                raise TypeError(f"{fn_path} must return a dict of arrays, got {type(out).__name__}")
            meta = {"params": task.params, **extra}
            info = write_shard(root_path, task.output, task.kind, task.key, out, meta, chunk_rows)
            rows = info.rows
    except Exception:  # noqa: BLE001 - reported to the runner, the build goes on
        return TaskResult(
            task.kind, task.key, False, 0, time.perf_counter() - start, traceback.format_exc()
        )
    return TaskResult(task.kind, task.key, True, rows, time.perf_counter() - start)


def plan(recipe: Recipe, split: Split | None = None) -> list[list[Task]]:
    """The build's stages (scenes, mid-air, in-scene), each a list of independent tasks."""
    split = split or make_split(
        recipe.train_objects, recipe.eval_objects, recipe.train_scenes, recipe.eval_scenes
    )
    scenes: list[Task] = []
    for split_name in schema.SPLITS:
        set_name = split.set_name(split_name)
        for i in range(split.scenes(split_name)):
            name = schema.scene_name(i)
            scenes.append(
                Task(
                    "scene",
                    f"{split_name}/{name}",
                    schema.scene_path(split_name, name),
                    {
                        "split": split_name,
                        "index": i,
                        "scene": name,
                        "object_set": base_set(set_name),
                        "object_ids": list(split.objects(split_name)),
                        "min_objects": recipe.min_objects,
                        "max_objects": recipe.max_objects,
                    },
                )
            )
    transfer = dataclasses.asdict(recipe.transfer)
    midair: list[Task] = []
    for gripper in recipe.grippers:
        for split_name in schema.SPLITS:
            if not split.scenes(split_name):
                continue
            set_name = base_set(split.set_name(split_name))
            synthesis = dataclasses.asdict(recipe.synthesis_for(gripper))
            # the scene-aware approach prior reads the resting poses in the split's scenes
            files = (
                tuple(
                    schema.scene_path(split_name, schema.scene_name(i))
                    for i in range(split.scenes(split_name))
                )
                if recipe.synthesis.scene_prior > 0
                else ()
            )
            for oid in split.objects(split_name):
                midair.append(
                    Task(
                        "midair",
                        f"{gripper}/{oid}",
                        schema.midair_path(gripper, oid),
                        {
                            "gripper": gripper,
                            "object_set": set_name,
                            "object_id": oid,
                            "synthesis": synthesis,
                            "prior_scenes": list(files),
                        },
                        deps=files,
                    )
                )
    inscene: list[Task] = []
    for gripper in recipe.grippers:
        for split_name in schema.SPLITS:
            deps_objects = tuple(schema.midair_path(gripper, o) for o in split.objects(split_name))
            set_name = base_set(split.set_name(split_name))
            for i in range(split.scenes(split_name)):
                name = schema.scene_name(i)
                sfile = schema.scene_path(split_name, name)
                inscene.append(
                    Task(
                        "inscene",
                        f"{gripper}/{split_name}/{name}",
                        schema.inscene_path(gripper, split_name, name),
                        {
                            "gripper": gripper,
                            "split": split_name,
                            "scene": name,
                            "scene_file": sfile,
                            "object_set": set_name,
                            "transfer": transfer,
                        },
                        deps=(sfile, *deps_objects),
                    )
                )
    return [scenes, midair, inscene]


def scene_task(task: Task, ctx: TaskContext) -> None:
    """Make one scene file with the scenes package (issue 3's generator).

    Scene ``i`` of a split is scene ``i`` of a ``seededgrasp scenes generate`` run with seed
    ``stable_hash(recipe seed, "scenes", split) % 2**31`` over the split's objects, so it
    does not depend on which worker makes it. A scene whose drop fails every attempt is a
    task failure (rerunning gives the same drop: raise ``DropConfig.max_attempts``).
    """
    from seededgrasp.objects import ObjectSet, load_set
    from seededgrasp.scenes.drop import DropConfig
    from seededgrasp.scenes.format import write_scene
    from seededgrasp.scenes.generate import SceneConfig, make_scene

    p = task.params
    base = load_set(p["object_set"])
    ids = list(p["object_ids"])
    objects = ObjectSet(p["object_set"], ids, base.get, {i: base.entry(i) for i in ids})
    cfg = SceneConfig(drop=DropConfig(min_objects=p["min_objects"], max_objects=p["max_objects"]))
    seed = stable_hash(ctx.seed, "scenes", p["split"]) % 2**31
    made = make_scene(objects, p["object_set"], seed, int(p["index"]), cfg)
    if made.arrays is None:
        raise SeededGraspError(
            f"scene {task.key} was dropped after {len(made.failures)} "
            f"attempts: {'; '.join(made.reasons[-2:])}"
        )
    write_scene(ctx.output_path, made.arrays, made.meta)


def midair_task(task: Task, ctx: TaskContext) -> tuple[dict[str, np.ndarray], dict]:
    """One (gripper, object) mid-air shard: ``grasps.synthesize`` computes, this stores."""
    from seededgrasp.grasps.config import SynthesisConfig
    from seededgrasp.grasps.synthesize import ScenePrior, load_object, synthesize_object

    p = task.params
    cfg = SynthesisConfig(**p.get("synthesis", {}))
    t0 = time.perf_counter()
    obj = load_object(p["object_set"], p["object_id"])
    prior = None
    if cfg.scene_prior > 0 and p.get("prior_scenes"):
        prior = ScenePrior.from_scene_files(
            [ctx.root / f for f in p["prior_scenes"]], p["object_id"], obj.collision_mesh.vertices
        )
    arrays = synthesize_object(
        p["gripper"], obj, p["object_id"], cfg.per_object, ctx.seed, cfg, prior=prior
    )
    return arrays, {
        "seconds": time.perf_counter() - t0,
        "resting_poses": len(prior or ()),
        "passed": int(arrays["passed"].sum()),
        "synthesized": len(arrays["passed"]),
    }


def inscene_task(task: Task, ctx: TaskContext) -> tuple[dict[str, np.ndarray], dict]:
    """One (scene, gripper) in-scene shard: ``grasps.transfer`` computes, this stores."""
    from seededgrasp.grasps.config import TransferConfig
    from seededgrasp.grasps.transfer import transfer_scene
    from seededgrasp.objects import load_set
    from seededgrasp.scenes import load

    p = task.params
    scene = load(ctx.scene_file())
    cfg = TransferConfig(**p.get("transfer", {}))
    objects = load_set(p.get("object_set", scene.meta["object_set"]))
    midair = {oid: ctx.midair(p["gripper"], oid) for oid in sorted({o.id for o in scene.objects})}
    arrays = transfer_scene(scene, p["gripper"], midair, cfg, objects)
    candidates = sum(int(np.asarray(midair[o.id]["passed"]).sum()) for o in scene.objects)
    return arrays, {
        "candidates": candidates,
        "kept": len(arrays["object_index"]),
        "transfer": dataclasses.asdict(cfg),
    }
