"""scripts/results.py on tiny fixtures: every number in RESULTS.md comes from the inputs,
and missing inputs say "not measured yet" with the command that makes them."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("results_script", ROOT / "scripts" / "results.py")
results = importlib.util.module_from_spec(spec)
spec.loader.exec_module(results)


def _entry(s: int, n: int) -> dict:
    from seededgrasp.evaluation.stats import rate_entry

    return rate_entry(s, n)


def _report(d: Path, policy: str, seeder: str, counts: dict, guidance=None, **extra) -> Path:
    per = {g: _entry(*c) for g, c in counts.items()}
    rates = [e["rate"] for e in per.values() if e["trials"]]
    d.mkdir(parents=True)
    (d / "report.json").write_text(
        json.dumps(
            {
                "policy": policy,
                "seeder": seeder,
                "guidance": guidance,
                "split": "eval",
                "protocol": {"name": "lift"},
                "per_gripper": per,
                "mean_rate": float(np.mean(rates)),
                **extra,
            }
        )
    )
    return d


@pytest.fixture
def inputs(tmp_path):
    stats = {
        "format_version": 1,
        "recipe": "tiny",
        "grippers": {
            "allegro": {
                "synthesized": 192,
                "filtered": 80,
                "in_scene_train": 37,
                "in_scene_eval": 12,
            }
        },
        "totals": {"synthesized": 192, "filtered": 80, "in_scene_train": 37, "in_scene_eval": 12},
        "scenes": {"train": 4, "eval": 2},
        "planned_scenes": {"train": 4, "eval": 2},
        "corrupt": [],
        "unfinished": [],
        "failed": [],
        "verified": True,
    }
    (tmp_path / "stats.json").write_text(json.dumps(stats))
    run = tmp_path / "run"
    run.mkdir()
    lines = [
        {
            "step": s,
            "loss/total": 2.0 / s,
            "loss/trans": 1.0 / s,
            "loss/rot": 0.6 / s,
            "loss/joints": 0.4 / s,
            "lr": 1e-4,
        }
        for s in (10, 20, 30)
    ]
    lines.insert(2, {"step": 20, "val/loss/allegro": 0.5})
    (run / "metrics.jsonl").write_text("\n".join(json.dumps(x) for x in lines) + '\n{"step": 4')
    two = {"franka_panda": (45, 60), "allegro": (30, 60)}
    evals = [
        _report(tmp_path / "e_oracle", "model", "oracle", two),
        _report(
            tmp_path / "e_label", "model", "label", {"franka_panda": (20, 60), "allegro": (10, 60)}
        ),
        _report(
            tmp_path / "e_gt",
            "ground-truth",
            "none",
            {"franka_panda": (58, 60), "allegro": (60, 60)},
        ),
        _report(
            tmp_path / "e_canon",
            "canonical",
            "oracle",
            {"franka_panda": (0, 60), "allegro": (19, 60)},
        ),
        _report(tmp_path / "e_nog", "model", "oracle", two, guidance=1.0),
    ]
    delivered = {"label": (50, 40), "oracle": (48, 42)}  # what predict returns, per seeder
    evals += [
        _report(
            tmp_path / f"e_deliv_{seeder}",
            "model",
            seeder,
            {"franka_panda": (panda, 60), "allegro": (allegro, 60)},
            samples=32,
            refine=True,
            verifier_used=True,
        )
        for seeder, (panda, allegro) in delivered.items()
    ]
    abl = _report(tmp_path / "e_abl", "model", "oracle", {"franka_panda": (6, 60)})
    bench = {
        "measured_at": "2026-01-01T00:00:00",
        "machine": {"cpu_count": 2, "torch": "2.x"},
        "figures": {
            "model": "cpu-small",
            "torch_threads": 2,
            "gripper": "allegro",
            "repeats": 20,
            "targets_ms": {"1": 100.0, "32": 300.0},
            "pixel_seeder_k1": {
                "seed_ms": 0.3,
                "encode_sample_ms": 38.2,
                "rank_ms": 1.7,
                "total_ms": 41.1,
                "total_ms_min": 38.1,
                "total_ms_quartiles": [39.0, 44.5],
                "meets_target": True,
            },
            "pixel_seeder_k32_refine_verifier": {
                "gripper": "franka_panda",
                "total_ms": 250.0,
                "meets_target": True,
            },
            "pixel_seeder_k32_refine_verifier_allegro": {
                "gripper": "allegro",
                "total_ms": 312.5,
                "meets_target": False,
            },
            "pixel_seeder_k32_refine_bf16_verifier_allegro": {  # opt-in: not a goal row
                "model": "shipped (bfloat16 nets)",
                "gripper": "allegro",
                "total_ms": 201.5,
            },
            "label_seeder_k32": {
                "seed_ms": 18.6,
                "encode_sample_ms": 78.4,
                "rank_ms": 15.2,
                "total_ms": 113.2,
            },
        },
    }
    (tmp_path / "predict.json").write_text(json.dumps(bench))
    train_row = dict(preset="cpu-small", samples_per_s_network_only=30.0, batch_size=16)
    model_bench = {
        "machine": {"cpu_count": 2, "torch_threads": 2, "torch": "2.13.0"},
        "training": [
            dict(train_row, path="per-sample", grasps_per_scene=1, samples_per_s=20.0),
            dict(train_row, path="tensor", grasps_per_scene=32, samples_per_s=250.0),
        ],
        "inference": [{"preset": "cpu-small", "guidance": 1.1, "euler_steps": 5,
                       "k1_ms_median": 44.0, "k1_ms_cold_median": 60.0, "k32_ms_median": 160.5}],
        "targets_cpu_small_ms": {"k1": 50, "k32": 150},
    }  # fmt: skip
    (tmp_path / "bench_model.json").write_text(json.dumps(model_bench))
    serve = {
        "machine": {"cpu_count": 2, "torch": "2.13.0"},
        "figures": dict(clients=4, seconds=30.0, threads=2, k=32, requests=120, errors=0,
                        requests_per_s=4.0, p50_ms=950.0, p99_ms=1210.0, rss_start_mb=800.0,
                        rss_half_mb=801.0, rss_end_mb=801.0),
    }  # fmt: skip
    (tmp_path / "serve.json").write_text(json.dumps(serve))
    row = dict(
        gripper="franka_panda",
        seeder="oracle",
        targets="ground-truth",
        samples=32,
        refine=True,
        trials=50,
        raw_success=0.05,
        rank0_success=0.25,
        top1_success=0.4,
        roc_auc=0.93,
        pass_at_k=0.5,
        ranked_by="verifier",
        pass_at={"1": 0.05, "8": 0.3, "32": 0.5},
    )
    selection = {"verifier": "v.pt", "info": {"samples": 900, "positives": 60,
                 "trained_grippers": ["franka_panda"], "generator_sha256": "ab" * 32,
                 "size_bytes": 634029}, "rows": [row]}  # fmt: skip
    (tmp_path / "selection.json").write_text(json.dumps(selection))
    runs = [dict(seed=i, target="025_mug", seed_on_target=True, success=i % 2 == 0,
                 failure=None if i % 2 == 0 else "no_contact") for i in range(4)]  # fmt: skip
    demo = {"gripper": "franka_panda", "seeder": "label", "stage": "refined", "runs": runs}
    (tmp_path / "demo_runs.json").write_text(json.dumps(demo))
    rt = {"trials": 4, "samples": 128, "success": 0.25, "agree": [1.0, 0.9], "flaky": 0.05,
          "pass_at_k": 0.5, "robust_pass_at_k": 0.25, "informed_top1": 0.5}  # fmt: skip
    retest = {"records": "/x/sel", "shifts": [0.0, 1e-3], "per_gripper": {"franka_panda": rt}}
    (tmp_path / "retest.json").write_text(json.dumps(retest))
    floor = {"groups": 20, "grasps_per_group_median": 3.0, "palm_err_mm": 15.04,
             "floor_mm": 19.66, "canonical_mm": 41.0, "palm_err_all_groups_mm": 15.8}  # fmt: skip
    diag = {"checkpoint": "m.pt", "split": "eval", "k": 32, "groups": 10000,
            "grippers": {"allegro": {"floor": floor}}}  # fmt: skip
    (tmp_path / "diagnose.json").write_text(json.dumps(diag))
    (tmp_path / "offsets.json").write_text(json.dumps(_offsets()))
    return tmp_path, run, evals, abl


def _offsets(paired: bool = True) -> dict:
    """An eval-offsets summary: the Allegro lifts more 10 mm back, the Panda best as is."""

    def move(s: int, n: int, gained: int, lost: int, p: float) -> dict:
        extra = dict(gained=gained, lost=lost, p_mcnemar=p) if paired else {}
        return {**_entry(s, n), "failures": {"no_contact": n - s}, **extra}

    return {
        "records": "/x/raw",
        "source": {"policy": "model", "seeder": "oracle", "samples": 1, "refine": False,
                   "checkpoint_sha256": "cd" * 32},
        "moves": ["as is", "back 10 mm", "yaw 10 deg"],
        "per_gripper": {
            "allegro": {"as is": _entry(50, 100), "back 10 mm": move(60, 100, 15, 5, 0.0414),
                        "yaw 10 deg": move(48, 100, 4, 6, 0.754)},
            "franka_panda": {"as is": _entry(40, 80), "back 10 mm": move(30, 80, 0, 10, 0.002),
                             "yaw 10 deg": move(39, 80, 2, 3, 1.0)},
        },
    }  # fmt: skip


def test_every_section_comes_from_the_inputs(inputs):
    tmp, run, evals, abl = inputs
    out = tmp / "docs" / "RESULTS.md"
    argv = [
        "--dataset-stats",
        str(tmp / "stats.json"),
        "--run",
        str(run),
        "--eval",
        *map(str, evals),
        "--ablation",
        f"no seed token={abl}",
        "--predict-bench",
        str(tmp / "predict.json"),
        "--selection",
        str(tmp / "selection.json"),
        "--demo-runs",
        str(tmp / "demo_runs.json"),
        "--retest",
        str(tmp / "retest.json"),
        "--diagnose",
        str(tmp / "diagnose.json"),
        "--offsets",
        str(tmp / "offsets.json"),
        "--out",
        str(out),
    ]
    results.main(argv)
    md = out.read_text()
    assert "| allegro | 192 | 80 | 37 | 12 |" in md and "train 4 / 4" in md
    png = tmp / "docs" / "results" / "training_curves.png"
    assert "](results/training_curves.png)" in md
    img = np.asarray(Image.open(png).convert("RGB"))
    assert img.std() > 5
    assert "| last | 30 | 0.0667 | 0.0333 | 0.0200 | 0.0133 |" in md  # the cut last line skipped
    rows = [ln for ln in md.splitlines() if ln.startswith("| ") and "(" in ln and "n=60" in ln]
    names = [r.split(" | ")[0][2:] for r in rows]
    assert names == [
        "model, oracle seeds",
        "model, label seeds",
        "model, oracle seeds, best of 32 by the verifier, refined",
        "model, label seeds, best of 32 by the verifier, refined",
        "ground truth",
        "canonical baseline",
        "no guidance",
        "ablation: no seed token",
    ]
    lo, hi = _entry(45, 60)["ci95"]
    assert f"75.0 ({100 * lo:.1f}-{100 * hi:.1f}, n=60)" in rows[0]
    # issue 13 (raw, oracle): mean (75 + 50) / 2 = 62.5 >= 50; gaps 75.0 and 18.3 points
    assert (
        "Goal (issue 13, one raw sample), mean success over 2 gripper(s) >= 50.0 %: 62.5 % - **met**"
        in md
    )
    assert "franka_panda 75.0 points (met)" in md and "allegro 18.3 points (short by 1.7)" in md
    # issue 14 (delivered): oracle (80 + 70) / 2 = 75.0 < 80; label (83.3 + 66.7) / 2 >= 72
    oracle = "model, oracle seeds, best of 32 by the verifier, refined"
    assert f"`{oracle}`), mean success over 2 gripper(s) >= 80.0 %: 75.0 % - **missed by 5.0" in md
    deliv = "model, label seeds, best of 32 by the verifier, refined"
    assert (
        f"Goal (issue 14, `{deliv}`), mean success over 2 gripper(s) >= 72.0 %: 75.0 % - **met**"
        in md
    )
    assert "allegro 35.0 points (met)" in md
    assert (
        "| pixel_seeder_k1 | cpu-small, allegro | 0.3 | 38.2 | 0.0 | 1.7 | 41.1 (38.1) | 39.0-44.5 "
        "| 100.0 |" in md
    )
    assert (
        "| label_seeder_k32 | cpu-small, allegro | 18.6 | 78.4 | 0.0 | 15.2 | 113.2 (113.2) | - "
        "| - |" in md
    )
    assert (
        "Goal (issue 14), `predict` with K = 32, refinement and the verifier, median <= 300 ms: "
        "franka_panda 250.0 ms (met), allegro 312.5 ms (missed by 12.5 ms)." in md
    )
    assert (
        "| pixel_seeder_k32_refine_bf16_verifier_allegro | shipped (bfloat16 nets), allegro" in md
    )
    sel = "| franka_panda | oracle | ground-truth | 32 | yes | 50 | 5.0 | 25.0 | 40.0 | 0.930 |"
    assert sel + " 5.0 | 30.0 | 50.0 | - | 0.80 |" in md and "900 labelled samples (60" in md
    assert "oracle seeds, refine yes: 40.0 % vs 45.0 % - **missed by 5.0 points**" in md
    assert "franka_panda: the best pass@K of these rows is 50.0 % (K = 32), below the goal" in md
    assert "Lifted **2 of 4**" in md and "| 1 | 025_mug | yes | no | no_contact |" in md
    assert (
        "| franka_panda | 4 | 128 | 25.0 | 100.0 / 90.0 | 5.0 | 50.0 | 25.0 | 50.0 | - | - |" in md
    )
    assert "| allegro | 20 | 3 | 15.0 | 19.7 | 41.0 |" in md and "checkpoint `m.pt`" in md
    assert "| cpu-small | tensor | 16 x 32 | 250.0 | 30.0 | 12.5x |" in md
    assert "the same bench run: 12.5x (16 x 32) - **met**." in md  # issue 13's 5x
    assert "K = 1 44.0 ms (cold 60.0), K = 32 160.5 ms." in md
    assert "K = 1 44.0 ms <= 50 ms (met); K = 32 160.5 ms <= 150 ms (missed by 10.5 ms)." in md
    k1 = json.loads((tmp / "predict.json").read_text())["figures"]["pixel_seeder_k1"]["total_ms"]
    over = f"{k1 - 50:.1f} ms over 50" if k1 > 50 else "within 50 ms"
    assert f"another bench run): {k1:.1f} ms median, {over}." in md
    assert "| 4 | 30 | 120 | 0 | 4.0 | 950 | 1210 | 800 -> 801 -> 801 |" in md
    assert (
        "| allegro | 100 | 50.0 | **60.0** | 48.0 | back 10 mm: +10.0 points (15 gained, 5 lost, "
        "p = 0.041) |" in md
    )
    assert "| franka_panda | 80 | **50.0** | 37.5 | 48.8 | as is |" in md
    assert "generator sha256 `cdcdcdcdcdcdcdcd...`" in md
    assert "not measured yet" not in md.lower()


def test_missing_inputs_say_how_to_make_them(tmp_path):
    out = tmp_path / "RESULTS.md"
    results.main(
        [
            "--dataset",
            str(tmp_path / "nope"),
            "--run",
            str(tmp_path / "norun"),
            "--eval",
            str(tmp_path / "noeval"),
            "--predict-bench",
            str(tmp_path / "none.json"),
            "--out",
            str(out),
        ]
    )
    md = out.read_text()
    assert md.count("Not measured yet") == 11
    for cmd in (
        "seededgrasp eval-offsets",
        "scripts/diagnose_samples.py",
        "seededgrasp verifier evaluate",
        "seededgrasp eval-retest",
        "scripts/demo_runs.py",
        "benchmarks/bench_model.py",
        "seededgrasp dataset build",
        "seededgrasp train",
        "seededgrasp eval",
        "benchmarks/bench_predict.py",
    ):
        assert cmd in md
    assert str(tmp_path / "noeval") in md


def test_dataset_dir_goes_through_the_stats_command(tmp_path):
    """A folder that is not a dataset: the CLI's one-line error is reported, nothing made up."""
    (tmp_path / "empty").mkdir()
    stats, why = results.dataset_stats(tmp_path / "empty", None)
    assert stats is None and why.startswith("error:")


