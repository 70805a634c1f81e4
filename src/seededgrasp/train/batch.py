"""Turning drawn samples into one training batch of flow-matching pairs.

Per sample: augment, take the seed point and normal, encode the ground truth as x1 and the
canonical grasp at that seed (plus ``x0_noise`` Gaussian noise) as x0, both normalised;
x1's Euler angles are moved to the representative nearest x0 (:func:`flow_target`). Then
t ~ Beta(1.5, 1) and the condition-drop flags. All randomness comes from ``rng``.
"""

from __future__ import annotations

import numpy as np
import torch

from seededgrasp.dataset.source import GraspSample
from seededgrasp.flow.path import sample_time
from seededgrasp.geometry import knn_graph
from seededgrasp.model.config import FlowConfig
from seededgrasp.model.run_config import AugmentConfig
from seededgrasp.model.sampler import start_vectors
from seededgrasp.representation.spec import GripperSpec
from seededgrasp.representation.vector import GraspNormalizer, flow_target, pose_to_vector
from seededgrasp.train.augment import augment


def make_batch(
    samples: list[GraspSample],
    specs: dict[str, GripperSpec],
    grippers: tuple[str, ...],
    normalizer: GraspNormalizer,
    flow: FlowConfig,
    aug: AugmentConfig | None,
    rng: np.random.Generator,
    cond_drop: bool = True,
    knn: int | None = None,
) -> dict[str, torch.Tensor]:
    """Tensors x0, x1 (B, 22), t (B,), drop (B,), mask (B, 16), gripper_id (B,), clouds;
    with ``knn`` also each scene's k-NN graph (B, N, k) (a k-d tree beats a dense top-k)."""
    x0s, x1s, pts, nrm, cur, seeds, masks = [], [], [], [], [], [], []
    for s in samples:
        s = augment(s, aug, rng) if aug is not None else s
        spec = specs[s.gripper]
        p, n = s.scene_points[s.seed_index], s.scene_normals[s.seed_index]
        x0 = start_vectors(p[None], n[None], [spec], normalizer, flow, 1, rng)[0, 0]  # (22,)
        x1 = normalizer.normalize(
            pose_to_vector(s.palm_position, s.hand_rotation, s.joints, p, spec), spec.name
        )  # (22,)
        x0s.append(x0)
        x1s.append(flow_target(x0, x1, normalizer.angle_period(spec.name)))
        pts.append(s.scene_points)
        nrm.append(s.scene_normals)
        cur.append(s.scene_curvature)
        seeds.append(s.seed_index)
        masks.append(normalizer.masks[spec.name])
    B = len(samples)
    t = sample_time(rng, B, flow.time_alpha, flow.time_beta)
    drop = rng.uniform(size=B) < flow.cond_drop_prob if cond_drop else np.zeros(B, bool)
    f32 = torch.float32
    out = {}
    if knn is not None:
        out["scene_knn"] = torch.as_tensor(knn_graph(np.stack(pts), knn))
    return out | {
        "x0": torch.as_tensor(np.stack(x0s), dtype=f32),
        "x1": torch.as_tensor(np.stack(x1s), dtype=f32),
        "t": torch.as_tensor(t, dtype=f32),
        "drop": torch.as_tensor(drop),
        "mask": torch.as_tensor(np.stack(masks), dtype=f32),
        "gripper_id": torch.tensor([grippers.index(s.gripper) for s in samples]),
        "scene_xyz": torch.as_tensor(np.stack(pts), dtype=f32),
        "scene_normals": torch.as_tensor(np.stack(nrm), dtype=f32),
        "scene_curvature": torch.as_tensor(np.stack(cur), dtype=f32),
        "seed_index": torch.as_tensor(np.asarray(seeds, dtype=np.int64)),
    }
