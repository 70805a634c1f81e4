"""``seededgrasp demo``: the whole job on one scene, on built-in defaults.

Generate a cluttered scene (seeded; YCB eval objects when the assets have them, else
procedural ones), take an instruction (default: one naming an object of the scene), pick the
seed (the ``label`` seeder offline, a VLM when GEMINI_API_KEY / OPENAI_API_KEY is set),
predict grasps with the shipped model (or, when none is available, the sampler's start
``canonical`` grasp, labelled as such), lift-test the top grasps in MuJoCo and write the
marked BEV image, an interactive HTML 3D view and a summary (terminal + JSON) to ``--out``.
"""

from __future__ import annotations

import os
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.io import save_config, write_json
from seededgrasp.seeders.base import OFF_OBJECT

STEPS = 7
VLM_KEYS = (
    ("GEMINI_API_KEY", "vlm:gemini"),
    ("GOOGLE_API_KEY", "vlm:gemini"),
    ("OPENAI_API_KEY", "vlm:openai"),
)
CANONICAL_NOTE = (
    "no trained model is available, so these are NOT model predictions: the "
    "grasp is the sampler's canonical start (open hand on the seed normal)"
)


@dataclass
class DemoConfig:
    """Settings of the demo (all have working defaults)."""

    out: Path = Path("demo_out")
    """Output folder."""
    prompt: str | None = None
    """The instruction; default: one naming an object of the generated scene."""
    gripper: str = "allegro"
    """franka_panda, robotiq_3finger or allegro."""
    seeder: str = "auto"
    """auto (a VLM when GEMINI_API_KEY/GOOGLE_API_KEY or OPENAI_API_KEY is set, else label),
    or any seeder spec: label, vlm:gemini, pixel:Y,X, point:X,Y,Z."""
    checkpoint: Path | None = None
    """Model checkpoint or run folder; default: the shipped model (canonical grasp if none)."""
    scene: Path | None = None
    """Use this scene file instead of generating one."""
    objects: str = "auto"
    """Object set: 'auto' (ycb-eval when the assets have it, else procedural), a set or folder."""
    num_objects: int = 5
    """Objects dropped on the table (1-10)."""
    seed: int = 0
    """Seed of every random step (scene, default target, sampling)."""
    k: int = 32
    """Grasps sampled by the model."""
    lift: int = 3
    """How many of the top-ranked grasps are lift-tested (and drawn in the 3D view)."""
    device: str = "cpu"
    """Torch device of the model."""

    def __post_init__(self) -> None:
        check(1 <= self.num_objects <= 10, f"num_objects must be 1..10, got {self.num_objects}")
        check(self.k >= 1, f"k must be >= 1, got {self.k}")
        check(self.lift >= 1, f"lift must be >= 1, got {self.lift}")
        check(self.seed >= 0, f"--seed must be >= 0, got {self.seed}")
        check(
            self.prompt is None or self.prompt.strip() != "",
            "--prompt is empty; name an object, e.g. --prompt 'the red mug'",
        )


class _Progress:
    """``[i/7] step ... (t s)`` lines on stderr."""

    def __init__(self, enabled: bool) -> None:
        self.enabled, self.i, self.t0 = enabled, 0, time.perf_counter()
        self.timings: dict[str, float] = {}
        self._last = self.t0

    def step(self, what: str) -> None:
        self.i += 1
        if self.enabled:
            print(
                f"[{self.i}/{STEPS}] {what} ({time.perf_counter() - self.t0:.1f} s)",
                file=sys.stderr,
                flush=True,
            )

    def done(self, key: str) -> None:
        now = time.perf_counter()
        self.timings[key] = round(now - self._last, 3)
        self._last = now


def object_set_name(name: str) -> str:
    """``auto`` -> ``ycb-eval`` when the assets hold it, else ``procedural``."""
    from seededgrasp import objects

    if name != "auto":
        return name
    try:
        objects.load_set("ycb-eval")
        return "ycb-eval"
    except SeededGraspError:
        return "procedural"


