"""Scene generation speed on one core, and what the scenes look like.

Seconds per scene (drop + 5 camera renders + fusion + sampling + normals; target <= 3 s for
10 objects) and, over 20 scenes with 1-10 objects: mean objects per scene, fraction of cloud
points on the table, fraction of objects visible in the BEV image.
Usage: ``python benchmarks/bench_scenes.py --out DIR [--objects ycb-train]`` (writes
``DIR/scenes.json``). Pinned to one CPU, with llvmpipe and BLAS limited to one thread.
"""

from __future__ import annotations

import os

# One core for everything, set before numpy / the GL driver start their threads.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "LP_NUM_THREADS"):
    os.environ[_var] = "1"
if hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from _common import write_result  # noqa: E402

import seededgrasp  # noqa: E402,F401  (sets MUJOCO_GL before mujoco loads)
from seededgrasp.objects import load_set  # noqa: E402
from seededgrasp.scenes.drop import DropConfig  # noqa: E402
from seededgrasp.scenes.format import scene_name, write_scene  # noqa: E402
from seededgrasp.scenes.generate import SceneConfig, make_scene  # noqa: E402


def _stats(xs: list[float]) -> dict[str, float]:
    a = np.asarray(xs)
    return {"mean": float(a.mean()), "median": float(np.median(a)), "max": float(a.max())}


def timed_scenes(objects, key: str, count: int, n_objects: int, seed: int) -> dict:
    cfg = SceneConfig(drop=DropConfig(min_objects=n_objects, max_objects=n_objects))
    totals, stages, writes, attempts = [], {"drop": [], "render": [], "cloud": []}, [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(count):
            t0 = time.perf_counter()
            made = make_scene(objects, key, seed, i, cfg)
            totals.append(time.perf_counter() - t0)
            for k in stages:
                stages[k].append(made.timings[k])
            attempts.append(len(made.failures) + 1)
            if made.arrays is not None:
                t1 = time.perf_counter()
                write_scene(Path(tmp) / scene_name(i), made.arrays, made.meta)
                writes.append(time.perf_counter() - t1)
    return {
        "objects_per_scene": n_objects,
        "scenes": count,
        "seconds_per_scene": _stats(totals),
        "seconds_per_stage_mean": {k: float(np.mean(v)) for k, v in stages.items()},
        "write_seconds_mean": float(np.mean(writes)) if writes else None,
        "drop_attempts_mean": float(np.mean(attempts)),
        "meets_3s_target": bool(np.median(totals) <= 3.0),
    }


def scene_statistics(objects, key: str, count: int, seed: int, min_pixels: int) -> dict:
    n_obj, table_frac, visible, visible_any, dropped, attempts = [], [], [], [], 0, []
    for i in range(count):
        made = make_scene(objects, key, seed, i, SceneConfig())
        attempts.append(len(made.failures) + 1)
        if made.arrays is None:
            dropped += 1
            continue
        labels = made.arrays["labels"]
        bev = made.arrays["bev_labels"]
        k = len(made.meta["objects"])
        n_obj.append(k)
        table_frac.append(float((labels < 0).mean()))
        pixels = np.bincount(bev[bev >= 0].ravel(), minlength=k)
        visible.append(float((pixels >= min_pixels).mean()))
        visible_any.append(float((pixels > 0).mean()))
    return {
        "scenes": count,
        "dropped_scenes": dropped,
        "drop_attempts_mean": float(np.mean(attempts)),
        "mean_objects_per_scene": float(np.mean(n_obj)),
        "fraction_cloud_points_on_table": float(np.mean(table_frac)),
        f"fraction_objects_visible_in_bev_ge_{min_pixels}px": float(np.mean(visible)),
        "fraction_objects_visible_in_bev_any_pixel": float(np.mean(visible_any)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default=None)
    parser.add_argument("--objects", default="ycb-train")
    parser.add_argument("--timed", type=int, default=5, help="10-object scenes to time")
    parser.add_argument("--stats", type=int, default=20, help="scenes for the statistics")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    figures: dict = {"object_set": args.objects, "config": "SceneConfig() defaults"}
    objects = load_set(args.objects)
    t0 = time.perf_counter()
    for oid in objects.ids:  # meshes load once per process; reported apart
        objects.get(oid)
    figures["object_load_seconds_total"] = time.perf_counter() - t0
    figures["objects_in_set"] = len(objects)
    make_scene(objects, args.objects, args.seed + 1000, 0, SceneConfig())  # warm-up (GL context)
    figures["ten_objects"] = timed_scenes(objects, args.objects, args.timed, 10, args.seed)
    proc = load_set("procedural")
    figures["ten_objects_procedural"] = timed_scenes(proc, "procedural", args.timed, 10, args.seed)
    figures["statistics_1_to_10_objects"] = scene_statistics(
        objects, args.objects, args.stats, args.seed, min_pixels=50
    )
    path = write_result("scenes", figures, args.out)
    print(path)
    ten = figures["ten_objects"]["seconds_per_scene"]
    print(f"10-object scene: {ten['median']:.2f} s median, {ten['max']:.2f} s max (one core)")
    print(figures["statistics_1_to_10_objects"])


if __name__ == "__main__":
    main()
