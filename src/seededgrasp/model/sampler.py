"""Inference: K grasps per seed from the canonical start with 5 guided Euler steps.

The robot tokens depend only on the gripper, so they are computed once and cached; each
call encodes the scene once per seed and integrates all K samples of all seeds as one
batch (two passes per step folded into one batch when the guidance weight is not 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from seededgrasp.errors import SeededGraspError
from seededgrasp.flow.solver import euler_solve, guided_velocity
from seededgrasp.geometry import knn_graph
from seededgrasp.model.config import FlowConfig
from seededgrasp.model.seededgrasp_net import SeededGraspNet
from seededgrasp.representation.spec import GripperSpec
from seededgrasp.representation.vector import (
    ROT,
    GraspNormalizer,
    canonical_grasp,
    pose_to_vector,
    vector_to_pose,
    wrap_angle,
)


@dataclass
class SampledGrasps:
    """K grasps for one seed: palm positions (K, 3), hand rotations (K, 3, 3), joints (K, J)."""

    gripper: str
    palm_position: np.ndarray
    hand_rotation: np.ndarray
    joints: np.ndarray


def start_vectors(
    seed_points: np.ndarray,
    seed_normals: np.ndarray,
    specs: list[GripperSpec],
    normalizer: GraspNormalizer,
    flow: FlowConfig,
    k: int,
    rng: np.random.Generator,
    exact: int = 0,
) -> np.ndarray:
    """Normalised start grasps (B, K, 22): canonical grasp per seed + x0_noise Gaussian,
    except the first ``exact`` starts of each seed, which are the canonical grasp itself."""
    out = []
    for p, n, spec in zip(seed_points, seed_normals, specs, strict=True):
        palm, rot, joints = canonical_grasp(p, n, spec, flow.standoff)
        x0 = normalizer.normalize(pose_to_vector(palm, rot, joints, p, spec), spec.name)  # (22,)
        noise = (
            rng.standard_normal((k, x0.shape[0]))
            * flow.x0_noise
            * np.r_[np.ones(6), normalizer.masks[spec.name]]
        )
        noise[:exact] = 0.0  # drawn all the same: the other starts do not depend on `exact`
        out.append(x0[None] + noise)  # (K, 22)
    return np.stack(out)  # (B, K, 22)


class GraspSampler:
    """Draws grasps from a trained :class:`SeededGraspNet` (kept in eval mode)."""

    def __init__(
        self,
        net: SeededGraspNet,
        normalizer: GraspNormalizer,
        flow: FlowConfig,
        specs: dict[str, GripperSpec],
    ) -> None:
        self.net = net.eval()
        self.normalizer, self.flow, self.specs = normalizer, flow, specs
        self._robot: torch.Tensor | None = None
        self.steps_taken = 0  # Euler steps of the last call (5 for step 0.2)

    @property
    def device(self) -> torch.device:
        return next(self.net.parameters()).device

    def _gripper_id(self, name: str) -> int:
        if name not in self.net.cfg.grippers or name not in self.specs:
            raise SeededGraspError(
                f"the model knows grippers {', '.join(self.net.cfg.grippers)}, not {name!r}"
            )
        return self.net.cfg.grippers.index(name)

    @torch.inference_mode()
    def sample_batch(
        self,
        scene_points: np.ndarray,
        scene_normals: np.ndarray,
        scene_curvature: np.ndarray,
        seed_index: np.ndarray,
        grippers: list[str],
        k: int = 32,
        seed: int = 0,
        guidance: float | None = None,
    ) -> list[SampledGrasps]:
        """Grasps for B (scene, seed, gripper) triples: clouds (B, N, 3), (B, N) curvature."""
        if k < 1:
            raise SeededGraspError(f"k (samples per seed) must be >= 1, got {k}")
        w = self.flow.guidance if guidance is None else guidance
        dev, dt = self.device, self.net.gripper_xyz.dtype
        pts = np.asarray(scene_points, dtype=np.float64)
        nrm = np.asarray(scene_normals, dtype=np.float64)
        idx = np.asarray(seed_index, dtype=np.int64)
        B = pts.shape[0]
        gid = torch.tensor([self._gripper_id(g) for g in grippers], device=dev)  # (B,)
        specs = [self.specs[g] for g in grippers]
        seeds, seed_n = pts[np.arange(B), idx], nrm[np.arange(B), idx]  # (B, 3)
        x0 = start_vectors(
            seeds,
            seed_n,
            specs,
            self.normalizer,
            self.flow,
            k,
            np.random.default_rng(seed),
            exact=int(self.flow.exact_first),
        )  # (B, K, 22): start 0 the method's fixed canonical grasp, the rest spread around it
        if self._robot is None:
            self._robot = self.net.robot_tokens()  # (G, n_r, D)
        f_c = self.net.scene_tokens(
            torch.as_tensor(pts, dtype=dt, device=dev),
            torch.as_tensor(nrm, dtype=dt, device=dev),
            torch.as_tensor(np.asarray(scene_curvature), dtype=dt, device=dev),
            torch.as_tensor(idx, device=dev),
            torch.as_tensor(knn_graph(pts, self.net.cfg.knn), device=dev),  # as in training
        )  # (B, n_c, D)
        mem = self.net.memory(self._robot[gid], f_c)  # (B, n_mem, H), shared by K samples
        mask = torch.as_tensor(
            np.stack([self.normalizer.masks[g] for g in grippers]), dtype=dt, device=dev
        ).repeat_interleave(k, dim=0)  # (B*K, 16)
        x = torch.as_tensor(x0.reshape(B * k, -1), dtype=dt, device=dev)  # (B*K, 22)
        n = x.shape[0]
        if w == 1.0:

            def velocity(xt: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
                return self.net.velocity(xt, t[:1], mask, mem)  # (B*K, 22); one t per step
        else:
            mem2, mask2 = (
                torch.cat([mem, mem]),
                torch.cat([mask, mask]),
            )  # (2B, n_mem, H), (2BK, 16)
            drop = torch.arange(2 * B, device=dev) >= B  # second half unconditional

            def velocity(xt: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
                v = self.net.velocity(
                    torch.cat([xt, xt]), t[:1], mask2, mem2, drop
                )  # (2BK, 22); the step's one flow time for every row
                return guided_velocity(v[:n], v[n:], w)  # (B*K, 22)

        counter = []
        x1 = euler_solve(velocity, x, self.flow.step, on_step=lambda i, t, x: counter.append(i))
        self.steps_taken = len(counter)
        x1 = x1.double().cpu().numpy().reshape(B, k, -1)  # (B, K, 22)
        out = []
        for b, spec in enumerate(specs):
            raw = self.normalizer.denormalize(x1[b], spec.name)  # (K, 22)
            raw[:, ROT] = wrap_angle(raw[:, ROT])
            palm, rot, joints = vector_to_pose(raw, seeds[b], spec)
            joints = np.clip(joints, spec.joint_limits[:, 0], spec.joint_limits[:, 1])
            out.append(SampledGrasps(spec.name, palm, rot, joints))
        return out

    def sample(
        self,
        scene_points: np.ndarray,
        scene_normals: np.ndarray,
        scene_curvature: np.ndarray,
        seed_index: int,
        gripper: str,
        k: int = 32,
        seed: int = 0,
        guidance: float | None = None,
    ) -> SampledGrasps:
        """K grasps of ``gripper`` at scene point ``seed_index`` (clouds (N, 3), (N,))."""
        return self.sample_batch(
            np.asarray(scene_points)[None],
            np.asarray(scene_normals)[None],
            np.asarray(scene_curvature)[None],
            np.array([seed_index]),
            [gripper],
            k=k,
            seed=seed,
            guidance=guidance,
        )[0]