def test_saved_inputs_rebuild_the_same_page_without_the_originals(inputs):
    import shutil

    tmp, run, evals, abl = inputs
    first, second = tmp / "a" / "RESULTS.md", tmp / "b" / "RESULTS.md"
    saved = tmp / "saved"
    saved.mkdir()
    (saved / "README.md").write_text("what this folder is")
    (saved / "stale.json").write_text("{}")
    common = ["--predict-bench", str(tmp / "predict.json")]
    results.main(
        [
            "--dataset-stats",
            str(tmp / "stats.json"),
            "--run",
            str(run),
            "--eval",
            *map(str, evals),
            "--ablation",
            f"no seed token={abl}",
            "--selection",
            str(tmp / "selection.json"),
            "--demo-runs",
            str(tmp / "demo_runs.json"),
            "--retest",
            str(tmp / "retest.json"),
            "--diagnose",
            str(tmp / "diagnose.json"),
            "--offsets",
            str(tmp / "offsets.json"),
            str(tmp / "offsets.json"),
            "--save-inputs",
            str(saved),
            "--out",
            str(first),
            *common,
        ]
    )
    for d in [run, *evals, abl]:  # the originals go away (a clean clone has none of them)
        shutil.rmtree(d)
    (tmp / "stats.json").unlink()
    assert (saved / "README.md").read_text() == "what this folder is"
    assert not (saved / "stale.json").exists()  # replaced as a whole
    results.main(["--inputs", str(saved), "--out", str(second), *common])
    assert first.read_text() == second.read_text()
    md = second.read_text()
    assert "| allegro | 192 | 80 | 37 | 12 |" in md and "ablation: no seed token" in md
    assert "| allegro | 20 | 3 | 15.0 | 19.7 | 41.0 |" in md  # from the saved copy
    assert md.count("| allegro | 100 | 50.0 | **60.0** |") == 2  # both offsets files saved
    assert (saved / "offsets-1.json").is_file()
    assert "not measured yet" not in md.lower()
    with pytest.raises(SystemExit, match="--save-inputs"):
        results.main(["--inputs", str(tmp / "nothing"), "--out", str(second)])


