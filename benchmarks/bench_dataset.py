"""Shard store throughput: grasps/s written and read back (with checksums), bytes per grasp.

Run: python benchmarks/bench_dataset.py --out benchmarks/results
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from _common import write_result  # noqa: E402

from seededgrasp.dataset import schema  # noqa: E402
from seededgrasp.dataset.store import read_shard, write_shard  # noqa: E402


def inscene(n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    return {
        "object_index": rng.integers(0, 10, n).astype(np.int16),
        "palm_pos": rng.normal(size=(n, 3)),
        "quat": rng.normal(size=(n, 4)),
        "joints": rng.normal(size=(n, 16)),
        "approach_angle": rng.random(n).astype(np.float32),
        "min_link_height": rng.random(n).astype(np.float32),
        "max_penetration": rng.random(n).astype(np.float32),
        "seeds": rng.integers(0, 2048, (n, 8)).astype(np.int32),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="benchmarks/results")
    ap.add_argument("--shards", type=int, default=40)
    ap.add_argument("--rows", type=int, default=4000, help="grasps per shard")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    data = [inscene(args.rows, rng) for _ in range(args.shards)]
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        for k, a in enumerate(data):
            write_shard(
                d,
                schema.inscene_path("allegro", "train", f"scene_{k:05d}"),
                "inscene",
                f"allegro/train/scene_{k:05d}",
                a,
            )
        t_write = time.perf_counter() - t0
        size = sum(p.stat().st_size for p in Path(d).rglob("*") if p.is_file())
        t0 = time.perf_counter()
        for k in range(args.shards):
            read_shard(Path(d) / schema.inscene_path("allegro", "train", f"scene_{k:05d}"))
        t_read = time.perf_counter() - t0
    n = args.shards * args.rows
    raw = sum(v.nbytes for v in data[0].values()) * args.shards
    figures = {
        "grasps": n,
        "shards": args.shards,
        "write_grasps_per_s": n / t_write,
        "read_verified_grasps_per_s": n / t_read,
        "bytes_per_grasp": size / n,
        "raw_bytes_per_grasp": raw / n,
        "write_s_per_shard": t_write / args.shards,
    }
    print(figures)
    write_result("dataset", figures, args.out)


if __name__ == "__main__":
    main()
