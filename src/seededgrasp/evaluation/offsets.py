"""``seededgrasp eval-offsets``: is a generator's pose biased, or only imprecise?

The grasp of every trial of an eval folder (what it scored: one raw sample, or what
predict returned) is lift-tested again, once per move, in the scene's world as eval builds
it: with the palm moved ``back`` metres along the hand's approach axis (positive: away
from the object; negative: in), and turned ``yaw`` degrees about that axis through the
palm point, moved ``side`` metres across the approach (along each of the hand's other two
axes, ``u`` and ``v``: the first and second in x, y, z order), and with the fingers moved
``open`` of the way toward the gripper's open joints (negative: toward its closed joints;
the palm kept): are the joints, not the pose, off? If some move lifts more often
than the grasps as they are, the poses have a bias that a shift of the training targets
(``--target-backoff``, ``--target-open``) would remove; if every move lifts less, what
fails is per-sample imprecision. One record per (gripper, scene) under ``out/records/``,
written atomically, so a rerun resumes; ``out/offsets.json`` has, per gripper and move,
the trials, successes, rate with its 95 % interval and the failures, and for each move the
trials it gains and loses against the grasps as they are, with the exact McNemar p (the
same trials, paired).
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from seededgrasp.errors import check
from seededgrasp.evaluation.retest import (
    RECORDS_DIR,
    each_record,
    record_files,
    saved_config,
    saved_protocol,
)
from seededgrasp.evaluation.stats import mcnemar_exact, wilson_interval
from seededgrasp.io import save_config, write_json
from seededgrasp.sim import check_resume

SUMMARY = "offsets.json"
AS_IS = "as is"


@dataclass
class OffsetsConfig:
    """Lift-test the grasps of an eval folder again, moved along and turned about their
    approach axis."""

    records: Path
    """A `seededgrasp eval` folder (its config.json says how it was tested)."""
    out: Path
    """Folder for the records and offsets.json (rerun the same command to resume)."""
    back: tuple[float, ...] = (-0.005, 0.005, 0.01, 0.02)
    """Palm moves along the approach axis (m; > 0 backs the hand off, < 0 pushes it in)."""
    yaw: tuple[float, ...] = (-20.0, -10.0, 10.0, 20.0)
    """Turns about the approach axis through the palm point (degrees)."""
    side: tuple[float, ...] = ()
    """Palm moves across the approach (m), along each of the hand's other two axes (u, v)."""
    open: tuple[float, ...] = ()
    """Finger moves as a fraction of the way toward the gripper's open joints (0 to 1; -1 to 0:
    toward its closed joints; the palm stays): the joints' counterpart of --back."""
    gripper: str = "all"
    """A gripper name or all of the folder's."""
    max_scenes: int | None = None
    """Scenes per gripper (the first in name order; default: all)."""
    workers: int = 1
    json: bool = False

    def __post_init__(self) -> None:
        self.records, self.out = Path(self.records), Path(self.out)
        self.back = tuple(float(v) for v in self.back)
        self.yaw = tuple(float(v) for v in self.yaw)
        self.side = tuple(float(v) for v in self.side)
        self.open = tuple(float(v) for v in self.open)
        check(
            bool(self.back or self.yaw or self.side or self.open),
            "give at least one --back (m), --yaw (degrees), --side (m) or --open (fraction)",
        )
        check(
            all(np.isfinite(v) for v in self.back + self.yaw + self.side),
            "--back, --yaw and --side must be finite numbers, got "
            f"{list(self.back)}, {list(self.yaw)} and {list(self.side)}",
        )
        check(
            all(-1.0 <= v <= 1.0 for v in self.open),
            "--open takes fractions in [-1, 1] (> 0 toward the open joints, < 0 toward the "
            f"closed ones), got {list(self.open)}",
        )
        check(self.workers >= 1, f"--workers must be >= 1, got {self.workers}")
        check(
            self.max_scenes is None or self.max_scenes >= 1,
            f"--max-scenes must be >= 1, got {self.max_scenes}",
        )

    @property
    def moves(self) -> list[str]:
        """The moves' names, in test order: ``back 5 mm``, ``yaw -10 deg``, ``side u 5 mm``,
        ``open 0.25``."""
        return (
            [f"back {1e3 * d:g} mm" for d in self.back]
            + [f"yaw {a:g} deg" for a in self.yaw]
            + [f"side {ax} {1e3 * d:g} mm" for d in self.side for ax in "uv"]
            + [f"open {f:g}" for f in self.open]
        )


