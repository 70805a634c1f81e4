"""Regenerate docs/RESULTS.md from measured outputs only: no number in it is written by hand.

    python scripts/results.py [--dataset DIR | --dataset-stats FILE] [--run DIR]
        [--eval DIR ...] [--ablation NAME=DIR ...] [--predict-bench FILE]
        [--out docs/RESULTS.md] [--figures docs/results] [--save-inputs results]
    python scripts/results.py --inputs results      # what `make results` runs by default

Inputs: the dataset table from `seededgrasp dataset stats DIR --json` (run here) or a saved
copy of it; training curves from RUN/metrics.jsonl (the train loop's JSON lines); the
evaluation table from `seededgrasp eval ... --out DIR` folders (their report.json; each row is
named from its policy, seeder and guidance); the predict latency from
benchmarks/results/predict.json. A missing input leaves its section saying "not measured
yet" and the command that makes it. ``--save-inputs DIR`` copies those small inputs (stats
JSON, metrics.jsonl, each report.json and config.json) into DIR with a manifest, so that
``--inputs DIR`` rebuilds the same page on a clean clone without the dataset or the runs.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GRIPPERS = ("franka_panda", "robotiq_3finger", "allegro")
GOAL_MARGIN = 0.20  # issues 13 and 14: every gripper this far above the canonical baseline
GOAL_RAW = 0.50  # issue 13: mean success of one raw sample at oracle seeds
GOAL_DELIVERED = {"oracle": 0.80, "label": 0.72}  # issue 14: what predict returns first
ROW_ORDER = (
    "model, oracle seeds",
    "model, oracle seeds, best of 32 ranked",
    "model, label seeds",
    "model, label seeds, best of 32 ranked",
    "model, oracle seeds, best of 32 by the verifier, refined",
    "model, label seeds, best of 32 by the verifier, refined",
    "model, oracle seeds, best of 32 by the verifier, refined, bfloat16 nets",
    "model, label seeds, best of 32 by the verifier, refined, bfloat16 nets",
    "ground truth",
    "canonical baseline",
    "no guidance",
    "no guidance, best of 32 ranked",
)
NOT_YET = "_Not measured yet._ Make it with:"


def _measured(path: Path | None) -> bool:
    """Whether a section's input file was given and exists."""
    return path is not None and path.is_file()


def _not_yet(lines: list[str], how: str) -> list[str]:
    """A section whose input is missing: its heading, then how to make the input."""
    return lines + [f"{NOT_YET} {how}", ""]


def _show(p: Path) -> str:
    """A path as the reader would type it: relative to the project when inside it."""
    try:
        return str(Path(p).resolve().relative_to(ROOT))
    except ValueError:
        return str(p)


def _pct(x: float) -> str:
    return f"{100 * x:.1f}"


def _write_text(path: Path, text: str) -> None:
    """Atomic write (temp file beside it, then rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".tmp-{path.name}")
    with os.fdopen(fd, "w") as f:
        f.write(text)
    os.replace(tmp, path)


# dataset --------------------------------------------------------------------------------
def dataset_stats(dataset: Path | None, stats_file: Path | None) -> tuple[dict | None, str]:
    """The stats JSON and where it came from (or None and why not)."""
    if stats_file is not None:
        if not stats_file.is_file():
            return None, f"{stats_file} does not exist"
        return json.loads(stats_file.read_text()), f"`{stats_file}`"
    if dataset is None or not dataset.exists():
        return None, f"{dataset} does not exist" if dataset else "no dataset given"
    cmd = [sys.executable, "-m", "seededgrasp.cli", "dataset", "stats", str(dataset), "--json"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        return None, (res.stderr.strip().splitlines() or ["failed"])[-1]
    return json.loads(res.stdout), f"`seededgrasp dataset stats {dataset} --json`"


def dataset_section(stats: dict | None, source: str) -> list[str]:
    lines = ["## Dataset", ""]
    if stats is None:
        return _not_yet(
            lines,
            "`seededgrasp dataset build --recipe default --out "
            "data/default`, then `make results` (reason: " + source + ").",
        )
    lines += [
        f"Recipe `{stats.get('recipe')}`, from {source}. Grasps per gripper: synthesized "
        "mid-air, passing the physics filter, kept in scenes (train / eval).",
        "",
        "| gripper | synthesized | filtered | in-scene train | in-scene eval |",
        "|---|---:|---:|---:|---:|",
    ]
    rows = list(stats.get("grippers", {}).items()) + [("**total**", stats.get("totals", {}))]
    for g, e in rows:
        lines.append(
            f"| {g} | "
            + " | ".join(
                str(e.get(k, "-"))
                for k in ("synthesized", "filtered", "in_scene_train", "in_scene_eval")
            )
            + " |"
        )
    sc, planned = stats.get("scenes", {}), stats.get("planned_scenes", {})
    cand = stats.get("candidates_per_object") or {}
    if cand:
        lines += [
            "",
            "Mid-air candidates per (object, gripper) this folder was built with: "
            + ", ".join(f"{g} {n}" for g, n in cand.items())
            + ".",
        ]
    lines += [
        "",
        "Scenes (made / planned): "
        + ", ".join(
            f"{s} {sc.get(s, 0)} / {planned.get(s, '?')}" for s in sorted(set(sc) | set(planned))
        )
        + f". Corrupt shards: {len(stats.get('corrupt', []))}; failed tasks: "
        f"{len(stats.get('failed', []))}; unfinished: {len(stats.get('unfinished', []))}.",
        "",
    ]
    return lines


# training -------------------------------------------------------------------------------
def read_metrics(run: Path | None) -> list[dict] | None:
    f = run / "metrics.jsonl" if run is not None else None
    if f is None or not f.is_file():
        return None
    rows = []
    for line in f.read_text().splitlines():
        line = line.strip()
        if line:
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:  # a line cut by a kill: skip it
                continue
    return rows or None


def plot_curves(rows: list[dict], png: Path) -> Path:
    """Training losses (total and terms) and validation scalars against the step."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    train = [r for r in rows if "loss/total" in r]
    val = [r for r in rows if any(k.startswith("val/") for k in r)]
    fig, axes = plt.subplots(1, 2 if val else 1, figsize=(12 if val else 7, 4.5), squeeze=False)
    ax = axes[0, 0]
    for key in ("loss/total", "loss/trans", "loss/rot", "loss/joints"):
        pts = [(r["step"], r[key]) for r in train if key in r]
        if pts:
            ax.plot(*zip(*pts, strict=True), label=key.split("/")[1])
    ax.set(xlabel="step", ylabel="flow-matching loss", title="training loss", yscale="log")
    ax.legend()
    if val:
        ax = axes[0, 1]
        keys = sorted({k for r in val for k in r if k.startswith("val/")})
        for key in keys:
            pts = [(r["step"], r[key]) for r in val if key in r]
            ax.plot(*zip(*pts, strict=True), marker="o", label=key[4:])
        ax.set(xlabel="step", title="validation")
        ax.legend(fontsize=7)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=png.parent, prefix=".tmp-", suffix=".png")
    os.close(fd)
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, png)
    return png


def training_section(
    run: Path | None, rows: list[dict] | None, png: Path | None, out_md: Path
) -> list[str]:
    lines = ["## Training", ""]
    if rows is None:
        return _not_yet(
            lines,
            "`seededgrasp train --data data/default --config cpu-small "
            "--out runs/default`, then `make results RUN=runs/default`.",
        )
    train = [r for r in rows if "loss/total" in r]
    rel = os.path.relpath(png, out_md.parent) if png else None
    lines += [f"From `{_show(run)}/metrics.jsonl` ({len(rows)} logged points).", ""]
    if rel:
        lines += [f"![training curves]({rel})", ""]
    if train:
        first, last = train[0], train[-1]
        lines += ["| | step | total | trans | rot | joints |", "|---|---:|---:|---:|---:|---:|"]
        for name, r in (("first", first), ("last", last)):
            lines.append(
                f"| {name} | {r['step']} | "
                + " | ".join(
                    f"{r[k]:.4f}" if k in r else "-"
                    for k in ("loss/total", "loss/trans", "loss/rot", "loss/joints")
                )
                + " |"
            )
        lines.append("")
    lines += _val_gap(rows)
    return lines