def make_scene(cfg: DemoConfig):
    """The demo's scene: ``cfg.scene`` loaded, or one generated into ``out/scenes``."""
    from seededgrasp import scenes
    from seededgrasp.scenes.drop import DropConfig
    from seededgrasp.scenes.generate import GenerateConfig, SceneConfig, generate

    if cfg.scene is not None:
        return scenes.load(cfg.scene)
    drop = DropConfig(min_objects=cfg.num_objects, max_objects=cfg.num_objects)
    gen = GenerateConfig(
        out=cfg.out / "scenes",
        count=1,
        objects=object_set_name(cfg.objects),
        seed=cfg.seed,
        scene=SceneConfig(drop=drop),
    )
    run = generate(gen, progress=False)
    paths = scenes.list_dir(gen.out)
    check(bool(paths), f"the demo scene could not be made: {run.get('dropped')}")
    return scenes.load(paths[0])


def default_instruction(scene, seed: int, min_points: int = 30) -> tuple[str, int]:
    """An instruction naming one well-visible object (seeded pick) and that object's label."""
    from seededgrasp.rng import rng_for

    counts = np.bincount(scene.labels[scene.labels >= 0], minlength=len(scene.objects))
    visible = [i for i in range(len(scene.objects)) if counts[i] >= min_points]
    pool = visible or [int(np.argmax(counts))]
    label = int(pool[int(rng_for(seed, "demo-target").integers(len(pool)))])
    o = scene.objects[label]
    text = re.sub(r"\s*\([^)]*\)", "", o.description or o.name).strip() or o.name
    return f"the {text}", label


def seeder_spec(spec: str) -> str:
    """``auto`` -> the VLM whose key is set, else ``label``."""
    if spec != "auto":
        return spec
    for env, name in VLM_KEYS:
        if os.environ.get(env):
            return name
    return "label"


def pick_seed(
    scene, instruction: str, spec: str, gripper: str, seed: int, auto: bool
) -> tuple[Any, str | None]:
    """The seed and a note when an automatic VLM choice failed and ``label`` stood in."""
    from seededgrasp import seeders

    rng = np.random.default_rng(seed)
    try:
        return seeders.get(spec).seed(scene, instruction, gripper, rng), None
    except SeededGraspError as exc:
        if not (auto and spec.startswith("vlm")):
            raise
        note = f"{spec} failed ({exc}); used the offline label seeder instead"
        return seeders.get("label").seed(scene, instruction, gripper, rng), note


class _FixedSeeder:
    """Hands predict the seed already chosen (so the model and the report use the same one)."""

    def __init__(self, s) -> None:
        self.s, self.name = s, s.seeder

    def seed(self, scene, instruction, gripper=None, rng=None):
        return self.s


def load_model(cfg: DemoConfig):
    """``(model or None, info)``: the checkpoint asked for, else the default; None if none."""
    from seededgrasp.predict.pipeline import SeededGrasp
    from seededgrasp.pretrained import NoDefaultModel, default_checkpoint

    path = cfg.checkpoint
    if path is None:
        try:
            path = default_checkpoint()
        except NoDefaultModel as exc:
            return None, {"available": False, "checkpoint": None, "message": str(exc)}
    model = SeededGrasp.load(path, cfg.device)
    precision = model.verifier.precision if model.verifier else None  # "auto" as chosen here
    info = {"available": True, "checkpoint": str(path), "message": ""}
    return model, {**info, "verifier_precision": precision}


def canonical_grasps(scene, s, hand, standoff: float | None = None) -> list[dict[str, Any]]:
    """The sampler's start grasp at the seed, with predict's ranking checks."""
    from seededgrasp.geometry import matrix_to_quat
    from seededgrasp.model.config import FlowConfig
    from seededgrasp.predict.rank import RankConfig, rank_grasps
    from seededgrasp.predict.view import Poses, SceneView
    from seededgrasp.representation import canonical_grasp, gripper_spec

    standoff = FlowConfig().standoff if standoff is None else standoff
    palm, rot, joints = canonical_grasp(
        s.point, scene.normals[s.index], gripper_spec(hand.name), standoff
    )
    r = rank_grasps(hand, Poses(palm, rot, joints), SceneView.of(scene), s.point, RankConfig())
    return [
        {
            "rank": 0,
            "sample": 0,
            "source": "canonical",
            "position": [float(v) for v in palm],
            "quaternion": [float(v) for v in matrix_to_quat(rot)],
            "joints": {n: float(v) for n, v in zip(hand.joint_names, joints, strict=True)},
            "score": float(r.score[0]),
            **r.checks(0),
        }
    ]


