"""The :class:`Gripper`: a simulation-ready hand with joints, FK and its surface points.

Frames: the *hand frame* is the URDF root link (``panda_hand``, ``RIQ_palm``, ``base_link``);
every pose and point is in it unless said otherwise. The *palm frame* is the hand frame
translated so that MGG's palm reference point (minus ``palm_pose``'s xyz) is the origin.
Joint arrays are in MuJoCo's qpos order (our canonical order); MGG's arrays are in Isaac
Sim's order and are converted with :meth:`Gripper.from_mgg` / :meth:`Gripper.to_mgg`.
"""

from __future__ import annotations

from functools import cached_property

import mujoco
import numpy as np

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.geometry import rotate
from seededgrasp.grippers.build import UrdfTree, build_spec
from seededgrasp.grippers.config import GripperInfo
from seededgrasp.grippers.kinematics import TreeFK, isaac_joint_order
from seededgrasp.grippers.surface import SurfaceSample, body_meshes, sample_surface


def _resolve_link(name: str, bodies: list[str], tree: UrdfTree, where: str = "") -> str:
    """The MuJoCo body for an MGG link name (Isaac writes ``link_0.0`` as ``link_0_0``).

    A link fused into its parent (fixed joint) resolves to the body it was fused into.
    """
    key = lambda s: s.replace(".", "_")  # noqa: E731
    by_key = {key(b): b for b in bodies}
    urdf = {key(c): c for c in [*tree.parent, tree.root]}
    link = urdf.get(key(name))
    while link is not None:
        if key(link) in by_key:
            return by_key[key(link)]
        link = tree.parent.get(link, (None, ""))[0]
    raise SeededGraspError(
        f"{where}contact link {name!r} is not a link of the hand; fix contact_names "
        f"(links: {', '.join(bodies)})"
    )