def test_the_learning_curve_pairs_snapshot_evals_with_validation(tmp_path):
    import shutil

    run = tmp_path / "curve"
    run.mkdir()
    (run / "config.json").write_text(
        json.dumps(
            {
                "config": {
                    "preset": "cpu-small",
                    "batch_size": 8,
                    "grasps_per_scene": 32,
                    "steps": 2000,
                }
            }
        )
    )
    rows = [{"step": 10, "loss/total": 1.0}]
    for step, err in ((1000, 0.0121), (2000, 0.0093)):
        rows.append({"step": step, "val/trans_err/franka_panda": err})
        rows.append({"step": step, "train_val/trans_err/franka_panda": err - 0.001})
    (run / "metrics.jsonl").write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    e1 = _report(tmp_path / "s1000", "model", "oracle", {"franka_panda": (30, 460)})
    e2 = _report(tmp_path / "s2000", "model", "oracle", {"franka_panda": (92, 460)})
    saved, out = tmp_path / "saved", tmp_path / "RESULTS.md"
    argv = ["--curve", str(run), "--curve-eval", f"1000={e1}", f"2000={e2}", "--out", str(out)]
    results.main([*argv, "--save-inputs", str(saved)])
    md = out.read_text()
    lo, hi = _entry(92, 460)["ci95"]
    assert "| 1000 | 0.26 M |" in md
    assert f"| 2000 | 0.51 M | 20.0 ({100 * lo:.1f}-{100 * hi:.1f}, n=460) | 9.3 | 8.3 |" in md
    for d in (run, e1, e2):
        shutil.rmtree(d)
    again = tmp_path / "again.md"
    results.main(["--inputs", str(saved), "--out", str(again)])
    assert "| 2000 | 0.51 M | 20.0" in again.read_text()


