"""Typed training configs and the ``paper`` / ``cpu-small`` presets."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.model.config import FlowConfig, ModelConfig, model_preset


@dataclass(frozen=True)
class AugmentConfig:
    """Random rigid motion applied to clouds, seed and grasp together, then point jitter."""

    z_rotation: float = 3.141592653589793  # yaw drawn from [-z_rotation, z_rotation] rad
    xy_shift: float = 0.05  # translation in x and y drawn from [-xy_shift, xy_shift] m
    point_noise: float = 0.002  # std of Gaussian noise on cloud points, metres

    def __post_init__(self) -> None:
        check(
            self.z_rotation >= 0 and self.xy_shift >= 0 and self.point_noise >= 0,
            "augment values must be >= 0",
        )


@dataclass(frozen=True)
class TrainConfig:
    """Everything a training run depends on; saved as RUN/config.json and in checkpoints."""

    preset: str = "cpu-small"
    model: ModelConfig = field(default_factory=lambda: model_preset("cpu-small"))
    flow: FlowConfig = field(default_factory=FlowConfig)
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    batch_size: int = 16  # per process
    lr: float = 3e-4
    weight_decay: float = 0.0
    warmup_steps: int = 500  # linear warm-up, then constant
    grad_clip: float = 1.0
    ema_decay: float = 0.999  # EMA of the weights that sampling uses (train/ema.py); 0 = raw
    steps: int = 10_000  # total optimiser steps
    checkpoint_every: int = 500
    log_every: int = 10
    val_every: int = 2000  # and at the end; 0 = no validation
    val_groups: int = 8  # (scene, object) groups per gripper in validation
    val_k: int = 8  # sampled grasps per validation seed
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("batch_size", "steps", "checkpoint_every", "log_every", "val_groups", "val_k"):
            check(getattr(self, name) >= 1, f"train.{name} must be >= 1, got {getattr(self, name)}")
        check(self.lr > 0, "train.lr must be > 0")
        check(
            self.weight_decay >= 0 and self.warmup_steps >= 0 and self.val_every >= 0,
            "train.weight_decay, warmup_steps and val_every must be >= 0",
        )
        check(self.grad_clip > 0, "train.grad_clip must be > 0")
        check(0 <= self.ema_decay < 1, f"train.ema_decay must be in [0, 1), got {self.ema_decay}")


TRAIN_PRESETS: dict[str, dict] = {
    # The method's network; batch per GPU, two GPUs in the method (48 h on two A100s).
    "paper": dict(
        batch_size=64,
        lr=1e-4,
        warmup_steps=2000,
        steps=400_000,
        ema_decay=0.9999,
        checkpoint_every=2000,
        val_every=10_000,
        val_groups=32,
        val_k=32,
    ),
    # Narrow model for 2 CPU cores: about two hours (see docs/model.md for the rate).
    "cpu-small": dict(
        batch_size=16, lr=3e-4, warmup_steps=500, steps=10_000, checkpoint_every=500, val_every=2000
    ),
}


def train_preset(name: str, **overrides) -> TrainConfig:
    """The training config called ``name`` (its model preset of the same name) + overrides."""
    if name not in TRAIN_PRESETS:
        raise SeededGraspError(f"unknown config {name!r}; valid: {', '.join(TRAIN_PRESETS)}")
    values = dict(TRAIN_PRESETS[name], preset=name, model=model_preset(name))
    values.update(overrides)
    return TrainConfig(**values)


def config_to_dict(cfg: TrainConfig) -> dict:
    return dataclasses.asdict(cfg)


def config_from_dict(d: dict) -> TrainConfig:
    """Rebuild a TrainConfig saved with :func:`config_to_dict` (tuples restored)."""
    model = dict(d["model"])
    model["edge_channels"] = tuple(model["edge_channels"])
    model["grippers"] = tuple(model["grippers"])
    rest = {k: v for k, v in d.items() if k not in ("model", "flow", "augment")}
    return TrainConfig(
        model=ModelConfig(**model),
        flow=FlowConfig(**d["flow"]),
        augment=AugmentConfig(**d["augment"]),
        **rest,
    )
