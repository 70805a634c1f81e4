"""Grasp candidates around an object, in the object frame, before any physics.

Two strategies, picked from the hand's joints: *antipodal* for parallel-jaw hands (every
joint prismatic, e.g. the Panda): a surface point and the point where a ray through the
object leaves it on the other side, the fingers along that pair axis and the approach
perpendicular to it with a random roll; *normal* for multi-finger hands (Robotiq, Allegro):
the approach along minus a (jittered) surface normal, the palm point at a random standoff
from the surface, random roll about the approach. Each candidate draws from its own RNG.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import mujoco
import numpy as np
import trimesh

from seededgrasp.errors import check
from seededgrasp.geometry import matrix_to_quat, quat_to_matrix
from seededgrasp.grasps.convex import ConvexSet, convex_set
from seededgrasp.grippers.gripper import Gripper
from seededgrasp.objects.spec import ObjectSpec


@dataclass(frozen=True)
class CandidateConfig:
    """How candidates are sampled (lengths in m, angles in rad)."""

    standoff: tuple[float, float] = (0.0, 0.015)
    """Normal strategy: palm point this far out from the surface point, uniform."""
    normal_jitter: float = 0.25
    """Normal strategy: the approach deviates from minus the normal by up to this angle."""
    centre_pull: float = 0.5
    """Normal strategy: blend of the approach towards the object's centre (0 = pure normal)."""
    pad_depth: tuple[float, float] = (0.008, 0.03)
    """Antipodal: the pair midpoint lies this far behind the fingertips along the approach."""
    antipodal_cone: float = 0.35
    """Antipodal: the far-side normal is within this angle of the ray (friction cone)."""
    width_margin: float = 0.006
    """Antipodal: the pair width must be at most the opening minus this margin."""
    max_tries: int = 32
    """Draws per candidate before giving up on an antipodal pair."""
    start_attempts: int = 8
    """Fresh draws per candidate while the open hand starts in penetration."""
    backoff_step: float = 0.005
    """A hand that starts in penetration is moved back along its approach in these steps..."""
    backoff_max: float = 0.03
    """...up to this far (antipodal: while the pair stays between the finger pads)."""

    def __post_init__(self) -> None:
        lo, hi = self.standoff
        check(
            0 <= lo <= hi,
            f"standoff must be (low, high) with 0 <= low <= high, got {self.standoff}",
        )
        lo, hi = self.pad_depth
        check(
            0 <= lo <= hi,
            f"pad_depth must be (low, high) with 0 <= low <= high, got {self.pad_depth}",
        )
        check(
            0 <= self.normal_jitter < np.pi / 2,
            f"normal_jitter must be in [0, pi/2) rad, got {self.normal_jitter}",
        )
        check(0 <= self.centre_pull <= 1, f"centre_pull must be in [0, 1], got {self.centre_pull}")
        check(
            0 < self.antipodal_cone < np.pi / 2,
            f"antipodal_cone must be in (0, pi/2) rad, got {self.antipodal_cone}",
        )
        check(self.width_margin >= 0, f"width_margin must be >= 0 m, got {self.width_margin}")
        check(self.max_tries >= 1, f"max_tries must be >= 1, got {self.max_tries}")
        check(self.start_attempts >= 1, f"start_attempts must be >= 1, got {self.start_attempts}")
        check(self.backoff_step > 0, f"backoff_step must be > 0 m, got {self.backoff_step}")
        check(self.backoff_max >= 0, f"backoff_max must be >= 0 m, got {self.backoff_max}")