def test_selection_rows_of_another_generator_say_so(tmp_path):
    """The selection table names its generator; when the pin ships another, the page says
    the rows were not re-measured for it (and says nothing when they match)."""
    sel = tmp_path / "selection.json"
    sel.write_text(json.dumps({"verifier": "v.pt", "info": {"generator_sha256": "ab" * 32}}))
    pin = tmp_path / "default.json"
    pin.write_text(json.dumps({"file": "m.pt", "size": 1, "sha256": "cd" * 32}))
    text = "\n".join(results.selection_section(sel, pin))
    assert f"not the shipped one (`{'cd' * 8}...`" in text
    pin.write_text(json.dumps({"file": "m.pt", "size": 1, "sha256": "ab" * 32}))
    assert "not the shipped one" not in "\n".join(results.selection_section(sel, pin))


def test_the_retest_table_comes_from_retest_json_and_the_verifiers_rows(tmp_path):
    """One row per gripper from retest.json; the verifier's top-1 and picks from the
    selection rows of the retested folder only; "not measured yet" without the file."""
    rt = tmp_path / "retest.json"
    per = {
        "success": 0.3125,
        "agree": [1.0, 0.975, 0.92],
        "flaky": 0.125,
        "pass_at_k": 0.95,
        "robust_pass_at_k": 0.9,
        "informed_top1": 0.925,
    }
    rt.write_text(
        json.dumps(
            {
                "records": "/x/sel-oracle",
                "shifts": [0.0, 1e-6, 1e-3],
                "per_gripper": {"allegro": {"trials": 40, "samples": 1280, **per}},
            }
        )
    )
    sel = tmp_path / "selection.json"
    picks = {"top1_success": 0.775, "picks": {"robust": 29, "flaky": 3, "fails": 8}}
    other = {**picks, "top1_success": 0.5}
    sel.write_text(
        json.dumps(
            {
                "rows": [
                    {"folder": "/y/sel-label", "gripper": "allegro", "retest": other},
                    {"folder": "/y/sel-oracle", "gripper": "allegro", "retest": picks},
                ]
            }
        )
    )
    text = "\n".join(results.retest_section(rt, sel))
    assert "palm moved: as is, 0.001 mm, 1 mm" in text
    row = next(line for line in text.splitlines() if line.startswith("| allegro"))
    assert row == (
        "| allegro | 40 | 1280 | 31.2 | 100.0 / 97.5 / 92.0 | 12.5 | 95.0 | 90.0 | 92.5 | "
        "77.5 | 29 / 3 / 8 |"
    )
    assert "verifier columns `-`" not in text
    bare = "\n".join(results.retest_section(rt, None))
    assert "| 92.5 | - | - |" in bare and "no `--retests` rows of `sel-oracle`" in bare
    assert results.NOT_YET in "\n".join(results.retest_section(None))


