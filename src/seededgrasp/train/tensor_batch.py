"""Training batches drawn from a :class:`~seededgrasp.train.tensors.TensorData`, in torch.

One batch is B *conditions* (gripper, scene, seed point), each with M flow-matching
targets. A condition is drawn as before (uniform over grippers, scenes, objects, grasps,
then one of the grasp's 8 seeds); its targets are every grasp of the same object whose
ground-truth seeds come within ``seed_radius`` of the drawn seed point (the grasps the model
may answer with at that seed), drawn M times with replacement. The scene is encoded once
per condition, so M targets cost about one encoder pass (docs/model.md).

Augmentation is one yaw about the world z axis and an xy shift per condition (clouds,
normals, seed and grasps move together), then Gaussian jitter on the points. For the
extrinsic ``"xyz"`` Euler angles R = Rz(c) Ry(b) Rx(a), a yaw only adds to c, so grasps are
augmented in vector form. Small draws come from the numpy ``rng``, the point jitter from a
torch generator seeded by it, so a batch is a pure function of ``rng``'s state.
"""

from __future__ import annotations

import numpy as np
import torch

from seededgrasp.model.config import FlowConfig
from seededgrasp.model.run_config import AugmentConfig
from seededgrasp.representation.spec import MAX_JOINTS, GripperSpec
from seededgrasp.representation.vector import GRASP_DIM, JOINTS, ROT, TRANS, GraspNormalizer
from seededgrasp.train.tensors import TensorData

TWO_PI = 2.0 * np.pi


def wrap(a: torch.Tensor) -> torch.Tensor:
    """Angles wrapped to (-pi, pi]."""
    return a + TWO_PI * torch.floor((np.pi - a) / TWO_PI)


def euler_xyz(frame: torch.Tensor) -> torch.Tensor:
    """Extrinsic "xyz" Euler angles (..., 3) of rotations (..., 3, 3) (R = Rz Ry Rx)."""
    b = torch.asin((-frame[..., 2, 0]).clamp(-1.0, 1.0))
    a = torch.atan2(frame[..., 2, 1], frame[..., 2, 2])
    c = torch.atan2(frame[..., 1, 0], frame[..., 0, 0])
    return torch.stack([a, b, c], dim=-1)


def euler_matrix(euler: torch.Tensor) -> torch.Tensor:
    """Rotations (..., 3, 3) of extrinsic "xyz" Euler angles (..., 3): R = Rz(c) Ry(b) Rx(a)."""
    ca, cb, cc = euler.cos().unbind(-1)
    sa, sb, sc = euler.sin().unbind(-1)
    rows = [
        [cc * cb, cc * sb * sa - sc * ca, cc * sb * ca + sc * sa],
        [sc * cb, sc * sb * sa + cc * ca, sc * sb * ca - cc * sa],
        [-sb, cb * sa, cb * ca],
    ]
    return torch.stack([torch.stack(r, dim=-1) for r in rows], dim=-2)


def nearer_half_turn(euler: torch.Tensor, start: torch.Tensor) -> torch.Tensor:
    """Euler angles (..., 3) of approach frames, each replaced by its half turn about the
    approach (z) axis where that is nearer the start frames (..., 3, 3) (a larger trace of
    start^T R: the half turn flips the x and y columns)."""
    R = euler_matrix(euler)
    align = (start[..., :, 0] * R[..., :, 0]).sum(-1) + (start[..., :, 1] * R[..., :, 1]).sum(-1)
    flip = torch.tensor([-1.0, -1.0, 1.0], dtype=R.dtype, device=R.device)
    turned = euler_xyz(R * flip)  # columns x and y negated: R @ Rz(pi)
    return torch.where((align < 0)[..., None], turned, euler)


