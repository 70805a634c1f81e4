"""The ``paper`` / ``cpu-small`` / ``cpu-wide`` training presets (the config type itself,
:class:`~seededgrasp.model.run_config.TrainConfig`, is recorded in every checkpoint and
lives in :mod:`seededgrasp.model.run_config`)."""

from __future__ import annotations

from seededgrasp.errors import SeededGraspError
from seededgrasp.model.config import model_preset
from seededgrasp.model.run_config import TrainConfig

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
    # Narrow model for 2 CPU cores: 8 scenes x 32 grasps per step (about 1 s), so the
    # 8000 steps (2 M samples) take about two hours (docs/model.md).
    "cpu-small": dict(
        batch_size=8,
        grasps_per_scene=32,
        lr=1e-3,  # picked by a short sweep (docs/model.md, "Presets"); 5e-4 before
        warmup_steps=200,
        steps=8000,
        checkpoint_every=250,
        val_every=1000,
    ),
}
# cpu-small's schedule for the wider DiT (issue 13's width ablation, docs/model.md).
TRAIN_PRESETS["cpu-wide"] = dict(TRAIN_PRESETS["cpu-small"])


def train_preset(name: str, **overrides) -> TrainConfig:
    """The training config called ``name`` (its model preset of the same name) + overrides."""
    if name not in TRAIN_PRESETS:
        raise SeededGraspError(f"unknown config {name!r}; valid: {', '.join(TRAIN_PRESETS)}")
    values = dict(TRAIN_PRESETS[name], preset=name, model=model_preset(name))
    values.update(overrides)
    return TrainConfig(**values)
