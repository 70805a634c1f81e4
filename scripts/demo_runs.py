"""Run `seededgrasp demo` on seeds 0..N-1 per gripper and collect how often it lifts.

The demo lift-tests what `predict` returns first (`--lift 1`). Every run's folder is kept
(`OUT/GRIPPER/sS`, its PNG, 3D view and summary.json); a run whose summary.json exists is
not run again, so an interrupted collection resumes. The collected table is written
atomically to `OUT/demo_runs.json`, the form `scripts/results.py --demo-runs` reads.

    python scripts/demo_runs.py --out demo_runs --grippers allegro franka_panda robotiq_3finger
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from seededgrasp.io import write_json

GRIPPERS = ("allegro", "franka_panda", "robotiq_3finger")


def run_one(exe: str, gripper: str, seed: int, out: Path) -> dict:
    """One demo run (skipped when its summary exists); the row the table keeps."""
    summary = out / "summary.json"
    if not summary.is_file():
        cmd = [exe, "demo", "--gripper", gripper, "--seed", str(seed), "--lift", "1"]
        rc = subprocess.run([*cmd, "--out", str(out)], stdout=subprocess.DEVNULL).returncode
        if rc:
            raise SystemExit(f"error: `{' '.join(cmd)}` exited with {rc} (its message is above)")
    s = json.loads(summary.read_text())
    top = s["grasps"][0]
    return {
        "seed": seed,
        "target": s["target"]["id"],
        "seed_on_target": bool(s["seed_on_target"]),
        "success": bool(s["success"]),
        "failure": top["lift"].get("failure"),
        "stage": top.get("stage"),
        "ranked_by": top.get("ranked_by"),
        "seeder": s["seed"]["seeder"],
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True, help="folder for the runs and the JSON")
    p.add_argument("--grippers", nargs="+", default=list(GRIPPERS), choices=GRIPPERS)
    p.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 per gripper")
    p.add_argument(
        "--exe",
        default=str(Path(sys.executable).with_name("seededgrasp")),
        help="the seededgrasp command (default: the one beside this Python)",
    )
    a = p.parse_args(argv)
    blocks = []
    for g in a.grippers:
        runs = []
        for seed in range(a.seeds):
            runs.append(run_one(a.exe, g, seed, a.out / g / f"s{seed}"))
            r = runs[-1]
            print(f"{g} seed {seed}: {r['target']} {'lifted' if r['success'] else r['failure']}")
        first = runs[0]
        blocks.append(
            {
                "gripper": g,
                "seeder": first["seeder"].split(":")[0],
                "stage": first["stage"],
                "ranked_by": first["ranked_by"],
                "command": f"seededgrasp demo --gripper {g} --seed S --lift 1 --out OUT/{g}/sS",
                "runs": runs,
            }
        )
        print(f"{g}: lifted {sum(r['success'] for r in runs)} of {len(runs)}")
    path = a.out / "demo_runs.json"
    write_json(path, {"grippers": blocks})
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