def test_demo_runs_one_block_per_gripper(tmp_path):
    """scripts/demo_runs.py's form: a block per gripper, each with its own count."""

    def block(g, wins):
        runs = [dict(seed=i, target="025_mug", seed_on_target=True, success=i < wins,
                     failure=None if i < wins else "slipped_during_lift")
                for i in range(3)]  # fmt: skip
        return {"gripper": g, "seeder": "label", "stage": "refined", "ranked_by": "verifier",
                "runs": runs}  # fmt: skip

    path = tmp_path / "demo_runs.json"
    path.write_text(json.dumps({"grippers": [block("allegro", 1), block("franka_panda", 3)]}))
    md = "\n".join(results.demo_section(path))
    assert md.count("Lifted **") == 2
    assert "--gripper allegro --seed S" in md and "Lifted **1 of 3**" in md
    assert "--gripper franka_panda --seed S" in md and "Lifted **3 of 3**" in md
    assert "| 2 | 025_mug | yes | no | slipped_during_lift |" in md


def test_resaving_saved_inputs_keeps_their_sources(tmp_path):
    """Refreshing some rows: the saved copies passed back in keep the source their manifest
    recorded (not the path of the copy), and the new row names its own folder."""
    old = _report(tmp_path / "runs" / "gt", "ground-truth", "oracle", {"franka_panda": (9, 10)})
    abl = _report(tmp_path / "runs" / "abl", "model", "oracle", {"franka_panda": (1, 10)})
    saved, out = tmp_path / "results", tmp_path / "RESULTS.md"
    results.main(["--eval", str(old), "--ablation", f"A={abl}", "--save-inputs", str(saved),
                  "--out", str(out)])  # fmt: skip
    new = _report(tmp_path / "runs" / "raw", "model", "oracle", {"franka_panda": (5, 10)})
    man = json.loads((saved / "inputs.json").read_text())
    copies = [saved / e["dir"] for e in man["evals"]]
    (abl_copy,) = [saved / e["dir"] for e in man["ablations"]]
    results.main(["--eval", *map(str, copies), str(new), "--ablation", f"A={abl_copy}",
                  "--save-inputs", str(saved), "--out", str(out)])  # fmt: skip
    man = json.loads((saved / "inputs.json").read_text())
    assert [e["source"] for e in man["evals"]] == [str(old.resolve()), str(new.resolve())]
    assert man["ablations"][0]["source"] == str(abl.resolve())
    assert man["ablations"][0]["name"] == "A"
    md = out.read_text()
    assert "ground truth" in md and "90.0" in md and "50.0" in md


