"""scripts/demo_runs.py: the table comes from each run's summary.json, and runs already
done are not run again (an interrupted collection resumes)."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("demo_runs", ROOT / "scripts" / "demo_runs.py")
demo_runs = importlib.util.module_from_spec(spec)
spec.loader.exec_module(demo_runs)


def _summary(out: Path, seed: int, success: bool) -> None:
    out.mkdir(parents=True)
    grasp = {"stage": "refined", "ranked_by": "verifier",
             "lift": {"success": success, "failure": None if success else "no_contact"}}  # fmt: skip
    s = {"target": {"id": f"obj{seed}"}, "seed_on_target": True, "success": success,
         "seed": {"seeder": "label:all-MiniLM-L6-v2"}, "grasps": [grasp]}  # fmt: skip
    (out / "summary.json").write_text(json.dumps(s))


def test_collects_existing_summaries_without_running(tmp_path):
    for seed in range(3):
        _summary(tmp_path / "allegro" / f"s{seed}", seed, success=seed != 1)
    # an executable that cannot run: every run must come from its summary
    rc = demo_runs.main(["--out", str(tmp_path), "--grippers", "allegro", "--seeds", "3",
                         "--exe", str(tmp_path / "missing")])  # fmt: skip
    assert rc == 0
    d = json.loads((tmp_path / "demo_runs.json").read_text())
    (block,) = d["grippers"]
    assert block["gripper"] == "allegro" and block["seeder"] == "label"
    assert [r["success"] for r in block["runs"]] == [True, False, True]
    assert block["runs"][1]["failure"] == "no_contact" and block["runs"][2]["target"] == "obj2"


def test_a_failing_demo_stops_with_its_command(tmp_path):
    exe = tmp_path / "fake"
    exe.write_text("#!/bin/sh\nexit 3\n")
    exe.chmod(0o755)
    with pytest.raises(SystemExit, match="exited with 3"):
        demo_runs.main(["--out", str(tmp_path), "--grippers", "allegro", "--seeds", "1",
                        "--exe", str(exe)])  # fmt: skip
    assert not (tmp_path / "demo_runs.json").exists()
