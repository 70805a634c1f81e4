"""The training loop: uniform sampling, flow-matching steps, logs, checkpoints, resume, DDP.

Every batch is a pure function of (seed, rank, step) (:func:`seededgrasp.rng.rng_for`), so a
run resumed from a checkpoint draws exactly the batches an uninterrupted run would have,
and with the restored optimiser state it follows the same loss curve.
"""

from __future__ import annotations

import json
import math
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable
from dataclasses import MISSING, dataclass, field, fields, replace
from pathlib import Path

import numpy as np
import torch

from seededgrasp.dataset.source import GraspSource
from seededgrasp.errors import SeededGraspError, check
from seededgrasp.io import changed_fields, save_config, write_text
from seededgrasp.model.checkpoint import (
    CHECKPOINT_NAME,
    load_checkpoint,
    sampling_weights,
    save_checkpoint,
)
from seededgrasp.model.grippers import gripper_inputs, serve_grippers
from seededgrasp.model.run_config import TrainConfig, config_to_dict
from seededgrasp.model.seededgrasp_net import SeededGraspNet, count_parameters
from seededgrasp.representation.spec import GripperSpec, gripper_spec
from seededgrasp.representation.vector import GraspNormalizer
from seededgrasp.rng import rng_for
from seededgrasp.train import distributed
from seededgrasp.train.data import open_source
from seededgrasp.train.ema import ema_of, ema_state, load_ema_state
from seededgrasp.train.lifted import lifted_split
from seededgrasp.train.loss import batch_loss
from seededgrasp.train.tensor_batch import BatchMaker
from seededgrasp.train.tensors import PACKED_SUFFIX, TensorData, load_packed, load_split
from seededgrasp.train.validate import validate


@dataclass
class TrainResult:
    """What one invocation did: the steps it ran and their total losses."""

    out: Path
    start_step: int
    end_step: int
    losses: list[float] = field(default_factory=list)
    validation: dict = field(default_factory=dict)
    net: SeededGraspNet | None = None  # the trained raw weights (unwrapped from DDP)
    sampling_net: SeededGraspNet | None = None  # what validation and sampling use (the EMA)


def build(
    cfg: TrainConfig, specs: dict[str, GripperSpec] | None = None
) -> tuple[SeededGraspNet, dict[str, GripperSpec], GraspNormalizer]:
    """A fresh network with its gripper clouds, the gripper specs (loaded from the gripper
    assets unless given) and the normaliser."""
    torch.manual_seed(cfg.seed)
    if specs is None:
        specs = {g: gripper_spec(g, cfg.model.gripper_points) for g in cfg.model.grippers}
    net = SeededGraspNet(cfg.model)
    net.set_gripper_clouds(*gripper_inputs(list(specs.values()), cfg.model.gripper_points))
    normalizer = GraspNormalizer.for_grippers(list(specs.values()), cfg.flow.trans_bound)
    return net, specs, normalizer


def is_packed(data: str | GraspSource) -> bool:
    return isinstance(data, str) and data.endswith(PACKED_SUFFIX)


def open_split(
    data: str | GraspSource, cfg: TrainConfig, specs: dict[str, GripperSpec], progress: bool
) -> TensorData:
    """The training split in memory from a dataset folder, ``synthetic`` or a source
    (a packed ``.npz`` is read by :func:`load_packed`, with its own gripper specs); with
    ``cfg.lifted``, the generator's lifting samples on the folder's train scenes."""
    if cfg.lifted:
        check(
            isinstance(data, str) and Path(data).is_dir(),
            f"--lifted trains on the label folders' scenes: give their dataset folder as --data, "
            f"not {data}",
        )
        return lifted_split(
            list(cfg.lifted),
            data,
            specs,
            cfg.model.grippers,
            cfg.model.knn,
            top=cfg.lifted_top,
            verifier=cfg.lifted_verifier or None,
        )
    source = (
        open_source(data, "train", cfg.seed, cfg.model.grippers) if isinstance(data, str) else data
    )
    return load_split(source, specs, cfg.model.grippers, cfg.model.knn, progress=progress)