def test_visible_or_narrowed_target_rows_are_named_and_not_goal_rows(tmp_path):
    """An eval over every visible object is its own row; the goal lines keep reading the
    default split's (ground-truth targets) rows."""
    common = {"samples": 32, "refine": True, "verifier_used": True}
    gt = _report(tmp_path / "a", "model", "label", {"allegro": (8, 10)}, **common)
    vis = _report(tmp_path / "b", "model", "label", {"allegro": (5, 10)}, targets="visible",
                  **common)  # fmt: skip
    one = _report(tmp_path / "c", "model", "label", {"allegro": (1, 10)},
                  objects=["050_medium_clamp"], **common)  # fmt: skip
    rows, _ = results.read_evals([gt, vis, one], [])
    names = [r[0] for r in rows]
    base = "model, label seeds, best of 32 by the verifier, refined"
    narrowed = base + ", targets ground-truth on 050_medium_clamp"
    assert names == [base, base + ", every visible object a target", narrowed]
    goals = "\n".join(results.goal_lines(rows))
    assert f"`{base}`), mean success over 1 gripper(s) >= 72.0 %: 80.0 %" in goals
    assert "visible" not in goals and "clamp" not in goals


def test_a_row_ranked_by_bfloat16_nets_says_so_and_is_still_a_goal_row(tmp_path):
    """predict's default precision is "auto" (bfloat16 nets where the CPU has them): the row
    name says which precision ranked, and the delivered goal reads either; reports from
    before the field read as float32."""
    common = {"samples": 32, "refine": True, "verifier_used": True}
    bf = _report(tmp_path / "a", "model", "oracle", {"allegro": (9, 10)},
                 verifier_precision="bfloat16", **common)  # fmt: skip
    old = _report(tmp_path / "b", "model", "label", {"allegro": (8, 10)}, **common)
    rows, _ = results.read_evals([bf, old], [])
    base = "model, {} seeds, best of 32 by the verifier, refined"
    assert [r[0] for r in rows] == [base.format("label"), base.format("oracle") + ", bfloat16 nets"]
    goals = "\n".join(results.goal_lines(rows))
    assert (
        f"`{base.format('oracle')}, bfloat16 nets`), mean success over 1 gripper(s) >= 80.0 %: 90.0 %"
        in goals
    )
    assert f"`{base.format('label')}`), mean success" in goals