def lift_test(scene, hand, grasps: list[dict[str, Any]], target: int) -> list[dict[str, Any]]:
    """The lift protocol (docs/evaluation.md) on each grasp; one compiled world."""
    from seededgrasp.evaluation.protocols import make_protocol
    from seededgrasp.grasps.world import Grasp, HandWorld

    world = HandWorld(scene, hand)
    protocol = make_protocol("lift")
    out = []
    for g in grasps:
        grasp = Grasp(
            np.asarray(g["position"]),
            np.asarray(g["quaternion"]),
            np.array([g["joints"][n] for n in hand.joint_names]),
        )
        t0 = time.perf_counter()
        res = protocol.run(world, grasp, target)
        rise = res.details.get("rise")
        out.append(
            {
                "success": bool(res.success),
                "failure": res.failure,
                "rise_m": None if rise is None else round(float(rise), 4),
                "penetration_m": round(float(res.details.get("penetration", 0.0)), 4),
                "sim_s": round(time.perf_counter() - t0, 3),
            }
        )
    return out


def run_demo(cfg: DemoConfig, progress: bool = True) -> dict:
    """Run every step and write the outputs; returns the summary (also ``summary.json``)."""
    from seededgrasp import grippers
    from seededgrasp.viz import write_bev_png, write_scene_html

    grippers.info(cfg.gripper)  # an unknown name -> one-line error before any output
    check_out(cfg.out)
    p = _Progress(progress)
    p.step(f"loading gripper {cfg.gripper}")
    hand = grippers.load(cfg.gripper)
    p.done("gripper_s")

    p.step("generating the scene" if cfg.scene is None else f"loading {cfg.scene}")
    scene = make_scene(cfg)
    p.done("scene_s")

    if cfg.prompt is None:
        instruction, target = default_instruction(scene, cfg.seed)
        prompt_source = "default (names an object of the scene)"
    else:
        instruction, target, prompt_source = cfg.prompt, None, "user"
    spec = seeder_spec(cfg.seeder)
    p.step(f"seeding '{instruction}' with {spec}")
    s, seeder_note = pick_seed(scene, instruction, spec, hand.name, cfg.seed, cfg.seeder == "auto")
    if int(s.label) < 0:
        raise SeededGraspError(
            f"{OFF_OBJECT}: {s.seeder} chose a table point for "
            f"'{instruction}'; name an object of the scene (--prompt)"
        )
    target = int(s.label) if target is None else target
    p.done("seed_s")

    p.step("loading the model")
    model, model_info = load_model(cfg)
    p.done("model_s")
    if model is None:
        p.step("no trained model: using the canonical grasp")
        if progress:
            print(f"note: {model_info['message']}\nnote: {CANONICAL_NOTE}", file=sys.stderr)
        grasps = canonical_grasps(scene, s, hand)
        source = "canonical"
    else:
        p.step(f"predicting {cfg.k} grasps")
        pred = model.predict(
            scene,
            instruction,
            hand.name,
            k=cfg.k,
            seeder=_FixedSeeder(s),
            top=cfg.lift,
            seed=cfg.seed,
        )
        grasps = [{**g, "source": "model"} for g in pred.grasps]
        source = "model"
    grasps = grasps[: cfg.lift]
    p.done("predict_s")

    p.step(f"lift test of {len(grasps)} grasp(s) in MuJoCo")
    for g, res in zip(grasps, lift_test(scene, hand, grasps, target), strict=True):
        g["lift"] = res
    p.done("lift_s")

    p.step("writing the BEV image and the 3D view")
    tgt = scene.objects[target]
    caption = f"'{instruction}' -> seed on {s.object_name or 'the table'} ({s.seeder})"
    bev = write_bev_png(cfg.out / "bev_seed.png", scene, s, grasps, caption=caption)
    labels = [
        f"{g['source']} grasp {i}: " + ("lifted" if g["lift"]["success"] else g["lift"]["failure"])
        for i, g in enumerate(grasps)
    ]
    title = f"{instruction} - {hand.name}, {source} grasps" + (
        " (no trained model)" if source == "canonical" else ""
    )
    html = write_scene_html(
        cfg.out / "scene_3d.html", scene, grasps, hand, s, title=title, labels=labels
    )
    p.done("write_s")

    summary = {
        "instruction": instruction,
        "instruction_source": prompt_source,
        "gripper": hand.name,
        "scene": str(scene.path) if scene.path else None,
        "object_set": scene.meta.get("object_set"),
        "objects": [{"label": o.label, "id": o.id, "name": o.name} for o in scene.objects],
        "target": {"label": target, "id": tgt.id, "name": tgt.name},
        "seeder": spec,
        "seeder_note": seeder_note,
        "seed": s.to_json(),
        "seed_on_target": int(s.label) == target,
        "model": model_info,
        "grasp_source": source,
        "grasp_note": CANONICAL_NOTE if source == "canonical" else "",
        "grasps": grasps,
        "success": bool(grasps[0]["lift"]["success"]),
        "successes": int(sum(g["lift"]["success"] for g in grasps)),
        "files": {
            "bev": str(bev),
            "html": str(html),
            "summary": str(cfg.out / "summary.json"),
            "config": str(cfg.out / "config.json"),
        },
        "timings_s": {**p.timings, "total_s": round(time.perf_counter() - p.t0, 3)},
    }
    # written last: config.json describes outputs that exist
    save_config(cfg, cfg.out)
    write_json(cfg.out / "summary.json", summary)
    return summary


