"""``seededgrasp train``: train the grasp generator (also under ``torchrun`` for DDP)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal

from seededgrasp.errors import SeededGraspError
from seededgrasp.train import distributed
from seededgrasp.train.config import train_preset


def main(
    data: str,
    out: Path | None = None,
    config: Literal["cpu-small", "paper"] = "cpu-small",
    steps: int | None = None,
    resume: bool = False,
    batch_size: int | None = None,
    checkpoint_every: int | None = None,
    snapshot_every: int | None = None,
    val_every: int | None = None,
    ema_decay: float | None = None,
    grasps_per_scene: int | None = None,
    lr: float | None = None,
    lr_schedule: Literal["cosine", "constant"] | None = None,
    warmup_steps: int | None = None,
    time_limit_s: float | None = None,
    half_turn_grippers: tuple[str, ...] | None = None,
    target_open: float | None = None,
    target_backoff: float | None = None,
    pack: Path | None = None,
    seed: int = 0,
    gripper_query: bool = True,
    gripper_cloud: bool = True,
    scene_origin: Literal["world", "seed"] = "world",
    progress: bool = True,
) -> None:
    """Train the flow-matching grasp generator.

    Args:
        data: `synthetic` (procedural boxes and cylinders) or a dataset folder.
        out: run folder: checkpoint.pt, config.json, tb/ (TensorBoard), metrics.jsonl
            (required unless --pack).
        config: preset: `cpu-small` (2 CPU cores) or `paper` (the method's network).
        steps: total optimiser steps to reach (default: the preset's).
        resume: continue from OUT/checkpoint.pt exactly where it stopped.
        batch_size: grasps per process and step (default: the preset's).
        checkpoint_every: steps between checkpoints (also written on Ctrl-C and at the end).
        snapshot_every: keep a copy of the checkpoint every this many steps in
            OUT/snapshots/ (for a learning curve; 0: none).
        val_every: steps between validations on the eval split, also run at the end (0: none).
        ema_decay: decay of the EMA weights that validation and sampling use (default: the
            preset's; 0: sample with the raw weights).
        grasps_per_scene: flow-matching targets per scene encoding (default: the preset's;
            1: one grasp per encoding, as in the method).
        lr: peak learning rate (default: the preset's).
        lr_schedule: `cosine` decay to 1 % of the peak at STEPS, or `constant`.
        warmup_steps: linear warm-up steps (default: the preset's).
        time_limit_s: stop with a checkpoint after this many seconds (0: none); `--resume`
            continues on the same schedule.
        half_turn_grippers: grippers whose grasp equals its half turn about the approach
            axis (e.g. franka_panda): targets in the form nearer the start's roll.
        target_open: train on pre-grasps: joints this fraction of the way to open (0: exact).
        target_backoff: ... and the palm this far (m) back along the approach (0: exact).
        pack: write the training split of DATA as one .npz to PACK (train later with
            `--data PACK.npz`, e.g. on a GPU machine) and exit.
        seed: seed of every random draw (data, augmentation, noise, initial weights).
        gripper_query: the learnable query per gripper (`--no-gripper-query`: the method's
            ablation without it).
        gripper_cloud: the gripper point-cloud tokens (`--no-gripper-cloud`: the ablation
            with the query token only).
        scene_origin: origin of the scene coordinates the encoder sees: `world` (the
            method's) or `seed` (the cloud relative to the seed point; issue 13's ablation).
        progress: show a progress bar.
    """
    from seededgrasp.model.config import model_preset
    from seededgrasp.train.loop import train

    overrides = {
        k: v
        for k, v in dict(
            steps=steps,
            batch_size=batch_size,
            checkpoint_every=checkpoint_every,
            snapshot_every=snapshot_every,
            val_every=val_every,
            ema_decay=ema_decay,
            grasps_per_scene=grasps_per_scene,
            lr=lr,
            lr_schedule=lr_schedule,
            warmup_steps=warmup_steps,
            time_limit_s=time_limit_s,
            half_turn_grippers=half_turn_grippers,
            target_open=target_open,
            target_backoff=target_backoff,
        ).items()
        if v is not None
    }
    if not (gripper_query and gripper_cloud) or scene_origin != "world":
        overrides["model"] = model_preset(
            config,
            use_gripper_query=gripper_query,
            use_gripper_cloud=gripper_cloud,
            scene_origin=scene_origin,
        )
    cfg = train_preset(config, seed=seed, **overrides)
    if pack is not None:
        from seededgrasp.train.loop import build, open_split

        _, specs, _ = build(cfg)
        path = open_split(data, cfg, specs, progress).save(pack, specs)
        print(
            f"packed the training split of {data} into {path} ({path.stat().st_size / 1e6:.1f} MB)"
        )
        return
    if out is None:
        raise SeededGraspError("train needs --out RUN_FOLDER (or --pack FILE to pack the data)")
    info = distributed.setup()
    try:
        result = train(cfg, data, out, resume=resume, progress=progress)
    finally:
        distributed.teardown(info)
    if info.is_main:
        last = f"{result.losses[-1]:.4f}" if result.losses else "n/a"
        print(
            f"trained steps {result.start_step}..{result.end_step}, last loss {last}; "
            f"checkpoint {Path(out) / 'checkpoint.pt'}"
        )
        if result.validation:
            print(json.dumps(result.validation, indent=2))


if __name__ == "__main__":
    import tyro

    try:
        tyro.cli(main)
    except SeededGraspError as exc:
        raise SystemExit(f"error: {exc}") from None
