"""Closing a hand on a free object in mid-air and MGG's 6-axis physics test, in MuJoCo.

One world per (gripper, object), compiled once: no table, gravity off, the object on a free
joint at the origin (world frame = object frame at the start), the hand floating on its
mocap weld. A trial resets the state, places the open hand, rejects it if it starts in
penetration, closes it with :func:`seededgrasp.grippers.close_fingers` (``transfer_close_dir``,
contact threshold) and then, from the same closed state each time, pulls the object along
-x, +x, -y, +y, -z, +z of its frame with a uniform acceleration (gravity, applied to the
object only: the hand has gravity compensation) for a fixed time. A test fails once the
object moved more than a tolerance (translation or rotation) relative to the hand.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from seededgrasp.errors import check
from seededgrasp.geometry import matrix_to_quat
from seededgrasp.grasps.config import AXES, AXIS_VECTORS, SynthesisConfig
from seededgrasp.grippers import attach_floating, close_fingers
from seededgrasp.grippers.gripper import Gripper
from seededgrasp.objects import ObjectSpec, add_object
from seededgrasp.sim import SimSettings, new_world

OBJECT_BODY = "object"


@dataclass(frozen=True)
class FilterConfig:
    """Physics settings of the closing and the axis tests beyond :class:`SynthesisConfig`."""

    rotation_tolerance: float = 0.3
    """A test fails once the object turned more than this (rad) relative to the hand."""
    start_penetration: float = 0.001
    """The open hand may touch the object at the start by at most this depth (m)."""
    close_speed: float = 1.0
    """Finger target speed, in joint ranges per second times |transfer_close_dir|."""
    squeeze_time: float = 0.2
    """Seconds of squeezing after the contact threshold is met."""
    check_every: float = 0.05
    """Seconds between displacement checks during a test (a failed test stops early)."""
    object_solref: tuple[float, float] = (0.004, 1.0)
    """Contact solref of the object's geoms (they take priority over the hand's): stiff
    contacts, so that a squeezing hand sinks at most ~1 mm into the object instead of the
    1-2 cm MuJoCo's soft defaults give, and the stored closed grasp is near penetration-free."""
    object_solimp: tuple[float, float, float] = (0.95, 0.99, 0.001)
    """Contact solimp of the object's geoms (see ``object_solref``)."""
    hold_object: bool = True
    """Weld the object in place while the fingers close, then release it (the brief's
    "object fixed then released"): the grasp forms where it was sampled instead of the
    fingers dragging the free object into the palm (a power grasp every time)."""
    release_time: float = 0.1
    """Seconds (gravity off) after the release before the relative pose is recorded."""

    def __post_init__(self) -> None:
        check(
            self.rotation_tolerance > 0,
            f"rotation_tolerance must be > 0 rad, got {self.rotation_tolerance}",
        )
        check(
            self.start_penetration >= 0,
            f"start_penetration must be >= 0 m, got {self.start_penetration}",
        )
        check(self.close_speed > 0, f"close_speed must be > 0, got {self.close_speed}")
        check(self.squeeze_time >= 0, f"squeeze_time must be >= 0 s, got {self.squeeze_time}")
        check(self.check_every > 0, f"check_every must be > 0 s, got {self.check_every}")
        check(self.release_time >= 0, f"release_time must be >= 0 s, got {self.release_time}")
        check(
            self.object_solref[0] > 0,
            f"object_solref time constant must be > 0 s, got {self.object_solref}",
        )
        check(
            len(self.object_solimp) == 3 and 0 < self.object_solimp[0] <= self.object_solimp[1] < 1,
            f"object_solimp must be (dmin, dmax, width) with 0 < dmin <= dmax < 1, got "
            f"{self.object_solimp}",
        )


@dataclass
class Trial:
    """Outcome of one candidate: where the hand ended relative to the object, and the tests."""

    started: bool
    """False: the open hand penetrated the object at its start pose (not simulated)."""
    closed: bool
    """The contact threshold was met after closing."""
    pose: np.ndarray
    """(7,) hand in the object frame after closing: x y z qw qx qy qz."""
    joints: np.ndarray
    """(J,) finger joints after closing (our order)."""
    axis_pass: np.ndarray = field(default_factory=lambda: np.zeros(len(AXES), bool))
    steps: int = 0

    @property
    def passed(self) -> bool:
        return bool(self.axis_pass.all())


def _relative(model: mujoco.MjModel, data: mujoco.MjData, a: int, b: int) -> np.ndarray:
    """4x4 pose of body ``b`` in the frame of body ``a``."""
    Ta, Tb = np.eye(4), np.eye(4)
    Ta[:3, :3], Ta[:3, 3] = data.xmat[a].reshape(3, 3), data.xpos[a]
    Tb[:3, :3], Tb[:3, 3] = data.xmat[b].reshape(3, 3), data.xpos[b]
    return np.linalg.inv(Ta) @ Tb


def _angle(R: np.ndarray) -> float:
    return float(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0)))