def _val_gap(rows: list[dict]) -> list[str]:
    """Validation on eval scenes against the same measures on train scenes, per gripper."""
    out = []
    val = [r for r in rows if any(k.startswith("val/") for k in r)]
    both = [r for r in val if any(k.startswith("train_val/") for k in r)]
    if not val:
        return out
    out += [
        "Validation (sampled palms' distance to the nearest ground-truth palm, and the flow "
        "loss; eval = unseen objects, train = the same measure on train scenes):",
        "",
        "| step | gripper | eval palm err mm | train palm err mm | eval loss | train loss |",
        "|---:|---|---:|---:|---:|---:|",
    ]
    for r in (both or val)[-4:]:
        for g in GRIPPERS:
            if f"val/trans_err/{g}" not in r:
                continue
            tr = r.get(f"train_val/trans_err/{g}")
            tl = r.get(f"train_val/loss/{g}")
            out.append(
                f"| {r['step']} | {g} | {1000 * r[f'val/trans_err/{g}']:.1f} | "
                + (f"{1000 * tr:.1f}" if tr is not None else "-")
                + f" | {r[f'val/loss/{g}']:.4f} | "
                + (f"{tl:.4f}" if tl is not None else "-")
                + " |"
            )
    return out + [""]


def palm_floor_section(path: Path | None) -> list[str]:
    """The validation palm error against what the ground truth itself scores on it
    (`scripts/diagnose_samples.py --out`'s ``floor`` block per gripper)."""
    lines = ["### The palm error against its floor", ""]
    if not _measured(path):
        return _not_yet(
            lines,
            "`python scripts/diagnose_samples.py --data data/default --checkpoint "
            "CKPT --groups 10000 --out diagnose.json`, then `scripts/results.py --diagnose "
            "diagnose.json`.",
        )
    d = json.loads(path.read_text())
    lines += [
        f"From `{_show(path)}` (`scripts/diagnose_samples.py`, checkpoint `{d['checkpoint']}`, "
        f"{d['split']} split, {d['k']} samples per group at the first seed of its first grasp). "
        "Over the (scene, object) groups with two ground truths or more: the sampled palms' "
        "mean distance to the nearest ground-truth palm (validation's palm error), the same "
        "for a held-out ground truth against the others (the floor: what a perfect sampler "
        "of these labels scores) and for the canonical start (no model).",
        "",
        "| gripper | groups | ground truths per group (median) | palm err mm | floor mm | "
        "canonical start mm |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for g in GRIPPERS:
        f = d["grippers"].get(g, {}).get("floor")
        if not f or not f["groups"]:
            continue
        lines.append(
            f"| {g} | {f['groups']} | {f['grasps_per_group_median']:g} | "
            f"{f['palm_err_mm']:.1f} | {f['floor_mm']:.1f} | {f['canonical_mm']:.1f} |"
        )
    return lines + [""]


# evaluation -----------------------------------------------------------------------------
def _targets(report: dict) -> str:
    """An eval report's or selection row's targets; the goals' split is "ground-truth" (the
    objects with ground-truth grasps), and files from before the field mean that; a run
    narrowed to some objects (``--objects``) names them, so it is never a goal's row."""
    targets = report.get("targets") or "ground-truth"
    objects = report.get("objects") or []
    return f"{targets} on {', '.join(objects)}" if objects else targets


def row_name(report: dict) -> str:
    """What an eval run measured, from its own report; targets other than the default
    (objects with ground-truth grasps) are named, so such a row is never a goal's row."""
    name = _row_name(report)
    targets = _targets(report)
    if targets == "visible":
        return name + ", every visible object a target"
    return name if targets == "ground-truth" else f"{name}, targets {targets}"


def _row_name(report: dict) -> str:
    policy, seeder = report.get("policy"), report.get("seeder")
    if policy == "ground-truth":
        return "ground truth"
    if policy == "canonical":
        return "canonical baseline"
    if policy == "model":
        k = report.get("samples") or 1
        best = f", best of {k} ranked" if k > 1 else ""
        if report.get("refine"):
            best += ", refined"
        if k > 1 and report.get("verifier_used"):
            best = best.replace(" ranked", " by the verifier")
            if report.get("verifier_precision") == "bfloat16":  # float32 before the field
                best += ", bfloat16 nets"
        if report.get("guidance") == 1.0:
            return "no guidance" + best
        if seeder == "oracle":
            return "model, oracle seeds" + best
        if str(seeder).startswith("label"):
            return "model, label seeds" + best
        return f"model, {seeder} seeds{best}"
    return f"{policy} ({seeder})"


def read_evals(dirs: list[Path], ablations: list[tuple[str, Path]]) -> tuple[list, list[str]]:
    """``[(row name, report, dir, is_ablation)]`` and the folders without a report."""
    rows, missing = [], []
    for d, name in [(d, None) for d in dirs] + [(d, n) for n, d in ablations]:
        f = d / "report.json"
        if not f.is_file():
            missing.append(str(d))
            continue
        rep = json.loads(f.read_text())
        rows.append((name or row_name(rep), rep, d, name is not None))
    order = {n: i for i, n in enumerate(ROW_ORDER)}
    rows.sort(key=lambda r: (r[3], order.get(r[0], len(order)), r[0]))
    return rows, missing


def _cell(e: dict | None) -> str:
    if not e or not e.get("trials"):
        return "-"
    lo, hi = e["ci95"]
    return f"{_pct(e['rate'])} ({_pct(lo)}-{_pct(hi)}, n={e['trials']})"


def goal_lines(rows: list) -> list[str]:
    """The open issues' goals on the main rows: issue 13's on the raw sample at oracle
    seeds (mean >= 50 %), issue 14's on what predict returns first (the rows ranked by the
    verifier: mean >= 80 % with oracle seeds, >= 72 % with label seeds); each also asks every
    gripper to be 20 points above the canonical baseline (an oracle-seed row)."""
    by = {name: rep for name, rep, _, abl in rows if not abl and _targets(rep) == "ground-truth"}
    out = []
    for name, goal, label in goal_rows(by):
        out += ([""] if out else []) + _goal(by, name, goal, label)
    return out


def goal_rows(by: dict) -> list[tuple[str, float, str]]:
    """(row name, goal, label) of the goals' rows among ``by`` (row name -> report, the
    default targets only): issue 13's raw sample first (listed even when not measured),
    then issue 14's verifier-ranked rows per seeder."""
    out = [("model, oracle seeds", GOAL_RAW, "issue 13, one raw sample")]
    for seeder, goal in GOAL_DELIVERED.items():
        prefix = f"model, {seeder} seeds, best of"
        for name in sorted(n for n in by if n.startswith(prefix) and "verifier" in n):
            out.append((name, goal, f"issue 14, `{name}`"))
    return out


def _goal(by: dict, row: str, goal: float, label: str) -> list[str]:
    model, floor = by.get(row), by.get("canonical baseline")
    if model is None:
        return [
            f"Goal ({label}): not measured yet (needs a `seededgrasp eval --policy model "
            "--seeder oracle` run)."
        ]
    rated = {g: e for g, e in model["per_gripper"].items() if e.get("trials")}
    mean, verdict = _mean_verdict(rated, goal)
    out = [
        f"Goal ({label}), mean success over {len(rated)} gripper(s) >= "
        f"{_pct(goal)} %: {_pct(mean)} % - **{verdict}**."
    ]
    if floor is None:
        return out + [
            "Every gripper 20 points above the canonical baseline: not measured yet "
            "(needs a `--policy canonical` run)."
        ]
    parts = []
    for g, e in rated.items():
        base = floor["per_gripper"].get(g, {})
        if not base.get("trials"):
            parts.append(f"{g}: no canonical trials")
            continue
        parts.append(_gap_part(g, e, base))
    return out + [
        f"Every gripper >= {_pct(GOAL_MARGIN)} points above the canonical baseline "
        "(its oracle-seed row): " + "; ".join(parts) + "."
    ]


def _mean_verdict(rated: dict, goal: float) -> tuple[float, str]:
    """The mean of per-gripper rate entries and whether it meets ``goal``."""
    mean = sum(e["rate"] for e in rated.values()) / len(rated) if rated else 0.0
    return mean, "met" if mean >= goal else f"missed by {_pct(goal - mean)} points"


def _gap_part(g: str, e: dict, base: dict, spread: bool = False) -> str:
    """Gripper ``g``'s gap to the canonical baseline (rate entries ``e`` and ``base``)
    against the 20-point margin; ``spread``: with the 95 % half-width of the difference."""
    from seededgrasp.evaluation.stats import Z95

    gap = e["rate"] - base["rate"]
    ok = "met" if gap >= GOAL_MARGIN else f"short by {_pct(GOAL_MARGIN - gap)}"
    if not spread:
        return f"{g} {_pct(gap):s} points ({ok})"
    var = sum(r["rate"] * (1 - r["rate"]) / r["trials"] for r in (e, base))
    return f"{g} {_pct(gap)} +/- {_pct(Z95 * var**0.5)} points ({ok})"


def eval_section(rows: list, missing: list[str]) -> list[str]:
    lines = ["## Evaluation (lift test)", ""]
    if not rows:
        return _not_yet(
            lines,
            "`seededgrasp eval --data data/default --policy model "
            "--checkpoint runs/default --seeder oracle --out runs/eval_oracle` (and "
            "`--seeder label`, `--policy ground-truth`, `--policy canonical`, "
            '`--no-guidance`), then `make results EVALS="runs/eval_oracle ..."`.'
            + (f" Folders without report.json: {', '.join(missing)}." if missing else ""),
        )
    grippers = [g for g in GRIPPERS if any(g in r[1]["per_gripper"] for r in rows)]
    grippers += sorted({g for r in rows for g in r[1]["per_gripper"]} - set(grippers))
    splits = sorted({str(r[1].get("split")) for r in rows})
    protos = sorted({str(r[1].get("protocol", {}).get("name")) for r in rows})
    lines += [
        f"Success rate % (95 % Wilson interval, trials) on split {', '.join(splits)}, "
        f"protocol {', '.join(protos)}; one row per `seededgrasp eval` run.",
        "",
        "| run | " + " | ".join(grippers) + " | mean | source |",
        "|---|" + "---|" * len(grippers) + "---:|---|",
    ]
    for name, rep, d, abl in rows:
        label = f"ablation: {name}" if abl else name
        lines.append(
            f"| {label} | "
            + " | ".join(_cell(rep["per_gripper"].get(g)) for g in grippers)
            + f" | {_pct(rep.get('mean_rate', 0.0))} | `{_show(d)}` |"
        )
    lines += [""] + goal_lines(rows) + [""]
    if missing:
        lines += [f"Folders without report.json (not included): {', '.join(missing)}.", ""]
    return lines


def _eval_seed(d: Path) -> int:
    """The eval seed a folder's trials were drawn with (its config.json; 0 when absent)."""
    f = d / "config.json"
    cfg = json.loads(f.read_text()).get("config", {}) if f.is_file() else {}
    return int(cfg.get("seed") or 0)


def draws_section(rows: list, draws: list[Path]) -> list[str]:
    """Rows measured again on other draws of the trials (``seededgrasp eval --seed S``:
    other targets and seed points on the same eval scenes): each draw, the trials pooled
    (95 % Wilson interval), and the goals (:func:`goal_rows`) on the pooled rates."""
    from seededgrasp.evaluation.stats import rate_entry

    extra, missing = read_evals(draws, [])
    if not extra:
        return [f"Draw folders without report.json: {', '.join(missing)}.", ""] if missing else []
    main = {name: (rep, d) for name, rep, d, abl in rows if not abl}
    groups: dict[str, list] = {}
    for name, rep, d, _abl in extra:
        if name in main and not groups.get(name):
            groups[name] = [(_eval_seed(main[name][1]), main[name][0], main[name][1])]
        groups.setdefault(name, []).append((_eval_seed(d), rep, d))
    lines = [
        "## Across draws of the trials",
        "",
        "The same rows on other draws of the trials (`seededgrasp eval ... --seed S`: other "
        "targets and seed points on the same eval scenes; seed 0 is the row above). "
        "Success % (trials); pooled: every draw's trials together, with the 95 % Wilson "
        "interval.",
        "",
        "| run | eval seed | " + " | ".join(GRIPPERS) + " | mean | source |",
        "|---|---:|" + "---|" * len(GRIPPERS) + "---:|---|",
    ]
    pooled: dict[str, dict] = {}
    for name, entries in groups.items():
        entries.sort(key=lambda e: e[0])
        for seed, rep, d in entries:
            cells = []
            for g in GRIPPERS:
                e = rep["per_gripper"].get(g)
                cells.append(f"{_pct(e['rate'])} ({e['trials']})" if e and e["trials"] else "-")
            lines.append(
                f"| {name} | {seed} | " + " | ".join(cells) + f" | "
                f"{_pct(rep.get('mean_rate', 0.0))} | `{_show(d)}` |"
            )
        tot = {}
        for g in GRIPPERS:
            n = sum(rep["per_gripper"].get(g, {}).get("trials", 0) for _, rep, _ in entries)
            k = sum(rep["per_gripper"].get(g, {}).get("successes", 0) for _, rep, _ in entries)
            if n:
                tot[g] = rate_entry(k, n)
        pooled[name] = tot
        mean = sum(e["rate"] for e in tot.values()) / len(tot) if tot else 0.0
        lines.append(
            f"| **{name}, pooled** | {len(entries)} draws | "
            + " | ".join(_cell(tot.get(g)) for g in GRIPPERS)
            + f" | {_pct(mean)} | |"
        )
    lines.append("")
    if missing:
        lines += [f"Draw folders without report.json (not included): {', '.join(missing)}.", ""]
    floor = pooled.get("canonical baseline")
    default = {n: e[0][1] for n, e in groups.items() if _targets(e[0][1]) == "ground-truth"}
    for name, goal, label in goal_rows(default):
        if name in default and floor:
            lines += [_pooled_goal(pooled[name], floor, goal, label), ""]
    return lines


def _pooled_goal(rated: dict, floor: dict, goal: float, label: str) -> str:
    """A goal line on pooled rates: the mean, and each gripper's gap to the canonical
    baseline with the 95 % half-width of the difference of two rates."""
    mean, verdict = _mean_verdict(rated, goal)
    parts = [_gap_part(g, e, floor[g], spread=True) for g, e in rated.items() if g in floor]
    return (
        f"Goal ({label}), pooled over the draws: mean {_pct(mean)} % >= {_pct(goal)} % - "
        f"**{verdict}**; every gripper >= {_pct(GOAL_MARGIN)} points above the canonical "
        "baseline (pooled gap +/- its 95 % half-width): " + ", ".join(parts) + "."
    )


def shipped_section(pin: Path) -> list[str]:
    """Which checkpoint ships as the default model (its pin)."""
    if not pin.is_file():
        return []
    d = json.loads(pin.read_text())
    if not d.get("sha256"):
        return ["## Shipped model", "", "None yet (the pin has no SHA-256).", ""]
    return [
        "## Shipped model",
        "",
        f"`{d['file']}` ({d.get('preset', '?')}, step {d.get('step', '?')}, "
        f"{d['size'] / 1e6:.1f} MB, sha256 `{d['sha256'][:16]}...`), from `{_show(pin)}`.",
        "",
    ]


# latency --------------------------------------------------------------------------------
PASS_COLUMNS = ("1", "8", "32", "128")


def offsets_section(paths: list[Path]) -> list[str]:
    """Bias or imprecision (``seededgrasp eval-offsets``): each trial's grasp lift-tested
    again moved along, turned about or across its approach, or with its fingers moved; lift
    % per gripper and move, one table per offsets.json."""
    lines = ["## Bias or imprecision: the grasp moved", ""]
    paths = [p for p in paths if _measured(p)]
    if not paths:
        return _not_yet(
            lines,
            "`seededgrasp eval-offsets --records E --out O` on an eval folder (e.g. the raw "
            "sample's), then `make results` with `--offsets O/offsets.json`.",
        )
    lines += [
        "Each table: the scored grasp of every trial of an eval folder lift-tested again in "
        "its own world, moved. Back D: the palm D along the approach axis, away from the "
        "object (negative: deeper); yaw A: the hand turned A degrees about that axis; side u "
        "/ v D: the palm D across the approach, along the hand's first / second other axis "
        "(named under the table); open F: the fingers F of the way to the gripper's open "
        "joints (negative: to its closed ones), the palm kept. Lift %, the best move in bold; "
        "against the grasp as it is, the trials it gains and loses and the exact McNemar p "
        "(paired: the same trials). A move that gains significantly is a bias the generator "
        "can be trained out of (docs/model.md); none, imprecision.",
        "",
    ]
    from seededgrasp.evaluation.offsets import axes_note, table  # the one form of these

    for path in paths:
        d = json.loads(path.read_text())
        name, src = Path(d.get("records", "")).name, d.get("source") or {}
        made = ""
        if src:
            sha = src.get("checkpoint_sha256")
            made = (
                f" Its trials: policy {src.get('policy')}, {src.get('seeder')} seeds, "
                f"{src.get('samples')} sample(s), refined {'yes' if src.get('refine') else 'no'}"
                + (f", eval seed {src['seed']}" if src.get("seed") is not None else "")
                + (f", generator sha256 `{sha[:16]}...`" if sha else "")
                + "."
            )
        lines += [f"From `{_show(path)}` (`seededgrasp eval-offsets --records {name}`).{made}", ""]
        note = axes_note(d)
        lines += [*table(d), *([""] + note if note else []), ""]
    return lines


def selection_section(path: Path | None, pin: Path | None = None) -> list[str]:
    """Rows: raw sample, geometric top-1, verifier top-1, pass@k, per every-sample folder;
    says so when they measured another generator than the one the pin ships."""
    lines = ["## Selection: from K samples to the grasp predict returns", ""]
    if not _measured(path):
        return _not_yet(
            lines,
            "`seededgrasp eval ... --samples 32 --every-sample --out E` (with and "
            "without `--refine`), then `seededgrasp verifier evaluate --verifier V --records E "
            "--out selection.json` and `make results` with `--selection selection.json`.",
        )
    d = json.loads(path.read_text())
    info = d.get("info", {})
    sha = str(info.get("generator_sha256") or "?")[:16]
    lines += [
        f"From `{_show(path)}` (`seededgrasp verifier evaluate`): every one of the K samples "
        "of each trial lift-tested (`seededgrasp eval --every-sample`, unseen objects), so "
        "each selection rule is scored on the same samples. Verifier "
        f"`{_show(Path(d.get('verifier', '?')))}` ({info.get('size_bytes', '?')} bytes), "
        f"its largest member trained on {info.get('samples', '?')} labelled samples "
        f"({info.get('positives', '?')} lifted), {len(info.get('labels') or [])} label folders "
        f"of train scenes in all, grippers {', '.join(info.get('trained_grippers') or [])}; "
        f"generator sha256 `{sha}...`. Raw sample = the mean over the K (pass@1); geometric "
        "= the first of the predict ranking's cost; verifier = the highest P(lift), its nets "
        "in float32 (for a gripper the verifier was not trained on: the geometric order; "
        "predict's bfloat16 nets pick the same grasp in 99 % of trials, docs/verifier.md); "
        "pass@k = at least "
        "one of k samples lifts (the ceiling of any choice among them).",
        "",
    ]
    shipped = json.loads(pin.read_text()).get("sha256") if pin and pin.is_file() else None
    full = str(info.get("generator_sha256") or "")
    if shipped and full and shipped != full:
        lines += [
            f"These rows measured generator `{sha}...`, not the shipped one "
            f"(`{shipped[:16]}...`, section Shipped model); they are not re-measured for it.",
            "",
        ]
    lines += [
        "| gripper | seeds | targets | K | refine | trials | raw sample | geometric top-1 | "
        "verifier top-1 | ROC AUC | "
        + " | ".join(f"pass@{k}" for k in PASS_COLUMNS)
        + " | top-1 / pass@K | folder |",
        "|---|---|---|---:|---|---:|---:|---:|---:|---:|"
        + "---:|" * len(PASS_COLUMNS)
        + "---:|---|",
    ]
    for r in d.get("rows", []):
        pa = r.get("pass_at") or {}
        auc = "-" if r.get("roc_auc") is None else f"{r['roc_auc']:.3f}"
        top = _pct(r["top1_success"]) if r.get("ranked_by") == "verifier" else "-"
        ratio = r["top1_success"] / r["pass_at_k"] if r["pass_at_k"] else 0.0
        lines.append(
            f"| {r['gripper']} | {r.get('seeder')} | {r.get('targets') or 'ground-truth'} | "
            f"{r.get('samples')} | {'yes' if r.get('refine') else 'no'} | {r['trials']} | "
            f"{_pct(r['raw_success'])} | {_pct(r['rank0_success'])} | {top} | {auc} | "
            + " | ".join(_pct(pa[k]) if k in pa else "-" for k in PASS_COLUMNS)
            + f" | {ratio:.2f} | `{Path(str(r.get('folder', '-'))).name}` |"
        )
    lines.append("")
    # The goals are set on the default split, whose targets have ground-truth grasps; rows
    # with other targets (every visible object) are reported beside them, never as a goal.
    default = [r for r in d.get("rows", []) if _targets(r) == "ground-truth"]
    for r in d.get("rows", []):
        if r.get("ranked_by") != "verifier" or not r.get("pass_at_k"):
            continue
        want = 0.9 * r["pass_at_k"]
        got = r["top1_success"]
        what = (
            f"top-1 >= 0.9 x pass@{r.get('samples')}, {r['gripper']}, "
            f"{r.get('seeder')} seeds, refine {'yes' if r.get('refine') else 'no'}"
        )
        if r not in default:
            lines.append(
                f"- Not a goal row (targets {r.get('targets')}): {what}: {_pct(got)} % vs "
                f"{_pct(want)} %."
            )
            continue
        verdict = "met" if got >= want else f"missed by {_pct(want - got)} points"
        lines.append(f"- Goal (issue 14) {what}: {_pct(got)} % vs {_pct(want)} % - **{verdict}**.")
    lines += _pooled_selection_goals(default)
    for seeder, goal in (("oracle", 0.80), ("label", 0.72)):
        for g in dict.fromkeys(r["gripper"] for r in default):
            ceil = [
                (r["pass_at_k"], r.get("samples"))
                for r in default
                if r.get("seeder") == seeder and r["gripper"] == g
            ]
            if not ceil:
                continue
            best, k = max(ceil, key=lambda c: c[0])
            note = "below" if best < goal else "above"
            lines.append(
                f"- Ceiling for the {_pct(goal)} % {seeder}-seed goal, {g}: the best pass@K of "
                f"these rows is {_pct(best)} % (K = {k}), {note} the goal"
                + (": no choice among those samples can reach it." if best < goal else ".")
            )
    return lines + [""] + misses_table(d.get("rows", []))


def _pooled_selection_goals(rows: list[dict]) -> list[str]:
    """Issue 14's top-1 >= 0.9 x pass@K on the trials of several folders of one condition
    (draws of the trials at other eval seeds) taken together."""
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        if r.get("ranked_by") == "verifier" and r.get("pass_at_k") is not None:
            key = (r["gripper"], r.get("seeder"), r.get("samples"), bool(r.get("refine")))
            groups.setdefault(key, []).append(r)
    out = []
    for (g, seeder, k, refine), rs in groups.items():
        if len(rs) < 2:
            continue
        n = sum(r["trials"] for r in rs)
        got = sum(r["top1_success"] * r["trials"] for r in rs) / n
        want = 0.9 * sum(r["pass_at_k"] * r["trials"] for r in rs) / n
        verdict = "met" if got >= want else f"missed by {_pct(want - got)} points"
        out.append(
            f"- Goal (issue 14) top-1 >= 0.9 x pass@{k}, {g}, {seeder} seeds, refine "
            f"{'yes' if refine else 'no'}, the {len(rs)} folders' {n} trials together: "
            f"{_pct(got)} % vs {_pct(want)} % - **{verdict}**."
        )
    return out


def misses_table(rows: list[dict]) -> list[str]:
    """Where the verifier's top-1 misses: by failure, and the objects with the most misses
    (rows of selection JSONs from before `top1_misses` are left out)."""
    rows = [r for r in rows if r.get("ranked_by") == "verifier" and r.get("top1_misses")]
    if not rows:
        return []
    lines = [
        "Where the verifier's top-1 misses (the same rows; per object: misses of its trials, "
        "all of which had a lifting sample unless said):",
        "",
        "| gripper | seeds | targets | misses | by failure | objects with the most misses |",
        "|---|---|---|---:|---|---|",
    ]
    for r in rows:
        m = r["top1_misses"]
        kinds = ", ".join(f"{k} {n}" for k, n in sorted(m["failures"].items(), key=lambda x: -x[1]))
        objs = ", ".join(
            f"{o} {n} of {t}" + ("" if ok == t else f" ({t - ok} without one)")
            for o, n, t, ok in m["objects"][:3]
        )
        lines.append(
            f"| {r['gripper']} | {r.get('seeder')} | {_targets(r)} | {m['misses']} of "
            f"{r['trials']} | {kinds or '-'} | {objs or '-'} |"
        )
    return lines + [""]


def retest_section(path: Path | None, selection: Path | None = None) -> list[str]:
    """The lift test's repeatability on an every-sample folder (``seededgrasp eval-retest``)
    and, from the selection JSON's rows of that folder, what the verifier's picks are."""
    lines = ["## How repeatable the lift test is", ""]
    if not _measured(path):
        return _not_yet(
            lines,
            "`seededgrasp eval-retest --records E --out R` on an every-sample "
            "folder, `seededgrasp verifier evaluate ... --retests R --out selection.json`, "
            "then `make results` with `--retest R/retest.json`.",
        )
    d = json.loads(path.read_text())
    rows = (
        json.loads(selection.read_text()).get("rows", [])
        if selection and selection.is_file()
        else []
    )
    name = Path(d.get("records", "")).name
    picked = {
        r["gripper"]: r["retest"] for r in rows if "retest" in r and Path(r["folder"]).name == name
    }
    moved = ", ".join("as is" if x == 0 else f"{1e3 * x:g} mm" for x in d.get("shifts", []))
    lines += [
        f"From `{_show(path)}` (`seededgrasp eval-retest --records {name}`): every sample of "
        f"the every-sample folder `{name}` lift-tested again, once per retest (palm moved: "
        f"{moved}; a seeded random direction). Agree = the retest's outcome is the first "
        "test's; flaky = the tests of a sample disagree; robust pass@K = trials with a sample "
        "that lifted in every test; informed top-1 = the first-test success of the sample "
        "with the best rate over the moved retests (a ranker that knew how well each grasp "
        "holds); the verifier's picks (`verifier evaluate --retests`): lifted in every test "
        "/ in some / in none.",
        "",
        "| gripper | trials | samples | lift % | agree % per retest | flaky % | pass@K | "
        "robust pass@K | informed top-1 | verifier top-1 | verifier picks |",
        "|---|---:|---:|---:|---|---:|---:|---:|---:|---:|---|",
    ]
    for g, r in d.get("per_gripper", {}).items():
        v = picked.get(g)
        top = _pct(v["top1_success"]) if v else "-"
        kinds = " / ".join(str(v["picks"][k]) for k in ("robust", "flaky", "fails")) if v else "-"
        lines.append(
            f"| {g} | {r['trials']} | {r['samples']} | {_pct(r['success'])} | "
            + " / ".join(_pct(a) for a in r["agree"])
            + f" | {_pct(r['flaky'])} | {_pct(r['pass_at_k'])} | {_pct(r['robust_pass_at_k'])} "
            f"| {_pct(r['informed_top1'])} | {top} | {kinds} |"
        )
    if not picked:
        lines += [
            "",
            f"(verifier columns `-`: the selection JSON has no `--retests` rows of `{name}`, "
            "e.g. when it measures another generator's samples than this folder holds.)",
        ]
    return lines + [""]


def demo_section(path: Path | None) -> list[str]:
    """How often the demo's delivered grasp lifts, one row per demo seed, per gripper
    (`scripts/demo_runs.py` writes one block per gripper; an older file holds one)."""
    lines = ["## The demo on 10 seeds", ""]
    if not _measured(path):
        return _not_yet(
            lines,
            "`python scripts/demo_runs.py --out demo_runs` (the demo on seeds "
            "0-9 per gripper), then `make results` with its demo_runs.json.",
        )
    d = json.loads(path.read_text())
    for block in d.get("grippers", [d]):
        lines += _demo_block(path, block)
    return lines


def _demo_block(path: Path, d: dict) -> list[str]:
    runs = d.get("runs", [])
    won = sum(bool(r["success"]) for r in runs)
    lines = [
        f"From `{_show(path)}`: `seededgrasp demo --gripper {d.get('gripper')} --seed S --lift 1`"
        f" (seeder {d.get('seeder')}; the delivered grasp: what predict returns first, "
        f"stage {d.get('stage')}, ranked by {d.get('ranked_by')}). Lifted **{won} of "
        f"{len(runs)}**.",
        "",
        "| seed | target | seed on target | lifted | failure |",
        "|---:|---|---|---|---|",
    ]
    for r in runs:
        lines.append(
            f"| {r['seed']} | {r['target']} | {'yes' if r['seed_on_target'] else 'no'} | "
            f"{'yes' if r['success'] else 'no'} | {r.get('failure') or '-'} |"
        )
    return lines + [""]


def latency_section(bench: Path) -> list[str]:
    lines = ["## Predict latency", ""]
    if not bench.is_file():
        return _not_yet(lines, f"`python benchmarks/bench_predict.py --out {_show(bench.parent)}`.")
    d = json.loads(bench.read_text())
    fig, m = d.get("figures", {}), d.get("machine", {})
    targets = fig.get("targets_ms", {})
    lines += [
        f"From `{_show(bench)}` (measured {d.get('measured_at')}; {m.get('cpu_model', '?')}, "
        f"{m.get('cpu_count', '?')} cores, torch {m.get('torch', '?')}, "
        f"{fig.get('torch_threads', '?')} threads; model {fig.get('model', '?')}, gripper "
        f"{fig.get('gripper', '?')}; median of {fig.get('repeats', '?')} warm calls).",
        "",
        "| case | model, gripper | seed ms | encode + sample ms | refine ms | rank ms "
        "| total ms (min) | quartiles ms | target ms |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for case, e in fig.items():
        if not isinstance(e, dict) or "total_ms" not in e:
            continue
        k = re.match(r"\d*", case.rsplit("_k", 1)[-1]).group() if "meets_target" in e else ""
        who = f"{e.get('model', fig.get('model', '?'))}, {e.get('gripper', fig.get('gripper'))}"
        q = e.get("total_ms_quartiles")  # files from before 2026-12-25 have none
        quart = f"{q[0]:.1f}-{q[1]:.1f}" if q else "-"
        lines.append(
            f"| {case} | {who} | {e.get('seed_ms', 0):.1f} | {e.get('encode_sample_ms', 0):.1f}"
            f" | {e.get('refine_ms', 0):.1f} | {e.get('rank_ms', 0):.1f} | {e['total_ms']:.1f} "
            f"({e.get('total_ms_min', e['total_ms']):.1f}) | {quart} | "
            f"{targets.get(k, '-')} |"
        )
    return lines + [""] + latency_goal(fig)


def latency_goal(fig: dict) -> list[str]:
    """Issue 14's: predict with K = 32, refinement and the verifier in 300 ms or less
    (median), per gripper of the bench's delivered rows."""
    want = fig.get("targets_ms", {}).get("32")
    rows = [e for c, e in fig.items() if c.startswith("pixel_seeder_k32_refine_verifier")]
    if want is None or not rows:
        return []
    parts = []
    for e in rows:
        got = e["total_ms"]
        parts.append(f"{e.get('gripper', '?')} {got:.1f} ms ({_ms_verdict(got, want)})")
    return [
        f"Goal (issue 14), `predict` with K = 32, refinement and the verifier, median <= "
        f"{want:.0f} ms: " + ", ".join(parts) + ".",
        "",
    ]


def curve_section(run: Path | None, evals: list[tuple[int, Path]]) -> list[str]:
    """Issue 13's learning curve: one raw sample's lift success (oracle seeds, the eval
    split) and the validation palm error against samples seen, per gripper."""
    if run is None:
        return []
    lines = ["## Learning curve", ""]
    metrics = read_metrics(run)
    if metrics is None:
        return _not_yet(lines, f"`seededgrasp train ... --snapshot-every N --out {run}`.")
    cfg_file = run / "config.json"
    cfg = json.loads(cfg_file.read_text()).get("config", {}) if cfg_file.is_file() else {}
    per_step = int(cfg.get("batch_size", 1)) * int(cfg.get("grasps_per_scene", 1))
    val = {r["step"]: r for r in metrics if any(k.startswith("val/") for k in r)}
    tv = {r["step"]: r for r in metrics if any(k.startswith("train_val/") for k in r)}
    reports = {}
    for step, d in evals:
        if (d / "report.json").is_file():
            reports[step] = json.loads((d / "report.json").read_text())
    grippers = sorted(
        {k.rsplit("/", 1)[-1] for r in val.values() for k in r if k.startswith("val/trans_err/")}
        | {g for rep in reports.values() for g in rep.get("per_gripper", {})}
    )
    lines += [
        f"Run `{_show(run)}` ({cfg.get('preset', '?')}, {cfg.get('batch_size', '?')} scenes x "
        f"{cfg.get('grasps_per_scene', '?')} grasps per step, {cfg.get('steps', '?')} steps "
        "planned): one raw sample per trial at oracle seeds on the eval split's unseen "
        "objects (95 % interval), and the mean distance from a sampled palm to the nearest "
        "ground-truth palm on eval scenes (val) and on train scenes (train).",
        "",
        "| step | samples seen | "
        + " | ".join(f"{g}: raw success | val palm mm | train palm mm" for g in grippers)
        + " |",
        "|---:|---:|" + "---|---:|---:|" * len(grippers),
    ]
    for step in sorted(set(val) | set(reports)):
        cells = []
        for g in grippers:
            rep = reports.get(step, {}).get("per_gripper", {}).get(g)
            v = val.get(step, {}).get(f"val/trans_err/{g}")
            t = tv.get(step, {}).get(f"train_val/trans_err/{g}")
            cells += [
                _cell(rep),
                "-" if v is None else f"{1000 * v:.1f}",
                "-" if t is None else f"{1000 * t:.1f}",
            ]
        lines.append(f"| {step} | {step * per_step / 1e6:.2f} M | " + " | ".join(cells) + " |")
    return lines + [""]


def serve_section(bench: Path) -> list[str]:
    """The grasp service's load test on loopback (benchmarks/bench_serve.py)."""
    lines = ["## Grasp service under load", ""]
    if not bench.is_file():
        return _not_yet(lines, "`python benchmarks/bench_serve.py`.")
    d = json.loads(bench.read_text())
    f, m = d.get("figures", {}), d.get("machine", {})
    lines += [
        f"From `{_show(bench)}` (measured {d.get('measured_at')}; {m.get('cpu_count', '?')} "
        f"cores, torch {m.get('torch', '?')}, {f.get('threads', '?')} threads; `seededgrasp "
        f"serve`'s app under uvicorn on 127.0.0.1, a cpu-small model, a 2048-point cloud, "
        f"K = {f.get('k', '?')}; requests run one at a time on the model, so p50 grows with "
        "the number of clients: queueing).",
        "",
        "| clients | seconds | requests | errors | requests/s | p50 ms | p99 ms | RSS start -> half way -> end MB |",
        "|---:|---:|---:|---:|---:|---:|---:|---|",
        f"| {f.get('clients')} | {f.get('seconds', 0):.0f} | {f.get('requests')} | "
        f"{f.get('errors')} | {f.get('requests_per_s', 0):.1f} | {f.get('p50_ms') or 0:.0f} | "
        f"{f.get('p99_ms') or 0:.0f} | {f.get('rss_start_mb', 0):.0f} -> "
        f"{f.get('rss_half_mb') or float('nan'):.0f} -> {f.get('rss_end_mb', 0):.0f} |",
        "",
    ]
    return lines


THROUGHPUT_GOAL = 5.0  # issue 13: the tensor path's samples/s against the per-sample path


def throughput_section(bench: Path, profile_md: Path, predict: Path | None = None) -> list[str]:
    """Training samples/s of the old per-sample path and the tensor path, one bench run."""
    lines = ["## Training throughput", ""]
    if not bench.is_file():
        return _not_yet(lines, "`python benchmarks/bench_model.py`.")
    d = json.loads(bench.read_text())
    rows = [r for r in d.get("training", []) if "path" in r]
    if not rows:
        return _not_yet(lines, "`python benchmarks/bench_model.py` (this file predates it).")
    m = d.get("machine", {})
    lines += [
        f"From `{_show(bench)}` (one run; {m.get('cpu_count', '?')} cores, "
        f"{m.get('torch_threads', '?')} threads, torch {m.get('torch', '?')}, 1-min load average "
        f"before {float(m.get('load_average_1_5_15', [float('nan')])[0]):.1f}); synthetic scenes "
        "of 2048 points, "
        "data building included.",
        "",
        "| preset | path | scenes x grasps per step | samples/s | network alone | vs first row |",
        "|---|---|---|---:|---:|---:|",
    ]
    base = rows[0]["samples_per_s"]
    for r in rows:
        lines.append(
            f"| {r['preset']} | {r['path']} | {r['batch_size']} x {r['grasps_per_scene']} | "
            f"{r['samples_per_s']:.1f} | {r['samples_per_s_network_only']:.1f} | "
            f"{r['samples_per_s'] / base:.1f}x |"
        )
    lines.append("")
    tensor = [r for r in rows[1:] if r["path"].startswith("tensor")]
    if tensor:
        best = max(tensor, key=lambda r: r["samples_per_s"])
        x = best["samples_per_s"] / base
        lines += [
            f"Goal (issue 13), training samples/s at least {THROUGHPUT_GOAL:g}x the first row's, "
            f"the same bench run: {x:.1f}x ({best['batch_size']} x {best['grasps_per_scene']}) "
            f"- **{'met' if x >= THROUGHPUT_GOAL else 'missed'}**.",
            "",
        ]
    lines += _sampling_lines(d, predict)
    if profile_md.is_file():
        lines += [
            f"Where a step's time goes (`{_show(profile_md)}`, torch.profiler, "
            "`benchmarks/profile_train.py`):",
            "",
            profile_md.read_text().strip(),
            "",
        ]
    return lines


def _sampling_lines(d: dict, predict: Path | None = None) -> list[str]:
    """The network's sampling time (scene and gripper encoded, the guided Euler steps; no
    seeding, refinement or ranking) against issue 13's targets, from the same bench file;
    with ``predict`` (the predict bench), the whole K = 1 call beside it."""
    targets = d.get("targets_cpu_small_ms") or {}
    runs = [r for r in d.get("inference", []) if r.get("preset") == "cpu-small"]
    if not runs or not targets:
        return []
    r = runs[0]
    parts, verdicts = [], []
    for key in sorted(targets, key=lambda k: int(k[1:])):
        ms, goal = r.get(f"{key}_ms_median"), float(targets[key])
        if ms is None:
            continue
        k = key[1:]
        cold = r.get(f"{key}_ms_cold_median")
        parts.append(f"K = {k} {ms:.1f} ms" + (f" (cold {cold:.1f})" if cold is not None else ""))
        verdicts.append(f"K = {k} {ms:.1f} ms <= {goal:g} ms ({_ms_verdict(ms, goal)})")
    if not parts:
        return []
    return [
        f"Sampling with cpu-small ({r.get('euler_steps')} Euler steps at guidance "
        f"{r.get('guidance')}: the scene and gripper encoded, K samples drawn at one seed; "
        "median of warm calls, cold: the gripper tokens made again; no seeding, refinement or "
        'ranking, which `predict` adds: "Predict latency" below): ' + ", ".join(parts) + ".",
        "",
        "Goal (issue 13), sampling median: "
        + "; ".join(verdicts)
        + "."
        + _predict_k1(predict, targets.get("k1")),
        "",
    ]


def _ms_verdict(ms: float, goal: float) -> str:
    """A median against a latency goal: met, or by how much it is missed."""
    return "met" if ms <= goal else f"missed by {ms - goal:.1f} ms"


def _predict_k1(predict: Path | None, goal: float | None) -> str:
    """The whole ``predict`` call at K = 1 (cloud, seed, sampling, ranking) from the predict
    bench, against issue 13's K = 1 target (``goal`` ms, the sampling bench's): what a user
    waits for, beside the network's time."""
    if predict is None or not predict.is_file() or goal is None:
        return ""
    e = json.loads(predict.read_text()).get("figures", {}).get("pixel_seeder_k1")
    if not e or "total_ms" not in e:
        return ""
    ms = e["total_ms"]
    verdict = f"within {goal:g} ms" if ms <= goal else f"{ms - goal:.1f} ms over {goal:g}"
    return (
        f" The whole `predict` call at K = 1 (the cloud prepared, the pixel seeded, the sample "
        f'ranked; `pixel_seeder_k1` in "Predict latency", another bench run): {ms:.1f} ms '
        f"median, {verdict}."
    )


# main -----------------------------------------------------------------------------------
def build(args: argparse.Namespace) -> str:
    out: Path = args.out
    stats, source = dataset_stats(args.dataset, args.dataset_stats)
    metrics = read_metrics(args.run)
    png = plot_curves(metrics, args.figures / "training_curves.png") if metrics else None
    evals, missing = read_evals(args.eval, args.ablation)
    lines = [
        "# Results",
        "",
        "Generated by `make results` (`scripts/results.py`) from the files and commands "
        "named in each section; no number here is written by hand. Rerun it after a new "
        "build, training, evaluation or benchmark.",
        "",
    ]
    lines += dataset_section(stats, source)
    lines += training_section(args.run, metrics, png, out)
    lines += palm_floor_section(args.diagnose)
    lines += throughput_section(
        args.predict_bench.parent / "bench_model.json",
        args.predict_bench.parent / "profile_train.md",
        args.predict_bench,
    )
    lines += shipped_section(args.pin)
    lines += eval_section(evals, missing)
    lines += draws_section(evals, args.draws)
    lines += offsets_section(args.offsets)
    lines += selection_section(args.selection, args.pin)
    lines += retest_section(args.retest, args.selection)
    lines += demo_section(args.demo_runs)
    lines += curve_section(args.curve, args.curve_eval)
    lines += latency_section(args.predict_bench)
    lines += serve_section(args.predict_bench.parent / "serve.json")
    return "\n".join(lines).rstrip() + "\n"


def _ablation(text: str) -> tuple[str, Path]:
    name, sep, path = text.partition("=")
    if not sep or not name or not path:
        raise argparse.ArgumentTypeError(f"--ablation takes NAME=DIR, got {text!r}")
    return name, Path(path)


def _curve_eval(text: str) -> tuple[int, Path]:
    step, sep, path = text.partition("=")
    if not sep or not step.isdigit() or not path:
        raise argparse.ArgumentTypeError(f"--curve-eval takes STEP=DIR, got {text!r}")
    return int(step), Path(path)


def parse(argv: list[str] | None = None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "--dataset",
        type=Path,
        default=Path("data/default"),
        help="dataset folder (runs `seededgrasp dataset stats DIR --json`)",
    )
    p.add_argument("--dataset-stats", type=Path, help="a saved `dataset stats --json` output")
    p.add_argument(
        "--run",
        type=Path,
        default=Path("runs/default"),
        help="training run folder with metrics.jsonl",
    )
    p.add_argument(
        "--eval",
        type=Path,
        nargs="*",
        default=[],
        help="`seededgrasp eval --out` folders (report.json)",
    )
    p.add_argument(
        "--ablation",
        type=_ablation,
        nargs="*",
        default=[],
        help="NAME=DIR eval folders listed as ablation rows",
    )
    p.add_argument("--curve", type=Path, default=None, help="a run folder for the learning curve")
    p.add_argument(
        "--diagnose",
        type=Path,
        default=None,
        help="scripts/diagnose_samples.py --out JSON (the palm error against its floor)",
    )
    p.add_argument(
        "--demo-runs", type=Path, default=None, help="demo runs JSON (the 10-seed demo table)"
    )
    p.add_argument(
        "--selection",
        type=Path,
        default=None,
        help="a `seededgrasp verifier evaluate --out` JSON (the selection table)",
    )
    p.add_argument(
        "--retest",
        type=Path,
        default=None,
        help="a `seededgrasp eval-retest` retest.json (the lift test's repeatability)",
    )
    p.add_argument(
        "--offsets",
        type=Path,
        nargs="*",
        default=[],
        help="`seededgrasp eval-offsets` offsets.json files (the grasp moved: bias or "
        "imprecision), one table each",
    )
    p.add_argument(
        "--draws",
        type=Path,
        nargs="*",
        default=[],
        help="eval folders of rows above at other eval seeds (`seededgrasp eval --seed S`)",
    )
    p.add_argument(
        "--curve-eval",
        type=_curve_eval,
        nargs="*",
        default=[],
        help="STEP=DIR: the eval of the curve run's snapshot at STEP",
    )
    p.add_argument(
        "--predict-bench", type=Path, default=ROOT / "benchmarks" / "results" / "predict.json"
    )
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "RESULTS.md")
    p.add_argument(
        "--pin",
        type=Path,
        default=ROOT / "src" / "seededgrasp" / "pretrained" / "default.json",
        help="the default model's pin (which checkpoint ships)",
    )
    p.add_argument(
        "--figures",
        type=Path,
        default=None,
        help="where the PNGs go (default: results/ beside --out)",
    )
    p.add_argument(
        "--save-inputs",
        type=Path,
        default=None,
        help="copy the inputs (stats, metrics, reports) here, with a manifest",
    )
    p.add_argument(
        "--inputs",
        type=Path,
        default=None,
        help="read every input from a folder written by --save-inputs",
    )
    args = p.parse_args(argv)
    if args.figures is None:
        args.figures = args.out.parent / "results"
    return args


MANIFEST = "inputs.json"


def _origin(path: Path | None) -> str:
    """Where an input came from: for a copy inside a saved-inputs folder (re-saving some
    inputs of an earlier page beside new ones), the source its manifest records."""
    if path is None:
        return "None"
    path = Path(path).resolve()
    for folder in path.parents:
        if (folder / MANIFEST).is_file():
            man = json.loads((folder / MANIFEST).read_text())
            rel = path.relative_to(folder).as_posix()
            kinds = ("evals", "ablations", "draws", "curve_evals")
            items = [e for k in kinds for e in man.get(k, [])]
            for e in items:
                if e["dir"] == rel:
                    return e["source"]
            if rel == man.get("run"):
                return man.get("sources", {}).get("run", str(path))
            if rel == man.get("dataset"):
                return man.get("sources", {}).get("dataset", str(path))
            break
    return str(path)


def save_inputs(args: argparse.Namespace, dest: Path) -> Path:
    """Copy the inputs of this page into ``dest`` (replacing what was there) + a manifest."""
    stats, _ = dataset_stats(args.dataset, args.dataset_stats)
    tmp = Path(tempfile.mkdtemp(dir=dest.parent, prefix=f".tmp-{dest.name}"))
    draws = [(None, d) for d in args.draws]
    man: dict = {
        "dataset": None,
        "run": None,
        "evals": [],
        "ablations": [],
        "draws": [],
        "curve": None,
        "curve_evals": [],
        "sources": {
            "dataset": _origin(args.dataset_stats or args.dataset),
            "run": _origin(args.run),
        },
    }
    if stats is not None:
        (tmp / "dataset_stats.json").write_text(json.dumps(stats, indent=1))
        man["dataset"] = "dataset_stats.json"
    for key, run in (("run", args.run), ("curve", args.curve)):
        if run is not None and (run / "metrics.jsonl").is_file():
            (tmp / key).mkdir()
            for name in ("metrics.jsonl", "config.json"):
                if (run / name).is_file():
                    shutil.copy2(run / name, tmp / key / name)
            man[key] = key
    evals = [(None, d) for d in args.eval]
    for key, items in (("evals", evals), ("ablations", args.ablation), ("draws", draws)):
        for i, (name, d) in enumerate(items):
            if not (d / "report.json").is_file():
                continue
            base = re.sub(r"^(\d+-)+", "", d.name)  # one index prefix, not one per save
            sub = f"{key}/{i:02d}-{base}"
            (tmp / sub).mkdir(parents=True)
            for f in ("report.json", "config.json"):
                if (d / f).is_file():
                    shutil.copy2(d / f, tmp / sub / f)
            entry = {"dir": sub, "source": _origin(d), **({"name": name} if name else {})}
            man[key].append(entry)
    for step, d in args.curve_eval:
        if (d / "report.json").is_file():
            sub = f"curve_evals/{step:07d}"
            (tmp / sub).mkdir(parents=True)
            for f in ("report.json", "config.json"):
                if (d / f).is_file():
                    shutil.copy2(d / f, tmp / sub / f)
            man["curve_evals"].append({"step": step, "dir": sub, "source": _origin(d)})
    if args.demo_runs is not None and args.demo_runs.is_file():
        shutil.copy2(args.demo_runs, tmp / "demo_runs.json")
        man["demo_runs"] = "demo_runs.json"
    if args.diagnose is not None and args.diagnose.is_file():
        shutil.copy2(args.diagnose, tmp / "diagnose.json")
        man["diagnose"] = "diagnose.json"
    if args.selection is not None and args.selection.is_file():
        shutil.copy2(args.selection, tmp / "selection.json")
        man["selection"] = "selection.json"
    if args.retest is not None and args.retest.is_file():
        shutil.copy2(args.retest, tmp / "retest.json")
        man["retest"] = "retest.json"
    kept = [f for f in args.offsets if f.is_file()]
    if kept:
        names = ["offsets.json"] + [f"offsets-{i}.json" for i in range(1, len(kept))]
        for f, n in zip(kept, names, strict=True):
            shutil.copy2(f, tmp / n)
        man["offsets"] = names
    (tmp / MANIFEST).write_text(json.dumps(man, indent=1))
    if (dest / "README.md").is_file():  # the folder's own description stays
        shutil.copy2(dest / "README.md", tmp / "README.md")
    if dest.exists():
        shutil.rmtree(dest)
    os.replace(tmp, dest)
    return dest


def apply_inputs(args: argparse.Namespace, src: Path) -> None:
    """Point every input of ``args`` at a folder written by :func:`save_inputs`."""
    f = src / MANIFEST
    if not f.is_file():
        raise SystemExit(
            f"error: {f} does not exist; make it with --save-inputs {src} "
            "(with --dataset/--run/--eval), or give those inputs directly"
        )
    man = json.loads(f.read_text())
    args.dataset = None
    args.dataset_stats = src / man["dataset"] if man.get("dataset") else None
    args.run = src / man["run"] if man.get("run") else None
    args.eval = [src / e["dir"] for e in man.get("evals", [])]
    args.ablation = [(e["name"], src / e["dir"]) for e in man.get("ablations", [])]
    args.draws = [src / e["dir"] for e in man.get("draws", [])]
    args.curve = src / man["curve"] if man.get("curve") else None
    args.curve_eval = [(int(e["step"]), src / e["dir"]) for e in man.get("curve_evals", [])]
    args.selection = src / man["selection"] if man.get("selection") else None
    args.retest = src / man["retest"] if man.get("retest") else None
    args.demo_runs = src / man["demo_runs"] if man.get("demo_runs") else None
    args.diagnose = src / man["diagnose"] if man.get("diagnose") else None
    saved = man.get("offsets") or []  # one name in manifests from before several tables
    args.offsets = [src / n for n in ([saved] if isinstance(saved, str) else saved)]


def main(argv: list[str] | None = None) -> Path:
    args = parse(argv)
    if args.inputs is not None:
        apply_inputs(args, args.inputs)
    elif args.save_inputs is not None:
        save_inputs(args, args.save_inputs)
        print(f"saved the inputs in {args.save_inputs}")
        apply_inputs(args, args.save_inputs)  # the page names the saved copies
    _write_text(args.out, build(args))
    print(f"wrote {args.out}")
    return args.out


if __name__ == "__main__":
    main()
