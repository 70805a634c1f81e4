"""One compiled MuJoCo world per (scene, gripper): the lift test and the transfer's contact check.

The scene's own world (table plus objects ``obj0..`` at their settled poses, with the
contact settings they settled in) gets the floating hand of :mod:`seededgrasp.grippers.sim`;
it is compiled once and every trial starts from ``mj_resetData``, so a trial's outcome does
not depend on the trials before it.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from seededgrasp.grippers import attach_floating, load
from seededgrasp.grippers.gripper import Gripper
from seededgrasp.scenes.drop import body_name

HAND_PREFIX = "hand/"
PARK_HEIGHT = 1.5
"""Where the hand waits (m above the table) between trials: far from everything."""


@dataclass(frozen=True)
class Grasp:
    """A grasp to test: palm point (3,) and hand orientation (w x y z) in the world, joints."""

    palm_pos: np.ndarray
    quat: np.ndarray
    joints: np.ndarray

    @classmethod
    def from_rotation(cls, palm_pos, rotation, joints) -> Grasp:
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, np.ascontiguousarray(rotation, np.float64).ravel())
        return cls(np.asarray(palm_pos, np.float64), q, np.asarray(joints, np.float64))

    def to_json(self) -> dict:
        return {
            "palm_pos": self.palm_pos.tolist(),
            "quat": self.quat.tolist(),
            "joints": self.joints.tolist(),
        }


def quat_rotate(quat: np.ndarray, v: np.ndarray) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, np.asarray(v, np.float64), np.asarray(quat, np.float64))
    return out


class HandWorld:
    """The scene's world with a floating ``gripper``; places hands and reads contacts."""

    def __init__(self, scene, gripper: str | Gripper, objects=None) -> None:
        self.scene = scene
        self.gripper = load(gripper) if isinstance(gripper, str) else gripper
        spec = scene.build_world(objects=objects)
        self.hand = attach_floating(self.gripper, spec, HAND_PREFIX, pos=(0.0, 0.0, PARK_HEIGHT))
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.object_bodies = np.array(
            [m.body(body_name(i)).id for i in range(len(scene.objects))], np.int64
        )
        self.table_geom = int(m.geom("table").id)
        ids = self.hand.bind(m)
        self.hand_bodies = np.asarray(ids["bodies"], np.int64)
        self.base_body = int(m.body(self.hand.base).id)
        self.mocap = int(ids["mocap"])
        self._is_hand = np.zeros(m.nbody, bool)
        self._is_hand[self.hand_bodies] = True
        self._label_of_body = np.full(m.nbody, -1, np.int64)
        self._label_of_body[self.object_bodies] = np.arange(len(self.object_bodies))
        self._object_geoms = np.flatnonzero(np.isin(m.geom_bodyid, self.object_bodies))

    def set_object_contact(self, solref, solimp) -> None:
        """Give every scene object's geoms this contact (priority over the hand's), e.g. the
        mid-air filter's stiff contact, so that a squeezing hand meets the same physics."""
        m, geoms = self.model, self._object_geoms
        m.geom_priority[geoms] = 1
        m.geom_solref[geoms] = np.asarray(solref, np.float64)
        m.geom_solimp[geoms] = [*solimp, 0.5, 2.0]

    # placing -------------------------------------------------------------------------
    def hand_origin(self, grasp: Grasp) -> np.ndarray:
        """The hand frame's origin for a grasp given by its palm point."""
        return grasp.palm_pos - quat_rotate(grasp.quat, self.gripper.palm_point)

    def place(self, grasp: Grasp, joints: np.ndarray) -> None:
        """Reset the world and put the hand at ``grasp`` with ``joints`` (at rest)."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        q = np.asarray(grasp.quat, np.float64)
        self.hand.set_pose(m, d, self.hand_origin(grasp), q / np.linalg.norm(q))
        lo, hi = self.gripper.joint_limits.T
        self.hand.set_joints(m, d, np.clip(np.asarray(joints, np.float64), lo, hi))
        mujoco.mj_forward(m, d)

    # contacts ------------------------------------------------------------------------
    def _hand_contacts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Contacts between a hand geom and a non-hand geom: (other geom, other body, dist)."""
        d, m = self.data, self.model
        n = d.ncon
        if n == 0:
            e = np.zeros(0, np.int64)
            return e, e, np.zeros(0)
        geoms = d.contact.geom[:n]
        bodies = m.geom_bodyid[geoms]
        hand = self._is_hand[bodies]
        pair = hand[:, 0] ^ hand[:, 1]
        other_col = np.where(hand[:, 0], 1, 0)[pair]
        idx = np.flatnonzero(pair)
        other_geom = geoms[idx, other_col]
        return other_geom, m.geom_bodyid[other_geom], d.contact.dist[:n][idx]

    def penetration(self) -> tuple[float, str]:
        """Deepest hand penetration (m, >= 0) now and into what (``table``, an object id)."""
        geom, body, dist = self._hand_contacts()
        if len(dist) == 0 or dist.min() >= 0:
            return 0.0, ""
        k = int(np.argmin(dist))
        if geom[k] == self.table_geom:
            what = "table"
        else:
            label = self._label_of_body[body[k]]
            what = self.scene.objects[label].id if label >= 0 else self.model.body(body[k]).name
        return float(-dist[k]), what

    def touched_labels(self) -> list[int]:
        """Scene object labels the hand touches now."""
        _, body, _ = self._hand_contacts()
        labels = self._label_of_body[body]
        return sorted({int(x) for x in labels if x >= 0})

    def touches_table(self, label: int) -> bool:
        """Whether object ``label`` touches the table now."""
        d, m = self.data, self.model
        n = d.ncon
        if n == 0:
            return False
        geoms = d.contact.geom[:n]
        b = self.object_bodies[label]
        on_table = geoms == self.table_geom
        on_obj = m.geom_bodyid[geoms] == b
        return bool(((on_table[:, 0] & on_obj[:, 1]) | (on_table[:, 1] & on_obj[:, 0])).any())

    def object_positions(self) -> np.ndarray:
        """(K, 3) centres of mass of the scene objects now."""
        return self.data.xipos[self.object_bodies].copy()

    def object_in_hand(self, label: int) -> np.ndarray:
        """Position of object ``label``'s centre of mass in the hand base frame."""
        d = self.data
        R = d.xmat[self.base_body].reshape(3, 3)
        return R.T @ (d.xipos[self.object_bodies[label]] - d.xpos[self.base_body])

    def object_mass(self, label: int) -> float:
        return float(self.model.body_subtreemass[self.object_bodies[label]])