def side_axes(approach_axis: np.ndarray) -> str:
    """The hand's two axes across the approach, u then v (``"xz"`` for an approach along
    y): every gripper's approach runs along one hand axis."""
    along = int(np.argmax(np.abs(np.asarray(approach_axis, np.float64))))
    return "xyz".replace("xyz"[along], "")


def moved_grasps(
    palm: np.ndarray, rot: np.ndarray, joints: np.ndarray, hand: Any, cfg: OffsetsConfig
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The palm (3,), world-from-hand rotation (3, 3) and joints after each move of ``cfg``
    (``hand``: its ``approach_axis``, ``open_joints`` and ``closed_joints``): the same
    ``joints`` object for a pose move, the same palm and rotation for a finger one."""
    from scipy.spatial.transform import Rotation

    a = rot @ np.asarray(hand.approach_axis, np.float64)  # unit, toward the object
    out = [(palm - d * a, rot, joints) for d in cfg.back]
    for deg in cfg.yaw:
        turn = Rotation.from_rotvec(np.deg2rad(deg) * a).as_matrix()
        out.append((palm, turn @ rot, joints))
    uv = ["xyz".index(c) for c in side_axes(hand.approach_axis)]
    out += [(palm + d * rot[:, i], rot, joints) for d in cfg.side for i in uv]
    for f in cfg.open:  # within the limits: both ends are
        end = np.asarray(hand.open_joints if f >= 0 else hand.closed_joints, np.float64)
        out.append((palm, rot, joints + abs(f) * (end - joints)))
    return out


def offsets_record(cfg: OffsetsConfig, src: Path) -> Path:
    """Test one (gripper, scene) record's grasps at every move; writes and returns its record."""
    from seededgrasp.geometry import quat_to_matrix
    from seededgrasp.grasps.world import Grasp, HandWorld
    from seededgrasp.grippers import load as load_gripper
    from seededgrasp.scenes import load

    gripper, split, scene_name = src.parent.parent.name, src.parent.name, src.stem
    dst = cfg.out / RECORDS_DIR / gripper / split / src.name
    if dst.is_file():
        return dst
    source = _source(cfg.records)
    trials = [t for t in json.loads(src.read_text()).get("trials", []) if t.get("grasp")]
    out: list[dict[str, Any]] = []
    if trials:
        scene = load(Path(source["data"]) / "scenes" / split / f"{scene_name}.npz")
        hand = load_gripper(gripper)
        world, protocol = HandWorld(scene, hand, scene.object_set()), saved_protocol(source)
        for t in trials:
            g = t["grasp"]
            palm, quat = np.asarray(g["palm_pos"], np.float64), np.asarray(g["quat"], np.float64)
            joints = np.asarray(g["joints"], np.float64)
            moved = []
            R0 = quat_to_matrix(quat)
            for p, R, q in moved_grasps(palm, R0, joints, hand, cfg):
                res = protocol.run(world, Grasp.from_rotation(p, R, q), int(t["target"]))
                moved.append(None if res.success else res.failure)
            as_is = None if t.get("success") else t.get("failure")
            out.append({"trial": t["trial"], "as_is": as_is, "moved": moved})
    write_json(dst, {"gripper": gripper, "split": split, "scene": scene_name, "trials": out})
    return dst


def _no_new_moves(old: dict[str, Any]) -> None:
    """A folder from before ``--side`` and ``--open`` made neither move."""
    old.setdefault("side", [])
    old.setdefault("open", [])


def _source(folder: Path) -> dict[str, Any]:
    return saved_config(folder, "an eval folder", "seededgrasp eval --out DIR")


def offsets(cfg: OffsetsConfig, progress: bool = True) -> dict[str, Any]:
    """Test every planned record at every move (resumable), then ``out/offsets.json``."""
    made = _made_by(_source(cfg.records))  # refuses a folder that is not an eval's
    files = record_files(cfg.records, cfg.gripper, cfg.max_scenes)
    only = ("records", "back", "yaw", "side", "open")
    check_resume(cfg, cfg.out, "offset tests", only=only, upgrade=_no_new_moves)
    cfg.out.mkdir(parents=True, exist_ok=True)
    save_config(cfg, cfg.out)
    results = each_record(cfg, files, offsets_record, "offsets", progress)
    summary = summarize(cfg, results, made)
    write_json(cfg.out / SUMMARY, summary)
    return summary


def _row(outcomes: list[str | None], as_is: list[str | None] | None = None) -> dict[str, Any]:
    """Rate, interval and failures of one move; against ``as_is`` (the same trials
    unmoved), the trials it gains and loses and the exact McNemar p."""
    n, ok = len(outcomes), sum(o is None for o in outcomes)
    row = {
        "trials": n,
        "successes": ok,
        "rate": ok / n,
        "ci95": list(wilson_interval(ok, n)),
        "failures": dict(sorted(Counter(o for o in outcomes if o is not None).items())),
    }
    if as_is is not None:
        pairs = list(zip(as_is, outcomes, strict=True))
        gained = sum(a is not None and m is None for a, m in pairs)
        lost = sum(a is None and m is not None for a, m in pairs)
        row.update(gained=gained, lost=lost, p_mcnemar=mcnemar_exact(gained, lost))
    return row


def summarize(cfg: OffsetsConfig, results: list[Path], made: dict[str, Any]) -> dict[str, Any]:
    """Per gripper and move (``as is`` first): trials, successes, rate, interval, failures,
    and the paired counts; ``made``: what made the trials (saved as ``source``);
    ``side_axes``: each gripper's hand axes u and v."""
    from seededgrasp.grippers import load as load_gripper

    by: dict[str, list[dict[str, Any]]] = {}
    for path in results:
        rec = json.loads(path.read_text())
        by.setdefault(rec["gripper"], []).extend(rec["trials"])
    per = {}
    for g, trials in sorted(by.items()):
        if trials:
            first = [t["as_is"] for t in trials]
            rows = {AS_IS: _row(first)}
            for i, name in enumerate(cfg.moves):
                rows[name] = _row([t["moved"][i] for t in trials], first)
            per[g] = rows
    return {
        "records": str(cfg.records),
        "source": made,
        "moves": [AS_IS, *cfg.moves],
        "side_axes": {g: side_axes(load_gripper(g).approach_axis) for g in per},
        "per_gripper": per,
    }


def _made_by(src: dict[str, Any]) -> dict[str, Any]:
    """What made the trials, from the eval's config.json (the generator's SHA-256 too):
    which model a bias belongs to."""
    keys = "policy checkpoint checkpoint_sha256 seeder targets samples refine seed".split()
    return {k: src.get(k) for k in keys}


def table(summary: dict[str, Any]) -> list[str]:
    """Lift % per gripper (rows) and move (columns), the best move in bold, and the best
    move against the grasps as they are: points, and the trials it gains and loses with
    McNemar's p (a summary written before the paired counts gives the points alone)."""
    moves = summary["moves"]
    lines = [
        "| gripper | trials | " + " | ".join(moves) + " | best move, against as is |",
        "|---|---:|" + "---:|" * len(moves) + "---|",
    ]
    for g, rows in summary["per_gripper"].items():
        best = max(moves, key=lambda m: rows[m]["rate"])
        top = rows[best]["rate"]
        cells = [
            f"**{100 * r['rate']:.1f}**" if r["rate"] == top else f"{100 * r['rate']:.1f}"
            for r in (rows[m] for m in moves)
        ]
        lines.append(
            f"| {g} | {rows[AS_IS]['trials']} | " + " | ".join(cells) + f" | {_gain(rows, best)} |"
        )
    return lines


def _gain(rows: dict[str, Any], best: str) -> str:
    if best == AS_IS:
        return AS_IS
    r = rows[best]
    text = f"{best}: {100 * (r['rate'] - rows[AS_IS]['rate']):+.1f} points"
    if "gained" in r:
        text += f" ({r['gained']} gained, {r['lost']} lost, p = {r['p_mcnemar']:.2g})"
    return text


def axes_note(summary: dict[str, Any]) -> list[str]:
    """The line naming each gripper's side axes u and v, when the summary has side moves."""
    axes = summary.get("side_axes") or {}
    if not axes or not any(m.startswith("side ") for m in summary.get("moves", [])):
        return []
    return ["Side axes (u, v): " + ", ".join(f"{g} {a[0]}, {a[1]}" for g, a in axes.items()) + "."]


def markdown(summary: dict[str, Any]) -> str:
    """The table under a line naming the records (what the command prints)."""
    head = (
        f"Grasps of `{summary['records']}` lift-tested again, moved (lift %; back: along the "
        "approach axis, away from the object; yaw: about it; side: across it, along the "
        "hand's axes u and v; open: the fingers that fraction of the way to the open joints, "
        "or to the closed ones when negative)."
    )
    note = axes_note(summary)
    return "\n".join([head, "", *table(summary), *([""] + note if note else [])])
