"""The per-grasp arrays grasp synthesis and transfer make: name, dtype and shape after the
row axis. The dataset stores each kind as a shard (:mod:`seededgrasp.dataset.schema`)."""

from __future__ import annotations

from dataclasses import dataclass

from seededgrasp.grasps.config import AXES


@dataclass(frozen=True)
class Field:
    """One stored array: dtype and shape after the row axis (``"J"`` = gripper joint count)."""

    dtype: str
    tail: tuple[int | str, ...] = ()


MIDAIR_FIELDS: dict[str, Field] = {
    "pose": Field("float64", (7,)),  # hand in the object frame: x y z qw qx qy qz
    "joints": Field("float64", ("J",)),  # closed joints, the gripper's canonical order
    "axis_pass": Field("bool", (len(AXES),)),  # the six axis tests, in AXES order
    "passed": Field("bool", ()),  # passed the physics filter (all six tests)
}

INSCENE_FIELDS: dict[str, Field] = {
    "object_index": Field("int16", ()),  # target object's index in the scene's object list
    "palm_pos": Field("float64", (3,)),  # palm point, world frame (m)
    "quat": Field("float64", (4,)),  # hand orientation, world frame, w x y z
    "joints": Field("float64", ("J",)),
    "approach_angle": Field("float32", ()),  # rad below horizontal (>= approach_min_angle)
    "min_link_height": Field("float32", ()),  # m above the table (>= table_clearance)
    "max_penetration": Field("float32", ()),  # m into any object (<= max_penetration)
    "seeds": Field("int32", ("S",)),  # indices into the scene cloud (S = seeds_per_grasp)
}
