"""Pluggable grasp tests: ``lift`` (the method's, default) and ``disturbance`` (six forces).

A protocol runs one grasp on an :class:`~seededgrasp.grasps.world.HandWorld` and says
whether it held the target object and, if not, why (one of :data:`FAILURE_KINDS`).
``protocol.params()`` is written into every report.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Protocol

import mujoco
import numpy as np

from seededgrasp.evaluation.config import DisturbanceConfig, LiftConfig
from seededgrasp.grasps.config import AXIS_VECTORS
from seededgrasp.grasps.world import Grasp, HandWorld
from seededgrasp.grippers import close_fingers
from seededgrasp.registry import Registry

FAILURE_KINDS = (
    "initial_penetration",  # the placed hand is deeper than max_penetration in something
    "no_contact",  # after closing, the hand touches no object
    "slipped_during_lift",  # the target is not in the hand, lifted, after the hold
    "wrong_object_lifted",  # another object came up in the hand instead of the target
    "moved_under_force",  # disturbance only: the target moved > tolerance under a force
    "unstable",  # the simulation diverged (non-finite state)
)


@dataclass
class Outcome:
    """The result of one grasp test; ``details`` holds measured values for the record."""

    success: bool
    failure: str | None
    details: dict[str, Any] = field(default_factory=dict)


class GraspProtocol(Protocol):
    name: str

    def params(self) -> dict[str, Any]: ...

    def run(self, world: HandWorld, grasp: Grasp, target: int) -> Outcome: ...


def _min_jerk(s: float) -> float:
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def _finite(data: mujoco.MjData) -> bool:
    return bool(np.isfinite(data.qpos).all())


class LiftProtocol:
    """Place (pre-grasp joints), reject penetration, close until contact, lift, hold, check."""

    name = "lift"

    def __init__(self, cfg: LiftConfig | None = None) -> None:
        self.cfg = cfg or LiftConfig()

    def params(self) -> dict[str, Any]:
        return {"name": self.name, **dataclasses.asdict(self.cfg)}

    def run(self, world: HandWorld, grasp: Grasp, target: int) -> Outcome:
        cfg, m, d = self.cfg, world.model, world.data
        g = world.gripper
        pre = grasp.joints if cfg.pregrasp == "grasp" else g.open_joints
        world.set_object_contact(cfg.object_solref, cfg.object_solimp)
        world.place(grasp, pre)
        depth, into = world.penetration()
        info: dict[str, Any] = {"penetration": depth, "penetrated": into}
        if depth > cfg.max_penetration:
            return Outcome(False, "initial_penetration", info)
        start = world.object_positions()
        res = close_fingers(
            m,
            d,
            world.hand,
            world.object_bodies.tolist(),
            speed=cfg.close_speed,
            max_time=cfg.close_time,
            squeeze_time=cfg.squeeze_time,
        )
        if not _finite(d):
            return Outcome(False, "unstable", info)
        touched = world.touched_labels()
        info.update(
            contact_links=len(res.touching),
            ready=bool(res.ready),
            touched_after_close=touched,
            closed_joints=res.joints.tolist(),
        )
        if not touched:
            return Outcome(False, "no_contact", info)
        top = d.mocap_pos[world.mocap].copy()
        n = max(1, int(round(cfg.lift_time / m.opt.timestep)))
        for i in range(1, n + 1):
            d.mocap_pos[world.mocap] = top + (0.0, 0.0, cfg.lift_height * _min_jerk(i / n))
            mujoco.mj_step(m, d)
        mujoco.mj_step(m, d, nstep=max(0, int(round(cfg.hold_time / m.opt.timestep))))
        if not _finite(d):
            return Outcome(False, "unstable", info)
        mujoco.mj_forward(m, d)
        rise = world.object_positions()[:, 2] - start[:, 2]
        touched = world.touched_labels()
        need = cfg.lift_height - cfg.height_tolerance
        info.update(rise=float(rise[target]), touched_after_lift=touched, sim_time=float(d.time))
        if target in touched and rise[target] >= need and not world.touches_table(target):
            return Outcome(True, None, info)
        others = [k for k in touched if k != target and rise[k] >= need]
        info["lifted_instead"] = [world.scene.objects[k].id for k in others]
        return Outcome(False, "wrong_object_lifted" if others else "slipped_during_lift", info)


class DisturbanceProtocol:
    """The lift test, then from the lifted state six forces of half the object's weight."""

    name = "disturbance"

    def __init__(
        self, cfg: DisturbanceConfig | None = None, lift: LiftConfig | None = None
    ) -> None:
        self.cfg = cfg or DisturbanceConfig()
        self.lift = LiftProtocol(lift)

    def params(self) -> dict[str, Any]:
        return {"name": self.name, **dataclasses.asdict(self.cfg), "lift": self.lift.params()}

    def run(self, world: HandWorld, grasp: Grasp, target: int) -> Outcome:
        out = self.lift.run(world, grasp, target)
        if not out.success:
            return out
        cfg, m, d = self.cfg, world.model, world.data
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.empty(mujoco.mj_stateSize(m, spec))
        mujoco.mj_getState(m, d, state, spec)
        body = int(world.object_bodies[target])
        weight = world.object_mass(target) * float(np.linalg.norm(m.opt.gravity))
        every = max(1, int(round(cfg.check_every / m.opt.timestep)))
        total = max(1, int(round(cfg.force_time / m.opt.timestep)))
        passed: dict[str, bool] = {}
        moved: dict[str, float] = {}
        for name, direction in AXIS_VECTORS.items():
            mujoco.mj_setState(m, d, state, spec)
            mujoco.mj_forward(m, d)
            ref = world.object_in_hand(target)
            d.xfrc_applied[body, :3] = cfg.force_fraction * weight * np.asarray(direction, float)
            done, worst, ok = 0, 0.0, True
            while done < total:
                k = min(every, total - done)
                mujoco.mj_step(m, d, nstep=k)
                done += k
                if not _finite(d):
                    ok, worst = False, float("inf")
                    break
                worst = max(worst, float(np.linalg.norm(world.object_in_hand(target) - ref)))
                if worst > cfg.tolerance:
                    ok = False
                    break
            d.xfrc_applied[body] = 0.0
            passed[name], moved[name] = ok, worst
        out.details.update(
            force=cfg.force_fraction * weight, directions_passed=passed, max_displacement=moved
        )
        if all(passed.values()):
            return out
        return Outcome(False, "moved_under_force", out.details)


PROTOCOLS: Registry[GraspProtocol] = Registry("protocol")
PROTOCOLS.register("lift", lambda lift=None, disturbance=None: LiftProtocol(lift))
PROTOCOLS.register(
    "disturbance", lambda lift=None, disturbance=None: DisturbanceProtocol(disturbance, lift)
)


def make_protocol(
    name: str, lift: LiftConfig | None = None, disturbance: DisturbanceConfig | None = None
) -> GraspProtocol:
    """The protocol ``name`` (``lift`` | ``disturbance``) with its settings."""
    return PROTOCOLS.get(name, lift=lift, disturbance=disturbance)
