"""The SeededGrasp generator: point encoders -> robot and scene tokens -> DiT velocity.

The gripper clouds (with normals and curvature) are buffers of the model, one per entry
of ``cfg.grippers``, so a checkpoint carries exactly the clouds it was trained with. The
model only predicts velocities in the normalised grasp space; losses and sampling live in
``seededgrasp.train.loss`` and ``seededgrasp.model.sampler``.
"""

from __future__ import annotations

import torch
from torch import nn

from seededgrasp.model.config import ModelConfig
from seededgrasp.model.dit import DiTBlock, FinalLayer, TimestepEmbedder
from seededgrasp.model.encoder import PointEncoder, input_dim, knn_indices, point_inputs
from seededgrasp.representation.spec import MAX_JOINTS
from seededgrasp.representation.vector import GRASP_DIM, JOINTS, ROT, TRANS


class SeededGraspNet(nn.Module):
    """Velocity field v(x_t, t | gripper cloud, scene cloud, seed) over 22-d grasps."""

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.cfg = cfg
        D, H, G = cfg.point_dim, cfg.hidden, len(cfg.grippers)
        self.scene_encoder = PointEncoder(
            input_dim(cfg.fourier_freqs, True), cfg.edge_channels, D, cfg.knn
        )
        if cfg.use_gripper_cloud:
            self.robot_encoder = PointEncoder(
                input_dim(cfg.fourier_freqs, False), cfg.edge_channels, D, cfg.knn
            )
        if cfg.use_gripper_query:
            self.gripper_query = nn.Parameter(torch.randn(G, D) * 0.02)  # (G, D)
        self.register_buffer("gripper_xyz", torch.zeros(G, cfg.gripper_points, 3))
        self.register_buffer("gripper_normals", torch.zeros(G, cfg.gripper_points, 3))
        self.register_buffer("gripper_curvature", torch.zeros(G, cfg.gripper_points))
        self.register_buffer(
            "gripper_knn", torch.zeros(G, cfg.gripper_points, cfg.knn, dtype=torch.long)
        )
        n_mem = cfg.robot_tokens + cfg.scene_tokens
        self.cond_proj = nn.Linear(D, H)
        self.cond_pos = nn.Parameter(torch.randn(1, n_mem, H) * 0.02)  # token type / position
        self.null_memory = nn.Parameter(torch.randn(1, n_mem, H) * 0.02)  # CFG "no condition"
        self.embed_trans = nn.Linear(3, H)
        self.embed_rot = nn.Linear(3, H)
        self.embed_joints = nn.Linear(2 * MAX_JOINTS, H)  # joints and their mask
        self.grasp_pos = nn.Parameter(torch.randn(1, 3, H) * 0.02)
        self.t_embedder = TimestepEmbedder(H, cfg.time_freq_dim)
        self.blocks = nn.ModuleList(DiTBlock(H, cfg.heads, cfg.mlp_ratio) for _ in range(cfg.depth))
        self.final = FinalLayer(H)
        self.heads = nn.ModuleList([nn.Linear(H, 3), nn.Linear(H, 3), nn.Linear(H, MAX_JOINTS)])
        for head in self.heads:
            nn.init.zeros_(head.weight)
            nn.init.zeros_(head.bias)

    # -- conditions -------------------------------------------------------------------
    def set_gripper_clouds(
        self, xyz: torch.Tensor, normals: torch.Tensor, curvature: torch.Tensor
    ) -> None:
        """Store the (G, Nr, 3) gripper clouds (palm frame), normals and (G, Nr) curvature."""
        self.gripper_xyz.copy_(xyz)
        self.gripper_normals.copy_(normals)
        self.gripper_curvature.copy_(curvature)
        self.gripper_knn.copy_(knn_indices(self.gripper_xyz, self.cfg.knn))  # (G, Nr, k), fixed

    def robot_tokens(self) -> torch.Tensor:
        """f_r for every gripper: (G, robot_tokens, D) = [max, mean, query]."""
        toks = []
        if self.cfg.use_gripper_cloud:
            feats = point_inputs(
                self.gripper_xyz,
                self.gripper_normals,
                self.gripper_curvature,
                self.cfg.fourier_freqs,
                self.cfg.fourier_base,
            )  # (G, Nr, C_in)
            h = self.robot_encoder(feats, self.gripper_xyz, self.gripper_knn)  # (G, Nr, D)
            toks += [h.amax(dim=1), h.mean(dim=1)]  # 2 x (G, D)
        if self.cfg.use_gripper_query:
            toks.append(self.gripper_query)  # (G, D)
        return torch.stack(toks, dim=1)  # (G, n_r, D)

    def scene_tokens(
        self,
        xyz: torch.Tensor,
        normals: torch.Tensor,
        curvature: torch.Tensor,
        seed_index: torch.Tensor,
        knn: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """f_c: (B, 2 + seed_tokens, D) = [max, mean, features of the points nearest the seed].

        ``knn`` (B, N, k) is the scene's k-NN graph if the data pipeline computed it."""
        seed = xyz.gather(1, seed_index[:, None, None].expand(-1, 1, 3))[:, 0]  # (B, 3)
        origin = seed if self.cfg.scene_origin == "seed" else torch.zeros_like(seed)  # (B, 3)
        feats = point_inputs(
            xyz - origin[:, None],
            normals,
            curvature,
            self.cfg.fourier_freqs,
            self.cfg.fourier_base,
            seed_xyz=seed - origin,
        )  # (B, N, C_in)
        h = self.scene_encoder(feats, xyz, knn)  # (B, N, D)
        near = (
            (xyz - seed[:, None]).norm(dim=-1).topk(self.cfg.seed_tokens, largest=False).indices
        )  # (B, S)
        local = h.gather(1, near[..., None].expand(-1, -1, h.shape[-1]))  # (B, S, D)
        return torch.cat(
            [h.amax(dim=1, keepdim=True), h.mean(dim=1, keepdim=True), local], dim=1
        )  # (B, 2+S, D)

    def memory(self, f_r: torch.Tensor, f_c: torch.Tensor) -> torch.Tensor:
        """Cross-attention memory from f_r (B, n_r, D) and f_c (B, n_c, D): (B, M, H)."""
        return self.cond_proj(torch.cat([f_r, f_c], dim=1)) + self.cond_pos  # (B, M, H)

    # -- velocity ---------------------------------------------------------------------
    def velocity(
        self,
        x: torch.Tensor,
        t: torch.Tensor,
        mask: torch.Tensor,
        memory: torch.Tensor,
        drop: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """v (B*M, 22) at grasps x (B*M, 22), times t (B*M,) (or (1,): one time for every row,
        as in sampling, embedded once), joint masks (B*M, 16), with
        memory (B, n_mem, H) shared by the M rows of each condition (M = 1: one each);
        ``drop`` (B,) True replaces a condition by the learnt null tokens (classifier-free
        guidance)."""
        if x.shape[0] % memory.shape[0]:
            raise ValueError(f"{x.shape[0]} grasps do not divide over {memory.shape[0]} conditions")
        if drop is not None:
            memory = torch.where(
                drop[:, None, None], self.null_memory.to(memory.dtype), memory
            )  # (B, M, H)
        tokens = torch.stack(
            [
                self.embed_trans(x[:, TRANS]),
                self.embed_rot(x[:, ROT]),
                self.embed_joints(torch.cat([x[:, JOINTS], mask], dim=-1)),
            ],
            dim=1,
        )  # (B, 3, H)
        tokens = tokens + self.grasp_pos  # (B, 3, H)
        c = self.t_embedder(t)  # (B or 1, H); one time (sampling) is embedded once, broadcast
        for block in self.blocks:
            tokens = block(tokens, c, memory)  # (B, 3, H)
        tokens = self.final(tokens, c)  # (B, 3, H)
        v = torch.cat([head(tokens[:, i]) for i, head in enumerate(self.heads)], dim=-1)  # (B, 22)
        assert v.shape[-1] == GRASP_DIM
        return v

    def forward(
        self,
        x: torch.Tensor,
        t: torch.Tensor,
        mask: torch.Tensor,
        gripper_id: torch.Tensor,
        scene_xyz: torch.Tensor,
        scene_normals: torch.Tensor,
        scene_curvature: torch.Tensor,
        seed_index: torch.Tensor,
        drop: torch.Tensor | None = None,
        scene_knn: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Training forward: encode both clouds once per condition, predict v (B*M, 22).

        The conditions (``gripper_id``, clouds, ``seed_index``, ``drop``) have B rows; ``x``,
        ``t`` and ``mask`` have B*M rows, rows b*M .. b*M + M-1 sharing condition b (M = 1:
        one grasp per scene encoding)."""
        B = scene_xyz.shape[0]
        if x.shape[0] % B:
            raise ValueError(f"{x.shape[0]} grasps do not divide over {B} conditions")
        f_r = self.robot_tokens()[gripper_id]  # (B, n_r, D)
        f_c = self.scene_tokens(
            scene_xyz, scene_normals, scene_curvature, seed_index, scene_knn
        )  # (B, n_c, D)
        return self.velocity(x, t, mask, self.memory(f_r, f_c), drop)  # (B*M, 22)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