class Gripper:
    """A hand built from a URDF + MGG settings. Arrays use our joint order (MuJoCo qpos)."""

    def __init__(self, info: GripperInfo) -> None:
        self.info = info
        self.name = info.name
        self._spec, tree = build_spec(info)
        self.model: mujoco.MjModel = self._spec.compile()
        m = self.model
        check(m.nq == m.njnt, f"gripper {self.name!r}: every joint must have one value")
        self.num_joints = int(m.njnt)
        self.joint_names = [m.joint(j).name for j in range(m.njnt)]
        self.joint_limits = m.jnt_range.copy()
        self.joint_limits[~m.jnt_limited.astype(bool)] = (-np.pi, np.pi)
        check(
            len(info.opened_dofs) == self.num_joints,
            f"gripper {self.name!r} has {self.num_joints} joints but its JSON lists "
            f"{len(info.opened_dofs)} opened_dofs",
        )
        if info.joint_order == "isaac":
            self.mgg_order = np.array(isaac_joint_order(m), dtype=np.int64)
        else:
            self.mgg_order = np.arange(self.num_joints)
        self._fk = TreeFK(m)
        self.body_names = self._fk.names
        self.root_body = self.body_names[0]
        lo, hi = self.joint_limits.T
        self.open_joints = np.clip(self.from_mgg(info.opened_dofs), lo, hi)
        self.close_dir = self.from_mgg(info.close_dir)
        self.transfer_close_dir = self.from_mgg(info.transfer_close_dir)
        self.closed_joints = np.where(
            self.close_dir > 0, hi, np.where(self.close_dir < 0, lo, self.open_joints)
        )
        names = []
        where = f"gripper {self.name!r} ({info.source}): "
        for c in info.contact_names:
            body = _resolve_link(c, self.body_names, tree, where)
            if body not in names:
                names.append(body)
        check(
            info.contact_threshold <= len(names),
            f"{where}contact_th is {info.contact_threshold} but its contact_names are "
            f"{len(names)} bodies once fixed links are merged ({', '.join(names)}), so a grasp "
            f"could never be ready; lower contact_th to at most {len(names)}",
        )
        self.contact_links = names
        self.contact_threshold = int(info.contact_threshold)
        self.palm_point = -np.asarray(info.palm_pose[:3], dtype=np.float64)
        axis = np.zeros(3)
        axis[abs(info.ef_axis) - 1] = np.sign(info.ef_axis)
        self.approach_axis = axis
        self._samples: dict[tuple[int, int], SurfaceSample] = {}

    def __repr__(self) -> str:
        return f"Gripper({self.name!r}, {self.num_joints} joints, {self.info.source})"

    # joint orders -----------------------------------------------------------------------
    def from_mgg(self, dofs: np.ndarray | list[float] | tuple[float, ...]) -> np.ndarray:
        """An MGG (Isaac order) joint array (..., J) in our order."""
        d = np.asarray(dofs, dtype=np.float64)
        check(d.shape[-1:] == (self.num_joints,), f"expected {self.num_joints} MGG joint values")
        out = np.empty_like(d)
        out[..., self.mgg_order] = d
        return out

    def to_mgg(self, joints: np.ndarray) -> np.ndarray:
        """Our joint array (..., J) in MGG's (Isaac) order."""
        j = np.asarray(joints, dtype=np.float64)
        check(j.shape[-1:] == (self.num_joints,), f"expected {self.num_joints} joint values")
        return j[..., self.mgg_order]

    # model ------------------------------------------------------------------------------
    def spec(self) -> mujoco.MjSpec:
        """A fresh editable copy of the hand (colliders, inertias, actuators, sim options)."""
        return self._spec.copy()

    def _joints(self, joints: np.ndarray) -> np.ndarray:
        """``joints`` as float64 (J,) or (B, J); a one-line error for another shape."""
        j = np.asarray(joints, dtype=np.float64)
        check(
            j.ndim in (1, 2) and j.shape[-1] == self.num_joints,
            f"{self.name}: joints must have shape ({self.num_joints},) or (B, "
            f"{self.num_joints}), got {j.shape}",
        )
        return j

    def fk(self, joints: np.ndarray) -> dict[str, np.ndarray]:
        """4x4 pose of every body in the hand frame; (B, J) joints give (B, 4, 4) per body."""
        return self._fk(self._joints(joints))

    # surface ----------------------------------------------------------------------------
    @cached_property
    def _meshes(self) -> tuple[list[int], list]:
        ids = [self.model.body(n).id for n in self.body_names]
        meshes = body_meshes(self.model, ids)
        order = [i for i, b in enumerate(ids) if b in meshes]
        return order, [meshes[ids[i]] for i in order]

    def surface_area(self) -> float:
        """Total area (m^2) of the collision surface."""
        return float(sum(m.area for m in self._meshes[1]))

    def _sample(self, n: int, seed: int) -> SurfaceSample:
        key = (int(n), int(seed))
        if key not in self._samples:
            check(n >= 1, f"number of surface points must be >= 1, got {n}")
            order, meshes = self._meshes
            s = sample_surface(meshes, n, seed)
            self._samples[key] = SurfaceSample(np.asarray(order)[s.body], s.local, s.normal)
        return self._samples[key]

    def surface_points(
        self, joints: np.ndarray, n: int, seed: int = 0, normals: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """``n`` collision-surface points (n, 3) at ``joints``, in the hand frame.

        Points are sampled once per ``(n, seed)`` (area-weighted over all links) and moved
        with their links, so the same seed gives corresponding points at any configuration.
        Batched joints (B, J) give (B, n, 3). With ``normals=True`` also returns the unit
        normals of the sampled faces (same shape).
        """
        s = self._sample(n, seed)
        poses = self.fk(joints)
        T = np.stack([poses[name] for name in self.body_names], axis=-3)  # (..., K, 4, 4)
        Tp = T[..., s.body, :, :]  # (..., n, 4, 4)
        R, t = Tp[..., :3, :3], Tp[..., :3, 3]
        pts = rotate(R, s.local) + t
        if not normals:
            return pts
        return pts, rotate(R, s.normal)

    def closing_path(self, joints: np.ndarray, fractions) -> np.ndarray:
        """The joints (K, S, J) the lift test's closing passes through from ``joints``
        (K, J), at ``fractions`` (S,) of the time its slowest joint takes to reach its limit;
        one joint vector (J,) gives (S, J).

        As :func:`~seededgrasp.grippers.sim.close_fingers` commands them, unobstructed: each
        joint's target moves toward its limit at ``|transfer_close_dir|`` times its range
        per unit time, and stops there; joints with direction 0 stay.
        """
        q0 = self._joints(joints)
        if q0.ndim == 1:
            return self.closing_path(q0[None], fractions)[0]
        d = self.transfer_close_dir
        lo, hi = self.joint_limits.T
        goal = np.where(d > 0, hi, np.where(d < 0, lo, q0))  # (K, J)
        rate = np.abs(d) * (hi - lo)  # (J,) per unit time
        moving = rate > 0
        t_end = np.max(np.abs(goal - q0)[:, moving] / rate[moving], axis=1, initial=0.0)  # (K,)
        t = np.asarray(fractions, np.float64)[None, :, None] * t_end[:, None, None]  # (K, S, 1)
        q = q0[:, None] + np.sign(d) * rate * t  # (K, S, J)
        lower, upper = np.minimum(q0, goal)[:, None], np.maximum(q0, goal)[:, None]
        return np.clip(q, lower, upper)

    def surface_bodies(self, n: int, seed: int = 0) -> np.ndarray:
        """Index into :attr:`body_names` of the body each of :meth:`surface_points`' points
        lies on (n,)."""
        return self._sample(n, seed).body

    @cached_property
    def body_chain(self) -> np.ndarray:
        """(B, B) bool over :attr:`body_names`: ``[b, a]`` is true when ``a`` is ``b`` or one
        of its ancestors (a finger link moves, and stops, with the links it hangs from)."""
        ids = self._fk.bodies
        chain = np.eye(len(ids), dtype=bool)
        for i, b in enumerate(ids):
            while b in self._fk.parent:
                b = self._fk.parent[b]
                chain[i, ids.index(b)] = True
        return chain

    def point_cloud(self, n: int = 1024, seed: int = 0) -> np.ndarray:
        """The model's gripper cloud: ``n`` surface points, open configuration, palm frame."""
        return self.surface_points(self.open_joints, n, seed) - self.palm_point

    def point_cloud_normals(self, n: int = 1024, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`point_cloud` with the unit normals (n, 3) of the faces the points lie on."""
        pts, nrm = self.surface_points(self.open_joints, n, seed, normals=True)
        return pts - self.palm_point, nrm
