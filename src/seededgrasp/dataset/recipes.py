"""Dataset recipes: typed, named, overridable settings of a whole build (``tiny``,
``default``, ``paper``).

A recipe says which grippers, objects and scene counts to use, the synthesis and transfer
settings, and which task functions do the work (``"module:function"`` strings, so spawned
and Ray workers import them by name).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.grasps.config import SynthesisConfig, TransferConfig
from seededgrasp.objects import SET_NAMES
from seededgrasp.representation.spec import GRIPPER_NAMES

SCENE_PRIOR = 0.8
"""Share of mid-air candidates drawn from the scenes' resting poses in the dataset recipes
(``SynthesisConfig.scene_prior``; docs/grasps.md)."""


MOVED_TASKS = {
    "seededgrasp.grasps.synthesize:midair_task": "seededgrasp.dataset.tasks:midair_task",
    "seededgrasp.grasps.transfer:inscene_task": "seededgrasp.dataset.tasks:inscene_task",
}
"""Where the adapters were before issue 17: recipes stored with these names (dataset.json,
plan.json, a pin) still read as the same recipe."""


@dataclass(frozen=True)
class TaskFunctions:
    """The function that runs each task kind, as ``"package.module:function"``."""

    scene: str = "seededgrasp.dataset.tasks:scene_task"
    """Makes one scene file (calls the scenes package's generator)."""
    midair: str = "seededgrasp.dataset.tasks:midair_task"
    """Synthesizes and physics-filters the mid-air grasps of one (gripper, object)."""
    inscene: str = "seededgrasp.dataset.tasks:inscene_task"
    """Transfers the passing mid-air grasps into one (scene, gripper) and checks them."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = MOVED_TASKS.get(getattr(self, f.name), getattr(self, f.name))
            object.__setattr__(self, f.name, value)
            check(
                isinstance(value, str) and value.count(":") == 1 and all(value.split(":")),
                f"task function for {f.name!r} must look like 'package.module:function', "
                f"got {value!r}",
            )


@dataclass(frozen=True)
class Recipe:
    """Everything a dataset build needs; saved as config.json in the dataset folder."""

    name: str = "default"
    seed: int = 0
    """Root seed: every task's RNG is ``rng_for(seed, kind, key)``."""
    grippers: tuple[str, ...] = GRIPPER_NAMES
    train_objects: str = "ycb-train"
    """Object set of the train scenes (and their mid-air grasps): a set name or a folder of
    your own objects (docs/objects.md), recorded as the folder it resolves to."""
    eval_objects: str = "ycb-eval"
    """Object set of the eval scenes: unseen objects only (disjoint from train_objects)."""
    train_scenes: int = 200
    eval_scenes: int = 50
    min_objects: int = 1
    max_objects: int = 10
    synthesis: SynthesisConfig = field(default_factory=SynthesisConfig)
    per_object_by_gripper: dict[str, int] = field(default_factory=dict)
    """Per-gripper override of ``synthesis.per_object`` (grippers whose grasps survive the
    transfer less often need more candidates)."""
    transfer: TransferConfig = field(default_factory=TransferConfig)
    tasks: TaskFunctions = field(default_factory=TaskFunctions)
    chunk_rows: int = 4096
    """Rows per compressed chunk inside a shard."""

    def __post_init__(self) -> None:
        check(bool(self.name), "recipe name must not be empty")
        check(self.seed >= 0, f"--seed must be >= 0, got {self.seed}")
        check(len(self.grippers) > 0, "a recipe needs at least one gripper")
        from seededgrasp.grippers import info

        for g in self.grippers:  # a typo fails here, before a dataset folder names it
            info(g)
        for key in ("train_objects", "eval_objects"):  # the scenes name the folder, not cwd
            folder = Path(getattr(self, key)).expanduser()
            if getattr(self, key) not in SET_NAMES and folder.is_dir():
                object.__setattr__(self, key, str(folder.resolve()))
        check(
            len(set(self.grippers)) == len(self.grippers),
            f"grippers are listed twice: {list(self.grippers)}",
        )
        check(
            self.train_scenes >= 0 and self.eval_scenes >= 0,
            f"scene counts must be >= 0, got train={self.train_scenes} eval={self.eval_scenes}",
        )
        check(self.train_scenes + self.eval_scenes > 0, "a recipe needs at least one scene")
        check(
            1 <= self.min_objects <= self.max_objects <= 10,
            f"objects per scene must satisfy 1 <= min <= max <= 10, got "
            f"{self.min_objects}..{self.max_objects}",
        )
        check(self.chunk_rows >= 1, f"chunk_rows must be >= 1, got {self.chunk_rows}")
        for g, n in self.per_object_by_gripper.items():
            check(
                g in self.grippers,
                f"per_object_by_gripper names {g!r}, which is not one of "
                f"the recipe's grippers {list(self.grippers)}",
            )
            check(int(n) >= 1, f"per_object_by_gripper[{g!r}] must be >= 1, got {n}")

    def synthesis_for(self, gripper: str) -> SynthesisConfig:
        """The synthesis settings of one gripper (``per_object_by_gripper`` applied)."""
        n = self.per_object_by_gripper.get(gripper)
        return (
            self.synthesis if n is None else dataclasses.replace(self.synthesis, per_object=int(n))
        )

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["grippers"] = list(self.grippers)
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Recipe:
        d = dict(d)
        try:
            d["synthesis"] = SynthesisConfig(**d.get("synthesis", {}))
            d["transfer"] = TransferConfig(**d.get("transfer", {}))
            d["tasks"] = TaskFunctions(**d.get("tasks", {}))
            d["grippers"] = tuple(d.get("grippers", GRIPPER_NAMES))
            d["per_object_by_gripper"] = dict(d.get("per_object_by_gripper", {}))
            return cls(**d)
        except TypeError as exc:
            raise SeededGraspError(f"recipe has unknown or missing fields ({exc})") from None


def stored_recipe(d: Any) -> dict[str, Any] | None:
    """A recipe dict read from a file, in today's form (moved task names renamed), so it
    compares equal to ``Recipe.to_dict()`` of the same recipe; None if it is not a dict."""
    if not isinstance(d, dict):
        return None
    tasks = {k: MOVED_TASKS.get(v, v) for k, v in dict(d.get("tasks", {})).items()}
    return {**d, "tasks": tasks} if "tasks" in d else dict(d)


def tiny() -> Recipe:
    """Minutes on 2 cores, no mesh files: procedural objects, a handful of scenes (tests, demo)."""
    return Recipe(
        name="tiny",
        train_objects="procedural-train",
        eval_objects="procedural-eval",
        train_scenes=4,
        eval_scenes=2,
        min_objects=1,
        max_objects=4,
        synthesis=SynthesisConfig(per_object=16, scene_prior=SCENE_PRIOR),
    )


def default() -> Recipe:
    """Fits one 2-core machine in about two hours: YCB objects, 1000 train + 50 eval scenes.

    Sized for >= 10,000 in-scene training grasps per gripper (see docs/dataset.md).
    """
    # Built with these counts: 23,184 / 11,746 / 10,961 in-scene train grasps (Panda /
    # Robotiq / Allegro); on 2 workers: scenes 11 min, Robotiq + Allegro synthesis and all
    # transfer 82 min (docs/dataset.md).
    return Recipe(
        name="default",
        train_scenes=1000,
        eval_scenes=50,
        synthesis=SynthesisConfig(per_object=100, scene_prior=SCENE_PRIOR),
        per_object_by_gripper={"franka_panda": 80, "robotiq_3finger": 300, "allegro": 230},
    )


def paper() -> Recipe:
    """The method's scale: 610 scenes (504 train + 106 eval), about 2.5 M in-scene grasps."""
    return Recipe(
        name="paper",
        train_scenes=504,
        eval_scenes=106,
        synthesis=SynthesisConfig(per_object=8000, scene_prior=SCENE_PRIOR),
    )


RECIPES = {"tiny": tiny, "default": default, "paper": paper}


def get_recipe(name: str, **overrides: Any) -> Recipe:
    """A named recipe with some fields replaced (``None`` values are ignored)."""
    if name not in RECIPES:
        raise SeededGraspError(f"unknown recipe {name!r}; valid recipes: {', '.join(RECIPES)}")
    recipe = RECIPES[name]()
    overrides = {k: v for k, v in overrides.items() if v is not None}
    per_object = overrides.pop("per_object", None)
    if per_object is not None:  # one count for every gripper
        overrides["synthesis"] = dataclasses.replace(recipe.synthesis, per_object=per_object)
        overrides.setdefault("per_object_by_gripper", {})
    unknown = set(overrides) - {f.name for f in dataclasses.fields(Recipe)}
    if unknown:
        raise SeededGraspError(f"unknown recipe fields {sorted(unknown)}")
    if "grippers" in overrides:
        overrides["grippers"] = tuple(overrides["grippers"])
        by = overrides.get("per_object_by_gripper", recipe.per_object_by_gripper)
        overrides["per_object_by_gripper"] = {
            g: n for g, n in by.items() if g in overrides["grippers"]
        }
    return dataclasses.replace(recipe, **overrides)
