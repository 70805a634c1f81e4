"""Typed configs of the network (``ModelConfig``) and of the flow method (``FlowConfig``).

Every number of the method is a named default here; presets are looked up by name with
:func:`model_preset` (``paper`` = the method's numbers, ``cpu-small`` = narrower widths
and fewer layers for 2 CPU cores; point counts, neighbours and token counts never change).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.representation.spec import GRIPPER_NAMES


@dataclass(frozen=True)
class ModelConfig:
    """Encoders, tokens and DiT of the SeededGrasp generator."""

    scene_points: int = 2048  # scene cloud p_c size
    gripper_points: int = 1024  # gripper cloud p_r size
    knn: int = 16  # EdgeConv neighbourhood
    fourier_freqs: int = 6  # octaves of Fourier features per coordinate
    fourier_base: float = 1.0  # lowest frequency, cycles per metre (1 m wavelength)
    edge_channels: tuple[int, ...] = (64, 64, 128, 256)  # EdgeConv widths (DGCNN's)
    point_dim: int = 512  # per-point feature width = token width
    seed_tokens: int = 16  # scene points nearest the seed kept as tokens
    hidden: int = 512  # DiT width
    depth: int = 8  # DiT blocks
    heads: int = 8  # attention heads
    mlp_ratio: float = 4.0
    time_freq_dim: int = 256  # sinusoidal time embedding size (DiT's)
    grippers: tuple[str, ...] = GRIPPER_NAMES  # one learnable query per gripper
    use_gripper_query: bool = True  # ablation: robot tokens without the learnable query
    use_gripper_cloud: bool = True  # ablation: no gripper cloud (query token only)
    scene_origin: Literal["world", "seed"] = "world"
    """Origin of the scene coordinates the Fourier features see: ``world`` (the method's)
    or ``seed`` (the cloud minus the seed point, so the scene tokens do not change when the
    whole scene moves, as the grasp vector already does not: issue 13's seed frame)."""

    def __post_init__(self) -> None:
        for name in (
            "scene_points",
            "gripper_points",
            "knn",
            "point_dim",
            "hidden",
            "depth",
            "heads",
            "seed_tokens",
            "time_freq_dim",
        ):
            check(getattr(self, name) >= 1, f"model.{name} must be >= 1, got {getattr(self, name)}")
        check(self.fourier_freqs >= 0, "model.fourier_freqs must be >= 0")
        check(self.fourier_base > 0, "model.fourier_base must be > 0 cycles per metre")
        check(
            len(self.edge_channels) >= 1 and min(self.edge_channels) >= 1,
            "model.edge_channels needs at least one positive width",
        )
        check(
            self.hidden % self.heads == 0,
            f"model.hidden ({self.hidden}) must be divisible by model.heads ({self.heads})",
        )
        check(self.mlp_ratio > 0, "model.mlp_ratio must be > 0")
        check(self.seed_tokens <= self.scene_points, "model.seed_tokens must be <= scene_points")
        check(
            self.knn <= min(self.scene_points, self.gripper_points),
            "model.knn must be <= the number of points",
        )
        check(
            len(self.grippers) >= 1 and len(set(self.grippers)) == len(self.grippers),
            "model.grippers must list distinct gripper names",
        )
        check(
            self.scene_origin in ("world", "seed"),
            f"model.scene_origin must be 'world' or 'seed', got {self.scene_origin!r}",
        )
        check(
            self.use_gripper_query or self.use_gripper_cloud,
            "the model needs the gripper query or the gripper cloud (both are off)",
        )

    @property
    def robot_tokens(self) -> int:
        """Tokens in f_r: [max, mean] from the cloud (if used) + the query (if used)."""
        return 2 * self.use_gripper_cloud + int(self.use_gripper_query)

    @property
    def scene_tokens(self) -> int:
        return 2 + self.seed_tokens


def whole_steps(step: float) -> bool:
    """True when Euler steps of ``step`` cover t = 0 .. 1 exactly (0.2: 5 steps)."""
    return 0 < step <= 1 and abs(round(1 / step) * step - 1) < 1e-6


@dataclass(frozen=True)
class FlowConfig:
    """The flow-matching method: time law, guidance, sampler and start grasp."""

    time_alpha: float = 1.5  # t ~ Beta(alpha, beta), biased toward t -> 1
    time_beta: float = 1.0
    cond_drop_prob: float = 0.1  # drop f_r and f_c together in training (CFG)
    guidance: float = 1.1  # w at inference
    step: float = 0.2  # forward Euler step from t = 0 to 1 (5 steps)
    standoff: float = 0.06  # metres from the seed along its normal to the canonical palm
    x0_noise: float = 0.1  # std of Gaussian noise on the normalised canonical grasp
    exact_first: bool = True  # sampling: start 0 of K is the exact canonical grasp (the method's)
    trans_bound: float = 0.15  # +- metres of palm minus seed mapped to [-1, 1]
    weight_trans: float = 0.4  # loss weights
    weight_rot: float = 0.04
    weight_joints: float = 0.8

    def __post_init__(self) -> None:
        check(self.time_alpha > 0 and self.time_beta > 0, "flow.time_alpha/beta must be > 0")
        check(0.0 <= self.cond_drop_prob < 1.0, "flow.cond_drop_prob must be in [0, 1)")
        check(self.step > 0 and self.step <= 1, "flow.step must be in (0, 1]")
        check(whole_steps(self.step), f"flow.step {self.step} must divide [0, 1] into whole steps")
        check(self.standoff >= 0, "flow.standoff must be >= 0 metres")
        check(self.x0_noise >= 0, "flow.x0_noise must be >= 0")
        check(self.trans_bound > 0, "flow.trans_bound must be > 0 metres")
        check(
            min(self.weight_trans, self.weight_rot, self.weight_joints) >= 0,
            "flow loss weights must be >= 0",
        )


PRESETS: dict[str, ModelConfig] = {
    "paper": ModelConfig(),
    "cpu-small": ModelConfig(
        edge_channels=(32, 32, 64), point_dim=128, hidden=128, depth=4, heads=4, time_freq_dim=128
    ),
    # cpu-small's encoder with a DiT (and tokens) twice as wide: issue 13's width ablation.
    "cpu-wide": ModelConfig(
        edge_channels=(32, 32, 64), point_dim=256, hidden=256, depth=4, heads=8, time_freq_dim=128
    ),
}


def model_preset(name: str, **overrides) -> ModelConfig:
    """The model config called ``name`` with ``overrides`` applied."""
    if name not in PRESETS:
        raise SeededGraspError(f"unknown model preset {name!r}; valid: {', '.join(PRESETS)}")
    return dataclasses.replace(PRESETS[name], **overrides)