def init_weights(
    net: SeededGraspNet, cfg: TrainConfig, specs: dict[str, GripperSpec]
) -> GraspNormalizer:
    """Load ``cfg.init``'s sampling weights into ``net`` (a fine-tune's start); returns the
    normaliser to train with.

    The init may serve other grippers than this run (``--grippers``): its per-gripper rows
    follow their names and a gripper new to it starts as the mean of its queries with its
    own cloud (:func:`seededgrasp.model.grippers.serve_grippers`; ``specs``: this run's).
    That is how the shipped model learns a gripper of yours."""
    ckpt = load_checkpoint(cfg.init)
    ours = config_to_dict(cfg)["model"]
    theirs = ckpt["config"]["model"]
    check(
        {**theirs, "grippers": None} == {**ours, "grippers": None},
        f"--init {cfg.init} has another network (model config) than this run's; fine-tune "
        "with the same --config and model switches it was trained with",
    )
    ckpt = serve_grippers(ckpt, cfg.model.grippers, specs)
    net.load_state_dict(sampling_weights(ckpt))
    return GraspNormalizer.from_state_dict(ckpt["normalizer"])


def lr_at(cfg: TrainConfig, step: int) -> float:
    """Linear warm-up over ``warmup_steps``, then constant or cosine decay to
    ``min_lr_ratio * lr`` at ``steps``."""
    if step < cfg.warmup_steps:
        return cfg.lr * (step + 1) / cfg.warmup_steps
    if cfg.lr_schedule == "constant":
        return cfg.lr
    span = max(cfg.steps - cfg.warmup_steps, 1)
    p = min(1.0, (step - cfg.warmup_steps) / span)
    low = cfg.lr * cfg.min_lr_ratio
    return low + (cfg.lr - low) * 0.5 * (1.0 + math.cos(math.pi * p))


class _Logger:
    """TensorBoard scalars + a JSON-lines copy (rank 0 only)."""

    def __init__(self, out: Path, enabled: bool) -> None:
        self.writer = None
        self.lines = out / "metrics.jsonl"
        if enabled:
            from torch.utils.tensorboard import SummaryWriter

            self.writer = SummaryWriter(str(out / "tb"))

    def log(self, step: int, scalars: dict[str, float]) -> None:
        if self.writer is None:
            return
        for k, v in scalars.items():
            self.writer.add_scalar(k, v, step)
        with open(self.lines, "a") as f:
            f.write(json.dumps({"step": step, **scalars}) + "\n")

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()


