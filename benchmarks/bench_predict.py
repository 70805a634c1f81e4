"""Benchmark of the predict pipeline: end-to-end latency without the VLM call, load excluded.

A ``cpu-small`` model with untrained weights (the cost does not depend on them) predicts on a
generated scene for K = 1 and K = 32 with the ``pixel:Y,X`` seeder (what a VLM seeder does
after its answer arrives: project the pixel onto the cloud), and with ``label`` (the
sentence-embedding match) and on a user's 20k-point ``.npy`` cloud (``point:X,Y,Z``, cloud
preparation included), and the delivered pipeline: the shipped model and verifier
(``SeededGrasp.load()``), K = 32 refined and ranked, for each gripper the verifier knows
(their calls taken in turn). Torch uses ``--threads`` (2) threads.
Targets (issues 6, 14): 100 ms for K = 1 and 300 ms for K = 32 with the pixel seeder, also
with refinement and the verifier. The delivered rows use the verifier's default precision
(``auto``: bfloat16 nets where the CPU has them natively), again in float32 where that is
bfloat16, and at K = 64.

    python benchmarks/bench_predict.py [--out DIR] [--repeats 20] [--threads 2]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).parent))
from _common import write_result  # noqa: E402

TARGETS_MS = {1: 100.0, 32: 300.0}


def make_checkpoint(out: Path) -> Path:
    from seededgrasp.model.checkpoint import save_checkpoint
    from seededgrasp.train.config import train_preset
    from seededgrasp.train.loop import build

    cfg = train_preset("cpu-small")
    net, specs, norm = build(cfg)
    return save_checkpoint(out / "checkpoint.pt", net, None, cfg, norm, specs, 0)


def make_scene(out: Path):
    import seededgrasp.scenes as scenes
    from seededgrasp.scenes.drop import DropConfig
    from seededgrasp.scenes.generate import GenerateConfig, SceneConfig, generate

    generate(
        GenerateConfig(
            out=out,
            count=1,
            objects="procedural",
            seed=11,
            scene=SceneConfig(drop=DropConfig(min_objects=5, max_objects=5)),
        ),
        progress=False,
    )
    return scenes.load(scenes.list_dir(out)[0])


def object_pixel(scene, label: int) -> tuple[float, float]:
    rows, cols = np.nonzero(scene.bev_labels == label)
    h, w = scene.bev_labels.shape
    k = np.argmin((rows - np.median(rows)) ** 2 + (cols - np.median(cols)) ** 2)
    return (rows[k] + 0.5) / h * 1000, (cols[k] + 0.5) / w * 1000


def user_cloud(path: Path, n: int = 20000) -> Path:
    """A box on a table, ``n`` points, as a user's .npy."""
    rng = np.random.default_rng(0)
    table = np.c_[rng.uniform(-0.25, 0.25, (n // 2, 2)), np.zeros(n // 2)]
    box = rng.uniform(-1, 1, (n - n // 2, 3)) * [0.03, 0.04, 0.05]
    box[:, 2] = 0.05  # the top face
    np.save(path, np.concatenate([table, box + [0, 0, 0.05]]))
    return path


def measure(model, scene, seeder: str, gripper: str, k: int, repeats: int) -> dict:
    return measure_each({gripper: (model, gripper, k)}, scene, seeder, repeats)[gripper]


def measure_each(cases: dict, scene, seeder: str, repeats: int) -> dict:
    """Stage medians per case (name -> (model, gripper, K)), the cases' calls taken in turn
    (round-robin): a slow spell of a shared machine then slows every case alike instead of
    one, so cases compare (float32 against bfloat16 nets, one gripper against another)."""
    for model, g, k in cases.values():  # warm-up
        model.predict(scene, "the object", g, k=k, seeder=seeder, seed=0)
    runs: dict[str, list] = {name: [] for name in cases}
    for i in range(repeats):
        for name, (model, g, k) in cases.items():
            runs[name].append(model.predict(scene, "the object", g, k=k, seeder=seeder, seed=i))
    out = {}
    for name, preds in runs.items():
        t = [p.timings_ms for p in preds]
        med = {f"{key}_ms": statistics.median(r[key] for r in t) for key in t[0]}
        totals = sorted(r["total"] for r in t)
        med["total_ms_min"] = totals[0]  # least disturbed by other jobs
        med["total_ms_max"] = totals[-1]
        q = statistics.quantiles(totals, n=4) if len(totals) > 1 else [totals[0]] * 3
        med["total_ms_quartiles"] = [q[0], q[2]]
        out[name] = med
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--gripper", default="allegro")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    import os

    from seededgrasp.predict import SeededGrasp
    from seededgrasp.predict.verify import native_bf16

    figures: dict = {
        "model": "cpu-small (untrained weights)",
        "torch_threads": args.threads,
        "gripper": args.gripper,
        "repeats": args.repeats,
        "load_average_1_5_15_before": list(os.getloadavg()),
        "targets_ms": TARGETS_MS,
    }
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        # the plain rows: raw samples ranked by geometry (no refinement, no verifier)
        model = SeededGrasp.load(make_checkpoint(tmp), refine=None, verifier=None)
        scene = make_scene(tmp / "scenes")
        y, x = object_pixel(scene, 0)
        for k in (1, 32):
            m = measure(model, scene, f"pixel:{y:.1f},{x:.1f}", args.gripper, k, args.repeats)
            m["meets_target"] = m["total_ms"] <= TARGETS_MS[k]
            figures[f"pixel_seeder_k{k}"] = m
            print(
                f"pixel seeder K={k}: total {m['total_ms']:.1f} ms median, "
                f"{m['total_ms_min']:.1f} ms min, "
                f"target {TARGETS_MS[k]:.0f} ms",
                flush=True,
            )
        # the delivered row: what a user gets from SeededGrasp.load() - the shipped model,
        # refined, ranked by the shipped verifier - for the gripper the verifier knows (the
        # refinement's early exit depends on real grasps, so trained weights are used here)
        full = SeededGrasp.load()
        knows = (
            [g for g in full.verifier.cfg.grippers if full.verifier.knows(g)]
            if full.verifier
            else []
        )
        hand = knows[0] if knows else args.gripper
        seeder = f"pixel:{y:.1f},{x:.1f}"
        model_name = "shipped default + " + ("shipped verifier" if full.verifier else "no verifier")
        # the delivered rows at the default precision ("auto": bfloat16 nets where the CPU has
        # them natively, else float32), and where that is bfloat16, again in float32; at K = 32
        # and 64, every case's calls in one round-robin so that they compare
        precision = full.verifier.precision if full.verifier else "float32"
        fp32 = SeededGrasp.load(verifier_precision="float32") if precision != "float32" else full
        figures["cpu_native_bf16"], figures["verifier_precision"] = native_bf16(), precision
        cases = {}
        for g in knows or [hand]:  # the hands cost more (more links to move and check)
            cases[f"pixel_seeder_k32_refine_verifier{'' if g == hand else '_' + g}"] = (full, g, 32)
            if precision != "float32":
                cases[f"pixel_seeder_k32_refine_f32_verifier_{g}"] = (fp32, g, 32)
            cases[f"pixel_seeder_k64_refine_verifier_{g}"] = (full, g, 64)
        for case, m in measure_each(cases, scene, seeder, args.repeats).items():
            model_of, other, k = cases[case]
            p = precision if model_of is full else "float32"
            if model_of is full and k == 32:
                m["meets_target"] = m["total_ms"] <= TARGETS_MS[32]
            m["model"] = model_name + (f" ({p} nets)" if full.verifier else "")
            m["gripper"], m["verifier_precision"] = other, p
            figures[case] = m
            print(
                f"pixel seeder K={k} + refine + verifier in {p} ({other}): total "
                f"{m['total_ms']:.1f} ms median, quartiles {m['total_ms_quartiles'][0]:.1f}-"
                f"{m['total_ms_quartiles'][1]:.1f} (refine {m['refine_ms']:.1f}, rank + "
                f"verifier {m['rank_ms']:.1f})",
                flush=True,
            )
        # predict --k 128: the same pipeline with four times the samples (docs/RESULTS.md)
        m = measure(full, scene, seeder, hand, 128, max(3, args.repeats // 2))
        m["model"] = model_name + (f" ({precision} nets)" if full.verifier else "")
        m["gripper"], m["verifier_precision"] = hand, precision
        figures["pixel_seeder_k128_refine_verifier"] = m
        print(f"pixel seeder K=128 + refine + verifier: total {m['total_ms']:.1f} ms median")
        try:
            figures["label_seeder_k32"] = measure(
                model, scene, "label", args.gripper, 32, args.repeats
            )
        except Exception as exc:  # the embedding model package is optional
            figures["label_seeder_k32"] = {"skipped": f"{type(exc).__name__}: {exc}"}
        cloud = user_cloud(tmp / "cloud.npy")
        figures["user_cloud_20k_k32"] = measure(
            model, cloud, "point:0,0,0.1", args.gripper, 32, max(3, args.repeats // 4)
        )
    figures["load_average_1_5_15_after"] = list(os.getloadavg())
    path = write_result("predict", figures, args.out)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
