"""``seededgrasp train``: train the grasp generator (also under ``torchrun`` for DDP)."""

from __future__ import annotations

import dataclasses
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from seededgrasp.errors import SeededGraspError
from seededgrasp.train import distributed
from seededgrasp.train.config import train_preset


@dataclass
class TrainArgs:
    """Train the flow-matching grasp generator (a flag left unset takes the preset's value)."""

    data: str
    """`synthetic` (procedural boxes and cylinders) or a dataset folder."""
    out: Path | None = None
    """Run folder: checkpoint.pt, config.json, tb/ (TensorBoard), metrics.jsonl (required unless
    --pack)."""
    config: Literal["cpu-small", "cpu-wide", "paper"] = "cpu-small"
    """Preset: `cpu-small` (2 CPU cores), `cpu-wide` (its DiT twice as wide) or `paper` (the
    method's network)."""
    steps: int | None = None
    """Total optimiser steps to reach (default: the preset's)."""
    resume: bool = False
    """Continue from OUT/checkpoint.pt exactly where it stopped."""
    batch_size: int | None = None
    """Grasps per process and step (default: the preset's)."""
    checkpoint_every: int | None = None
    """Steps between checkpoints (also written on Ctrl-C and at the end)."""
    snapshot_every: int | None = None
    """Keep a copy of the checkpoint every this many steps in OUT/snapshots/ (for a learning curve;
    0: none)."""
    val_every: int | None = None
    """Steps between validations on the eval split, also run at the end (0: none)."""
    ema_decay: float | None = None
    """Decay of the EMA weights that validation and sampling use (default: the preset's; 0: sample
    with the raw weights)."""
    grasps_per_scene: int | None = None
    """Flow-matching targets per scene encoding (default: the preset's; 1: one grasp per encoding,
    as in the method)."""
    lr: float | None = None
    """Peak learning rate (default: the preset's)."""
    lr_schedule: Literal["cosine", "constant"] | None = None
    """`cosine` decay to 1 % of the peak at STEPS, or `constant`."""
    warmup_steps: int | None = None
    """Linear warm-up steps (default: the preset's)."""
    time_limit_s: float | None = None
    """Stop with a checkpoint after this many seconds (0: none); `--resume` continues on the same
    schedule."""
    half_turn_grippers: tuple[str, ...] | None = None
    """Grippers whose grasp equals its half turn about the approach axis (e.g. franka_panda):
    targets in the form nearer the start's roll."""
    target_open: float | None = None
    """Train on pre-grasps: joints this fraction of the way to open (0: exact)."""
    target_backoff: float | None = None
    """... and the palm this far (m) back along the approach (0: exact)."""
    target_grippers: tuple[str, ...] | None = None
    """Only these grippers' targets are moved by --target-open/--target-backoff (default: all)."""
    init: str | None = None
    """Start from this checkpoint's sampling weights with a fresh optimiser and schedule (a
    fine-tune; same --config and model switches; --grippers may differ: a gripper new to
    the model starts from everything else the init learnt)."""
    lifted: tuple[str, ...] | None = None
    """Every-sample eval folders on DATA's train scenes: train on the generator's own samples
    that lifted there (self-training; with --init, the generator that made them)."""
    lifted_top: int | None = None
    """Per trial, keep the N lifting samples --lifted-verifier scores highest (default: all)."""
    lifted_verifier: str | None = None
    """verifier.pt ranking the lifting samples for --lifted-top."""
    pack: Path | None = None
    """Write the training split of DATA as one .npz to PACK (train later with `--data PACK.npz`,
    e.g. on a GPU machine) and exit."""
    seed: int = 0
    """Seed of every random draw (data, augmentation, noise, initial weights)."""
    gripper_query: bool = True
    """The learnable query per gripper (`--no-gripper-query`: the method's ablation without it)."""
    gripper_cloud: bool = True
    """The gripper point-cloud tokens (`--no-gripper-cloud`: the ablation with the query token
    only)."""
    scene_origin: Literal["world", "seed"] = "world"
    """Origin of the scene coordinates the encoder sees: `world` (the method's) or `seed` (the
    cloud relative to the seed point; issue 13's ablation)."""
    grippers: tuple[str, ...] | None = None
    """The grippers the model serves, one query each (default: the preset's built-ins); to
    train for a gripper of your own, name it (a folder gripper, docs/grippers.md), e.g.
    `--grippers my_hand` or `--grippers franka_panda my_hand`."""
    seed_tokens: int | None = None
    """Scene points nearest the seed kept as conditioning tokens (default: the method's 16; more
    is issue 13's local-crop ablation: 64 see about the whole target object)."""
    progress: bool = True
    """Show a progress bar."""


def main(args: TrainArgs) -> None:
    """Train the flow-matching grasp generator; a flag left unset takes the preset's value."""
    from seededgrasp.model.config import model_preset
    from seededgrasp.model.run_config import TrainConfig
    from seededgrasp.train.loop import train

    # every flag named like a TrainConfig field overrides the preset's value when set
    fields = {f.name for f in dataclasses.fields(TrainConfig)} - {"seed"}
    overrides = {k: getattr(args, k) for k in sorted(fields) if getattr(args, k, None) is not None}
    model = {
        "use_gripper_query": args.gripper_query,
        "use_gripper_cloud": args.gripper_cloud,
        "scene_origin": args.scene_origin,
    }
    if args.seed_tokens is not None:
        model["seed_tokens"] = args.seed_tokens
    if args.grippers is not None:
        model["grippers"] = args.grippers
    overrides["model"] = model_preset(args.config, **model)  # the preset's, with the switches
    cfg = train_preset(args.config, seed=args.seed, **overrides)
    if args.pack is not None:
        from seededgrasp.train.loop import build, open_split

        _, specs, _ = build(cfg)
        path = open_split(args.data, cfg, specs, args.progress).save(args.pack, specs)
        size = path.stat().st_size / 1e6
        print(f"packed the training split of {args.data} into {path} ({size:.1f} MB)")
        return
    if args.out is None:
        raise SeededGraspError("train needs --out RUN_FOLDER (or --pack FILE to pack the data)")
    info = distributed.setup()
    try:
        result = train(cfg, args.data, args.out, resume=args.resume, progress=args.progress)
    finally:
        distributed.teardown(info)
    if info.is_main:
        last = f"{result.losses[-1]:.4f}" if result.losses else "n/a"
        print(
            f"trained steps {result.start_step}..{result.end_step}, last loss {last}; "
            f"checkpoint {Path(args.out) / 'checkpoint.pt'}"
        )
        if result.validation:
            print(json.dumps(result.validation, indent=2))


if __name__ == "__main__":  # torchrun -m seededgrasp.train.cli ...: as `seededgrasp train`
    # (one `error:` line and exit 2 for a mistake, SIGTERM / Ctrl-C: a checkpoint, exit 130)
    from seededgrasp.cli import main as cli_main

    cli_main(["train", *sys.argv[1:]])
