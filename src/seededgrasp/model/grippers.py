"""The grippers a model serves: their network inputs, and a checkpoint re-targeted to others.

The network knows a gripper by two things: its point cloud (encoded into tokens, the same
encoder for every gripper) and a learnable query (one row of ``gripper_query``). So a
trained model can serve a gripper it never saw: :func:`serve_grippers` keeps every weight,
carries each known gripper's rows by name and gives a new gripper its own cloud and the
mean of the known queries, an average gripper told apart by its geometry. A fine-tune
(``seededgrasp train --init``) or an export (``seededgrasp export-model --grippers``)
starts from there (docs/grippers.md, "Training for your gripper").
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.geometry import pca_normals_curvature
from seededgrasp.model.checkpoint import sampling_weights, spec_dict
from seededgrasp.model.encoder import knn_indices
from seededgrasp.representation.spec import GripperSpec
from seededgrasp.representation.vector import GraspNormalizer

PER_GRIPPER = (
    "gripper_query",
    "gripper_xyz",
    "gripper_normals",
    "gripper_curvature",
    "gripper_knn",
)
"""The network's tensors with one row per gripper of ``ModelConfig.grippers``."""


def gripper_inputs(specs: list[GripperSpec], n: int) -> tuple[torch.Tensor, ...]:
    """(G, n, 3) clouds in the palm frame, their PCA normals and (G, n) curvature."""
    xyz, nrm, cur = [], [], []
    for spec in specs:
        cloud = spec.cloud
        if len(cloud) != n:
            raise SeededGraspError(
                f"{spec.name} cloud has {len(cloud)} points, the model wants {n}"
            )
        normals, curvature = pca_normals_curvature(cloud, k=16)
        xyz.append(cloud)
        nrm.append(normals)
        cur.append(curvature)
    f = torch.float32
    return (
        torch.as_tensor(np.stack(xyz), dtype=f),
        torch.as_tensor(np.stack(nrm), dtype=f),
        torch.as_tensor(np.stack(cur), dtype=f),
    )


def serve_grippers(
    ckpt: dict[str, Any], grippers: tuple[str, ...], specs: dict[str, GripperSpec]
) -> dict[str, Any]:
    """``ckpt`` (sampling weights only) serving ``grippers`` in that order.

    A gripper the checkpoint knows keeps its query, clouds, normalisation bounds and facts;
    a new one (its spec in ``specs``) gets the cloud of its spec and the mean of the known
    queries. Every other weight is the checkpoint's. Returns a new checkpoint dict."""
    grippers = tuple(grippers)
    check(
        len(grippers) >= 1 and len(set(grippers)) == len(grippers),
        f"list each gripper once, got {list(grippers)}",
    )
    model = dict(ckpt["config"]["model"])
    old = tuple(model["grippers"])
    if grippers == old:
        return ckpt
    new = [g for g in grippers if g not in old]
    missing = [g for g in new if g not in specs]
    check(not missing, f"no gripper facts for {', '.join(missing)} (load them with gripper_spec)")
    weights = dict(sampling_weights(ckpt))
    n = int(model["gripper_points"])
    if new:
        xyz, normals, curvature = gripper_inputs([specs[g] for g in new], n)
        knn = knn_indices(xyz, int(model["knn"]))
        fresh = {
            "gripper_xyz": xyz,
            "gripper_normals": normals,
            "gripper_curvature": curvature,
            "gripper_knn": knn,
        }
        if "gripper_query" in weights:
            mean = weights["gripper_query"].mean(dim=0, keepdim=True)
            fresh["gripper_query"] = mean.expand(len(new), -1)
    for key in PER_GRIPPER:
        if key not in weights:
            continue
        rows = [
            weights[key][old.index(g)] if g in old else fresh[key][new.index(g)].to(weights[key])
            for g in grippers
        ]
        weights[key] = torch.stack(rows)  # (G, ...)
    saved = GraspNormalizer.from_state_dict(ckpt["normalizer"])
    norm = GraspNormalizer(trans_bound=saved.trans_bound)
    for g in grippers:
        if g in old:
            norm.lower[g], norm.upper[g], norm.masks[g] = (
                saved.lower[g],
                saved.upper[g],
                saved.masks[g],
            )
        else:
            norm.add(specs[g])
    facts = {g: ckpt["grippers"][g] if g in old else spec_dict(specs[g]) for g in grippers}
    model["grippers"] = grippers
    extra = {**ckpt.get("extra", {}), "grippers_from": list(old)}
    return {
        **ckpt,
        "config": {**ckpt["config"], "model": model},
        "model": weights,
        "ema": None,
        "optimizer": None,
        "rng": None,
        "normalizer": norm.state_dict(),
        "grippers": facts,
        "extra": extra,
    }
