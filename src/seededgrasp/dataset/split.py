"""Train/eval split by scene and by object: eval scenes hold only objects never trained on.

Object sets are the names :func:`seededgrasp.objects.load_set` knows (``ycb-train``,
``ycb-eval``, a folder, ...) plus ``procedural-train`` / ``procedural-eval``, a fixed
partition of the built-in procedural set (every fourth id, in sorted order, is held out),
so the tiny recipe needs no mesh files.
"""

from __future__ import annotations

from dataclasses import dataclass

from seededgrasp.errors import SeededGraspError

DERIVED = {"procedural-train": ("procedural", False), "procedural-eval": ("procedural", True)}


def object_ids(set_name: str) -> tuple[str, ...]:
    """The object ids of a set name (derived sets included), in a fixed order."""
    from seededgrasp.objects import load_set

    if set_name in DERIVED:
        base, held_out = DERIVED[set_name]
        ids = sorted(load_set(base).ids)
        return tuple(i for k, i in enumerate(ids) if (k % 4 == 3) == held_out)
    return tuple(load_set(set_name).ids)


def base_set(set_name: str) -> str:
    """The set to load objects from (``procedural`` for the derived sets)."""
    return DERIVED[set_name][0] if set_name in DERIVED else set_name


@dataclass(frozen=True)
class Split:
    """Which objects each split's scenes may contain, and how many scenes each has."""

    train_set: str
    eval_set: str
    train_ids: tuple[str, ...]
    eval_ids: tuple[str, ...]
    train_scenes: int
    eval_scenes: int

    def objects(self, split: str) -> tuple[str, ...]:
        return {"train": self.train_ids, "eval": self.eval_ids}[split]

    def set_name(self, split: str) -> str:
        return {"train": self.train_set, "eval": self.eval_set}[split]

    def scenes(self, split: str) -> int:
        return {"train": self.train_scenes, "eval": self.eval_scenes}[split]


def make_split(train_set: str, eval_set: str, train_scenes: int, eval_scenes: int) -> Split:
    """Resolve both object sets and refuse any overlap (an eval object in a train scene)."""
    train_ids, eval_ids = object_ids(train_set), object_ids(eval_set)
    if not train_ids and train_scenes:
        raise SeededGraspError(f"object set {train_set!r} is empty; train scenes need objects")
    if not eval_ids and eval_scenes:
        raise SeededGraspError(f"object set {eval_set!r} is empty; eval scenes need objects")
    overlap = sorted(set(train_ids) & set(eval_ids))
    if overlap:
        raise SeededGraspError(
            f"train objects ({train_set}) and eval objects ({eval_set}) share {overlap}; eval "
            "scenes must hold only unseen objects: pick disjoint sets (e.g. ycb-train/ycb-eval)"
        )
    return Split(train_set, eval_set, train_ids, eval_ids, train_scenes, eval_scenes)


def check_scene_objects(split: Split, split_name: str, scene: str, ids: list[str]) -> None:
    """Raise if a scene of ``split_name`` holds an object outside its split's set."""
    allowed = set(split.objects(split_name))
    bad = sorted(set(ids) - allowed)
    if bad:
        raise SeededGraspError(
            f"{split_name} scene {scene} holds objects {bad} that are not in "
            f"{split.set_name(split_name)}"
        )