def canonical_frame(normal: torch.Tensor) -> torch.Tensor:
    """The canonical start's approach frame (..., 3, 3) at unit-ish seed normals (..., 3).

    Same rule as :func:`seededgrasp.representation.vector.canonical_grasp`: z = -normal, x =
    world x made orthogonal to z (world y when z is within acos(0.9) of world x).
    """
    z = -normal / normal.norm(dim=-1, keepdim=True).clamp(min=1e-12)  # (..., 3)
    ex = torch.tensor([1.0, 0.0, 0.0], dtype=z.dtype, device=z.device).expand_as(z)
    ey = torch.tensor([0.0, 1.0, 0.0], dtype=z.dtype, device=z.device).expand_as(z)
    ref = torch.where((z[..., :1].abs() < 0.9), ex, ey)  # (..., 3)
    x = ref - (ref * z).sum(-1, keepdim=True) * z
    x = x / x.norm(dim=-1, keepdim=True)
    return torch.stack([x, torch.linalg.cross(z, x), z], dim=-1)  # columns x, y, z


def seed_targets(seed_points: torch.Tensor, seed: torch.Tensor, radius: float) -> torch.Tensor:
    """(..., L) True where a grasp of seed points (..., L, 8, 3) has one within ``radius`` (m)
    of the condition's seed point (..., 3): the grasps training draws as its targets."""
    gap = (seed_points - seed[..., None, None, :]).norm(dim=-1)  # (..., L, 8)
    return gap.amin(dim=-1) <= radius  # (..., L)


