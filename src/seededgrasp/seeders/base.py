"""The seeder interface: a ``Seed`` (where to grasp) and ``Seeder.seed(scene, instruction)``.

Every seeder ends in the same place: a cloud point of the scene (``index``/``point``), its
object label, and the BEV pixel (y, x in 0..1000) it corresponds to, plus a record of what
made it (``seeder``) and, for VLMs, the raw answer. Predict and evaluation only see this.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from seededgrasp.errors import SeededGraspError
from seededgrasp.labels import TABLE

OFF_OBJECT = "seed off every object"
"""How every refusal of a seed that lands on no object begins."""


@dataclass
class Seed:
    """A seed point on a scene: ``pixel`` (y, x) in 0..1000 of the BEV image (None when the
    point is not seen by the BEV camera), the cloud ``point`` (3,) and its ``index``, the
    object ``label`` (-1 = table), the object's ``object`` id and ``object_name``, what made
    it (``seeder``), the raw VLM answer (``raw``) and an ``explanation``."""

    pixel: tuple[float, float] | None
    point: np.ndarray
    index: int
    label: int
    object: str | None
    object_name: str | None
    seeder: str
    raw: str | None = None
    explanation: str = ""
    distance: float = 0.0  # m, from the chosen location to the snapped cloud point

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (lists and plain numbers)."""
        return {
            "pixel": None if self.pixel is None else [float(v) for v in self.pixel],
            "point": [float(v) for v in np.asarray(self.point).reshape(3)],
            "index": int(self.index),
            "label": int(self.label),
            "object": self.object,
            "object_name": self.object_name,
            "seeder": self.seeder,
            "raw": self.raw,
            "explanation": self.explanation,
            "distance": float(self.distance),
        }


class Seeder(ABC):
    """Chooses a seed point on a scene for an instruction. ``name`` says what it is."""

    name: str = "seeder"

    @abstractmethod
    def seed(
        self,
        scene,
        instruction: str,
        gripper: str | None = None,
        rng: np.random.Generator | None = None,
    ) -> Seed:
        """The seed for ``instruction`` on ``scene`` (``gripper`` and ``rng`` if it uses them)."""

    def seed_many(
        self,
        scenes: Sequence,
        instructions: Sequence[str],
        gripper: str | None = None,
        rng: np.random.Generator | None = None,
    ) -> list[Seed]:
        """One seed per (scene, instruction); VLM seeders send them in one request."""
        _check_batch(scenes, instructions)
        return [self.seed(s, t, gripper, rng) for s, t in zip(scenes, instructions, strict=True)]

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


def _check_batch(scenes: Sequence, instructions: Sequence[str]) -> None:
    if len(scenes) != len(instructions):
        raise SeededGraspError(
            f"seed_many got {len(scenes)} scene(s) but {len(instructions)} "
            "instruction(s); give one instruction per scene"
        )
    if not scenes:
        raise SeededGraspError("seed_many needs at least one scene")


def make_seed(
    scene,
    index: int,
    seeder: str,
    *,
    pixel: tuple[float, float] | None = None,
    raw: str | None = None,
    explanation: str = "",
    distance: float = 0.0,
) -> Seed:
    """A Seed on cloud point ``index`` of ``scene``; ``pixel`` defaults to its BEV projection."""
    point = np.asarray(scene.points[index], np.float64)
    label = int(scene.labels[index])
    if pixel is None:
        pixel = bev_pixel(scene, point)
    obj = scene.object_of(label) if label != TABLE else None
    return Seed(
        pixel,
        point,
        int(index),
        label,
        obj.id if obj else None,
        obj.name if obj else None,
        seeder,
        raw,
        explanation,
        float(distance),
    )


def bev_pixel(scene, point: np.ndarray) -> tuple[float, float] | None:
    """The BEV (y, x) of ``point`` in 0..1000, or None when it falls outside the image."""
    try:
        y, x = scene.point_to_pixel(np.asarray(point, np.float64))
    except SeededGraspError:
        return None
    if not (0.0 <= y <= 1000.0 and 0.0 <= x <= 1000.0):
        return None
    return float(y), float(x)


def object_at_pixel(scene, y: float, x: float) -> int:
    """The label the BEV segmentation shows at (y, x): object index, -1 table, -2 nothing."""
    from seededgrasp.perception.pixels import pixel_index

    h, w = scene.bev_labels.shape
    row, col = pixel_index(y, x, h, w)
    return int(scene.bev_labels[row, col])