def test_selection_goal_lines_read_only_the_default_targets(tmp_path):
    """A selection row over every visible object is shown and said not to be a goal row;
    the goal and ceiling lines come from the ground-truth-target rows alone."""
    row = dict(gripper="allegro", seeder="label", samples=32, refine=True, trials=10,
               raw_success=0.3, rank0_success=0.2, top1_success=0.85, roc_auc=0.9,
               pass_at_k=0.9, ranked_by="verifier", pass_at={"32": 0.9})  # fmt: skip
    vis = dict(row, targets="visible", top1_success=0.5, pass_at_k=0.6, pass_at={"32": 0.6})
    sel = tmp_path / "selection.json"
    sel.write_text(json.dumps({"verifier": "v.pt", "info": {}, "rows": [row, vis]}))
    text = "\n".join(results.selection_section(sel))
    assert "| allegro | label | visible | 32 | yes | 10 |" in text
    assert "- Goal (issue 14) top-1 >= 0.9 x pass@32, allegro, label seeds, refine yes: " \
           "85.0 % vs 81.0 % - **met**." in text  # fmt: skip
    assert "- Not a goal row (targets visible): top-1 >= 0.9 x pass@32, allegro, label " \
           "seeds, refine yes: 50.0 % vs 54.0 %." in text  # fmt: skip
    assert text.count("- Goal (issue 14)") == 1
    assert "the best pass@K of these rows is 90.0 %" in text


def test_the_selection_section_says_where_the_top1_misses(tmp_path):
    """A row with `top1_misses` gets a line of the misses table (objects with the most
    misses first, and how many of their trials had no lifting sample); a row from before
    the field gets none."""
    row = dict(gripper="allegro", seeder="oracle", samples=32, refine=True, trials=72,
               raw_success=0.5, rank0_success=0.4, top1_success=0.8, roc_auc=0.8,
               pass_at_k=0.98, ranked_by="verifier", pass_at={"32": 0.98})  # fmt: skip
    miss = {"misses": 14, "failures": {"no_contact": 4, "slipped_during_lift": 10},
            "objects": [["051_large_clamp", 5, 7, 7], ["010_potted_meat_can", 4, 18, 17]]}  # fmt: skip
    old = dict(row, gripper="franka_panda")
    sel = tmp_path / "selection.json"
    sel.write_text(json.dumps({"verifier": "v.pt", "info": {},
                               "rows": [dict(row, top1_misses=miss), old]}))  # fmt: skip
    text = "\n".join(results.selection_section(sel))
    assert "| allegro | oracle | ground-truth | 14 of 72 | slipped_during_lift 10, no_contact 4 " \
           "| 051_large_clamp 5 of 7, 010_potted_meat_can 4 of 18 (1 without one) |" in text  # fmt: skip
    assert "| franka_panda | oracle | ground-truth | " not in text.split("top-1 misses")[-1]
    sel.write_text(json.dumps({"verifier": "v.pt", "info": {}, "rows": [old]}))
    assert "top-1 misses" not in "\n".join(results.selection_section(sel))


def test_an_offsets_file_without_paired_counts_gives_the_points_alone(tmp_path):
    """offsets.json written before the paired counts: the best move's gain in points only."""
    f = tmp_path / "offsets.json"
    f.write_text(json.dumps(_offsets(paired=False)))
    text = "\n".join(results.offsets_section([f]))
    assert "| back 10 mm: +10.0 points |" in text and "gained" not in text
    assert results.NOT_YET in "\n".join(results.offsets_section([]))


def test_draws_pool_with_their_row_and_survive_save_and_rebuild(tmp_path):
    """Two more draws of the raw row and the canonical baseline: each draw listed under its
    eval seed (from config.json), the trials pooled (30 + 40 + 50 of 100 each = 40.0 %), and
    issue 13's margin taken on the pooled rates; saved inputs keep the draws."""
    import shutil

    def seeded(d: Path, seed: int) -> Path:
        (d / "config.json").write_text(json.dumps({"config": {"seed": seed}}))
        return d

    main = [
        _report(tmp_path / "raw", "model", "oracle", {"allegro": (30, 100)}),
        _report(tmp_path / "canon", "canonical", "oracle", {"allegro": (10, 100)}),
    ]
    draws = [
        seeded(_report(tmp_path / f"raw{s}", "model", "oracle", {"allegro": (n, 100)}), s)
        for s, n in ((1, 40), (2, 50))
    ] + [seeded(_report(tmp_path / "canon1", "canonical", "oracle", {"allegro": (25, 100)}), 1)]
    rows, _ = results.read_evals(main, [])
    text = "\n".join(results.draws_section(rows, draws))
    assert "| model, oracle seeds | 0 | - | - | 30.0 (100) | 30.0 |" in text
    assert "| model, oracle seeds | 2 | - | - | 50.0 (100) | 50.0 |" in text
    assert "| **model, oracle seeds, pooled** | 3 draws | - | - | 40.0 (34.6-45.6, n=300) |" in text
    assert "| **canonical baseline, pooled** | 2 draws |" in text
    # 40.0 - 17.5 = 22.5 points: met; half-width 1.96 sqrt(.4 .6 / 300 + .175 .825 / 200) = 7.6
    assert "mean 40.0 % >= 50.0 % - **missed by 10.0 points**" in text
    assert "allegro 22.5 +/- 7.6 points (met)" in text
    assert results.draws_section(rows, []) == []  # no draws, no section
    # a folder without a report is said, not dropped in silence; a draw over every visible
    # object is listed but is no goal's row
    vis = _report(tmp_path / "vis", "model", "oracle", {"allegro": (9, 10)}, samples=32,
                  refine=True, verifier_used=True, targets="visible")  # fmt: skip
    more = "\n".join(results.draws_section(rows, [*draws, vis, tmp_path / "nope"]))
    assert f"Draw folders without report.json (not included): {tmp_path / 'nope'}." in more
    assert "every visible object a target, pooled" in more and more.count("Goal (") == 1

    saved, out1, out2 = tmp_path / "saved", tmp_path / "a.md", tmp_path / "b.md"
    common = ["--predict-bench", str(tmp_path / "none.json"), "--figures", str(tmp_path / "f")]
    args = ["--eval", *map(str, main), "--draws", *map(str, draws)]
    results.main([*args, "--save-inputs", str(saved), "--out", str(out1), *common])
    for d in [*main, *draws]:
        shutil.rmtree(d)
    results.main(["--inputs", str(saved), "--out", str(out2), *common])
    assert out1.read_text() == out2.read_text()
    assert "allegro 22.5 +/- 7.6 points (met)" in out2.read_text()


