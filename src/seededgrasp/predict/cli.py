"""``seededgrasp predict``: ranked grasps for an instruction on a scene or your own cloud.

seededgrasp predict --scene FILE --prompt TEXT --gripper G --seeder S [--checkpoint C]
                    [--k 32] [--json]
"""

from __future__ import annotations

import json as _json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from seededgrasp.errors import SeededGraspError


@dataclass
class PredictArgs:
    """Ranked grasps for an instruction on a scene file or your own point cloud."""

    gripper: str
    """franka_panda, robotiq_3finger, allegro (or a user gripper the model knows)."""
    scene: Path | None = None
    """A scene file (.npz from `seededgrasp scenes generate`) or your cloud (.ply, or .npy
    (N, 3)) in a world frame with z up, metres. Or give --depth and --intrinsics."""
    prompt: str = ""
    """The instruction, e.g. "the red mug" (not needed with point:/pixel: seeds or --mask)."""
    depth: Path | None = None
    """A camera's depth image instead of --scene: 16-bit PNG in millimetres or float .npy in
    metres (docs/predict.md, "Camera input")."""
    intrinsics: Path | None = None
    """With --depth: fx, fy, cx, cy as JSON, or a ROS camera_info / calibration YAML/JSON."""
    extrinsics: Path | None = None
    """With --depth: the camera's pose in the robot base frame (4x4 base-from-camera JSON or
    .npy); the output is then in the base frame. Without it: the RANSAC table frame."""
    rgb: Path | None = None
    """With --depth: the colour image registered to it, for pixel and VLM seeders."""
    mask: Path | None = None
    """With --depth: a segmentation image; the seed is the top centre of the target segment."""
    mask_id: int | None = None
    """The target's id in --mask (default: every non-zero pixel)."""
    frame: Literal["world", "camera"] = "world"
    """Frame of the output poses with --depth: world (base or table frame) or camera."""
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
    scene, seeder, depth = args.scene, args.seeder, None
    if (args.scene is None) == (args.depth is None):
        raise SeededGraspError("give either --scene FILE or --depth FILE --intrinsics FILE")
    if args.depth is None:
        extra = [f for f in ("intrinsics", "extrinsics", "rgb", "mask") if getattr(args, f)]
        if extra or args.frame != "world":
            raise SeededGraspError(f"--{extra[0] if extra else 'frame'} goes with --depth")
    else:
        from seededgrasp.predict.depth_input import load_depth_scene

        if args.intrinsics is None:
            raise SeededGraspError("--depth needs --intrinsics FILE (fx, fy, cx, cy)")
        depth = load_depth_scene(
            args.depth,
            args.intrinsics,
            args.extrinsics,
            args.rgb,
            args.mask,
            args.mask_id,
            CloudConfig(table_z=args.table_z),
        )
        scene = depth.scene
        if depth.mask_seed is not None:
            seeder = "point:" + ",".join(f"{v:.6f}" for v in depth.mask_seed)
    pred = model.predict(
        scene,
        args.prompt,
        args.gripper,
        k=args.k,
        seeder=seeder,
        top=min(args.top, args.k),
        seed=args.seed,
        seeder_options=options,
        bev_image=args.bev_image,
        camera=args.camera,
    )
    out = pred.to_json()
    if depth is not None:
        from seededgrasp.predict.depth_input import to_camera_frame

        out["scene"] = str(args.depth)
        out["frame"] = "camera" if args.frame == "camera" else depth.cloud.frame
        out["T_world_cam"] = depth.cloud.T_world_cam.tolist()
        if args.frame == "camera":
            out["grasps"] = to_camera_frame(out["grasps"], depth.cloud.T_world_cam)
    return out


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
