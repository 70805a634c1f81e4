"""``seededgrasp predict``: ranked grasps for an instruction on a scene or your own cloud.

seededgrasp predict --scene FILE --prompt TEXT --gripper G --seeder S [--checkpoint C]
                    [--k 32] [--json] [--out grasps.json|grasps.npz] [--html view.html]
seededgrasp predict --depth D.png --intrinsics K.yaml [--extrinsics T.json] [--rgb C.png]
                    [--mask M.png --mask-id N] --gripper G [--frame base|camera] ...
"""

from __future__ import annotations

import json as _json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from seededgrasp.errors import SeededGraspError
from seededgrasp.predict.refine import RefineConfig
from seededgrasp.predict.verify import Precision


@dataclass
class PredictArgs:
    """Ranked grasps for an instruction on a scene file or your own point cloud."""

    gripper: str
    """franka_panda, robotiq_3finger, allegro (or a user gripper the model knows)."""
    scene: Path | None = None
    """A scene file (.npz from `seededgrasp scenes generate`) or your cloud (.ply, .pcd or
    .npy (N, 3)) in a world frame with z up, metres. Or give --depth and --intrinsics."""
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
    frame: Literal["base", "camera"] = "base"
    """Frame of the output with --depth: base (the --extrinsics base frame, else the RANSAC
    table frame) or camera (OpenCV axes). A --scene or cloud is answered in its own frame."""
    seeder: str = "label"
    """label, point:X,Y,Z, pixel:Y,X, oracle, vlm:gemini, vlm:openai, vlm:qwen, vlm:vllm,
    vlm:ollama (vlm:PROVIDER/MODEL picks a model)."""
    checkpoint: Path | None = None
    """Run folder or checkpoint.pt of a trained model (default: the shipped model,
    `seededgrasp.pretrained.default_checkpoint()`)."""
    k: int = 32
    """Grasps sampled in one batch."""
    top: int = 5
    """How many of the ranked grasps to print/return (at most k)."""
    json: bool = False
    """Print the full JSON output instead of a table."""
    out: Path | None = None
    """Also write the output to this file (atomically): .json (the JSON below) or .npz
    ((M, 4, 4) T_root / T_palm / T_pregrasp, joints (M, J), scores; docs/predict.md)."""
    html: Path | None = None
    """Also write an offline interactive 3D view (cloud, seed, the top grasps) to this file."""
    pregrasp_m: float = 0.10
    """Pre-grasp standoff (m): T_pregrasp is T_root backed off this far along the approach."""
    seed: int = 0
    """Seed of every random step (same seed, same grasps)."""
    bev_image: Path | None = None
    """Your cloud's top-down RGB image (PNG/JPEG), for pixel and VLM seeders."""
    camera: Path | None = None
    """JSON with "K" (3x3) and "T_world_cam" (4x4 camera to world, OpenCV axes) of it."""
    table_z: float | None = None
    """Table height (m) of your cloud; estimated when not given."""
    units: Literal["m", "cm", "mm"] = "m"
    """Units of your cloud's coordinates (scaled to metres; the output is in metres). A
    depth image's units come from its file type (PNG mm, .npy m)."""
    base_url: str | None = None
    """VLM endpoint (OpenAI-compatible servers); else from the environment."""
    api_key: str | None = None
    """VLM key; prefer the provider's environment variable (never logged)."""
    device: str = "cpu"
    """Torch device of the model (cpu, cuda)."""
    refine: bool = True
    """Refine every sample against the cloud and the table before ranking (open the
    pre-shape, back off along the approach until free; docs/predict.md);
    `--no-refine` ranks the raw samples."""
    refinement: RefineConfig = field(default_factory=RefineConfig)
    """The refinement's settings (e.g. --refinement.open-fraction 0.5; docs/predict.md)."""
    verifier: str = "auto"
    """Rank by a learned verifier's P(lift): auto (the shipped one when it was trained for
    this model), none (the geometric cost) or a verifier.pt (`seededgrasp verifier train`)."""
    verifier_precision: Precision = "auto"
    """How the verifier's nets compute: auto takes bfloat16 where the CPU has it natively
    (lscpu's flags list avx512_bf16 or amx_bf16: about twice as fast, the same grasp in 99 %
    of trials) and float32 elsewhere (docs/verifier.md, "What it costs")."""


