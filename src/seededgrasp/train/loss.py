"""The L1 conditional flow-matching loss with per-term weights and joint masking.

total = w_t L_trans + w_r L_rot + w_j L_joints (0.4, 0.04, 0.8). Each term is the mean
absolute velocity error of its components; padded joints are masked out, each sample's
joint error is averaged over its own joints, and L_joints averages the per-gripper means so
every gripper present in the batch weighs the same.
"""

from __future__ import annotations

import torch

from seededgrasp.flow.path import interpolate, target_velocity
from seededgrasp.model.config import FlowConfig
from seededgrasp.representation.vector import JOINTS, ROT, TRANS


def flow_loss(
    v_pred: torch.Tensor,
    u: torch.Tensor,
    mask: torch.Tensor,
    gripper_id: torch.Tensor,
    flow: FlowConfig,
    num_grippers: int,
) -> dict[str, torch.Tensor]:
    """Loss terms from predicted and target velocities (B, 22), masks (B, 16), ids (B,).

    Returns ``total``, ``trans``, ``rot``, ``joints`` and ``per_gripper`` (G,) weighted
    totals (NaN for grippers absent from the batch; for logging).
    """
    err = (v_pred - u).abs()  # (B, 22)
    trans = err[:, TRANS].mean(dim=-1)  # (B,)
    rot = err[:, ROT].mean(dim=-1)  # (B,)
    joints = (err[:, JOINTS] * mask).sum(dim=-1) / mask.sum(dim=-1).clamp(min=1.0)  # (B,)
    count = torch.zeros(num_grippers, dtype=err.dtype, device=err.device).index_add_(
        0, gripper_id, torch.ones_like(joints)
    )  # (G,)
    present = count > 0

    def per_gripper(x: torch.Tensor) -> torch.Tensor:
        total = torch.zeros_like(count).index_add_(0, gripper_id, x)  # (G,)
        return total / count.clamp(min=1.0)  # (G,)

    joints_g = per_gripper(joints)  # (G,)
    l_trans, l_rot, l_joints = trans.mean(), rot.mean(), joints_g[present].mean()
    total = flow.weight_trans * l_trans + flow.weight_rot * l_rot + flow.weight_joints * l_joints
    with torch.no_grad():
        g_total = (
            flow.weight_trans * per_gripper(trans)
            + flow.weight_rot * per_gripper(rot)
            + flow.weight_joints * joints_g
        )
        g_total = torch.where(present, g_total, torch.full_like(g_total, float("nan")))
    return {
        "total": total,
        "trans": l_trans,
        "rot": l_rot,
        "joints": l_joints,
        "per_gripper": g_total,
    }


def batch_loss(net, batch: dict[str, torch.Tensor], flow: FlowConfig, num_grippers: int):
    """Loss terms of one batch on the straight path x0 -> x1 (gradients not yet applied).

    The batch has B conditions and B*M targets (:mod:`seededgrasp.train.tensor_batch`) or
    one target per condition (:func:`seededgrasp.train.batch.make_batch`); training and
    validation both score it here."""
    xt = interpolate(batch["x0"], batch["x1"], batch["t"])  # (B*M, 22)
    v = net(
        xt,
        batch["t"],
        batch["mask"],
        batch["gripper_id"],
        batch["scene_xyz"],
        batch["scene_normals"],
        batch["scene_curvature"],
        batch["seed_index"],
        batch["drop"],
        batch.get("scene_knn"),
    )  # (B*M, 22)
    return flow_loss(
        v,
        target_velocity(batch["x0"], batch["x1"]),
        batch["mask"],
        batch.get("target_gripper_id", batch["gripper_id"]),
        flow,
        num_grippers,
    )
