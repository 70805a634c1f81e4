"""Validation on eval scenes: flow loss per gripper and errors of sampled grasps.

For the first ``val_groups`` (scene, object) pairs of each gripper: the conditional loss on
one grasp per group (no augmentation, no condition drop), and K grasps sampled at that
grasp's first seed, scored by the distance from each sampled palm to the nearest
ground-truth palm of the object (metres) and the mean absolute joint difference to that
nearest grasp (joint units: m for the Panda, rad for the hands). Beside the palm error, its
floor on these labels (``palm_error_floor``): what a perfect sampler of the data would score.
"""

from __future__ import annotations

import numpy as np
import torch

from seededgrasp.dataset.source import GraspSource, SceneGrasps
from seededgrasp.model.run_config import TrainConfig
from seededgrasp.model.sampler import GraspSampler
from seededgrasp.model.seededgrasp_net import SeededGraspNet
from seededgrasp.representation.spec import GripperSpec
from seededgrasp.representation.vector import GraspNormalizer
from seededgrasp.rng import rng_for
from seededgrasp.train.batch import make_batch
from seededgrasp.train.loss import batch_loss
from seededgrasp.train.tensor_batch import seed_targets


def _groups(source: GraspSource, gripper: str, n: int) -> list[SceneGrasps]:
    out = []
    for scene in source.scenes(gripper):
        for obj in source.objects(gripper, scene):
            out.append(source.grasps(gripper, scene, obj))
            if len(out) == n:
                return out
    return out


def palm_error_floor(block: SceneGrasps, seed_index: int, radius: float) -> float:
    """Leave-one-out floor of the palm error for one group (m); NaN with a single grasp.

    For each ground truth with a seed within ``radius`` of ``seed_index`` (the grasps
    training draws as targets of that condition), the distance to the nearest OTHER
    ground-truth palm of the object, averaged. A perfect sampler draws grasps like these,
    and a fresh draw lies about this far from the stored ones (a little less: it has all M
    as neighbours, not M - 1), so no generator scores much below it on these labels.
    """
    if len(block) < 2:
        return float("nan")
    pts = torch.as_tensor(block.scene_points)  # (N, 3)
    near = seed_targets(pts[block.seed_indices], pts[seed_index], radius).numpy()  # (M,)
    if not near.any():
        return float("nan")
    d = np.linalg.norm(block.palm_positions[:, None] - block.palm_positions[None], axis=-1)
    np.fill_diagonal(d, np.inf)  # (M, M) leave each grasp out of its own neighbours
    return float(d[near].min(axis=1).mean())


@torch.no_grad()
def validate(
    net: SeededGraspNet,
    source: GraspSource,
    specs: dict[str, GripperSpec],
    normalizer: GraspNormalizer,
    cfg: TrainConfig,
) -> dict[str, dict[str, float]]:
    """Per gripper: ``loss``, ``trans_err`` (m), ``joint_err`` and, where a group has two
    grasps or more, ``trans_floor`` (m); deterministic given cfg.seed."""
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
        loss = batch_loss(net, batch, cfg.flow, len(net.cfg.grippers))["total"].item()
        grasps = sampler.sample_batch(
            np.stack([b.scene_points for b in blocks]),
            np.stack([b.scene_normals for b in blocks]),
            np.stack([b.scene_curvature for b in blocks]),
            np.array([s.seed_index for s in samples]),
            [gripper] * len(blocks),
            k=cfg.val_k,
            seed=cfg.seed,
        )
        floors = [
            palm_error_floor(b, s.seed_index, cfg.seed_radius)
            for b, s in zip(blocks, samples, strict=True)
        ]
        finite = [f for f in floors if np.isfinite(f)]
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
        if finite:
            results[gripper]["trans_floor"] = float(np.mean(finite))
    net.train(was_training)
    return results
