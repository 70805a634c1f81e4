"""Seeds for evaluation trials: the ``oracle`` seed and any ``seededgrasp.seeders`` seeder.

``oracle`` is a ground-truth seed: one of the 8 seed indices of a dataset in-scene grasp of
the target (the same rule as the seeders package's oracle, drawn here from the trial's own
RNG). Every other spec (``label``, ``vlm:...``, ``pixel:...``) goes to
``seededgrasp.seeders.get(spec).seed(scene, instruction, gripper, rng)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class SeedChoice:
    """The seed of one trial: cloud index and point, the label it lands on, who chose it."""

    index: int
    point: np.ndarray
    label: int
    seeder: str
    pixel: tuple[float, float] | None = None
    raw: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "point": np.asarray(self.point).tolist(),
            "label": self.label,
            "seeder": self.seeder,
            "pixel": list(self.pixel) if self.pixel is not None else None,
        }


def from_index(scene, index: int, seeder: str) -> SeedChoice:
    """The seed at cloud point ``index`` of ``scene``."""
    return SeedChoice(
        int(index), np.asarray(scene.points[index], np.float64), int(scene.labels[index]), seeder
    )


def oracle_seed(scene, seed_rows: np.ndarray, rng: np.random.Generator) -> SeedChoice | None:
    """One of the seeds of a uniformly drawn grasp: ``seed_rows`` is (M, 8) cloud indices."""
    seed_rows = np.asarray(seed_rows)
    if seed_rows.size == 0:
        return None
    row = seed_rows[int(rng.integers(len(seed_rows)))]
    return from_index(scene, int(row[int(rng.integers(len(row)))]), "oracle")


_seeders: dict[str, Any] = {}


def external_seeder(spec: str):
    """``seededgrasp.seeders.get(spec)``, made once per process (a VLM client is reused)."""
    if spec not in _seeders:
        from seededgrasp.seeders import get

        _seeders[spec] = get(spec)
    return _seeders[spec]


def choose_seed(
    spec: str,
    scene,
    instruction: str,
    gripper: str,
    seed_rows: np.ndarray,
    rng: np.random.Generator,
) -> SeedChoice | None:
    """The trial's seed from seeder ``spec``; ``None`` when the oracle has no grasp rows."""
    if spec == "oracle":
        return oracle_seed(scene, seed_rows, rng)
    s = external_seeder(spec).seed(scene, instruction, gripper=gripper, rng=rng)
    index = int(s.index)
    label = int(getattr(s, "label", scene.labels[index]))
    pixel = getattr(s, "pixel", None)
    return SeedChoice(
        index,
        np.asarray(s.point, np.float64),
        label,
        str(getattr(s, "seeder", spec)),
        tuple(float(v) for v in pixel) if pixel is not None else None,
        getattr(s, "raw", None),
    )