def run(args: PredictArgs) -> dict:
    """Run the prediction and return its JSON dict."""
    from seededgrasp.predict.cloud import CloudConfig
    from seededgrasp.predict.pipeline import SeededGrasp

    if args.top < 1:
        raise SeededGraspError(f"--top must be >= 1, got {args.top}")
    check_outputs(args)
    options = {}
    if args.seeder.strip().startswith("vlm"):
        options = {
            k: v
            for k, v in (("base_url", args.base_url), ("api_key", args.api_key))
            if v is not None
        }
    model = SeededGrasp.load(
        args.checkpoint,
        args.device,
        cloud=CloudConfig(table_z=args.table_z, units=args.units),
        refine=args.refinement if args.refine else None,
        verifier=args.verifier,
        verifier_precision=args.verifier_precision,
    )
    model.gripper(args.gripper)  # an unknown gripper is named before any input is read
    scene, seeder, depth = args.scene, args.seeder, None
    if (args.scene is None) == (args.depth is None):
        raise SeededGraspError("give either --scene FILE or --depth FILE --intrinsics FILE")
    if args.depth is None:
        extra = [f for f in ("intrinsics", "extrinsics", "rgb", "mask") if getattr(args, f)]
        if extra or args.frame != "base":
            raise SeededGraspError(f"--{extra[0] if extra else 'frame'} goes with --depth")
    else:
        if args.bev_image is not None or args.camera is not None:
            raise SeededGraspError(
                "--bev-image/--camera go with a --scene cloud; with --depth, give the "
                "registered colour image as --rgb"
            )
        from seededgrasp.predict.depth_input import load_depth_scene

        if args.units != "m":
            raise SeededGraspError(
                "--units is for a --scene cloud; a depth image's units come from its file "
                "(PNG: mm, .npy: m)"
            )
        if args.intrinsics is None:
            raise SeededGraspError("--depth needs --intrinsics FILE (fx, fy, cx, cy)")
        if args.mask_id is not None and args.mask is None:
            raise SeededGraspError("--mask-id N picks a segment of --mask FILE: give the mask too")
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
        seeder = seeder_in_base(seeder, depth.cloud.T_world_cam, args.frame)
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
        pregrasp_m=args.pregrasp_m,
    )
    out = pred.to_json()
    if depth is not None:
        out["scene"] = str(args.depth)
        out = depth_output(out, depth.cloud.frame, depth.cloud.T_world_cam, args.frame)
    if args.html is not None:
        write_view(args.html, model, pred.cloud, pred)
    return out


def seeder_in_base(seeder, T_world_cam, frame: str):
    """A ``point:X,Y,Z`` seeder given in the output ``frame`` ``camera``, re-expressed in
    the base frame the prediction runs in; any other seeder as it is."""
    if frame != "camera" or not isinstance(seeder, str) or not seeder.startswith("point:"):
        return seeder
    import numpy as np

    from seededgrasp.geometry import transform_points
    from seededgrasp.seeders.simple import parse_numbers

    p = np.asarray(parse_numbers(seeder[len("point:") :], 3, "point:X,Y,Z"), np.float64)
    base = transform_points(np.asarray(T_world_cam, np.float64), p[None])[0]
    return "point:" + ",".join(f"{v:.6f}" for v in base)


