"""Turning trial records into the report: JSON, a markdown table and a bar chart PNG.

``summarize`` counts successes per gripper (95% Wilson interval), failure kinds and
per-object rates; skipped trials (the policy had no grasp, e.g. retrieval on an unseen
object) are counted apart and never enter a rate.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from seededgrasp.evaluation.protocols import FAILURE_KINDS
from seededgrasp.evaluation.stats import pass_at_k, rate_entry
from seededgrasp.io import write_bytes, write_json, write_text

REPORT_JSON = "report.json"
REPORT_MD = "report.md"
REPORT_PNG = "report.png"


def summarize(
    records: list[dict[str, Any]], grippers: list[str], meta: dict[str, Any]
) -> dict[str, Any]:
    """The report dict: ``per_gripper``, ``mean_rate``, ``overall``, ``failures``,
    ``per_object``, plus ``meta`` (policy, seeder, protocol and its parameters, ...)."""
    per_gripper: dict[str, dict] = {}
    per_object: dict[str, dict] = {}
    failures_all: Counter = Counter()
    on_target = [
        r["seed_on_target"] for r in records if not r.get("skipped") and "seed_on_target" in r
    ]
    for g in grippers:
        rs = [r for r in records if r["gripper"] == g]
        done = [r for r in rs if not r.get("skipped")]
        wins = sum(bool(r["success"]) for r in done)
        fails = Counter(r["failure"] for r in done if not r["success"])
        failures_all.update(fails)
        times = [r["timings"]["sim_s"] for r in done if "timings" in r]
        entry = rate_entry(wins, len(done))
        entry.update(
            skipped=len(rs) - len(done),
            failures={k: fails.get(k, 0) for k in FAILURE_KINDS if fails.get(k, 0)},
            sim_seconds_per_trial=float(np.mean(times)) if times else None,
        )
        entry.update(sample_summary(done))
        entry["penetration_hits"] = penetration_hits(done)
        per_gripper[g] = entry
        objs: dict[str, list[int]] = defaultdict(lambda: [0, 0])
        for r in done:
            objs[r["object"]][0] += int(bool(r["success"]))
            objs[r["object"]][1] += 1
        per_object[g] = {o: rate_entry(s, n) for o, (s, n) in sorted(objs.items())}
    rated = [e["rate"] for e in per_gripper.values() if e["trials"]]
    done = [r for r in records if not r.get("skipped")]
    return {
        "per_gripper": per_gripper,
        "mean_rate": float(np.mean(rated)) if rated else 0.0,
        "overall": rate_entry(sum(bool(r["success"]) for r in done), len(done)),
        "failures": {k: failures_all.get(k, 0) for k in FAILURE_KINDS},
        "skipped": len(records) - len(done),
        "seed_on_target": float(np.mean(on_target)) if on_target else None,
        "per_object": per_object,
        **meta,
    }


PASS_KS = (1, 2, 4, 8, 16, 32, 64, 128, 256)


def sample_summary(done: list[dict[str, Any]]) -> dict[str, Any]:
    """For ``--every-sample`` trials: ``pass_at`` {k: mean unbiased pass@k} for the powers
    of two up to the fewest samples of a trial, and ``samples_tested``; {} otherwise."""
    rows = [r["samples"] for r in done if r.get("samples")]
    if not rows:
        return {}
    n_min = min(len(s) for s in rows)
    out = {}
    for k in (k for k in PASS_KS if k <= n_min):
        vals = [pass_at_k(len(s), sum(bool(x["success"]) for x in s), k) for s in rows]
        out[str(k)] = float(np.mean(vals))
    return {"pass_at": out, "samples_tested": int(sum(len(s) for s in rows))}


def penetration_hits(done: list[dict[str, Any]]) -> dict[str, Any]:
    """What each initial penetration hits (table, target, neighbour) and how deep (median
    mm), over every tested sample (all of them with ``--every-sample``, else the first)."""
    hits: dict[str, list[float]] = {"table": [], "target": [], "neighbour": []}
    for r in done:
        target_id = r.get("object")
        tested = r.get("samples") or [{"failure": r.get("failure"), **(r.get("details") or {})}]
        for x in tested:
            if x.get("failure") != "initial_penetration":
                continue
            into = x.get("penetrated")
            kind = "table" if into == "table" else "target" if into == target_id else "neighbour"
            hits[kind].append(float(x.get("penetration") or 0.0))
    return {
        k: {"count": len(v), "median_mm": float(1e3 * np.median(v)) if v else None}
        for k, v in hits.items()
    }


def _pct(x: float) -> str:
    return f"{100 * x:.1f}"


def markdown(summary: dict[str, Any]) -> str:
    """The report as markdown: the per-gripper table, failures, protocol, per-object rates."""
    p = summary.get("protocol", {})
    n = summary.get("trials_per_scene")
    w = summary.get("window")
    window = (
        f" Scenes {w['first_scene'] + 1}-{w['first_scene'] + w['scenes']} of the split's "
        f"{w['of']} only (--first-scene / --max-scenes: a partial report; rerun without them "
        "to report the whole split)."
        if w
        else ""
    )
    lines = [
        f"# Grasp evaluation: policy `{summary.get('policy')}`, seeder `{summary.get('seeder')}`",
        "",
        f"Split `{summary.get('split')}` of `{summary.get('data')}`; protocol "
        f"`{p.get('name')}`; {n} trial{'' if n == 1 else 's'} per scene; seed "
        f"{summary.get('seed')}."
        + window
        + (f" Targets: only {', '.join(summary['objects'])}." if summary.get("objects") else ""),
        "",
        "| gripper | trials | successes | rate % | 95% CI % | skipped |",
        "|---|---:|---:|---:|---|---:|",
    ]
    for g, e in summary["per_gripper"].items():
        lo, hi = e["ci95"]
        rate = f"{_pct(e['rate'])} | {_pct(lo)}-{_pct(hi)}" if e["trials"] else "- | -"
        lines.append(f"| {g} | {e['trials']} | {e['successes']} | {rate} | {e['skipped']} |")
    o = summary["overall"]
    lines += [
        f"| **all** | {o['trials']} | {o['successes']} | {_pct(o['rate'])} | "
        f"{_pct(o['ci95'][0])}-{_pct(o['ci95'][1])} | {summary['skipped']} |",
        "",
        f"Mean rate over grippers: **{_pct(summary['mean_rate'])}%**.",
        "",
    ]
    if summary.get("seed_on_target") is not None:
        lines += [f"Seeds on the target object: {_pct(summary['seed_on_target'])}%.", ""]
    lines += [
        "## Failures",
        "",
        "| kind | " + " | ".join(summary["per_gripper"]) + " | all |",
        "|---|" + "---:|" * (len(summary["per_gripper"]) + 1),
    ]
    for k in FAILURE_KINDS:
        row = [str(e["failures"].get(k, 0)) for e in summary["per_gripper"].values()]
        lines.append(f"| {k} | " + " | ".join(row) + f" | {summary['failures'][k]} |")
    lines += ["", "## Initial penetrations: what the hand starts inside", ""]
    lines += ["| gripper | table | target | neighbour | median depth mm (t / g / n) |"]
    lines += ["|---|---:|---:|---:|---|"]
    for g, e in summary["per_gripper"].items():
        h = e.get("penetration_hits", {})
        if not h:
            continue
        med = " / ".join(
            "-" if h[k]["median_mm"] is None else f"{h[k]['median_mm']:.1f}"
            for k in ("table", "target", "neighbour")
        )
        lines.append(
            f"| {g} | {h['table']['count']} | {h['target']['count']} | "
            f"{h['neighbour']['count']} | {med} |"
        )
    passing = {g: e["pass_at"] for g, e in summary["per_gripper"].items() if e.get("pass_at")}
    if passing:
        ks = sorted({int(k) for p in passing.values() for k in p})
        lines += ["", "## pass@k (at least one of k samples lifts; unbiased estimate)", ""]
        lines += ["| gripper | " + " | ".join(f"pass@{k} %" for k in ks) + " |"]
        lines += ["|---|" + "---:|" * len(ks)]
        for g, p in passing.items():
            cells = [_pct(p[str(k)]) if str(k) in p else "-" for k in ks]
            lines.append(f"| {g} | " + " | ".join(cells) + " |")
    lines += ["", "## Protocol", ""]
    lines += [f"- `{k}`: {v}" for k, v in p.items()]
    if summary.get("errors"):
        lines += ["", "## Skipped scenes (errors)", ""]
        lines += [f"- {e['gripper']} {e['scene']}: {e['error']}" for e in summary["errors"]]
    lines += [
        "",
        "## Per object",
        "",
        "| gripper | object | trials | rate % |",
        "|---|---|---:|---:|",
    ]
    for g, objs in summary["per_object"].items():
        for oid, e in objs.items():
            lines.append(f"| {g} | {oid} | {e['trials']} | {_pct(e['rate'])} |")
    return "\n".join(lines) + "\n"


def bar_chart(summary: dict[str, Any]) -> bytes:
    """PNG bytes: success rate per gripper with its 95% interval (matplotlib, Agg)."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(summary["per_gripper"])
    entries = [summary["per_gripper"][g] for g in names]
    rates = np.array([e["rate"] for e in entries]) * 100
    ci = np.array([e["ci95"] for e in entries]).reshape(-1, 2) * 100
    has = np.array([e["trials"] > 0 for e in entries], bool)
    err = np.clip(np.stack([rates - ci[:, 0], ci[:, 1] - rates]), 0, None) * has
    labels = [f"{g}\n{e['successes']}/{e['trials']}" for g, e in zip(names, entries, strict=True)]
    fig, ax = plt.subplots(figsize=(1.6 + 1.4 * max(len(names), 1), 3.2), dpi=100)
    ax.bar(labels, rates, yerr=err, capsize=6, color="#4c78a8")
    ax.set_ylim(0, 100)
    ax.set_ylabel("success % (95% CI)")
    ax.set_title(
        f"{summary.get('policy')} / {summary.get('seeder')} "
        f"({summary.get('protocol', {}).get('name')})",
        fontsize=9,
    )
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def write_report(summary: dict[str, Any], out: str | Path) -> dict[str, Path]:
    """Write report.json, report.md and report.png into ``out`` (each atomically)."""
    out = Path(out)
    return {
        "json": write_json(out / REPORT_JSON, summary),
        "markdown": write_text(out / REPORT_MD, markdown(summary)),
        "png": write_bytes(out / REPORT_PNG, bar_chart(summary)),
    }
