"""``seededgrasp predict``: ranked grasps for an instruction on a scene or your own cloud.

seededgrasp predict --scene FILE --prompt TEXT --gripper G --seeder S [--checkpoint C]
                    [--k 32] [--json]
"""

from __future__ import annotations

import json as _json
import sys
from dataclasses import dataclass
from pathlib import Path

from seededgrasp.errors import SeededGraspError


@dataclass
class PredictArgs:
    """Ranked grasps for an instruction on a scene file or your own point cloud."""

    scene: Path
    """A scene file (.npz from `seededgrasp scenes generate`) or your cloud (.ply, or .npy
    (N, 3)) in a world frame with z up, metres."""
    prompt: str
    """The instruction, e.g. "the red mug"."""
    gripper: str
    """franka_panda, robotiq_3finger, allegro (or a user gripper the model knows)."""
    seeder: str = "label"
    """label, point:X,Y,Z, pixel:Y,X, oracle, vlm:gemini, vlm:openai, vlm:qwen, vlm:vllm,
    vlm:ollama (vlm:PROVIDER/MODEL picks a model)."""
    checkpoint: Path | None = None
    """Run folder or checkpoint.pt of a trained model (required until a default ships)."""
    k: int = 32
    """Grasps sampled in one batch."""
    top: int = 5
    """How many of the ranked grasps to print/return (at most k)."""
    json: bool = False
    """Print the full JSON output instead of a table."""
    out: Path | None = None
    """Also write the JSON output to this file (atomically)."""
    seed: int = 0
    """Seed of every random step (same seed, same grasps)."""
    bev_image: Path | None = None
    """Your cloud's top-down RGB image (PNG/JPEG), for pixel and VLM seeders."""
    camera: Path | None = None
    """JSON with "K" (3x3) and "T_world_cam" (4x4 camera to world, OpenCV axes) of it."""
    table_z: float | None = None
    """Table height (m) of your cloud; estimated when not given."""
    base_url: str | None = None
    """VLM endpoint (OpenAI-compatible servers); else from the environment."""
    api_key: str | None = None
    """VLM key; prefer the provider's environment variable (never logged)."""
    device: str = "cpu"
    """Torch device of the model (cpu, cuda)."""
    refine: bool = False
    """Refine every sample against the cloud and the table before ranking (open the
    pre-shape a little, back off along the approach until free; docs/predict.md)."""


def run(args: PredictArgs) -> dict:
    """Run the prediction and return its JSON dict."""
    from seededgrasp.predict.cloud import CloudConfig
    from seededgrasp.predict.pipeline import SeededGrasp

    if args.top < 1:
        raise SeededGraspError(f"--top must be >= 1, got {args.top}")
    options = {}
    if args.seeder.strip().startswith("vlm"):
        options = {
            k: v
            for k, v in (("base_url", args.base_url), ("api_key", args.api_key))
            if v is not None
        }
    from seededgrasp.predict.refine import RefineConfig

    model = SeededGrasp.load(
        args.checkpoint,
        args.device,
        cloud=CloudConfig(table_z=args.table_z),
        refine=RefineConfig() if args.refine else None,
    )
    pred = model.predict(
        args.scene,
        args.prompt,
        args.gripper,
        k=args.k,
        seeder=args.seeder,
        top=min(args.top, args.k),
        seed=args.seed,
        seeder_options=options,
        bev_image=args.bev_image,
        camera=args.camera,
    )
    return pred.to_json()


def format_table(out: dict) -> str:
    """A short human-readable summary of a prediction."""
    s = out["seed"]
    lines = [
        f"gripper {out['gripper']}; seed {s['seeder']} on {s['object_name'] or s['object']}"
        f" at ({', '.join(f'{v:.3f}' for v in s['point'])}) m"
        + (f", pixel ({s['pixel'][0]:.0f}, {s['pixel'][1]:.0f})" if s["pixel"] else ""),
        f"{'rank':>4}  {'score':>7}  {'free':>4}  {'pen mm':>6}  {'table mm':>8}  "
        f"position (m)              quaternion (w x y z)",
    ]
    for g in out["grasps"]:
        pos = " ".join(f"{v:+.3f}" for v in g["position"])
        quat = " ".join(f"{v:+.3f}" for v in g["quaternion"])
        lines.append(
            f"{g['rank']:>4}  {g['score']:>7.3f}  {'yes' if g['collision_free'] else 'no':>4}"
            f"  {1e3 * g['penetration_m']:>6.1f}  {1e3 * g['table_height_m']:>8.1f}  "
            f"{pos}  {quat}"
        )
    t = out["timings_ms"]
    lines.append("timings (ms): " + ", ".join(f"{k} {v:.0f}" for k, v in t.items()))
    return "\n".join(lines)


def main(cfg: PredictArgs) -> None:
    """Ranked grasps for an instruction on a scene file or your own point cloud."""
    out = run(cfg)
    if cfg.out is not None:
        from seededgrasp.io import write_json

        write_json(cfg.out, out)
    if cfg.json:
        sys.stdout.write(_json.dumps(out, indent=2) + "\n")
    else:
        print(format_table(out))
