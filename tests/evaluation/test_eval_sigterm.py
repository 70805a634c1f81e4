"""`seededgrasp eval` stopped with SIGTERM (exit 130) or SIGKILL (no clean-up at all) mid-run:
no half-written record, and a rerun ends with exactly the trials of an uninterrupted run
(issue 16: killed at any point and rerun, the same outputs)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest


def _trials(out):
    recs = [
        r
        for p in sorted((out / "records").rglob("*.json"))
        for r in json.loads(p.read_text()).get("trials", [])
    ]
    keys = ("scene", "trial", "object", "success", "failure")
    return sorted(tuple(r[k] for k in keys) for r in recs)


def _timeless(rep):
    """Per-gripper figures without the wall-clock ones (they differ between runs)."""
    return {
        g: {k: v for k, v in e.items() if "seconds" not in k} for g, e in rep["per_gripper"].items()
    }


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_killed_then_rerun_gives_the_uninterrupted_trials(mini_data, tmp_path, sig):
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))

    def cmd(out):
        return [sys.executable, "-m", "seededgrasp.cli", "eval", "--data", str(mini_data),
                "--policy", "ground-truth", "--trials-per-scene", "8", "--workers", "1",
                "--out", str(out), "--json"]  # fmt: skip

    ref = tmp_path / "ref"
    r = subprocess.run(cmd(ref), env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "cut"
    p = subprocess.Popen(
        cmd(out), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.time() + 300
    while time.time() < deadline and p.poll() is None:  # the first scene's record, then stop
        if (out / "records").is_dir() and any((out / "records").rglob("scene_*.json")):
            break
        time.sleep(0.02)
    assert p.poll() is None, "the eval ended before the signal; make its jobs longer"
    p.send_signal(sig)
    p.wait(timeout=60)
    _, err = p.communicate()
    assert p.returncode == (130 if sig == signal.SIGTERM else -signal.SIGKILL), err
    assert "Traceback" not in err
    assert not (out / "report.json").exists()
    for f in (out / "records").rglob("*"):  # every record whole (a killed write: a .tmp only)
        if f.suffix == ".json":
            assert json.loads(f.read_text())["status"] == "done"
        elif sig == signal.SIGTERM:
            assert not f.name.startswith("."), f"temp file left: {f}"
    assert len(_trials(out)) < len(_trials(ref))
    r = subprocess.run(cmd(out), env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert _trials(out) == _trials(ref)
    a, b = (json.loads((d / "report.json").read_text()) for d in (ref, out))
    assert _timeless(a) == _timeless(b) and a["failures"] == b["failures"]
