"""Evaluation speed: lift-test trials per second on one core, per gripper, per object set.

For a generated clutter scene (procedural objects, and YCB objects when the meshes are
present) each gripper gets top-down grasps over every object (palm 3 cm above the object's
highest cloud point, 4 yaws); every grasp runs the full lift protocol. Reported: trials per
second (one process = one core), mean seconds per trial (all, and successful ones, which
simulate the whole lift and hold), the world compile time and the success share.

Usage: ``python benchmarks/bench_eval.py --out DIR`` (writes ``DIR/eval.json``).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np
from _common import write_result

from seededgrasp.evaluation.protocols import LiftProtocol
from seededgrasp.grasps.world import Grasp, HandWorld
from seededgrasp.grippers import load
from seededgrasp.representation.vector import align_rotation
from seededgrasp.scenes import list_dir
from seededgrasp.scenes import load as load_scene
from seededgrasp.scenes.drop import DropConfig
from seededgrasp.scenes.generate import GenerateConfig, SceneConfig, generate

GRIPPERS = ("franka_panda", "robotiq_3finger", "allegro")
YAWS = (0.0, np.pi / 4, np.pi / 2, 3 * np.pi / 4)


def top_down_grasps(scene, gripper) -> list[tuple[int, Grasp]]:
    g = load(gripper)
    base = np.diag([1.0, -1.0, -1.0]) @ align_rotation(g.approach_axis).T
    out = []
    for obj in scene.objects:
        pts = scene.points[scene.labels == obj.label].astype(np.float64)
        if len(pts) < 8:
            continue
        palm = np.r_[pts[:, :2].mean(0), pts[:, 2].max() + 0.03]
        for yaw in YAWS:
            c, s = np.cos(yaw), np.sin(yaw)
            R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]) @ base
            out.append((obj.label, Grasp.from_rotation(palm, R, g.open_joints)))
    return out


def bench_scene(scene, objects, repeat: int) -> dict[str, dict]:
    proto = LiftProtocol()
    res = {}
    for gripper in GRIPPERS:
        t0 = time.perf_counter()
        world = HandWorld(scene, gripper, objects)
        compile_s = time.perf_counter() - t0
        trials = top_down_grasps(scene, gripper) * repeat
        times, wins, kinds = [], [], Counter()
        for target, grasp in trials:
            t0 = time.perf_counter()
            out = proto.run(world, grasp, target)
            times.append(time.perf_counter() - t0)
            wins.append(out.success)
            kinds[out.failure or "success"] += 1
        times, wins = np.array(times), np.array(wins)
        res[gripper] = {
            "trials": int(len(times)),
            "trials_per_second_per_core": float(len(times) / times.sum()),
            "seconds_per_trial": float(times.mean()),
            "seconds_per_successful_trial": float(times[wins].mean()) if wins.any() else None,
            "success_share": float(wins.mean()),
            "outcomes": dict(sorted(kinds.items())),
            "world_compile_s": compile_s,
        }
        print(
            f"{scene.meta['object_set'][:12]:>12} {gripper:>16}: "
            f"{res[gripper]['trials_per_second_per_core']:.1f} trials/s "
            f"({len(times)} trials, {100 * wins.mean():.0f}% lifted)"
        )
    return res


def make_scene(folder: Path, objects: str, seed: int):
    generate(
        GenerateConfig(
            out=folder,
            count=1,
            objects=objects,
            seed=seed,
            scene=SceneConfig(drop=DropConfig(min_objects=5, max_objects=5)),
        ),
        progress=False,
    )
    return load_scene(list_dir(folder)[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="results folder (default benchmarks/results)")
    ap.add_argument("--repeat", type=int, default=2, help="passes over the grasps")
    args = ap.parse_args()
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("procedural", "ycb-train"):
            try:
                scene = make_scene(Path(tmp) / name, name, seed=1)
            except Exception as exc:  # YCB meshes missing: report and go on
                figures[name] = {"skipped": f"{type(exc).__name__}: {exc}"}
                continue
            figures[name] = {
                "objects": [o.id for o in scene.objects],
                **bench_scene(scene, scene.object_set(), args.repeat),
            }
    print(write_result("eval", figures, args.out))


if __name__ == "__main__":
    main()
