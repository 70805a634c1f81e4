"""Grasp data speed: physics-filtered mid-air grasps per second per core for each gripper,
and in-scene transfer checks per second.

Usage: ``python benchmarks/bench_grasps.py --out DIR [--per-object N] [--scenes K]``
(writes ``DIR/grasps.json``). One process (= one core): the dataset runner's throughput on
W cores is about W times these figures. Objects: a fixed mix of YCB objects (procedural
ones when the YCB assets are missing); scenes are dropped from the same objects.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import write_result  # noqa: E402

YCB_IDS = (
    "003_cracker_box",
    "005_tomato_soup_can",
    "006_mustard_bottle",
    "025_mug",
    "036_wood_block",
    "044_flat_screwdriver",
    "054_softball",
    "061_foam_brick",
)
GRIPPERS = ("franka_panda", "robotiq_3finger", "allegro")


def _objects(ids: tuple[str, ...]) -> tuple[str, list[str], Path | None]:
    """An object folder (YCB subset, symlinked) or the procedural set."""
    from seededgrasp.assets import root

    ycb = root() / "objects" / "ycb"
    if all((ycb / i).is_dir() for i in ids):
        folder = Path(tempfile.mkdtemp(prefix="bench_grasps_objects_"))
        catalog = json.loads((ycb / "catalog.json").read_text())
        (folder / "catalog.json").write_text(json.dumps({k: catalog[k] for k in ids}))
        for oid in ids:
            (folder / oid).symlink_to(ycb / oid)
        return str(folder), list(ids), folder
    from seededgrasp.objects import load_set

    return "procedural", list(load_set("procedural").ids), None


def bench_midair(gripper: str, objects: str, ids: list[str], n: int) -> tuple[dict, dict]:
    from seededgrasp.grasps.synthesize import synthesize_object
    from seededgrasp.objects import load_set

    objs = load_set(objects)
    for oid in ids:
        objs.get(oid)  # build meshes outside the timing
    arrays, seconds = {}, 0.0
    for oid in ids:
        t0 = time.perf_counter()
        arrays[oid] = synthesize_object(gripper, objs, oid, n, 0)
        seconds += time.perf_counter() - t0
    total = n * len(ids)
    passed = sum(int(a["passed"].sum()) for a in arrays.values())
    axis = np.sum([a["axis_pass"].sum(axis=0) for a in arrays.values()], axis=0)
    figures = {
        "candidates": total,
        "seconds": round(seconds, 2),
        "candidates_per_s": round(total / seconds, 3),
        "filtered_grasps_per_s_per_core": round(passed / seconds, 3),
        "pass_rate": round(passed / total, 3),
        "started_rate": round(sum(int(a["started"].sum()) for a in arrays.values()) / total, 3),
        "closed_rate": round(sum(int(a["closed"].sum()) for a in arrays.values()) / total, 3),
        "axis_pass_rate": {
            ax: round(int(v) / total, 3)
            for ax, v in zip(("-x", "+x", "-y", "+y", "-z", "+z"), axis, strict=True)
        },
        "pass_rate_per_object": {
            oid: round(float(a["passed"].mean()), 3) for oid, a in arrays.items()
        },
    }
    return figures, arrays


def bench_transfer(gripper: str, objects: str, scene_dir: Path, arrays: dict) -> dict:
    from seededgrasp.grasps.transfer import transfer_scene
    from seededgrasp.objects import load_set
    from seededgrasp.scenes import list_dir, load

    objs = load_set(objects)
    checks = kept = 0
    seconds = 0.0
    files = list_dir(scene_dir)
    for f in files:
        scene = load(f)
        transfer_scene(scene, gripper, arrays, objects=objs)  # warm caches (hulls, samples)
        t0 = time.perf_counter()
        out = transfer_scene(scene, gripper, arrays, objects=objs)
        seconds += time.perf_counter() - t0
        checks += sum(int(arrays[o.id]["passed"].sum()) for o in scene.objects if o.id in arrays)
        kept += len(out["object_index"])
    return {
        "scenes": len(files),
        "checked": checks,
        "kept": kept,
        "kept_rate": round(kept / max(checks, 1), 3),
        "checks_per_s": round(checks / max(seconds, 1e-9), 1),
        "kept_per_scene": round(kept / max(len(files), 1), 2),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="results folder (default benchmarks/results)")
    ap.add_argument("--per-object", type=int, default=16, help="candidates per object")
    ap.add_argument("--scenes", type=int, default=4, help="scenes for the transfer figures")
    ap.add_argument("--grippers", nargs="+", default=list(GRIPPERS))
    args = ap.parse_args()
    objects, ids, obj_dir = _objects(YCB_IDS)
    scene_dir = Path(tempfile.mkdtemp(prefix="bench_grasps_scenes_"))
    try:
        run(args, objects, ids, scene_dir)
    finally:
        shutil.rmtree(scene_dir, ignore_errors=True)
        if obj_dir is not None:
            shutil.rmtree(obj_dir, ignore_errors=True)


def run(args, objects: str, ids: list[str], scene_dir: Path) -> None:
    from seededgrasp.scenes.drop import DropConfig
    from seededgrasp.scenes.generate import GenerateConfig, SceneConfig, generate

    gen = {"objects_dir": Path(objects)} if objects != "procedural" else {"objects": objects}
    generate(
        GenerateConfig(
            out=scene_dir,
            count=args.scenes,
            seed=1,
            **gen,
            scene=SceneConfig(drop=DropConfig(min_objects=4, max_objects=8)),
        ),
        progress=False,
    )
    figures: dict = {
        "objects": objects if objects == "procedural" else "ycb subset",
        "object_ids": ids,
        "per_object": args.per_object,
        "grippers": {},
    }
    for g in args.grippers:
        midair, arrays = bench_midair(g, objects, ids, args.per_object)
        midair["transfer"] = bench_transfer(g, objects, scene_dir, arrays)
        figures["grippers"][g] = midair
        print(g, json.dumps(midair), flush=True)
    print(write_result("grasps", figures, args.out))


if __name__ == "__main__":
    main()
