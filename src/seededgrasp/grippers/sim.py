"""Putting a hand into a world and closing it on an object (for data synthesis and lift tests).

:func:`attach_floating` adds the hand under a free joint, held by a weld to a mocap body
``<prefix>mocap``: move the mocap body (``data.mocap_pos/quat``) and the hand follows with
physical, force-limited contact (no teleporting through objects). Hand bodies get gravity
compensation so the weld does not sag. :func:`close_fingers` drives the finger actuators
along ``transfer_close_dir`` until ``contact_threshold`` contact links touch the object,
then squeezes the joints whose direction magnitude is > 1 (MGG: 1 = sets up, 2 = squeezes).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from seededgrasp.errors import check
from seededgrasp.grippers.build import set_sim_options
from seededgrasp.grippers.gripper import Gripper

WELD_SOLREF = (0.01, 1.0)


@dataclass
class FloatingHand:
    """Names of a hand inside a world spec; :meth:`bind` turns them into ids of a model."""

    gripper: Gripper
    prefix: str
    mocap: str
    base: str
    free_joint: str
    weld: str
    joints: list[str]
    actuators: list[str]
    links: list[str]
    _ids: dict[int, dict[str, np.ndarray]] = field(default_factory=dict, repr=False)

    def bind(self, model: mujoco.MjModel) -> dict[str, np.ndarray]:
        """Ids in ``model``: qpos (J,), dof (J,), ctrl (J,), links (L,), mocap, free qpos adr."""
        key = id(model)
        if key not in self._ids:
            jid = [model.joint(n).id for n in self.joints]
            self._ids[key] = {
                "qpos": model.jnt_qposadr[jid].copy(),
                "dof": model.jnt_dofadr[jid].copy(),
                "ctrl": np.array([model.actuator(n).id for n in self.actuators]),
                "links": np.array([model.body(n).id for n in self.links]),
                "mocap": np.array(model.body_mocapid[model.body(self.mocap).id]),
                "free": np.array(model.jnt_qposadr[model.joint(self.free_joint).id]),
                "bodies": np.array(
                    [b for b in range(model.nbody) if model.body(b).name.startswith(self.prefix)]
                ),
            }
        return self._ids[key]

    def set_pose(self, model: mujoco.MjModel, data: mujoco.MjData, pos, quat) -> None:
        """Place hand and mocap body at ``pos`` / ``quat`` (w, x, y, z) at once, at rest."""
        ids = self.bind(model)
        data.mocap_pos[ids["mocap"]] = pos
        data.mocap_quat[ids["mocap"]] = quat
        a = int(ids["free"])
        data.qpos[a : a + 3], data.qpos[a + 3 : a + 7] = pos, quat
        dof = model.jnt_dofadr[model.joint(self.free_joint).id]
        data.qvel[dof : dof + 6] = 0.0

    def set_joints(self, model: mujoco.MjModel, data: mujoco.MjData, joints) -> None:
        """Set the finger joints (our order) and hold them there with the actuators."""
        ids = self.bind(model)
        data.qpos[ids["qpos"]] = joints
        data.qvel[ids["dof"]] = 0.0
        data.ctrl[ids["ctrl"]] = joints

    def joints_of(self, data: mujoco.MjData, model: mujoco.MjModel) -> np.ndarray:
        return data.qpos[self.bind(model)["qpos"]].copy()


def _copy_options(src: mujoco.MjSpec, dst: mujoco.MjSpec) -> None:
    for name in ("timestep", "solver", "integrator", "cone", "impratio"):
        setattr(dst.option, name, getattr(src.option, name))


def attach_floating(
    gripper: Gripper,
    world: mujoco.MjSpec,
    prefix: str = "hand/",
    pos=(0.0, 0.0, 0.5),
    quat=(1.0, 0.0, 0.0, 0.0),
    set_options: bool = True,
) -> FloatingHand:
    """Add ``gripper`` (open) to ``world`` under a free joint welded to a mocap body.

    The weld's data are set explicitly (anchor 0, relative pose identity): left unset, MuJoCo
    anchors it from the initial poses. ``set_options`` applies the grasp solver settings.
    """
    check(bool(prefix), "attach_floating needs a non-empty prefix (e.g. 'hand/')")
    hand = gripper.spec()
    if set_options:
        set_sim_options(world)
    _copy_options(world, hand)  # the world's options win; copying them avoids a conflict warning
    mocap = world.worldbody.add_body(name=f"{prefix}mocap", mocap=True, pos=pos, quat=quat)
    frame = world.worldbody.add_frame(pos=pos, quat=quat)
    base = frame.attach_body(hand.body(gripper.root_body), prefix, "")
    free = base.add_freejoint(name=f"{prefix}free")
    for body in [base, *base.find_all(mujoco.mjtObj.mjOBJ_BODY)]:
        body.gravcomp = 1.0
    weld = world.add_equality(
        name=f"{prefix}weld",
        type=mujoco.mjtEq.mjEQ_WELD,
        objtype=mujoco.mjtObj.mjOBJ_BODY,
        name1=mocap.name,
        name2=base.name,
    )
    data = np.zeros(len(weld.data))  # anchor (3), relpose pos (3) + quat (4), torquescale
    data[6], data[10] = 1.0, 1.0
    weld.data = data
    weld.solref = WELD_SOLREF
    names = [f"{prefix}{n}" for n in gripper.joint_names]
    return FloatingHand(
        gripper=gripper,
        prefix=prefix,
        mocap=mocap.name,
        base=base.name,
        free_joint=free.name,
        weld=weld.name,
        joints=names,
        actuators=list(names),
        links=[f"{prefix}{n}" for n in gripper.contact_links],
    )


def contact_links(
    model: mujoco.MjModel, data: mujoco.MjData, hand: FloatingHand, bodies
) -> list[str]:
    """Contact links of ``hand`` now touching any of ``bodies`` (body ids)."""
    ids = hand.bind(model)
    n = data.ncon
    if n == 0:
        return []
    gb = model.geom_bodyid[data.contact.geom[:n]]  # (n, 2) body ids
    targets = np.asarray(list(bodies))
    touching = set()
    for a, b in ((0, 1), (1, 0)):
        hit = np.isin(gb[:, b], targets)
        touching.update(int(x) for x in gb[hit, a])
    return [hand.links[i] for i, b in enumerate(ids["links"]) if b in touching]


@dataclass(frozen=True)
class CloseResult:
    """Outcome of :func:`close_fingers`: links touching, whether the threshold was met."""

    touching: list[str]
    ready: bool
    steps: int
    joints: np.ndarray


def close_fingers(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    hand: FloatingHand,
    bodies,
    speed: float = 1.0,
    max_time: float = 2.0,
    squeeze_time: float = 0.2,
) -> CloseResult:
    """Close along ``transfer_close_dir`` until enough contact links touch ``bodies``.

    Each moving joint's target advances by ``speed * |dir| * range`` per second towards its
    limit. When ``contact_threshold`` links touch (or the targets reach their limits), the
    joints with ``|dir| > 1`` are commanded to their limits (force-limited squeeze), the
    others hold where they are, and the simulation runs ``squeeze_time`` more seconds.
    """
    g = hand.gripper
    ids = hand.bind(model)
    lo, hi = g.joint_limits.T
    d = g.transfer_close_dir
    goal = np.where(d > 0, hi, np.where(d < 0, lo, 0.0))
    rate = speed * np.abs(d) * (hi - lo) * model.opt.timestep
    target = data.qpos[ids["qpos"]].copy()
    moving = d != 0
    steps, ready = 0, False
    touching: list[str] = []
    while steps * model.opt.timestep < max_time:
        target[moving] += np.sign(d[moving]) * rate[moving]
        target = np.clip(target, lo, hi)
        data.ctrl[ids["ctrl"]] = target
        mujoco.mj_step(model, data)
        steps += 1
        touching = contact_links(model, data, hand, bodies)
        if len(touching) >= g.contact_threshold:
            ready = True
            break
        if np.allclose(target[moving], goal[moving]):
            break
    hold = data.qpos[ids["qpos"]].copy()
    squeeze = np.abs(d) > 1
    data.ctrl[ids["ctrl"]] = np.where(squeeze, goal, np.where(moving, hold, target))
    for _ in range(int(round(squeeze_time / model.opt.timestep))):
        mujoco.mj_step(model, data)
        steps += 1
    touching = contact_links(model, data, hand, bodies)
    ready = len(touching) >= g.contact_threshold
    return CloseResult(touching, ready, steps, data.qpos[ids["qpos"]].copy())
