"""Gripper layer speed: build time, batched FK, surface points, point cloud, a close trial.

Usage: ``python benchmarks/bench_grippers.py --out DIR`` (writes ``DIR/grippers.json``).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _common import write_result

import seededgrasp.grippers as grippers
from seededgrasp.grippers.config import builtin_info
from seededgrasp.grippers.gripper import Gripper


def _best(fn, repeat: int = 5) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def bench(name: str) -> dict[str, float]:
    from seededgrasp.assets import root

    build_s = _best(lambda: Gripper(builtin_info(name, root())), repeat=3)
    g = grippers.load(name)
    lo, hi = g.joint_limits.T
    q = np.random.default_rng(0).uniform(lo, hi, size=(1024, g.num_joints))
    fk_single = _best(lambda: g.fk(q[0]), repeat=50)
    fk_batch = _best(lambda: g.fk(q))
    g.surface_points(q[:64], 1024)  # sample once
    surf_batch = _best(lambda: g.surface_points(q[:64], 1024))
    pc_first = _best(lambda: (g._samples.clear(), g.point_cloud(1024, seed=0)), repeat=3)
    return {
        "build_s": build_s,
        "fk_calls_per_s": 1.0 / fk_single,
        "fk_batch1024_s": fk_batch,
        "fk_configs_per_s_batched": 1024 / fk_batch,
        "surface_points_64x1024_s": surf_batch,
        "point_cloud_1024_fresh_sample_s": pc_first,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    figures = {name: bench(name) for name in grippers.names()[:3]}
    path = write_result("grippers", figures, args.out)
    for name, f in figures.items():
        print(name, {k: round(v, 5) for k, v in f.items()})
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