@dataclass(frozen=True)
class Candidate:
    """A hand pose in the object frame, and how far it may be backed off along its approach."""

    pos: np.ndarray  # (3,)
    quat: np.ndarray  # (4,) w x y z
    max_backoff: float
    approach: np.ndarray  # (3,) unit approach direction, object frame

    def backed_off(self, dist: float) -> tuple[np.ndarray, np.ndarray]:
        return self.pos - self.approach * dist, self.quat


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _perpendicular(v: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to unit ``v``."""
    helper = np.eye(3)[int(np.argmin(np.abs(v)))]
    return _unit(np.cross(v, helper))


def _frame(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Rotation whose columns are ``first``, the part of ``second`` orthogonal to it, and
    their cross product."""
    a = _unit(first)
    b = _unit(second - a * (a @ second))
    return np.stack([a, b, np.cross(a, b)], axis=1)


def _jitter(direction: np.ndarray, angle: float, rng: np.random.Generator) -> np.ndarray:
    """``direction`` tilted by a uniform angle in [0, ``angle``] towards a random side."""
    if angle <= 0:
        return direction
    side = _perpendicular(direction)
    side = quat_to_matrix(_axis_quat(direction, rng.uniform(0, 2 * np.pi))) @ side
    tilt = rng.uniform(0, angle)
    return _unit(np.cos(tilt) * direction + np.sin(tilt) * side)


def _axis_quat(axis: np.ndarray, angle: float) -> np.ndarray:
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * _unit(axis)])


def approach_rotation(hand_axis: np.ndarray, approach: np.ndarray, roll: float = 0.0) -> np.ndarray:
    """Hand rotation taking its approach axis ``hand_axis`` (hand frame) to ``approach``
    (object or world frame), then rolled by ``roll`` about it."""
    A = _unit(np.asarray(hand_axis, np.float64))
    a = _unit(np.asarray(approach, np.float64))
    R = _frame(a, _perpendicular(a)) @ _frame(A, _perpendicular(A)).T
    return quat_to_matrix(_axis_quat(a, roll)) @ R


class HandGeometry:
    """What candidate sampling needs to know about a hand, read from its model and FK."""

    def __init__(self, gripper: Gripper) -> None:
        self.gripper = gripper
        m = gripper.model
        self.approach = gripper.approach_axis
        self.antipodal = bool(np.all(m.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE))

    @cached_property
    def _open_closed(self) -> tuple[dict, dict]:
        g = self.gripper
        return g.fk(g.open_joints), g.fk(g.closed_joints)

    @cached_property
    def finger_axis(self) -> np.ndarray:
        """Parallel jaw: the unit direction the first moving finger opens along."""
        opened, closed = self._open_closed
        best = max(
            self.gripper.body_names[1:],
            key=lambda b: np.linalg.norm(opened[b][:3, 3] - closed[b][:3, 3]),
        )
        axis = _unit(opened[best][:3, 3] - closed[best][:3, 3])
        return _unit(axis - self.approach * (self.approach @ axis))

    @cached_property
    def opening(self) -> float:
        """Parallel jaw: the widest gap between the fingers (from the open surface)."""
        g = self.gripper
        pts = g.surface_points(g.open_joints, 2048, 0)
        proj = pts @ self.finger_axis
        depth = pts @ self.approach
        near_tip = depth > self.tip - 0.02
        left, right = proj[near_tip & (proj > 0)], proj[near_tip & (proj < 0)]
        if len(left) == 0 or len(right) == 0:
            return float(np.ptp(proj))
        return float(left.min() - right.max())

    @cached_property
    def tip(self) -> float:
        """How far the open hand reaches along the approach axis (hand frame)."""
        g = self.gripper
        return float((g.surface_points(g.open_joints, 2048, 0) @ self.approach).max())


