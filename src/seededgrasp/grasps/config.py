"""Named settings of grasp synthesis, the 6-axis physics filter and the in-scene transfer.

The defaults are the method's numbers (transfer thresholds) and MGG's test settings (six
axis tests, 2 cm tolerance); every one can be overridden (recipes, CLI flags).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from seededgrasp.errors import check

# The six axis tests in MGG's order (its AxesForces test pushes the object along -x, +x, -y,
# +y, -z, +z of the object frame, one sixth of the test time each). Stored flags use it.
AXES: tuple[str, ...] = ("-x", "+x", "-y", "+y", "-z", "+z")
AXIS_VECTORS: dict[str, tuple[int, int, int]] = {
    "-x": (-1, 0, 0),
    "+x": (1, 0, 0),
    "-y": (0, -1, 0),
    "+y": (0, 1, 0),
    "-z": (0, 0, -1),
    "+z": (0, 0, 1),
}
"""The unit direction of each axis test, in :data:`AXES` order (object frame)."""


@dataclass(frozen=True)
class SynthesisConfig:
    """Mid-air grasp synthesis and the MGG-style physics filter, per (object, gripper)."""

    per_object: int = 200
    """Candidate grasps synthesized per object (all are stored, with their filter flags)."""
    axis_test_duration: float = 1.0
    """Seconds the object is pulled along each of the six axes."""
    axis_acceleration: float = 9.81
    """Acceleration (m/s^2) applied to the object along each test axis (gravity)."""
    axis_tolerance: float = 0.02
    """A test fails once the object moved more than this (m) relative to the hand (MGG: 2 cm)."""
    contact_settle_time: float = 0.5
    """Seconds allowed for the fingers to close before the tests start."""
    scene_prior: float = 0.0
    """Scene-aware approach prior: this fraction of candidates approaches from inside the
    feasible cone of one of the object's resting poses in the dataset's scenes (the rest is
    uniform). 0 = off (plain MGG-style synthesis); the dataset recipes use 0.8."""
    prior_min_angle: float = 0.5
    """Prior cone: approaches at least this far (rad) below horizontal (the transfer check)..."""
    prior_margin: float = 0.1
    """...plus this margin (rad), so jitter at transfer time stays feasible."""
    prior_clearance: float = 0.005
    """Prior candidates: a closed hand whose lowest point lies below this height (m) over the
    resting pose's table plane is redrawn before the axis tests (the transfer's clearance)."""
    prior_redraws: int = 4
    """Prior candidates: at most this many closings per grasp to meet ``prior_clearance``."""

    def __post_init__(self) -> None:
        check(self.per_object >= 1, f"per_object must be >= 1, got {self.per_object}")
        check(
            self.axis_test_duration > 0,
            f"axis_test_duration must be > 0 s, got {self.axis_test_duration}",
        )
        check(
            self.axis_acceleration > 0,
            f"axis_acceleration must be > 0 m/s^2, got {self.axis_acceleration}",
        )
        check(self.axis_tolerance > 0, f"axis_tolerance must be > 0 m, got {self.axis_tolerance}")
        check(
            self.contact_settle_time > 0,
            f"contact_settle_time must be > 0 s, got {self.contact_settle_time}",
        )
        check(
            0.0 <= self.scene_prior <= 1.0, f"scene_prior must be in [0, 1], got {self.scene_prior}"
        )
        check(
            0.0 <= self.prior_min_angle + self.prior_margin < math.pi / 2,
            f"prior_min_angle + prior_margin must be in [0, pi/2) rad, got "
            f"{self.prior_min_angle} + {self.prior_margin}",
        )
        check(self.prior_redraws >= 1, f"prior_redraws must be >= 1, got {self.prior_redraws}")


@dataclass(frozen=True)
class TransferConfig:
    """Which mid-air grasps survive the move into a cluttered scene (the method's filter)."""

    approach_min_angle: float = 0.5
    """The approach direction must point down at least this much (rad) below horizontal."""
    table_clearance: float = 0.005
    """Every gripper link stays at least this high (m) above the table (0.5 cm)."""
    max_penetration: float = 0.010
    """The gripper may penetrate an object by at most this much (m) (10 mm)."""
    seeds_per_grasp: int = 8
    """Ground-truth seeds: scene-cloud points on the target object nearest the palm centre."""

    def __post_init__(self) -> None:
        check(
            0.0 <= self.approach_min_angle <= math.pi / 2,
            f"approach_min_angle must be in [0, pi/2] rad, got {self.approach_min_angle}",
        )
        check(
            self.table_clearance >= 0, f"table_clearance must be >= 0 m, got {self.table_clearance}"
        )
        check(
            self.max_penetration >= 0, f"max_penetration must be >= 0 m, got {self.max_penetration}"
        )
        check(
            self.seeds_per_grasp >= 1, f"seeds_per_grasp must be >= 1, got {self.seeds_per_grasp}"
        )