def _sigterm_as_interrupt() -> Callable[[], None]:
    """Make SIGTERM (a scheduler's preemption, `kill`) stop training like Ctrl-C: checkpoint,
    then exit; background jobs ignore SIGINT. Further SIGTERMs are ignored until the run has
    exited, so a sender that signals twice cannot abort the checkpoint being written (SIGKILL
    still can). Returns the call that restores the old handler (if no SIGTERM came)."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None

    def handler(signum, frame):  # noqa: ARG001
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, handler)

    def restore() -> None:
        if signal.getsignal(signal.SIGTERM) is handler:  # not signalled: hand SIGTERM back
            signal.signal(signal.SIGTERM, old)

    return restore


def _packed_split(
    data: str | GraspSource, cfg: TrainConfig
) -> tuple[TensorData | None, dict[str, GripperSpec] | None]:
    """A packed ``.npz`` split and the gripper specs it was packed with (else ``None``s)."""
    if not is_packed(data):
        return None, None
    check(
        not cfg.lifted,
        f"{data} is a packed split already (pack with --lifted to train on lifted samples); "
        "drop --lifted",
    )
    split, specs = load_packed(data, cfg.model.knn)
    if split.grippers != tuple(cfg.model.grippers):
        raise SeededGraspError(
            f"{data} was packed for grippers {list(split.grippers)}, the model has "
            f"{list(cfg.model.grippers)}"
        )
    return split, specs


RESUME_MAY_CHANGE = (
    "steps",
    "time_limit_s",
    "checkpoint_every",
    "snapshot_every",
    "log_every",
    "val_every",
)
"""TrainConfig fields a ``--resume`` may change: how long, and how often to save, log or
validate (validation draws from its own seeded RNG, never the training's). Any other (the
model, data, batch, schedule, what validation measures) would make the run's config.json
describe a run that did not happen."""


def data_name(data: str | GraspSource) -> str:
    """What a checkpoint records as its training data: a dataset folder resolved (so a
    resume from another directory names the same folder), ``synthetic``, or a type name."""
    if not isinstance(data, str):
        return type(data).__name__
    folder = Path(data).expanduser()
    return str(folder.resolve()) if folder.is_dir() else data


def _check_same_run(
    ckpt: dict, ckpt_path: Path, cfg: TrainConfig, data: str, world_size: int = 1
) -> None:
    """Refuse to resume ``ckpt`` with other settings, data or process count (each rank
    draws its own batches: another count is another run); one line naming them."""
    old, new = dict(ckpt["config"]), config_to_dict(cfg)
    for f in fields(TrainConfig):  # a field added since the run began: it had the default
        if f.name not in old and f.default is not MISSING:
            old[f.name] = f.default
    if old["model"] != new["model"]:
        raise SeededGraspError(
            f"{ckpt_path} was trained with another model config; use a new --out"
        )
    changed = [
        f"{k}={old.get(k)!r} (given {new.get(k)!r})"
        for k in changed_fields(old, new, ignore=("model", *RESUME_MAY_CHANGE))
    ]
    saved_data = ckpt.get("data") or ""
    if saved_data and data_name(saved_data) != data:
        changed.append(f"data={saved_data!r} (given {data!r})")
    saved_world = (ckpt.get("extra") or {}).get("world_size")
    if saved_world is not None and saved_world != world_size:
        changed.append(f"{saved_world} process(es) (given {world_size})")
    if changed:
        raise SeededGraspError(
            f"{ckpt_path} was trained with {'; '.join(changed)}: resume with the run's "
            "settings (its config.json; only --steps, --time-limit-s and how often to save, "
            "log or validate may change), or train into a new --out"
        )


def _restore(
    ckpt_path: Path,
    cfg: TrainConfig,
    net: SeededGraspNet,
    opt: torch.optim.Optimizer,
    data: str,
    info: distributed.DistInfo,
) -> tuple[int, GraspNormalizer, dict | None]:
    """Load a run's checkpoint into ``net`` and ``opt`` (and the torch RNG) to resume it,
    after refusing other settings or data; return its step, normaliser and EMA state."""
    ckpt = load_checkpoint(ckpt_path)
    _check_same_run(ckpt, ckpt_path, cfg, data, info.world_size)
    step, planned = int(ckpt["step"]), int(ckpt["config"]["steps"])
    if planned != cfg.steps and cfg.lr_schedule == "cosine" and info.is_main:
        was = lr_at(replace(cfg, steps=planned), step)
        print(
            f"--steps {planned} -> {cfg.steps}: the cosine decay is re-planned over "
            f"{cfg.steps} steps from step {step} (lr {was:.3g} -> {lr_at(cfg, step):.3g}); "
            "not the curve of one run planned that long",
            file=sys.stderr,
        )
    if ckpt.get("optimizer") is None:
        raise SeededGraspError(
            f"{ckpt_path} is an exported model without optimizer "
            "state; resume from the run's own checkpoint.pt"
        )
    net.load_state_dict(ckpt["model"])
    opt.load_state_dict(ckpt["optimizer"])
    normalizer = GraspNormalizer.from_state_dict(ckpt["normalizer"])
    torch.set_rng_state(ckpt["rng"]["torch"])
    return step, normalizer, ckpt.get("ema")


def _write_run_folder(out: Path, cfg: TrainConfig, net: SeededGraspNet) -> None:
    """RUN/config.json and RUN/model.txt (written once the first batch is drawn)."""
    out.mkdir(parents=True, exist_ok=True)
    save_config(cfg, out)
    write_text(out / "model.txt", f"parameters: {count_parameters(net)}\n{net}\n")


def _step_scalars(
    terms: dict[str, torch.Tensor], cfg: TrainConfig, lr: float, samples_per_s: float
) -> dict[str, float]:
    """What one logged step records: losses (total, per term, per gripper), lr, speed."""
    scalars = {f"loss/{k}": terms[k].item() for k in ("total", "trans", "rot", "joints")}
    for g, name in enumerate(cfg.model.grippers):
        value = terms["per_gripper"][g].item()
        if np.isfinite(value):
            scalars[f"loss_gripper/{name}"] = value
    scalars["lr"] = lr
    scalars["samples_per_s"] = samples_per_s
    return scalars


def train(
    cfg: TrainConfig,
    data: str | GraspSource,
    out: str | Path,
    resume: bool = False,
    progress: bool = True,
    eval_data: str | GraspSource | None = None,
) -> TrainResult:
    """Train to ``cfg.steps`` steps in ``out`` (checkpoint ``out/checkpoint.pt``).

    In order: refuse to overwrite a run; build the network (restored from the checkpoint to
    resume); read the training split and draw the first batch; only then write the run
    folder; the loop (log, checkpoint, snapshot, validate); a last checkpoint and validation.
    """
    out = Path(out)
    info = distributed.setup()
    ckpt_path = out / CHECKPOINT_NAME
    if ckpt_path.exists() and not resume:
        raise SeededGraspError(
            f"{ckpt_path} exists; resume it (--resume) or pick a new output folder (--out)"
        )
    split, pack_specs = _packed_split(data, cfg)
    net, specs, normalizer = build(cfg, pack_specs)
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    start = 0
    saved_ema = None
    data_id = data_name(data)
    if resume and not ckpt_path.exists() and info.is_main:  # a scheduler's "resume if any"
        print(f"no checkpoint in {out} yet: --resume starts a new run there", file=sys.stderr)
    if resume and ckpt_path.exists():
        start, normalizer, saved_ema = _restore(ckpt_path, cfg, net, opt, data_id, info)
    elif cfg.init:
        normalizer = init_weights(net, cfg, specs)
    net.to(info.device)
    ema = ema_of(net, cfg.ema_decay)
    load_ema_state(ema, saved_ema)
    sampling_net = ema.module if ema is not None else net
    model = net
    if info.enabled:
        # A one-gripper model's query (1, D) gets its gradient as a row of the stacked robot
        # tokens (row stride 3 D), which DDP copies into its bucket (D numbers) and warns of
        # on every rank: harmless, and nothing a user can act on.
        warnings.filterwarnings("ignore", message="Grad strides do not match bucket view")
        model = torch.nn.parallel.DistributedDataParallel(
            net, device_ids=[info.local_rank] if info.device.type == "cuda" else None
        )
    if split is None:
        split = open_split(data, cfg, specs, progress and info.is_main)
    split = split.to(info.device)
    maker = BatchMaker(
        split,
        specs,
        normalizer,
        cfg.flow,
        cfg.augment,
        cfg.seed_radius,
        cfg.half_turn_grippers,
        cfg.target_open,
        cfg.target_backoff,
        cfg.target_grippers,
    )

    def draw(step: int) -> dict[str, torch.Tensor]:
        """The batch of ``step``: a pure function of (seed, rank, step)."""
        rng = rng_for("train-batch", cfg.seed, info.rank, step)
        return maker.draw(cfg.batch_size, cfg.grasps_per_scene, rng)

    first = draw(start) if start < cfg.steps else None  # fails before anything is written
    if info.is_main:
        _write_run_folder(out, cfg, net)
    logger = _Logger(out, info.is_main)
    result = TrainResult(out, start, start, net=net, sampling_net=sampling_net)
    G = len(cfg.model.grippers)

    def checkpoint(step: int, path: Path = ckpt_path) -> None:
        if info.is_main:
            save_checkpoint(
                path,
                net,
                opt,
                cfg,
                normalizer,
                specs,
                step,
                data_id,
                extra={"world_size": info.world_size},
                ema=ema_state(ema),
            )

    def split_source(split: str) -> GraspSource | None:
        if split == "eval" and eval_data is not None:
            return (
                open_source(eval_data, "eval", cfg.seed, cfg.model.grippers)
                if isinstance(eval_data, str)
                else eval_data
            )
        if isinstance(data, str):
            return (
                None if is_packed(data) else open_source(data, split, cfg.seed, cfg.model.grippers)
            )
        return data if split == "train" else None

    def run_validation(step: int) -> None:
        """Validation on eval scenes (``val/``) and the same measures on train scenes
        (``train_val/``): their gap says whether training is data- or compute-bound."""
        if not info.is_main:
            return
        for split, prefix in (("eval", "val"), ("train", "train_val")):
            src = split_source(split)
            if src is None:
                continue
            res = validate(sampling_net, src, specs, normalizer, cfg)
            if split == "eval":
                result.validation = res
            logger.log(step, {f"{prefix}/{k}/{g}": v for g, r in res.items() for k, v in r.items()})

    bar = None
    if info.is_main and progress:
        from tqdm import tqdm

        bar = tqdm(total=cfg.steps, initial=start, desc="train", unit="step", dynamic_ncols=True)
    step = start
    tick = began = time.perf_counter()
    restore_sigterm = _sigterm_as_interrupt()
    try:
        model.train()
        while step < cfg.steps:
            batch, first = (first, None) if first is not None else (draw(step), None)
            lr = lr_at(cfg, step)
            for group in opt.param_groups:
                group["lr"] = lr
            terms = batch_loss(model, batch, cfg.flow, G)
            opt.zero_grad(set_to_none=True)
            terms["total"].backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), cfg.grad_clip)
            opt.step()
            if ema is not None:
                ema.update_parameters(net)
            step += 1
            loss = terms["total"].item()
            if not np.isfinite(loss):
                raise SeededGraspError(
                    f"the loss became {loss} at step {step}; lower the learning rate (--lr)"
                )
            result.losses.append(loss)
            result.end_step = step
            if bar is not None:
                bar.update(1)
                bar.set_postfix(loss=f"{loss:.4f}")
            if step % cfg.log_every == 0 or step == cfg.steps:
                now = time.perf_counter()
                n = min(cfg.log_every, step - start)
                speed = n * cfg.samples_per_step * info.world_size / max(now - tick, 1e-9)
                logger.log(step, _step_scalars(terms, cfg, lr, speed))
                tick = now
            if step % cfg.checkpoint_every == 0:
                checkpoint(step)
            if cfg.snapshot_every and step % cfg.snapshot_every == 0:
                checkpoint(step, out / "snapshots" / f"step_{step:07d}.pt")
            if cfg.val_every and step % cfg.val_every == 0:
                run_validation(step)
            if cfg.time_limit_s and time.perf_counter() - began > cfg.time_limit_s:
                break  # checkpointed and validated below; --resume continues
    except KeyboardInterrupt:
        checkpoint(step)
        raise
    finally:
        restore_sigterm()
        if bar is not None:
            bar.close()
        logger.close()
    if step % cfg.checkpoint_every != 0 or step == start:
        checkpoint(step)
    if cfg.val_every and step % cfg.val_every != 0:
        run_validation(step)  # always validate the final weights (unless validation is off)
    distributed.barrier(info)
    return result