class GraspSim:
    """A compiled mid-air world for one (gripper, object); runs trials on it."""

    def __init__(
        self,
        gripper: Gripper,
        obj: ObjectSpec,
        synthesis: SynthesisConfig | None = None,
        cfg: FilterConfig | None = None,
    ) -> None:
        self.gripper = gripper
        self.obj = obj
        self.synthesis = synthesis or SynthesisConfig()
        self.cfg = cfg or FilterConfig()
        world = new_world(SimSettings(gravity=(0.0, 0.0, 0.0)), table=False)
        body = add_object(world, obj, OBJECT_BODY)
        for geom in body.geoms:
            geom.priority = 1
            geom.solref = list(self.cfg.object_solref)
            geom.solimp = [*self.cfg.object_solimp, 0.5, 2.0]
        self.hand = attach_floating(gripper, world, "hand/", pos=(0.0, 0.0, 0.5))
        if self.cfg.hold_object:
            weld = world.add_equality(
                name="object_hold",
                type=mujoco.mjtEq.mjEQ_WELD,
                objtype=mujoco.mjtObj.mjOBJ_BODY,
                name1=OBJECT_BODY,
                name2="world",
            )
            wd = np.zeros(len(weld.data))
            wd[6], wd[10] = 1.0, 1.0  # anchor 0, relative pose identity (object at origin)
            weld.data = wd
        self.model = world.compile()
        self.model.opt.gravity[:] = 0.0
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.object_body = m.body(OBJECT_BODY).id
        self.base_body = m.body(self.hand.base).id
        self.object_qpos = int(m.jnt_qposadr[m.joint(f"{OBJECT_BODY}_free").id])
        self._hold = m.equality("object_hold").id if self.cfg.hold_object else None
        ids = self.hand.bind(m)
        self._hand_bodies = set(int(b) for b in ids["bodies"])
        self._state_spec = mujoco.mjtState.mjSTATE_INTEGRATION

    def _reset(self, pos: np.ndarray, quat: np.ndarray) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        m.opt.gravity[:] = 0.0
        if self._hold is not None:
            d.eq_active[self._hold] = 1
        a = self.object_qpos
        d.qpos[a : a + 3] = 0.0
        d.qpos[a + 3 : a + 7] = (1.0, 0.0, 0.0, 0.0)
        self.hand.set_pose(m, d, pos, quat)
        self.hand.set_joints(m, d, self.gripper.open_joints)
        mujoco.mj_forward(m, d)

    def start_penetration(self) -> float:
        """Deepest contact (m, >= 0) between hand and object in the current state."""
        m, d = self.model, self.data
        n = d.ncon
        if n == 0:
            return 0.0
        geoms = d.contact.geom[:n]
        bodies = m.geom_bodyid[geoms]
        hand = np.isin(bodies, list(self._hand_bodies))
        obj = bodies == self.object_body
        pair = (hand[:, 0] & obj[:, 1]) | (hand[:, 1] & obj[:, 0])
        if not pair.any():
            return 0.0
        return float(max(0.0, -d.contact.dist[:n][pair].min()))

    def starts_free(self, pos: np.ndarray, quat: np.ndarray) -> bool:
        """The open hand at ``pos``/``quat`` (object frame) does not penetrate the object."""
        self._reset(pos, quat)
        return self.start_penetration() <= self.cfg.start_penetration

    def close(self, pos: np.ndarray, quat: np.ndarray) -> Trial:
        """Place the open hand and close it; the tests are not run yet."""
        g = self.gripper
        if not self.starts_free(pos, quat):
            return Trial(False, False, np.concatenate([pos, quat]), g.open_joints.copy())
        res = close_fingers(
            self.model,
            self.data,
            self.hand,
            [self.object_body],
            speed=self.cfg.close_speed,
            max_time=self.synthesis.contact_settle_time,
            squeeze_time=self.cfg.squeeze_time,
        )
        steps = res.steps
        if self._hold is not None:
            self.data.eq_active[self._hold] = 0
            k = int(round(self.cfg.release_time / self.model.opt.timestep))
            mujoco.mj_step(self.model, self.data, nstep=max(k, 1))
            steps += k
        T = _relative(self.model, self.data, self.object_body, self.base_body)
        pose = np.concatenate([T[:3, 3], matrix_to_quat(T[:3, :3])])
        joints = self.hand.joints_of(self.data, self.model)
        return Trial(True, bool(res.ready), pose, joints, steps=steps)

    def axis_tests(self) -> tuple[np.ndarray, int]:
        """Run the six tests from the current (closed) state; returns flags and steps."""
        m, d, s = self.model, self.data, self.synthesis
        if self._hold is not None:
            d.eq_active[self._hold] = 0  # the tests always run on a free object
        size = mujoco.mj_stateSize(m, self._state_spec)
        state = np.empty(size)
        mujoco.mj_getState(m, d, state, self._state_spec)
        R_obj = d.xmat[self.object_body].reshape(3, 3).copy()
        ref = _relative(m, d, self.base_body, self.object_body)
        every = max(1, int(round(self.cfg.check_every / m.opt.timestep)))
        total = max(1, int(round(s.axis_test_duration / m.opt.timestep)))
        flags = np.zeros(len(AXES), dtype=bool)
        steps = 0
        for i, axis in enumerate(AXES):
            mujoco.mj_setState(m, d, state, self._state_spec)
            m.opt.gravity[:] = R_obj @ np.asarray(AXIS_VECTORS[axis], float) * s.axis_acceleration
            ok, done = True, 0
            while done < total:
                k = min(every, total - done)
                mujoco.mj_step(m, d, nstep=k)
                done += k
                if not np.isfinite(d.qpos).all():
                    ok = False
                    break
                T = np.linalg.inv(ref) @ _relative(m, d, self.base_body, self.object_body)
                if (
                    np.linalg.norm(T[:3, 3]) > s.axis_tolerance
                    or _angle(T[:3, :3]) > self.cfg.rotation_tolerance
                ):
                    ok = False
                    break
            flags[i] = ok
            steps += done
        m.opt.gravity[:] = 0.0
        mujoco.mj_setState(m, d, state, self._state_spec)
        return flags, steps

    def trial(self, pos: np.ndarray, quat: np.ndarray) -> Trial:
        """Close the hand from ``pos``/``quat`` (object frame) and run the six axis tests."""
        t = self.close(pos, quat)
        if t.started and t.closed:
            t.axis_pass, steps = self.axis_tests()
            t.steps += steps
        return t
