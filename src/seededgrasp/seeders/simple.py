"""Seeders that need no model: a given BEV pixel, a given 3-D point, or a dataset's own seed.

``pixel:Y,X`` and ``point:X,Y,Z`` are for a person or another system that already chose;
``oracle`` is for evaluation: one of the 8 ground-truth seed indices of a dataset grasp.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from seededgrasp.errors import SeededGraspError
from seededgrasp.seeders.base import OFF_OBJECT, TABLE, Seed, Seeder, make_seed, object_at_pixel


def parse_numbers(arg: str, count: int, spec: str) -> tuple[float, ...]:
    """``"1,2,3"`` -> floats; a one-line error naming the expected form otherwise."""
    parts = [p.strip() for p in (arg or "").split(",")]
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        vals = ()
    if len(vals) != count or not all(np.isfinite(vals)):
        raise SeededGraspError(
            f"seeder {spec!r} needs {count} comma-separated numbers, got {arg!r}"
        )
    return vals


class PixelSeeder(Seeder):
    """A BEV pixel (y, x) in 0..1000, projected onto the cloud like a VLM answer."""

    def __init__(self, y: float, x: float, require_object: bool = True) -> None:
        for n, v in (("y", y), ("x", x)):
            if not 0.0 <= v <= 1000.0:
                raise SeededGraspError(
                    f"pixel {n} = {v} is outside 0..1000; give pixel:Y,X "
                    "normalised to 0..1000 (y down the rows, x along columns)"
                )
        self.y, self.x, self.require_object = float(y), float(x), require_object
        self.name = f"pixel:{self.y:g},{self.x:g}"

    @classmethod
    def from_spec(cls, arg: str | None, require_object: bool = True) -> PixelSeeder:
        y, x = parse_numbers(arg or "", 2, "pixel:Y,X")
        return cls(y, x, require_object)

    def seed(
        self,
        scene,
        instruction: str = "",
        gripper: str | None = None,
        rng: np.random.Generator | None = None,
    ) -> Seed:
        hit = scene.pixel_to_point(self.y, self.x)
        seen = object_at_pixel(scene, self.y, self.x)
        if self.require_object and (hit.label == TABLE or seen < 0):
            where = "the table" if seen == TABLE else "empty space"
            raise SeededGraspError(
                f"{OFF_OBJECT}: pixel ({self.y:g}, {self.x:g}) shows {where}; "
                "choose a pixel on an object of the BEV image (pixel:Y,X is in 0..1000 of "
                "the image's height and width, not in raw pixels)"
            )
        return make_seed(
            scene,
            hit.index,
            self.name,
            pixel=(self.y, self.x),
            explanation="pixel given by the user",
            distance=hit.distance,
        )


class PointSeeder(Seeder):
    """A world point (m), snapped to the nearest cloud point."""

    def __init__(self, point, require_object: bool = True, max_distance: float = 0.05) -> None:
        self.target = np.asarray(point, np.float64).reshape(3)
        self.require_object, self.max_distance = require_object, float(max_distance)
        self.name = "point:" + ",".join(f"{v:g}" for v in self.target)

    @classmethod
    def from_spec(
        cls, arg: str | None, require_object: bool = True, max_distance: float = 0.05
    ) -> PointSeeder:
        return cls(parse_numbers(arg or "", 3, "point:X,Y,Z"), require_object, max_distance)

    def seed(
        self,
        scene,
        instruction: str = "",
        gripper: str | None = None,
        rng: np.random.Generator | None = None,
    ) -> Seed:
        dist, i = cKDTree(scene.points).query(self.target)
        if dist > self.max_distance:
            raise SeededGraspError(
                f"point {self.name[6:]} is {dist:.3f} m from the nearest cloud point (more than "
                f"{self.max_distance} m); give a point on the scene (world frame, metres)"
            )
        if self.require_object and int(scene.labels[i]) == TABLE:
            raise SeededGraspError(
                f"{OFF_OBJECT}: point {self.name[6:]} is nearest a table "
                "point; give a point on an object"
            )
        return make_seed(
            scene, int(i), self.name, explanation="point given by the user", distance=float(dist)
        )


class OracleSeeder(Seeder):
    """A ground-truth seed: one of the ``seed_indices`` (the 8 cloud points nearest a dataset
    grasp's palm), given directly or read from ``dataset`` (a folder) sample ``sample`` of
    ``split``: the flat index over all its grasps, or with ``gripper`` over that gripper's
    grasps only. ``pick`` is ``random`` (with the seed's rng) or ``first``."""

    name = "oracle"

    def __init__(
        self,
        seed_indices=None,
        dataset=None,
        sample: int | None = None,
        split: str = "eval",
        pick: str = "random",
        gripper: str | None = None,
    ) -> None:
        if pick not in ("random", "first"):
            raise SeededGraspError(f"oracle pick must be 'random' or 'first', got {pick!r}")
        if seed_indices is None and (dataset is None or sample is None):
            raise SeededGraspError(
                "the oracle seeder needs dataset=DIR (--dataset) and sample=N (oracle:N or "
                "--sample N: a grasp of the dataset split), or seed_indices=[...]"
            )
        if seed_indices is not None and gripper is not None:
            raise SeededGraspError(
                "the oracle's gripper picks a dataset grasp; give dataset=DIR and sample=N "
                "with it, or drop the gripper when giving seed_indices"
            )
        self.pick, self.source = pick, None
        if seed_indices is None:
            from seededgrasp.dataset.schema import scene_path

            s = _dataset_sample(dataset, split, _sample_index(sample), gripper)
            seed_indices = s["seeds"]
            self.source = {
                "scene": s["scene"],
                "scene_file": str(Path(dataset) / scene_path(*s["scene"].split("/", 1))),
                "points": s["points"],
                "gripper": s["gripper"],
                "object_id": s["object_id"],
            }
            self.name = f"oracle:{split}{'' if gripper is None else '/' + gripper}#{int(sample)}"
        self.seed_indices = np.asarray(seed_indices, np.int64).reshape(-1)
        if not len(self.seed_indices):
            raise SeededGraspError("the oracle seeder got no seed indices")

    @classmethod
    def from_spec(cls, arg: str | None, **options) -> OracleSeeder:
        """``oracle:N`` is ``sample=N``; a different ``sample`` beside it is refused."""
        if arg:
            n = _sample_index(parse_numbers(arg, 1, "oracle:N")[0], f"N of oracle:{arg}")
            given = options.get("sample")
            if given is not None and given != n:
                raise SeededGraspError(
                    f"oracle:{arg} and sample={given} (--sample) name different grasps; "
                    "give the grasp index once"
                )
            options["sample"] = n
        return cls(**options)

    def seed(
        self,
        scene,
        instruction: str = "",
        gripper: str | None = None,
        rng: np.random.Generator | None = None,
    ) -> Seed:
        n = len(scene.points)
        if (self.seed_indices < 0).any() or (self.seed_indices >= n).any():
            raise SeededGraspError(f"oracle seed indices must be in 0..{n - 1} (the scene cloud)")
        if self.source is not None and not np.array_equal(
            np.asarray(self.source["points"]), np.asarray(scene.points)
        ):
            raise SeededGraspError(
                f"the oracle's grasp belongs to scene {self.source['scene']}; pass that scene "
                f"({self.source['scene_file']})"
            )
        if self.pick == "first":
            k = 0
        else:
            if rng is None:
                raise SeededGraspError(
                    "the oracle seeder with pick='random' needs rng "
                    "(every random step takes a seed)"
                )
            k = int(rng.integers(len(self.seed_indices)))
        i = int(self.seed_indices[k])
        what = f"ground-truth seed {k + 1} of {len(self.seed_indices)}"
        if self.source is not None:
            what += f" of a {self.source['gripper']} grasp on {self.source['object_id']}"
        return make_seed(scene, i, self.name, explanation=what)


def _sample_index(value, what: str = "the oracle sample (--sample)") -> int:
    """A grasp index: a whole number >= 0."""
    ok = isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)
    if not ok or not np.isfinite(value) or value < 0 or value != int(value):
        raise SeededGraspError(f"{what} must be a whole number >= 0 (a grasp index), got {value!r}")
    return int(value)


def _dataset_sample(dataset, split: str, i: int, gripper: str | None) -> dict:
    """Grasp ``i`` of ``split`` (of ``gripper``'s grasps when given); the reader checks the range."""
    from seededgrasp.dataset import open_dataset
    from seededgrasp.dataset.reader import GraspIndexError

    reader = open_dataset(dataset).split(split, gripper)
    try:
        return reader.sample(i)
    except GraspIndexError as exc:
        raise SeededGraspError(f"oracle sample (oracle:N, --sample): {exc}") from None