def depth_output(out: dict, cloud_frame: str, T_world_cam, frame: str) -> dict:
    """A depth prediction's output named by frame (``base``/``table`` or ``camera``), with
    ``T_world_cam`` (output frame from camera before the change) and, for the camera frame,
    every pose, point and vector re-expressed in it."""
    import numpy as np

    from seededgrasp.geometry import transform_points
    from seededgrasp.predict.output import transform_grasps

    out = {**out, "frame": cloud_frame, "T_world_cam": np.asarray(T_world_cam).tolist()}
    if frame == "camera":
        T = np.linalg.inv(np.asarray(T_world_cam, np.float64))
        p = np.asarray(out["seed"]["point"], np.float64)
        out["seed"] = {**out["seed"], "point": transform_points(T, p[None])[0].tolist()}
        out["grasps"] = transform_grasps(out["grasps"], T)
        out["frame"] = "camera"
    return out


def write_view(path: Path, model, scene, pred) -> Path:
    """The offline 3D view of any input (generated scene or user cloud) and its top grasps,
    in the scene's own frame."""
    from seededgrasp.viz import write_scene_html

    hand = model.gripper(pred.gripper)
    labels = [
        f"rank {g['rank']} ("
        + (f"P(lift) {g['p_lift']:.2f}, " if "p_lift" in g else "")
        + f"score {g['score']:.3f})"
        for g in pred.grasps
    ]
    title = f"{pred.gripper}: {pred.instruction or pred.seed.seeder}"
    return write_scene_html(path, scene, pred.grasps, hand, pred.seed, title, labels=labels)


def check_outputs(args: PredictArgs) -> None:
    """Refuse a bad output path before any work: a folder, a parent that is a file, a wrong
    suffix (a missing parent folder is created when the file is written)."""
    for flag, path, suffixes in (
        ("out", args.out, (".json", ".npz")),
        ("html", args.html, (".html", ".htm")),
    ):
        if path is None:
            continue
        if path.suffix.lower() not in suffixes:
            raise SeededGraspError(
                f"--{flag} {path}: give a file ending in {' or '.join(suffixes)}"
            )
        if path.is_dir():
            raise SeededGraspError(f"--{flag} {path} is a folder; give a file path")
        if path.parent.exists() and not path.parent.is_dir():
            raise SeededGraspError(f"--{flag} {path}: {path.parent} is a file, not a folder")
    if args.pregrasp_m < 0:
        raise SeededGraspError(f"--pregrasp-m must be >= 0 m, got {args.pregrasp_m}")


def format_table(out: dict) -> str:
    """A short human-readable summary of a prediction."""
    s = out["seed"]
    lines = [
        f"gripper {out['gripper']}; seed {s['seeder']} on {s['object_name'] or s['object']}"
        f" at ({', '.join(f'{v:.3f}' for v in s['point'])}) m"
        + (f", pixel ({s['pixel'][0]:.0f}, {s['pixel'][1]:.0f})" if s["pixel"] else ""),
        *([f"  why: {s['explanation']}"] if s.get("explanation") else []),
        f"{'rank':>4}  {'P(lift)':>7}  {'score':>7}  {'free':>4}  {'pen mm':>6}  {'table mm':>8}  "
        f"position (m)              quaternion (w x y z)",
    ]
    for g in out["grasps"]:
        pos = " ".join(f"{v:+.3f}" for v in g["position"])
        quat = " ".join(f"{v:+.3f}" for v in g["quaternion"])
        p = f"{g['p_lift']:>7.3f}" if "p_lift" in g else f"{'-':>7}"  # no verifier: no P(lift)
        lines.append(
            f"{g['rank']:>4}  {p}  {g['score']:>7.3f}  {'yes' if g['collision_free'] else 'no':>4}"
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
        if cfg.out.suffix.lower() == ".npz":
            from seededgrasp.predict.output import write_grasps_npz

            write_grasps_npz(cfg.out, out)
        else:
            from seededgrasp.io import write_json

            write_json(cfg.out, out)
    if cfg.json:
        sys.stdout.write(_json.dumps(out, indent=2) + "\n")
    else:
        print(format_table(out))