class BatchMaker:
    """Draws training batches on the data's device (normaliser and open joints as tensors)."""

    def __init__(
        self,
        data: TensorData,
        specs: dict[str, GripperSpec],
        normalizer: GraspNormalizer,
        flow: FlowConfig,
        aug: AugmentConfig | None,
        seed_radius: float,
        half_turn_grippers: tuple[str, ...] = (),
        target_open: float = 0.0,
        target_backoff: float = 0.0,
        target_grippers: tuple[str, ...] = (),
    ) -> None:
        self.data, self.flow, self.aug, self.seed_radius = data, flow, aug, seed_radius
        dev = data.xyz.device
        moved = [not target_grippers or g in target_grippers for g in data.grippers]
        # per gripper (G,): how far its targets are opened and backed off (0: exact)
        self.target_open = torch.tensor([target_open * m for m in moved], device=dev)
        self.target_backoff = torch.tensor([target_backoff * m for m in moved], device=dev)
        self._backoff = bool(target_backoff) and any(moved)  # decided once, not per draw
        self._open = bool(target_open) and any(moved)
        self.half_turn = torch.tensor([g in half_turn_grippers for g in data.grippers], device=dev)
        lo = np.stack([normalizer.lower[g] for g in data.grippers])  # (G, 22)
        hi = np.stack([normalizer.upper[g] for g in data.grippers])
        self.lower = torch.as_tensor(lo, dtype=torch.float32, device=dev)
        self.span = torch.as_tensor(hi - lo, dtype=torch.float32, device=dev)
        masks = np.stack([normalizer.masks[g] for g in data.grippers])  # (G, 16)
        self.masks = torch.as_tensor(masks, dtype=torch.float32, device=dev)
        opened = np.zeros((len(data.grippers), MAX_JOINTS))
        for i, g in enumerate(data.grippers):
            opened[i, : specs[g].num_joints] = specs[g].open_joints
        self.open_joints = torch.as_tensor(opened, dtype=torch.float32, device=dev)  # (G, 16)
        self.present = data.present.cpu().numpy()

    def normalize(self, raw: torch.Tensor, gid: torch.Tensor) -> torch.Tensor:
        """Raw grasp vectors (..., 22) of grippers ``gid`` (...) to [-1, 1] units."""
        return 2.0 * (raw - self.lower[gid]) / self.span[gid] - 1.0

    def _conditions(self, B: int, rng: np.random.Generator) -> tuple[torch.Tensor, ...]:
        d = self.data
        dev = d.xyz.device
        u = torch.as_tensor(rng.random((4, B)), device=dev)  # (4, B)
        gid = torch.as_tensor(self.present[rng.integers(len(self.present), size=B)], device=dev)
        cell = d.gripper_cell_start[gid] + (u[0] * d.gripper_cell_len[gid]).long()  # (B,)
        group = d.cell_start[cell] + (u[1] * d.cell_len[cell]).long()  # (B,)
        row = d.group_start[group] + (u[2] * d.group_len[group]).long()  # (B,)
        slot = (u[3] * d.seeds.shape[1]).long()  # (B,)
        seed_index = d.seeds[row, slot]  # (B,)
        return gid, group, row, seed_index

    def _targets(
        self, group: torch.Tensor, row: torch.Tensor, scene: torch.Tensor, seed_index, M, rng
    ) -> torch.Tensor:
        """(B, M) grasp rows: grasps of the group with a seed within ``seed_radius``."""
        d = self.data
        dev = d.xyz.device
        n = d.group_len[group]  # (B,)
        L = int(n.max())
        slots = torch.arange(L, device=dev)  # (L,)
        valid = slots[None] < n[:, None]  # (B, L)
        cand = torch.where(valid, d.group_start[group][:, None] + slots, row[:, None])  # (B, L)
        seed_pt = d.xyz[scene, seed_index]  # (B, 3)
        cand_pts = d.xyz[scene[:, None, None], d.seeds[cand]]  # (B, L, 8, 3)
        ok = valid & seed_targets(cand_pts, seed_pt, self.seed_radius)  # (B, L)
        ok |= cand == row[:, None]  # the drawn grasp is always a target of its own seed
        cdf = ok.double().cumsum(dim=1)  # (B, L)
        cdf = cdf / cdf[:, -1:]
        u = torch.as_tensor(rng.random((len(row), M)), device=dev)  # (B, M)
        pick = torch.searchsorted(cdf, u, right=True).clamp(max=L - 1)  # (B, M)
        return cand.gather(1, pick)  # (B, M)

    def draw(
        self, B: int, M: int, rng: np.random.Generator, cond_drop: bool = True
    ) -> dict[str, torch.Tensor]:
        """Tensors x0, x1 (B*M, 22), t (B*M,), mask (B*M, 16), target_gripper_id (B*M,);
        per condition gripper_id, drop (B,), scene clouds (B, N, ...), scene_knn (B, N, k),
        seed_index (B,). Rows b*M .. b*M + M-1 belong to condition b; a dropped condition
        (classifier-free guidance) drops all its M targets."""
        d, flow = self.data, self.flow
        dev = d.xyz.device
        gid, group, row, seed_index = self._conditions(B, rng)
        scene = d.group_scene[group]  # (B,)
        rows = self._targets(group, row, scene, seed_index, M, rng)  # (B, M)
        a = self.aug
        yaw = rng.uniform(-a.z_rotation, a.z_rotation, B) if a else np.zeros(B)
        shift = rng.uniform(-a.xy_shift, a.xy_shift, (B, 2)) if a else np.zeros((B, 2))
        c, s = np.cos(yaw), np.sin(yaw)
        rz = np.zeros((B, 3, 3))
        rz[:, 0, 0], rz[:, 0, 1], rz[:, 1, 0], rz[:, 1, 1], rz[:, 2, 2] = c, -s, s, c, 1.0
        rz_t = torch.as_tensor(rz, dtype=torch.float32, device=dev)  # (B, 3, 3)
        shift_t = torch.zeros(B, 1, 3, device=dev)
        shift_t[:, 0, :2] = torch.as_tensor(shift, dtype=torch.float32, device=dev)
        pts = d.xyz[scene] @ rz_t.transpose(1, 2) + shift_t  # (B, N, 3)
        if a is not None and a.point_noise > 0:
            gen = torch.Generator(device=dev).manual_seed(int(rng.integers(2**62)))
            pts = pts + a.point_noise * torch.randn(pts.shape, generator=gen, device=dev)
        nrm = d.normals[scene] @ rz_t.transpose(1, 2)  # (B, N, 3)
        b_idx = torch.arange(B, device=dev)
        seed_pt, seed_n = pts[b_idx, seed_index], nrm[b_idx, seed_index]  # (B, 3)
        # targets (B, M, 22): palm minus seed, Euler angles (yaw added), joints
        palm = d.palm[rows] @ rz_t.transpose(1, 2) + shift_t  # (B, M, 3)
        euler = d.euler[rows].clone()  # (B, M, 3)
        euler[..., 2] = wrap(
            euler[..., 2] + torch.as_tensor(yaw, dtype=torch.float32, device=dev)[:, None]
        )
        start = canonical_frame(seed_n)  # (B, 3, 3)
        if bool(self.half_turn[gid].any()):  # symmetric grippers: the form nearer the start
            turned = nearer_half_turn(euler, start[:, None])  # (B, M, 3)
            euler = torch.where(self.half_turn[gid][:, None, None], turned, euler)
        joints = d.joints[rows]  # (B, M, 16)
        if self._backoff:  # a pre-grasp target: back off along the approach
            back = self.target_backoff[gid][:, None, None]  # (B, 1, 1)
            palm = palm - back * euler_matrix(euler)[..., :, 2]
        if self._open:  # ... with the fingers part way open
            frac = self.target_open[gid][:, None, None]  # (B, 1, 1)
            joints = joints + frac * (self.open_joints[gid][:, None] - joints)
        x1_raw = torch.cat([palm - seed_pt[:, None], euler, joints], dim=-1)  # (B, M, 22)
        # start (B, 22): canonical grasp at the seed, then M noisy copies
        x0_raw = torch.cat(
            [
                flow.standoff * seed_n / seed_n.norm(dim=-1, keepdim=True).clamp(min=1e-12),
                euler_xyz(start),
                self.open_joints[gid],
            ],
            dim=-1,
        )  # (B, 22)
        x0 = self.normalize(x0_raw, gid)[:, None]  # (B, 1, 22)
        noise_mask = torch.cat([torch.ones(B, 6, device=dev), self.masks[gid]], dim=-1)  # (B, 22)
        noise = torch.as_tensor(
            rng.standard_normal((B, M, GRASP_DIM)), dtype=torch.float32, device=dev
        )
        x0 = x0 + noise * flow.x0_noise * noise_mask[:, None]  # (B, M, 22)
        x1 = self.normalize(x1_raw, gid[:, None])  # (B, M, 22)
        period = 2.0 * TWO_PI / self.span[gid][:, None, ROT]  # (B, 1, 3) normalised 2 pi
        diff = (x1[..., ROT] - x0[..., ROT]) * (TWO_PI / period)
        x1[..., ROT] = x0[..., ROT] + wrap(diff) * (period / TWO_PI)  # short way round
        n = B * M
        t = rng.beta(flow.time_alpha, flow.time_beta, size=n)
        drop = rng.uniform(size=B) < flow.cond_drop_prob if cond_drop else np.zeros(B, bool)
        mask = self.masks[gid].repeat_interleave(M, dim=0)  # (B*M, 16)
        assert x1.shape[-1] == GRASP_DIM and TRANS.stop == 3 and JOINTS.start == 6
        return {
            "x0": x0.reshape(n, GRASP_DIM),
            "x1": x1.reshape(n, GRASP_DIM),
            "t": torch.as_tensor(t, dtype=torch.float32, device=dev),
            "drop": torch.as_tensor(drop, device=dev),
            "mask": mask,
            "gripper_id": gid,
            "target_gripper_id": gid.repeat_interleave(M),
            "target_rows": rows.reshape(n),
            "scene_xyz": pts,
            "scene_normals": nrm,
            "scene_curvature": d.curvature[scene],
            "scene_knn": d.knn[scene].long(),
            "seed_index": seed_index,
        }
