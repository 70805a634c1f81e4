"""``seededgrasp eval-retest``: how repeatable is the lift test, and what does that leave
for a ranker?

Every sample of an every-sample eval folder (``seededgrasp eval --every-sample``) is
lift-tested again (in the scene's world, built once per scene as eval does), once per
``shift``: with its palm moved by that distance (m) in a seeded random direction (0: the
same grasp again). One record per
(gripper, scene) under ``out/records/``, written atomically, so a rerun resumes. The summary
per gripper:

- ``agree``: per shift, the share of samples whose retest has the first test's outcome;
- ``flaky``: the share of samples whose tests do not all agree;
- ``pass_at_k``: trials with at least one sample that lifted in the first test;
- ``robust_pass_at_k``: trials with a sample that lifted in the first test and in every
  retest (a ranker that finds such samples reaches at least this);
- ``informed_top1``: the first-test success of the sample a ranker would pick if it knew
  each sample's rate over the moved retests (shift > 0; all retests when none is moved;
  ties: the earlier sample). The pick never sees the first test or an exact repeat of it,
  so this is what knowing how well each grasp holds is worth, given the lift test's
  noise.

``seededgrasp verifier evaluate --retests DIR`` sets a verifier's top-1 beside it and says
what its picks are (:func:`pick_kinds`: lifted in every test, flaky, or in none).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.io import save_config, write_json
from seededgrasp.rng import rng_for
from seededgrasp.sim import check_resume

RECORDS_DIR = "records"
SUMMARY = "retest.json"


@dataclass
class RetestConfig:
    """Lift-test every sample of an every-sample eval folder again, as is and moved."""

    records: Path
    """A `seededgrasp eval --every-sample` folder (its config.json says how it was tested)."""
    out: Path
    """Folder for the retest records and retest.json (rerun the same command to resume)."""
    shifts: tuple[float, ...] = (0.0, 1e-6, 1e-6, 1e-3, 1e-3)
    """One retest per entry: the palm moved this far (m) in a random direction (0: as is)."""
    gripper: str = "all"
    """A gripper name or all of the folder's."""
    max_scenes: int | None = None
    """Scenes per gripper (the first in name order; default: all)."""
    seed: int = 0
    workers: int = 1
    json: bool = False

    def __post_init__(self) -> None:
        self.records, self.out = Path(self.records), Path(self.out)
        check(len(self.shifts) >= 1, "--shifts needs at least one distance (m)")
        check(
            all(np.isfinite(s) and s >= 0 for s in self.shifts),
            f"--shifts must be finite distances >= 0 (m), got {list(self.shifts)}",
        )
        check(self.workers >= 1, f"--workers must be >= 1, got {self.workers}")
        check(
            self.max_scenes is None or self.max_scenes >= 1,
            f"--max-scenes must be >= 1, got {self.max_scenes}",
        )


def saved_config(folder: Path, what: str, make: str) -> dict[str, Any]:
    """The config saved in ``folder`` (one-line error naming the command that makes one)."""
    try:
        return json.loads((Path(folder) / "config.json").read_text())["config"]
    except (OSError, ValueError, KeyError):
        raise SeededGraspError(
            f"{folder} is not {what} (no readable config.json); make one with `{make}`"
        ) from None


def source_config(folder: Path) -> dict[str, Any]:
    """The eval config of an every-sample folder (one-line error for any other folder)."""
    cfg = saved_config(folder, "an eval folder", "seededgrasp eval --every-sample --out DIR")
    check(
        bool(cfg.get("every_sample")),
        f"{folder} was not evaluated with --every-sample: its records hold one grasp per "
        "trial; rerun `seededgrasp eval` with --every-sample",
    )
    return cfg


def saved_protocol(src: dict[str, Any]):
    """The protocol an eval folder's config.json (``src``) tested with, lift settings too."""
    from seededgrasp.evaluation.config import DisturbanceConfig, LiftConfig
    from seededgrasp.evaluation.protocols import make_protocol

    def build(cls, d):
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in (d or {}).items()})

    lift = build(LiftConfig, src.get("lift"))
    return make_protocol(
        src.get("protocol", "lift"), lift, build(DisturbanceConfig, src.get("disturbance"))
    )


