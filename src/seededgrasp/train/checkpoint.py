"""Atomic checkpoints (weights, optimiser, config, normalisation, gripper facts, RNG) and
loading them back for resuming or for inference (:func:`load_sampler`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from seededgrasp.errors import SeededGraspError
from seededgrasp.grasp.representation import GraspNormalizer
from seededgrasp.grasp.spec import GripperSpec
from seededgrasp.io import atomic_path
from seededgrasp.model.sampler import GraspSampler
from seededgrasp.model.seededgrasp_net import SeededGraspNet
from seededgrasp.train.config import TrainConfig, config_from_dict, config_to_dict

CHECKPOINT_NAME = "checkpoint.pt"
FORMAT = "seededgrasp-checkpoint/1"


def _spec_dict(spec: GripperSpec) -> dict:
    return {
        "joint_limits": spec.joint_limits.tolist(),
        "open_joints": spec.open_joints.tolist(),
        "palm_point": spec.palm_point.tolist(),
        "approach_axis": spec.approach_axis.tolist(),
    }


def save_checkpoint(
    path: str | Path,
    net: SeededGraspNet,
    optimizer: torch.optim.Optimizer | None,
    cfg: TrainConfig,
    normalizer: GraspNormalizer,
    specs: dict[str, GripperSpec],
    step: int,
    data: str = "",
    extra: dict[str, Any] | None = None,
    ema: dict[str, Any] | None = None,
) -> Path:
    """Write everything needed to resume or sample to ``path`` (temp file + rename);
    ``ema`` is :func:`seededgrasp.train.ema.ema_state`."""
    payload = {
        "format": FORMAT,
        "step": int(step),
        "data": data,
        "config": config_to_dict(cfg),
        "model": net.state_dict(),
        "ema": ema,
        "optimizer": optimizer.state_dict() if optimizer is not None else None,
        "normalizer": normalizer.state_dict(),
        "grippers": {name: _spec_dict(spec) for name, spec in specs.items()},
        "rng": {"torch": torch.get_rng_state()},
        "extra": extra or {},
    }
    with atomic_path(path) as tmp:
        torch.save(payload, tmp)
    return Path(path)


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """The checkpoint dict at ``path`` (tensors on the CPU); one-line error if unusable."""
    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    if not path.is_file():
        raise SeededGraspError(f"no checkpoint at {path}; train one with `seededgrasp train`")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # truncated or foreign file
        raise SeededGraspError(
            f"{path} is not a readable checkpoint ({type(exc).__name__})"
        ) from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise SeededGraspError(f"{path} is not a SeededGrasp checkpoint ({FORMAT})")
    return ckpt


def checkpoint_config(ckpt: dict[str, Any]) -> TrainConfig:
    return config_from_dict(ckpt["config"])


def checkpoint_specs(ckpt: dict[str, Any]) -> dict[str, GripperSpec]:
    """Gripper facts as trained, with the clouds taken from the model buffers."""
    cfg = checkpoint_config(ckpt)
    clouds = ckpt["model"]["gripper_xyz"].double().numpy()
    return {
        name: GripperSpec(
            name,
            np.asarray(d["joint_limits"]),
            np.asarray(d["open_joints"]),
            np.asarray(d["palm_point"]),
            np.asarray(d["approach_axis"]),
            clouds[cfg.model.grippers.index(name)],
        )
        for name, d in ckpt["grippers"].items()
    }


def sampling_weights(ckpt: dict[str, Any]) -> dict[str, torch.Tensor]:
    """The weights to sample with: the EMA when the checkpoint has one, else the raw ones."""
    ema = ckpt.get("ema")
    return ema["weights"] if ema else ckpt["model"]


def build_net(ckpt: dict[str, Any]) -> SeededGraspNet:
    """The network of a checkpoint with its sampling weights (:func:`sampling_weights`)."""
    net = SeededGraspNet(checkpoint_config(ckpt).model)
    net.load_state_dict(sampling_weights(ckpt))
    return net


def load_sampler(path: str | Path, device: str | torch.device = "cpu") -> GraspSampler:
    """A ready :class:`GraspSampler` from a checkpoint file or run folder."""
    ckpt = load_checkpoint(path)
    net = build_net(ckpt).to(device)
    return GraspSampler(
        net,
        GraspNormalizer.from_state_dict(ckpt["normalizer"]),
        checkpoint_config(ckpt).flow,
        checkpoint_specs(ckpt),
    )