class CandidateSampler:
    """Draws hand poses (object frame) for one (gripper, object)."""

    def __init__(
        self,
        gripper: Gripper,
        obj: ObjectSpec,
        cfg: CandidateConfig | None = None,
        convex: ConvexSet | None = None,
    ) -> None:
        self.hand = HandGeometry(gripper)
        self.gripper = gripper
        self.mesh: trimesh.Trimesh = obj.surface
        self.cfg = cfg or CandidateConfig()
        self.convex = convex or convex_set(obj)
        self.centre = np.asarray(obj.collision_mesh.bounds.mean(axis=0))

    @property
    def strategy(self) -> str:
        return "antipodal" if self.hand.antipodal else "normal"

    def _surface_point(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """A uniformly random surface point and its outward face normal."""
        m = self.mesh
        areas = m.area_faces
        face = int(np.searchsorted(np.cumsum(areas), rng.uniform(0, areas.sum())))
        face = min(face, len(areas) - 1)
        a, b = rng.uniform(size=2)
        if a + b > 1:
            a, b = 1 - a, 1 - b
        tri = m.triangles[face]
        p = tri[0] + a * (tri[1] - tri[0]) + b * (tri[2] - tri[0])
        return p, np.asarray(m.face_normals[face])

    def sample(
        self,
        rng: np.random.Generator,
        cone: tuple[np.ndarray, float] | None = None,
        tries: int = 64,
    ) -> Candidate:
        """One hand pose in the object frame. With ``cone = (axis, cos_max)`` the approach is
        drawn (by rejection, up to ``tries`` draws) within that cone: ``approach @ axis >=
        cos_max``; the last draw is returned when none fits."""
        if cone is None:
            return self._sample(rng, None)
        cand = None
        for _ in range(tries):
            cand = self._sample(rng, cone)
            if cand.approach @ cone[0] >= cone[1]:
                return cand
        return cand

    def _sample(self, rng: np.random.Generator, cone) -> Candidate:
        if self.hand.antipodal:
            for _ in range(self.cfg.max_tries):
                pose = self._antipodal(rng, cone)
                if pose is not None:
                    return pose
        return self._normal(rng)

    def _normal(self, rng: np.random.Generator) -> Candidate:
        cfg = self.cfg
        p, n = self._surface_point(rng)
        inward = -n
        to_centre = self.centre - p
        if np.linalg.norm(to_centre) > 1e-6 and cfg.centre_pull > 0:
            blend = (1 - cfg.centre_pull) * inward + cfg.centre_pull * _unit(to_centre)
            if np.linalg.norm(blend) > 1e-6 and blend @ inward > 0:
                inward = _unit(blend)
        approach = _jitter(inward, cfg.normal_jitter, rng)
        roll = rng.uniform(0, 2 * np.pi)
        standoff = rng.uniform(*cfg.standoff)
        R = self._rotation(approach, roll)
        palm_target = p - approach * standoff
        pos = palm_target - R @ self.gripper.palm_point
        return Candidate(pos, matrix_to_quat(R), cfg.backoff_max, approach)

    def _rotation(self, approach: np.ndarray, roll: float) -> np.ndarray:
        return approach_rotation(self.hand.approach, approach, roll)

    def _antipodal(self, rng: np.random.Generator, cone=None) -> Candidate | None:
        cfg, hand = self.cfg, self.hand
        p, n = self._surface_point(rng)
        d = -n
        hit = self.convex.ray_exit(p, d)
        if hit is None:
            return None
        dist, normal = hit
        if dist > hand.opening - cfg.width_margin or normal @ d < np.cos(cfg.antipodal_cone):
            return None
        q = p + d * dist
        mid = (p + q) / 2
        pair = _unit(q - p)
        # approach perpendicular to the pair axis, random roll about it
        side = _perpendicular(pair)
        approach = quat_to_matrix(_axis_quat(pair, rng.uniform(0, 2 * np.pi))) @ side
        if cone is not None:  # the roll about the pair axis that points into the cone
            axis, cos_max = cone
            flat = axis - pair * (pair @ axis)
            if np.linalg.norm(flat) < 1e-6 or np.linalg.norm(flat) < cos_max:
                return None  # no approach perpendicular to this pair fits the cone
            centre = _unit(flat)
            spread = np.arccos(np.clip(cos_max / np.linalg.norm(flat), -1.0, 1.0))
            approach = quat_to_matrix(_axis_quat(pair, rng.uniform(-spread, spread))) @ centre
        if rng.uniform() < 0.5:
            pair = -pair  # which finger takes which side
        hand_frame = _frame(hand.approach, hand.finger_axis)
        target = _frame(approach, pair)
        R = target @ hand_frame.T
        inset = rng.uniform(*cfg.pad_depth)
        pos = mid - R @ (hand.approach * (hand.tip - inset))
        room = min(cfg.backoff_max, max(0.0, inset - cfg.pad_depth[0]))
        return Candidate(pos, matrix_to_quat(R), room, approach)