def record_files(records: Path, gripper: str, max_scenes: int | None) -> list[Path]:
    """An eval folder's record files, in name order: every gripper's or ``gripper``'s, the
    first ``max_scenes`` scenes of each (all when None)."""
    root = records / RECORDS_DIR
    grippers = sorted(p.name for p in root.iterdir() if p.is_dir()) if root.is_dir() else []
    if gripper != "all":
        check(
            gripper in grippers,
            f"{records} has no records of {gripper}; it has {', '.join(grippers) or 'none'}",
        )
        grippers = [gripper]
    files = [f for g in grippers for f in sorted(root.glob(f"{g}/*/*.json"))[:max_scenes]]
    check(bool(files), f"{records} has no records to test")
    return files


def plan(cfg: RetestConfig) -> list[Path]:
    """The source record files to retest, in name order (per gripper: ``max_scenes``)."""
    return record_files(cfg.records, cfg.gripper, cfg.max_scenes)


def retest_record(cfg: RetestConfig, src: Path) -> Path:
    """Retest one (gripper, scene) record's samples; writes and returns its retest record."""
    from seededgrasp.grasps.world import Grasp, HandWorld
    from seededgrasp.scenes import load

    gripper, split, scene_name = src.parent.parent.name, src.parent.name, src.stem
    dst = cfg.out / RECORDS_DIR / gripper / split / src.name
    if dst.is_file():
        return dst
    source = source_config(cfg.records)
    rec = json.loads(src.read_text())
    trials = [t for t in rec.get("trials", []) if t.get("samples")]
    out: list[dict[str, Any]] = []
    if trials:
        scene = load(Path(source["data"]) / "scenes" / split / f"{scene_name}.npz")
        world, protocol = HandWorld(scene, gripper, scene.object_set()), saved_protocol(source)
        for t in trials:
            samples = []
            for i, s in enumerate(t["samples"]):
                g = s["grasp"]
                rng = rng_for(cfg.seed, "retest", split, scene_name, gripper, t["trial"], i)
                tests = []
                for d in cfg.shifts:
                    v = rng.normal(size=3)
                    palm = np.asarray(g["palm_pos"], np.float64) + d * v / np.linalg.norm(v)
                    grasp = Grasp(palm, np.asarray(g["quat"], np.float64), np.asarray(g["joints"]))
                    tests.append(bool(protocol.run(world, grasp, int(t["target"])).success))
                samples.append({"success": bool(s["success"]), "retests": tests})
            out.append({"trial": t["trial"], "samples": samples})
    write_json(dst, {"gripper": gripper, "split": split, "scene": scene_name, "trials": out})
    return dst


def each_record(cfg: Any, files: list[Path], record, desc: str, progress: bool) -> list[Path]:
    """``record(cfg, f)`` for every source record file (in a pool of ``cfg.workers``), with
    a progress bar; the written records' paths under ``cfg.out``, in ``files``' order."""
    from functools import partial

    from tqdm import tqdm

    from seededgrasp.parallel import process_pool

    bar = tqdm(total=len(files), desc=desc, unit="scene", disable=not progress)
    if cfg.workers == 1:
        for f in files:
            record(cfg, f)
            bar.update()
    else:
        with process_pool(min(cfg.workers, len(files))) as pool:
            for _ in pool.map(partial(record, cfg), files):
                bar.update()
    bar.close()
    return [cfg.out / RECORDS_DIR / f.relative_to(cfg.records / RECORDS_DIR) for f in files]


def retest(cfg: RetestConfig, progress: bool = True) -> dict[str, Any]:
    """Retest every planned record (resumable), then summarize into ``out/retest.json``."""
    source_config(cfg.records)
    files = plan(cfg)
    check_resume(cfg, cfg.out, "a retest", only=("records", "shifts", "seed"))
    cfg.out.mkdir(parents=True, exist_ok=True)
    save_config(cfg, cfg.out)
    results = each_record(cfg, files, retest_record, "retest", progress)
    summary = summarize(cfg, results)
    write_json(cfg.out / SUMMARY, summary)
    return summary


@dataclass
class RetestTrials:
    """One gripper's retested trials, in the source folder's order: the first outcome of
    each sample (K,) and its retests (K, R)."""

    first: list[np.ndarray] = field(default_factory=list)
    again: list[np.ndarray] = field(default_factory=list)
    keys: list[tuple[str, int]] = field(default_factory=list)  # (scene, trial)
    shifts: tuple[float, ...] = ()

    def informed_picks(self) -> list[int]:
        """Per trial, :func:`informed_pick` over the moved retests (all when none moved)."""
        moved = np.asarray(self.shifts) > 0
        cols = moved if moved.any() else np.ones(len(self.shifts), bool)
        return [informed_pick(a[:, cols]) for a in self.again]


