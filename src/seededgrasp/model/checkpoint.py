"""The checkpoint format: atomic checkpoints (weights, optimiser, config, normalisation,
gripper facts, RNG), written by training (:mod:`seededgrasp.train.loop`) and loaded back
here, checked, for resuming or for inference (:func:`load_sampler`)."""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np
import torch

from seededgrasp.errors import SeededGraspError, missing_path
from seededgrasp.io import sha256_file, write_bytes
from seededgrasp.model.run_config import TrainConfig, config_from_dict, config_to_dict
from seededgrasp.model.sampler import GraspSampler
from seededgrasp.model.seededgrasp_net import SeededGraspNet
from seededgrasp.representation.spec import GripperSpec
from seededgrasp.representation.vector import GraspNormalizer

CHECKPOINT_NAME = "checkpoint.pt"
FORMAT = "seededgrasp-checkpoint/1"


def spec_dict(spec: GripperSpec) -> dict:
    """A gripper's facts as a checkpoint stores them (its cloud lives in the model buffers)."""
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
        "grippers": {name: spec_dict(spec) for name, spec in specs.items()},
        "rng": {"torch": torch.get_rng_state()},
        "extra": extra or {},
    }
    return write_torch(path, payload)


def write_torch(path: str | Path, obj: Any) -> Path:
    """``torch.save`` of ``obj`` to ``path``, atomically and byte for byte the same for the
    same ``obj``: saved through a buffer, since a file name (the atomic write's random temp
    name) would be written into the archive's record names and change the SHA-256 pins."""
    buf = io.BytesIO()
    torch.save(obj, buf)
    return write_bytes(path, buf.getvalue())


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """The checkpoint dict at ``path`` (tensors on the CPU), checked (:func:`check_checkpoint`);
    one-line error naming the file if it is unusable."""
    path = existing_checkpoint(path)
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - a damaged file fails anywhere in torch's
        # unpickler (RuntimeError, EOFError, UnpicklingError, AttributeError, ...): say which
        raise SeededGraspError(
            f"{path} is not a readable checkpoint ({type(exc).__name__}: "
            f"{' '.join(str(exc).split())[:160]}); give a checkpoint.pt written by "
            "`seededgrasp train` or `seededgrasp export-model`"
        ) from None
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise SeededGraspError(f"{path} is not a SeededGrasp checkpoint ({FORMAT})")
    check_checkpoint(ckpt, path)
    return ckpt


def checkpoint_file(path: str | Path) -> Path:
    """The checkpoint file of a run folder (its checkpoint.pt) or of a file path."""
    path = Path(path)
    return path / CHECKPOINT_NAME if path.is_dir() else path


def existing_checkpoint(path: str | Path) -> Path:
    """The checkpoint file of ``path`` (:func:`checkpoint_file`), or one line saying it is
    missing and how to make one."""
    file = checkpoint_file(path)
    if not file.is_file():
        raise SeededGraspError(
            f"no checkpoint at {file} ({missing_path(file, 'file')}); train one with "
            "`seededgrasp train` or give the run folder or its checkpoint.pt"
        )
    return file


def checkpoint_sha256(path: str | Path) -> str:
    """SHA-256 of the checkpoint file: the generator pin a verifier is trained for, and the
    model an eval folder's records came from."""
    return sha256_file(existing_checkpoint(path))


REQUIRED = ("step", "config", "model", "normalizer", "grippers")
SPEC_KEYS = ("joint_limits", "open_joints", "palm_point", "approach_axis")


