"""``seededgrasp export-model``: a training checkpoint -> a small file to ship or share.

Keeps what sampling needs (the sampling weights, i.e. the EMA when the run kept one, config,
normalizer, gripper facts, step, data name) and drops the raw weights' optimizer and RNG
state (two thirds of a run's ``checkpoint.pt``); with
``--pin`` also writes the file's size and SHA-256 into a pin JSON (``default.json``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from seededgrasp.errors import SeededGraspError, missing_path
from seededgrasp.io import write_json


def export_checkpoint(
    src: str | Path, dst: str | Path, half: bool = False, grippers: tuple[str, ...] = ()
) -> dict:
    """Write the sampling-only copy of checkpoint ``src`` to ``dst``; return its facts.
    ``grippers``: serve these instead (a gripper new to the model starts from its own
    cloud and the mean query, :func:`seededgrasp.model.grippers.serve_grippers`)."""
    from seededgrasp.io import sha256_file
    from seededgrasp.model.checkpoint import load_checkpoint, sampling_weights, write_torch

    ckpt = load_checkpoint(src)
    kind = "ema" if ckpt.get("ema") else "raw"
    if grippers:
        from seededgrasp.model.grippers import serve_grippers
        from seededgrasp.representation.spec import gripper_spec

        known = ckpt["config"]["model"]["grippers"]
        n = int(ckpt["config"]["model"]["gripper_points"])
        specs = {g: gripper_spec(g, n) for g in grippers if g not in known}
        ckpt = serve_grippers(ckpt, tuple(grippers), specs)
    weights = sampling_weights(ckpt)
    if half:  # float16 storage; loaded back as float32 (load_state_dict casts)
        weights = {k: v.half() if v.is_floating_point() else v for k, v in weights.items()}
    payload = {
        **ckpt,
        "model": weights,
        "ema": None,
        "optimizer": None,
        "rng": None,
        "extra": {
            **ckpt.get("extra", {}),
            "exported_from": str(src),
            "weights": kind,
            "weights_dtype": "float16" if half else "float32",
        },
    }
    dst = Path(dst)
    dst.parent.mkdir(parents=True, exist_ok=True)
    write_torch(dst, payload)
    return {
        "file": str(dst),
        "size": dst.stat().st_size,
        "sha256": sha256_file(dst),
        "step": int(ckpt["step"]),
        "preset": ckpt["config"].get("preset"),
        "grippers": list(ckpt["config"]["model"]["grippers"]),
    }


def read_pin(pin: str | Path, out: str | Path) -> dict:
    """The pin JSON to update, checked before the model is written: a file (not a folder),
    a JSON object, writable, and not the model's own output path."""
    pin = Path(pin)
    fix = "pass the package's seededgrasp/pretrained/default.json or leave --pin out"
    if not pin.is_file():
        raise SeededGraspError(f"no pin file at {pin} ({missing_path(pin, 'file')}); {fix}")
    if pin.resolve() == Path(out).resolve():
        raise SeededGraspError(
            f"the pin {pin} (--pin) is the output file (--out); give the pin JSON beside it"
        )
    try:
        doc = json.loads(pin.read_text())
    except (UnicodeDecodeError, ValueError) as exc:
        raise SeededGraspError(f"pin file {pin} is not valid JSON ({exc}); {fix}") from None
    if not isinstance(doc, dict):
        raise SeededGraspError(
            f"pin file {pin} holds a JSON {type(doc).__name__}, not an object; {fix}"
        )
    if not os.access(pin, os.W_OK) or not os.access(pin.parent, os.W_OK):
        raise SeededGraspError(f"pin file {pin} is not writable; fix its permissions or copy it")
    return doc


def main(
    checkpoint: Path,
    out: Path,
    pin: Path | None = None,
    url: str | None = None,
    half: bool = False,
    grippers: tuple[str, ...] = (),
) -> None:
    """Export a checkpoint for shipping (no optimizer state) and optionally pin it.

    Args:
        checkpoint: a run folder or checkpoint.pt from `seededgrasp train`.
        out: the file to write (e.g. src/seededgrasp/pretrained/cpu-small.pt, at most 25 MB).
        pin: a pin JSON to update with the file name, size and SHA-256 (e.g. default.json).
        url: download URL to record in the pin (for a file too big to package).
        half: store the weights as float16 (half the size; sampling runs in float32).
        grippers: the grippers the exported model serves (default: the checkpoint's); one it
            was not trained for is served through its point cloud, starting from the mean
            query (docs/grippers.md, "Training for your gripper").
    """
    # validate first, write last: the pin, then the checkpoint (export_checkpoint), then files
    pin_doc = read_pin(pin, out) if pin is not None else None
    facts = export_checkpoint(checkpoint, out, half, grippers)
    if pin is not None:
        pin = Path(pin)
        d = pin_doc
        d.update(
            file=Path(out).name,
            size=facts["size"],
            sha256=facts["sha256"],
            step=facts["step"],
            preset=facts["preset"],
        )
        if url is not None:
            d["url"] = url
        write_json(pin, d)
    print(
        f"wrote {out}: {facts['size'] / 1e6:.1f} MB, sha256 {facts['sha256']}, "
        f"step {facts['step']}, grippers {', '.join(facts['grippers'])}"
        + (f"; pinned in {pin}" if pin else "")
    )


if __name__ == "__main__":
    import tyro

    tyro.cli(main)