def read_trials(results: list[Path], shifts: tuple[float, ...]) -> dict[str, RetestTrials]:
    """Retest records (made with ``shifts``) -> their trials per gripper."""
    by: dict[str, RetestTrials] = {}
    for path in results:
        rec = json.loads(path.read_text())
        tr = by.setdefault(rec["gripper"], RetestTrials(shifts=tuple(shifts)))
        for t in rec["trials"]:
            tr.first.append(np.array([s["success"] for s in t["samples"]], bool))
            tr.again.append(
                np.array([s["retests"] for s in t["samples"]], bool).reshape(len(t["samples"]), -1)
            )
            tr.keys.append((rec["scene"], int(t["trial"])))
    return by


def read_folder(out: Path) -> tuple[Path, dict[str, RetestTrials]]:
    """A retest folder -> the every-sample folder it retested and its trials per gripper."""
    cfg = saved_config(out, "a retest folder", "seededgrasp eval-retest --records DIR --out OUT")
    files = sorted((Path(out) / RECORDS_DIR).glob("*/*/*.json"))
    return Path(cfg["records"]), read_trials(files, tuple(cfg["shifts"]))


def informed_pick(again: np.ndarray) -> int:
    """The sample with the highest retest rate (K, R) -> index (the earlier one on ties)."""
    return int(np.argmax(again.mean(axis=1)))


def pick_kinds(tr: RetestTrials, picks: list[int]) -> dict[str, int]:
    """How many of the picked samples (one per trial) lifted in every test, in some, in none."""
    kinds = {"robust": 0, "flaky": 0, "fails": 0}
    for f, a, p in zip(tr.first, tr.again, picks, strict=True):
        tests = np.r_[f[p], a[p]]
        kinds["robust" if tests.all() else "fails" if not tests.any() else "flaky"] += 1
    return kinds


def summarize(cfg: RetestConfig, results: list[Path]) -> dict[str, Any]:
    """Per gripper: agreement per shift, flaky share, pass@K and the informed top-1."""
    per = {}
    for g, tr in sorted(read_trials(results, cfg.shifts).items()):
        if not tr.first:
            continue
        first, again = np.concatenate(tr.first), np.concatenate(tr.again)  # (S,), (S, R)
        tests = np.concatenate([first[:, None], again], axis=1)
        pairs = list(zip(tr.first, tr.again, strict=True))
        per[g] = {
            "trials": len(tr.first),
            "samples": int(len(first)),
            "success": float(first.mean()),
            "agree": [float(x) for x in (again == first[:, None]).mean(axis=0)],
            "flaky": float(np.mean(tests.any(axis=1) & ~tests.all(axis=1))),
            "pass_at_k": float(np.mean([f.any() for f in tr.first])),
            "robust_pass_at_k": float(np.mean([(a.all(axis=1) & f).any() for f, a in pairs])),
            "informed_top1": float(
                np.mean([f[p] for f, p in zip(tr.first, tr.informed_picks(), strict=True)])
            ),
        }
    return {"records": str(cfg.records), "shifts": list(cfg.shifts), "per_gripper": per}


def markdown(summary: dict[str, Any]) -> str:
    """The summary as a table (one row per gripper)."""
    shifts = ", ".join(f"{1e3 * s:g} mm" for s in summary["shifts"])
    lines = [
        f"Retests of `{summary['records']}` (palm moved by: {shifts}).",
        "",
        "| gripper | trials | samples | lift % | agree % per retest | flaky % | pass@K % | "
        "robust pass@K % | informed top-1 % |",
        "|---|---:|---:|---:|---|---:|---:|---:|---:|",
    ]
    for g, r in summary["per_gripper"].items():
        agree = " / ".join(f"{100 * a:.1f}" for a in r["agree"])
        lines.append(
            f"| {g} | {r['trials']} | {r['samples']} | {100 * r['success']:.1f} | {agree} | "
            f"{100 * r['flaky']:.1f} | {100 * r['pass_at_k']:.1f} | "
            f"{100 * r['robust_pass_at_k']:.1f} | {100 * r['informed_top1']:.1f} |"
        )
    return "\n".join(lines)