def check_out(out: Path) -> None:
    """Refuse an output folder that holds another command's ``config.json`` (a training
    run, a dataset, ...) before anything in it is touched."""
    path = out / "config.json"
    if not path.exists():
        return
    import json

    try:
        kind = json.loads(path.read_text()).get("type")
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        kind = "unreadable"
    if kind != DemoConfig.__qualname__:
        raise SeededGraspError(
            f"{out} holds the config.json of another command ({kind}); the demo would "
            "overwrite it: pick a new --out folder"
        )


def format_summary(summary: dict) -> str:
    """The terminal summary: seed, grasps with their lift results, files."""
    s = summary["seed"]
    lines = [
        f"instruction: {summary['instruction']!r} ({summary['instruction_source']})",
        f"scene: {', '.join(o['name'] for o in summary['objects'])} ({summary['object_set']})",
        f"seed: {s['seeder']} on {s['object_name'] or 'the table'} at "
        f"({', '.join(f'{v:.3f}' for v in s['point'])}) m"
        + (f", BEV pixel ({s['pixel'][0]:.0f}, {s['pixel'][1]:.0f})" if s["pixel"] else "")
        + ("" if summary["seed_on_target"] else f"  [target was {summary['target']['name']}]"),
    ]
    if summary["seeder_note"]:
        lines.append(f"note: {summary['seeder_note']}")
    if summary["grasp_source"] == "canonical":
        lines += [
            f"MODEL: none available - {summary['model']['message']}",
            f"GRASPS: {summary['grasp_note']}",
        ]
    else:
        lines.append(f"model: {summary['model']['checkpoint']}")
    lines.append(f"{summary['gripper']} grasps (lift test, target {summary['target']['name']}):")
    for g in summary["grasps"]:
        res = g["lift"]
        verdict = "SUCCESS" if res["success"] else f"failed: {res['failure']}"
        rank = (  # the number the grasps were ordered by
            f"P(lift) {g['p_lift']:.2f}"
            if g.get("ranked_by") == "verifier" and g.get("p_lift") is not None
            else f"score {g['score']:+.3f}"
        )
        lines.append(
            f"  {g['rank']}: {g['source']:9s} {rank}  palm "
            f"({', '.join(f'{v:.3f}' for v in g['position'])})  -> {verdict}"
        )
    lines.append(
        f"success (top grasp): {'yes' if summary['success'] else 'no'}; "
        f"{summary['successes']}/{len(summary['grasps'])} lifted"
    )
    f = summary["files"]
    lines.append(
        f"wrote {f['bev']}, {f['html']}, {f['summary']}, {f['config']} "
        f"in {summary['timings_s']['total_s']:.1f} s"
    )
    return "\n".join(lines)


def main(cfg: DemoConfig) -> None:
    """Run the demo and print a summary."""
    summary = run_demo(cfg)
    print(format_summary(summary))