def test_two_draws_of_a_selection_row_also_give_one_goal_line_on_their_trials_together(tmp_path):
    """Folders sel (10 trials, top-1 80 %, pass@32 100 %) and sel-s1 (30 trials, 90 % and
    90 %): each its own line, and together 87.5 % against 0.9 x 92.5 % = 83.3 %: met; the
    visible-target row joins no group."""
    row = dict(gripper="allegro", seeder="oracle", samples=32, refine=True, trials=10,
               raw_success=0.3, rank0_success=0.2, top1_success=0.8, roc_auc=0.9,
               pass_at_k=1.0, ranked_by="verifier", folder="/x/sel")  # fmt: skip
    other = dict(row, trials=30, top1_success=0.9, pass_at_k=0.9, folder="/x/sel-s1")
    vis = dict(row, targets="visible", folder="/x/sel-visible")
    sel = tmp_path / "selection.json"
    sel.write_text(json.dumps({"verifier": "v.pt", "info": {}, "rows": [row, other, vis]}))
    text = "\n".join(results.selection_section(sel))
    assert "| 0.80 | `sel` |" in text and "| 1.00 | `sel-s1` |" in text  # the folder column
    assert "refine yes: 80.0 % vs 90.0 % - **missed by 10.0 points**." in text
    assert "refine yes: 90.0 % vs 81.0 % - **met**." in text
    assert (
        "- Goal (issue 14) top-1 >= 0.9 x pass@32, allegro, oracle seeds, refine yes, the 2 "
        "folders' 40 trials together: 87.5 % vs 83.3 % - **met**." in text
    )
    assert text.count("folders' ") == 1


def test_several_offsets_files_give_a_table_each_and_survive_save_and_rebuild(tmp_path):
    """A pose table and a finger/side table: both rendered in order, the side axes named
    under theirs; a saved inputs folder's manifest lists both (an old one names one)."""
    first = tmp_path / "a.json"
    first.write_text(json.dumps(_offsets()))
    side = _offsets()
    side["moves"] = ["as is", "side u 5 mm", "open 0.5"]
    side["side_axes"] = {"allegro": "yz", "franka_panda": "xy"}
    for rows in side["per_gripper"].values():
        rows["side u 5 mm"], rows["open 0.5"] = rows.pop("back 10 mm"), rows.pop("yaw 10 deg")
    second = tmp_path / "b.json"
    second.write_text(json.dumps(side))
    text = "\n".join(results.offsets_section([first, second]))
    assert text.count("| gripper | trials |") == 2
    assert text.index("| back 10 mm |") < text.index("| side u 5 mm | open 0.5 |")
    assert "Side axes (u, v): allegro y, z, franka_panda x, y." in text
    assert "| side u 5 mm: +10.0 points (15 gained, 5 lost, p = 0.041) |" in text
    saved = tmp_path / "saved"  # what --save-inputs wrote: a list, or before, one name
    saved.mkdir()
    args = results.parse(["--out", str(tmp_path / "R.md")])
    for names, read in ((["offsets.json", "offsets-1.json"], 2), ("offsets.json", 1)):
        (saved / results.MANIFEST).write_text(json.dumps({"offsets": names}))
        results.apply_inputs(args, saved)
        assert args.offsets == [saved / "offsets.json", saved / "offsets-1.json"][:read]
