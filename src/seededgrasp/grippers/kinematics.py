"""Batched numpy forward kinematics read from a compiled hand's tree, and Isaac's joint order.

The tree walk mirrors ``mj_kinematics``: a body's pose is its parent's pose times its fixed
offset (``body_pos``/``body_quat``), then each of its joints in turn (hinge: rotation about
the axis through ``jnt_pos``; slide: translation along the axis), by ``qpos - qpos0``.
Poses are in the hand frame, i.e. relative to the root body (the URDF root link).
"""

from __future__ import annotations

from collections import deque

import mujoco
import numpy as np

from seededgrasp.geometry import quat_to_matrix


def _axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """(B, 3, 3) rotations about a unit ``axis`` by ``angle`` (B,) (Rodrigues)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1 - c) * (k @ k)


class TreeFK:
    """Forward kinematics for the subtree under ``root`` of a compiled model (batched)."""

    def __init__(self, model: mujoco.MjModel, root: int = 1) -> None:
        self.root = root
        self.bodies: list[int] = [root]
        for b in range(root + 1, model.nbody):  # MuJoCo orders parents before children
            if model.body_parentid[b] in self.bodies:
                self.bodies.append(b)
        self.names = [model.body(b).name for b in self.bodies]
        self.parent = {b: int(model.body_parentid[b]) for b in self.bodies[1:]}
        self.offset = {
            b: (model.body_pos[b].copy(), quat_to_matrix(model.body_quat[b])) for b in self.bodies
        }
        self.joints: dict[int, list[tuple[int, np.ndarray, np.ndarray, int, float]]] = {}
        for b in self.bodies:
            rows = []
            for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
                adr = int(model.jnt_qposadr[j])
                rows.append(
                    (
                        int(model.jnt_type[j]),
                        model.jnt_axis[j].copy(),
                        model.jnt_pos[j].copy(),
                        adr,
                        float(model.qpos0[adr]),
                    )
                )
            self.joints[b] = rows
        self.nq = model.nq

    def __call__(self, qpos: np.ndarray) -> dict[str, np.ndarray]:
        """Pose (4x4, or (B, 4, 4) for batched ``qpos`` (B, nq)) of every body, by name."""
        q = np.asarray(qpos, dtype=np.float64)
        single = q.ndim == 1
        q = np.atleast_2d(q)
        if q.shape[1] != self.nq:
            raise ValueError(f"expected {self.nq} joint values, got {q.shape[1]}")
        batch = q.shape[0]
        rot: dict[int, np.ndarray] = {}
        pos: dict[int, np.ndarray] = {}
        for b in self.bodies:
            if b == self.root:
                R = np.broadcast_to(np.eye(3), (batch, 3, 3)).copy()
                p = np.zeros((batch, 3))
            else:
                off_p, off_R = self.offset[b]
                Rp, pp = rot[self.parent[b]], pos[self.parent[b]]
                p = pp + Rp @ off_p
                R = Rp @ off_R
            for jtype, axis, anchor, adr, q0 in self.joints[b]:
                val = q[:, adr] - q0
                if jtype == mujoco.mjtJoint.mjJNT_HINGE:
                    Rj = _axis_angle(axis, val)
                    # rotate about the axis through the anchor: p' = p + R (a - Rj a)
                    p = p + np.einsum("bij,bj->bi", R, anchor - Rj @ anchor)
                    R = R @ Rj
                elif jtype == mujoco.mjtJoint.mjJNT_SLIDE:
                    p = p + np.einsum("bij,j->bi", R, axis) * val[:, None]
                else:
                    raise ValueError("only hinge and slide joints are supported")
            rot[b], pos[b] = R, p
        out = {}
        for b, name in zip(self.bodies, self.names, strict=True):
            T = np.zeros((batch, 4, 4))
            T[:, :3, :3], T[:, :3, 3], T[:, 3, 3] = rot[b], pos[b], 1.0
            out[name] = T[0] if single else T
        return out


def isaac_joint_order(model: mujoco.MjModel, root: int = 1) -> list[int]:
    """Joint ids in Isaac Sim's articulation order: breadth first over the (fused) body tree.

    Children of a body are visited sorted by name, which reproduces MGG's stated orders
    (Allegro ``0,12,4,8, 1,13,5,9, ...``; Robotiq scissor joints before the finger joints).
    """
    children: dict[int, list[int]] = {}
    for b in range(root + 1, model.nbody):
        children.setdefault(int(model.body_parentid[b]), []).append(b)
    order: list[int] = []
    queue = deque([root])
    while queue:
        b = queue.popleft()
        order += list(range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]))
        queue.extend(sorted(children.get(b, []), key=lambda c: model.body(c).name))
    return order
