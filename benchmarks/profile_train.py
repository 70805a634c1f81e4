"""Where a training step's time goes (torch.profiler), old per-sample path vs tensor path.

Each step is split into phases with ``record_function``: batch building, the gripper
(robot) encoder, the scene encoder, the DiT (memory + velocity), the loss, backward and
the optimiser; the scene encoder's and DiT's backward are separated by a second run with
the scene tokens detached. Writes benchmarks/results/profile_train.json and a Markdown
table (profile_train.md) for docs/model.md.

    python benchmarks/profile_train.py [--threads 2] [--steps 5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import torch
from torch.profiler import ProfilerActivity, profile, record_function

from seededgrasp.io import write_json, write_text
from seededgrasp.rng import rng_for
from seededgrasp.train.batch import make_batch
from seededgrasp.train.config import train_preset
from seededgrasp.train.data import draw_sample
from seededgrasp.train.loop import build
from seededgrasp.train.loss import flow_loss
from seededgrasp.train.synthetic import SyntheticSource
from seededgrasp.train.tensor_batch import BatchMaker
from seededgrasp.train.tensors import load_split

sys.path.insert(0, str(Path(__file__).parent))
from _common import machine_info  # noqa: E402

PHASES = ("data", "robot encoder", "scene encoder", "DiT", "loss", "backward", "optimizer")


def _step(net, opt, batch, cfg, detach_scene: bool) -> None:
    with record_function("robot encoder"):
        f_r = net.robot_tokens()[batch["gripper_id"]]
    with record_function("scene encoder"):
        f_c = net.scene_tokens(
            batch["scene_xyz"],
            batch["scene_normals"],
            batch["scene_curvature"],
            batch["seed_index"],
            batch["scene_knn"],
        )
        if detach_scene:
            f_c = f_c.detach()
    with record_function("DiT"):
        t = batch["t"][:, None]
        xt = (1 - t) * batch["x0"] + t * batch["x1"]
        v = net.velocity(xt, batch["t"], batch["mask"], net.memory(f_r, f_c), batch["drop"])
    with record_function("loss"):
        gid = batch.get("target_gripper_id", batch["gripper_id"])
        loss = flow_loss(v, batch["x1"] - batch["x0"], batch["mask"], gid, cfg.flow, 3)["total"]
    with record_function("backward"):
        opt.zero_grad()
        loss.backward()
    with record_function("optimizer"):
        opt.step()


def profile_path(name: str, b: int, m: int, steps: int) -> dict:
    cfg = train_preset("cpu-small", batch_size=b, grasps_per_scene=m)
    net, specs, norm = build(cfg)
    opt = torch.optim.AdamW(net.parameters(), lr=1e-4)
    source = SyntheticSource("train", cfg.seed)
    if m == 1 and name.startswith("old"):

        def draw(step):
            rng = rng_for("profile", step)
            samples = [draw_sample(source, rng) for _ in range(b)]
            return make_batch(
                samples, specs, cfg.model.grippers, norm, cfg.flow, cfg.augment, rng, knn=16
            )
    else:
        maker = BatchMaker(
            load_split(source, specs, cfg.model.grippers, cfg.model.knn),
            specs,
            norm,
            cfg.flow,
            cfg.augment,
            cfg.seed_radius,
        )

        def draw(step):
            return maker.draw(b, m, rng_for("profile", step))

    for s in range(2):  # warm-up
        _step(net, opt, draw(s), cfg, False)
    rows: dict[str, float] = {}
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for s in range(steps):
            with record_function("data"):
                batch = draw(100 + s)
            _step(net, opt, batch, cfg, False)
    events = {e.key: e for e in prof.key_averages()}
    for p in PHASES:
        rows[p] = events[p].cpu_time_total / 1e3 / steps if p in events else 0.0  # ms per step
    ops = sorted(
        (e for e in prof.key_averages() if e.key not in PHASES),
        key=lambda e: e.self_cpu_time_total,
        reverse=True,
    )[:8]
    # the scene encoder's backward: a step without it, timed the same way
    walls = {True: [], False: []}
    for detach in (False, True, False, True):
        for s in range(steps):
            batch = draw(200 + s)
            t0 = time.perf_counter()
            _step(net, opt, batch, cfg, detach)
            walls[detach].append(time.perf_counter() - t0)
    full, no_scene_bwd = statistics.median(walls[False]), statistics.median(walls[True])
    return {
        "path": name,
        "scenes_per_step": b,
        "grasps_per_scene": m,
        "samples_per_step": b * m,
        "phase_ms_per_step": rows,
        "scene_encoder_backward_ms": 1000 * (full - no_scene_bwd),
        "step_ms_median": 1000 * full,
        "samples_per_s": b * m / (full + rows["data"] / 1000),
        "top_ops_self_ms_per_step": {e.key: e.self_cpu_time_total / 1e3 / steps for e in ops},
    }


def table(results: list[dict]) -> str:
    head = "| phase (ms per step) | " + " | ".join(
        f"{r['path']} ({r['scenes_per_step']} x {r['grasps_per_scene']})" for r in results
    )
    lines = [head + " |", "|---|" + "---:|" * len(results)]
    for p in PHASES:
        lines.append(
            f"| {p} | " + " | ".join(f"{r['phase_ms_per_step'][p]:.0f}" for r in results) + " |"
        )
    lines.append(
        "| of backward: scene encoder | "
        + " | ".join(f"{r['scene_encoder_backward_ms']:.0f}" for r in results)
        + " |"
    )
    lines.append(
        "| **samples/s** | " + " | ".join(f"**{r['samples_per_s']:.0f}**" for r in results) + " |"
    )
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    machine = machine_info(a.threads)
    results = [
        profile_path("old per-sample", 16, 1, a.steps),
        profile_path("tensor", 16, 1, a.steps),
        profile_path("tensor", 8, 32, a.steps),
    ]
    machine["load_average_after"] = list(os.getloadavg())
    write_json(a.out / "profile_train.json", {"machine": machine, "results": results})
    write_text(a.out / "profile_train.md", table(results))
    print(table(results))


if __name__ == "__main__":
    main()
