"""`seededgrasp eval-language` killed (SIGKILL: no clean-up) mid-run, then rerun: the same
records and summary as an uninterrupted run (issue 16), nothing half-written."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

PROMPTS = {
    "prompts": [
        {"target": "p01_red_box", "kind": "easy", "text": "the red box"},
        {"target": "p05_white_mug", "kind": "difficult", "text": "the mug"},
    ]
}
KEYS = ("prompt", "scene", "target", "recognised", "success", "failure", "seed_object")


def _records(out):
    recs = [json.loads(p.read_text()) for p in sorted((out / "records").glob("*.json"))]
    return [tuple(r.get(k) for k in KEYS) + (r["seed"]["index"],) for r in recs]


@pytest.mark.slow
def test_sigkill_then_rerun_gives_the_uninterrupted_records(tmp_path):
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    prompts = tmp_path / "prompts.json"
    prompts.write_text(json.dumps(PROMPTS))

    def cmd(out):
        return [sys.executable, "-m", "seededgrasp.cli", "eval-language", "--prompts",
                str(prompts), "--objects", "procedural", "--distractors", "1", "2",
                "--scenes-per-prompt", "2", "--seeder", "oracle", "--policy", "canonical",
                "--out", str(out), "--json"]  # fmt: skip

    ref = tmp_path / "ref"
    r = subprocess.run(cmd(ref), env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "cut"
    p = subprocess.Popen(cmd(out), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 300
    while time.time() < deadline and p.poll() is None:  # the first record, then kill
        if (out / "records").is_dir() and any((out / "records").glob("*.json")):
            break
        time.sleep(0.02)
    assert p.poll() is None, "the run ended before the signal; give it more scenes"
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=60)
    assert not (out / "language.json").exists()
    assert 0 < len(_records(out)) < len(_records(ref))  # every record on disk is whole
    r = subprocess.run(cmd(out), env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert _records(out) == _records(ref)
    a, b = (json.loads((d / "language.json").read_text()) for d in (ref, out))
    assert {k: a[k] for k in ("easy", "difficult", "overall")} == {
        k: b[k] for k in ("easy", "difficult", "overall")
    }
