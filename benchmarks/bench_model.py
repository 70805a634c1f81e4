"""Benchmark of the grasp generator: training samples/s and inference latency.

Measures, for the ``cpu-small`` preset (and ``paper`` with --paper): training throughput
(synthetic data, augmentation and batch building included, and the network alone) of the
old per-sample path (one grasp per scene encoding) and of the tensor path the loop uses
(the split in memory, M grasps per scene encoding), and the
latency of one seed -> K grasps (scene encoder + 5 guided Euler steps, robot tokens cached
as in deployment; also "cold" with the gripper encoder). Writes JSON with machine info to
benchmarks/results/bench_model.json.

    python benchmarks/bench_model.py [--threads 2] [--train-steps 10] [--repeats 20] [--paper]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import torch

from seededgrasp.io import write_json
from seededgrasp.model import GraspSampler, count_parameters, model_preset
from seededgrasp.model.seededgrasp_net import SeededGraspNet
from seededgrasp.rng import rng_for
from seededgrasp.train.batch import make_batch
from seededgrasp.train.config import train_preset
from seededgrasp.train.data import draw_sample
from seededgrasp.train.loop import build, lr_at
from seededgrasp.train.loss import batch_loss
from seededgrasp.train.synthetic import SyntheticSource
from seededgrasp.train.tensor_batch import BatchMaker
from seededgrasp.train.tensors import load_split

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine_info  # noqa: E402

OLD_BATCH = 16  # the cpu-small batch of the per-sample path before the tensor path


def _time_steps(cfg, net, opt, draw, steps: int) -> tuple[list[float], list[float]]:
    """Seconds of batch building and of the optimiser step for ``steps`` steps after 2
    warm-up steps; ``draw(step)`` makes the batch."""
    data_t, model_t = [], []
    for step in range(steps + 2):
        t0 = time.perf_counter()
        batch = draw(step)
        t1 = time.perf_counter()
        for g in opt.param_groups:
            g["lr"] = lr_at(cfg, step)
        loss = batch_loss(net, batch, cfg.flow, len(cfg.model.grippers))["total"]
        opt.zero_grad()
        loss.backward()
        opt.step()
        t2 = time.perf_counter()
        if step >= 2:  # warm-up steps excluded
            data_t.append(t1 - t0)
            model_t.append(t2 - t1)
    return data_t, model_t


def bench_training(preset: str, steps: int, batch_size: int | None) -> dict:
    over = {} if batch_size is None else {"batch_size": batch_size}
    cfg = train_preset(preset, **over)
    net, specs, norm = build(cfg)
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr)
    source = SyntheticSource("train", cfg.seed)
    for i in range(64):
        source._scene(f"train-{i:05d}")  # pre-build part of the procedural scenes

    def draw(step: int) -> dict:
        rng = rng_for("bench", step)
        samples = [draw_sample(source, rng) for _ in range(cfg.batch_size)]
        return make_batch(
            samples, specs, cfg.model.grippers, norm, cfg.flow, cfg.augment, rng, knn=cfg.model.knn
        )

    data_t, model_t = _time_steps(cfg, net, opt, draw, steps)
    total = sum(data_t) + sum(model_t)
    return {
        "preset": preset,
        "path": "per-sample (train/batch.py make_batch)",
        "batch_size": cfg.batch_size,
        "grasps_per_scene": 1,
        "steps_timed": steps,
        "samples_per_s": steps * cfg.batch_size / total,
        "samples_per_s_network_only": steps * cfg.batch_size / sum(model_t),
        "data_s_per_step": statistics.median(data_t),
        "network_s_per_step": statistics.median(model_t),
        "parameters": count_parameters(net),
    }


def bench_training_tensor(preset: str, steps: int, batch_size: int | None, m: int | None) -> dict:
    """The training path of the loop: the split in memory, B scenes x M grasps per step."""
    over = {} if batch_size is None else {"batch_size": batch_size}
    if m is not None:
        over["grasps_per_scene"] = m
    cfg = train_preset(preset, **over)
    net, specs, norm = build(cfg)
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr)
    source = SyntheticSource("train", cfg.seed)
    t0 = time.perf_counter()
    data = load_split(source, specs, cfg.model.grippers, cfg.model.knn)
    load_s = time.perf_counter() - t0
    maker = BatchMaker(data, specs, norm, cfg.flow, cfg.augment, cfg.seed_radius)
    data_t, model_t = _time_steps(
        cfg,
        net,
        opt,
        lambda step: maker.draw(cfg.batch_size, cfg.grasps_per_scene, rng_for("bench", step)),
        steps,
    )
    total = sum(data_t) + sum(model_t)
    n = cfg.samples_per_step
    return {
        "preset": preset,
        "path": "tensor (train/tensor_batch.py)",
        "batch_size": cfg.batch_size,
        "grasps_per_scene": cfg.grasps_per_scene,
        "steps_timed": steps,
        "samples_per_s": steps * n / total,
        "scene_encodings_per_s": steps * cfg.batch_size / total,
        "samples_per_s_network_only": steps * n / sum(model_t),
        "data_s_per_step": statistics.median(data_t),
        "network_s_per_step": statistics.median(model_t),
        "split_load_s": load_s,
        "split_rows": data.rows,
    }


def bench_inference(preset: str, ks: list[int], repeats: int) -> dict:
    cfg = train_preset(preset)
    net, specs, norm = build(cfg)
    torch.manual_seed(0)
    for head in net.heads:  # non-zero outputs so the flow really moves
        torch.nn.init.normal_(head.weight, std=0.1)
    sampler = GraspSampler(net, norm, cfg.flow, specs)
    block = SyntheticSource("eval", 0).grasps("allegro", "eval-00000", "obj0")
    args = (
        block.scene_points,
        block.scene_normals,
        block.scene_curvature,
        int(block.seed_indices[0, 0]),
        "allegro",
    )
    out = {"preset": preset, "guidance": cfg.flow.guidance, "euler_steps": None}
    with torch.inference_mode():
        for k in ks:
            for _ in range(3):
                sampler.sample(*args, k=k)
            times = []
            for r in range(repeats):
                t0 = time.perf_counter()
                sampler.sample(*args, k=k, seed=r)
                times.append(time.perf_counter() - t0)
            cold = []
            for r in range(max(3, repeats // 4)):
                sampler._robot = None  # recompute the gripper tokens too
                t0 = time.perf_counter()
                sampler.sample(*args, k=k, seed=r)
                cold.append(time.perf_counter() - t0)
            out[f"k{k}_ms_median"] = 1000 * statistics.median(times)
            out[f"k{k}_ms_min"] = 1000 * min(times)
            out[f"k{k}_ms_cold_median"] = 1000 * statistics.median(cold)
    out["euler_steps"] = sampler.steps_taken
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--train-steps", type=int, default=10)
    ap.add_argument("--batch-size", type=int, default=None)
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--paper", action="store_true", help="also time the paper preset")
    ap.add_argument(
        "--out",
        type=Path,
        default=Path(__file__).parent / "results",
        help="folder for bench_model.json (or a .json file path)",
    )
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    result = {
        "machine": machine_info(a.threads),
        "parameters": {
            p: count_parameters(SeededGraspNet(model_preset(p))) for p in ("paper", "cpu-small")
        },
        "training": [
            bench_training("cpu-small", a.train_steps, a.batch_size or OLD_BATCH),
            bench_training_tensor("cpu-small", a.train_steps, 16, 1),
            bench_training_tensor("cpu-small", a.train_steps, None, None),
        ],
        "inference": [bench_inference("cpu-small", [1, 32], a.repeats)],
        "targets_cpu_small_ms": {"k1": 50, "k32": 150},
    }
    if a.paper:
        result["training"].append(bench_training("paper", 2, 4))
        result["training"].append(bench_training_tensor("paper", 2, 4, 8))
        result["inference"].append(bench_inference("paper", [1, 32], 3))
    result["machine"]["load_average_after"] = list(os.getloadavg())
    out = a.out if a.out.suffix == ".json" else a.out / "bench_model.json"
    write_json(out, result)
    print(f"wrote {out}")
    for r in result["training"]:
        print(
            f"train {r['preset']} {r['path']}: {r['samples_per_s']:.1f} samples/s (network "
            f"alone {r['samples_per_s_network_only']:.1f}), {r['batch_size']} scenes x "
            f"{r['grasps_per_scene']} grasps"
        )
    for r in result["inference"]:
        print(
            f"infer {r['preset']}: K=1 {r['k1_ms_median']:.1f} ms, K=32 {r['k32_ms_median']:.1f} ms "
            f"(cold {r['k1_ms_cold_median']:.1f} / {r['k32_ms_cold_median']:.1f} ms), "
            f"{r['euler_steps']} Euler steps"
        )


if __name__ == "__main__":
    main()