def check_checkpoint(ckpt: dict[str, Any], path: str | Path) -> None:
    """Every part sampling or resuming reads is there, of its type, and finite; else one
    :class:`SeededGraspError` line naming the file and what is wrong."""
    fix = "use another checkpoint (or an earlier snapshot) or retrain"

    def fail(what: str) -> SeededGraspError:
        return SeededGraspError(f"checkpoint {path} {what}; {fix}")

    missing = [k for k in REQUIRED if k not in ckpt]
    if missing:
        raise fail(f"lacks {', '.join(map(repr, missing))} (a damaged or hand-edited file)")
    if not isinstance(ckpt["step"], int) or ckpt["step"] < 0:
        raise fail(f"has step {ckpt['step']!r}, not a count")
    if not isinstance(ckpt["config"], dict):
        raise fail("has no config mapping")
    try:
        cfg = config_from_dict(ckpt["config"])
    except SeededGraspError as exc:
        raise fail(f"has a config that does not check ({exc})") from None
    except (KeyError, TypeError, ValueError) as exc:
        raise fail(f"has a config this release cannot read ({type(exc).__name__}: {exc})") from None
    for key in ("model", "ema"):
        weights = ckpt.get(key)
        if key == "ema":
            if weights is None:
                continue
            if not isinstance(weights, dict) or not isinstance(weights.get("weights"), dict):
                raise fail("has an 'ema' entry without its weights")
            weights = weights["weights"]
        if not isinstance(weights, dict) or not all(
            isinstance(v, torch.Tensor) for v in weights.values()
        ):
            raise fail(f"has {key!r} weights that are not a mapping of tensors")
        for name, t in weights.items():
            if t.is_floating_point() and not bool(torch.isfinite(t).all()):
                raise fail(
                    f"holds NaN/inf in its {key} weight {name!r} (training diverged: lower "
                    "--lr or resume from an earlier snapshot)"
                )
    if "gripper_xyz" not in ckpt["model"]:
        raise fail("lacks the model's gripper clouds ('gripper_xyz')")
    norm = ckpt["normalizer"]
    try:
        GraspNormalizer.from_state_dict(norm)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise fail(f"has a broken normalizer ({type(exc).__name__}: {exc})") from None
    specs = ckpt["grippers"]
    if not isinstance(specs, dict):
        raise fail("has no gripper facts mapping ('grippers')")
    for g in cfg.model.grippers:
        d = specs.get(g)
        if not isinstance(d, dict) or any(k not in d for k in SPEC_KEYS):
            raise fail(
                f"has no gripper facts for {g} though its model lists "
                f"{', '.join(cfg.model.grippers)} (re-export it from the run's checkpoint.pt)"
            )
    extra = [g for g in specs if g not in cfg.model.grippers]
    if extra:
        raise fail(f"has gripper facts for {', '.join(extra)}, which its model does not list")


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


def build_net(ckpt: dict[str, Any], where: str | Path = "the checkpoint") -> SeededGraspNet:
    """The network of a checkpoint with its sampling weights (:func:`sampling_weights`)."""
    net = SeededGraspNet(checkpoint_config(ckpt).model)
    try:
        net.load_state_dict(sampling_weights(ckpt))
    except RuntimeError as exc:  # missing / unexpected keys, other shapes
        first = " ".join(str(exc).split())[:200]
        raise SeededGraspError(
            f"checkpoint {where}: its weights do not fit the network its config describes "
            f"({first}); use the checkpoint that run wrote, unedited"
        ) from None
    return net


def torch_device(name: str | torch.device) -> torch.device:
    """``name`` as a device this torch can use, or a one-line error saying which can."""
    valid = "use cpu, cuda, cuda:N or mps"
    try:
        device = torch.device(name)
    except (RuntimeError, TypeError):
        raise SeededGraspError(f"unknown device {name!r}; {valid}") from None
    if device.type == "cuda":
        n = torch.cuda.device_count() if torch.cuda.is_available() else 0
        if n == 0:
            raise SeededGraspError(
                f"device {name!r}: this torch has no usable CUDA (a CPU build, or no GPU); "
                "use device cpu (--device cpu)"
            )
        if device.index is not None and device.index >= n:
            raise SeededGraspError(f"device {name!r}: this machine has {n} GPU(s), cuda:0..{n - 1}")
    elif device.type == "mps" and not torch.backends.mps.is_available():
        raise SeededGraspError(
            f"device {name!r}: this torch has no usable MPS; use device cpu (--device cpu)"
        )
    elif device.type not in ("cpu", "mps"):
        raise SeededGraspError(f"device {name!r} is not supported; {valid}")
    return device


def load_sampler(path: str | Path, device: str | torch.device = "cpu") -> GraspSampler:
    """A ready :class:`GraspSampler` from a checkpoint file or run folder."""
    return sampler_from(load_checkpoint(path), path, device)


def sampler_from(
    ckpt: dict[str, Any], where: str | Path = "the checkpoint", device: str | torch.device = "cpu"
) -> GraspSampler:
    """A ready :class:`GraspSampler` from a checkpoint dict already loaded (one read of the
    file for callers that need its config too)."""
    device = torch_device(device)
    net = build_net(ckpt, where).to(device)
    return GraspSampler(
        net,
        GraspNormalizer.from_state_dict(ckpt["normalizer"]),
        checkpoint_config(ckpt).flow,
        checkpoint_specs(ckpt),
    )
