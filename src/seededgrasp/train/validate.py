"""Validation on eval scenes: flow loss per gripper and errors of sampled grasps.

For the first ``val_groups`` (scene, object) pairs of each gripper: the conditional loss on
one grasp per group (no augmentation, no condition drop), and K grasps sampled at that
grasp's first seed, scored by the distance from each sampled palm to the nearest
ground-truth palm of the object (metres) and the mean absolute joint difference to that
nearest grasp (joint units: m for the Panda, rad for the hands).
"""

from __future__ import annotations

import numpy as np
import torch

from seededgrasp.dataset.source import GraspSource, SceneGrasps
from seededgrasp.flow.path import interpolate, target_velocity
from seededgrasp.model.run_config import TrainConfig
from seededgrasp.model.sampler import GraspSampler
from seededgrasp.model.seededgrasp_net import SeededGraspNet
from seededgrasp.representation.spec import GripperSpec
from seededgrasp.representation.vector import GraspNormalizer
from seededgrasp.rng import rng_for
from seededgrasp.train.batch import make_batch
from seededgrasp.train.loss import flow_loss


def _groups(source: GraspSource, gripper: str, n: int) -> list[SceneGrasps]:
    out = []
    for scene in source.scenes(gripper):
        for obj in source.objects(gripper, scene):
            out.append(source.grasps(gripper, scene, obj))
            if len(out) == n:
                return out
    return out


@torch.no_grad()
def validate(
    net: SeededGraspNet,
    source: GraspSource,
    specs: dict[str, GripperSpec],
    normalizer: GraspNormalizer,
    cfg: TrainConfig,
) -> dict[str, dict[str, float]]:
    """Per gripper: ``loss``, ``trans_err`` (m), ``joint_err``; deterministic given cfg.seed."""
    was_training = net.training
    net.eval()
    dev = next(net.parameters()).device
    sampler = GraspSampler(net, normalizer, cfg.flow, specs)
    results: dict[str, dict[str, float]] = {}
    for gripper in source.grippers():
        if gripper not in net.cfg.grippers:
            continue
        blocks = _groups(source, gripper, cfg.val_groups)
        rng = rng_for("validate", cfg.seed, gripper)
        samples = [b.sample(0, 0) for b in blocks]
        batch = make_batch(
            samples, specs, net.cfg.grippers, normalizer, cfg.flow, None, rng, cond_drop=False
        )
        batch = {k: v.to(dev) for k, v in batch.items()}
        xt = interpolate(batch["x0"], batch["x1"], batch["t"])  # (B, 22) the training path
        v = net(
            xt,
            batch["t"],
            batch["mask"],
            batch["gripper_id"],
            batch["scene_xyz"],
            batch["scene_normals"],
            batch["scene_curvature"],
            batch["seed_index"],
        )
        loss = flow_loss(
            v,
            target_velocity(batch["x0"], batch["x1"]),
            batch["mask"],
            batch["gripper_id"],
            cfg.flow,
            len(net.cfg.grippers),
        )["total"].item()
        grasps = sampler.sample_batch(
            np.stack([b.scene_points for b in blocks]),
            np.stack([b.scene_normals for b in blocks]),
            np.stack([b.scene_curvature for b in blocks]),
            np.array([s.seed_index for s in samples]),
            [gripper] * len(blocks),
            k=cfg.val_k,
            seed=cfg.seed,
        )
        t_err, j_err = [], []
        for b, g in zip(blocks, grasps, strict=True):
            d = np.linalg.norm(g.palm_position[:, None] - b.palm_positions[None], axis=-1)  # (K, M)
            nearest = d.argmin(axis=1)
            t_err.append(d.min(axis=1).mean())
            j_err.append(np.abs(g.joints - b.joints[nearest]).mean())
        results[gripper] = {
            "loss": loss,
            "trans_err": float(np.mean(t_err)),
            "joint_err": float(np.mean(j_err)),
        }
    net.train(was_training)
    return results
