"""SIGTERM stops a training run like Ctrl-C: a checkpoint at the step it reached, exit 130,
also when the sender keeps signalling while that checkpoint is written."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from seededgrasp.model.checkpoint import load_checkpoint


@pytest.mark.parametrize("signals", [1, 40], ids=["once", "burst"])
def test_sigterm_writes_a_checkpoint_and_exits(tmp_path, signals):
    run = tmp_path / "run"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "seededgrasp.cli",
            "train",
            "--data",
            "synthetic",
            "--out",
            str(run),
            "--steps",
            "100000",
            "--batch-size",
            "2",
            "--grasps-per-scene",
            "2",
            "--checkpoint-every",
            "100000",
            "--val-every",
            "0",
            "--no-progress",
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    metrics = run / "metrics.jsonl"
    deadline = time.time() + 600  # the synthetic split loads first (256 scenes)
    while time.time() < deadline and not (
        metrics.is_file() and len(metrics.read_text().splitlines()) >= 1
    ):
        time.sleep(0.2)
    assert proc.poll() is None, proc.communicate()
    assert metrics.is_file(), "training did not start in time"
    for _ in range(signals):  # a burst lands some signals inside the checkpoint's write
        proc.send_signal(signal.SIGTERM)
        time.sleep(0.002)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "interrupted" in err
    step = load_checkpoint(run)["step"]
    logged = [json.loads(x)["step"] for x in metrics.read_text().splitlines() if x.strip()]
    assert step >= max(logged) >= 10  # the checkpoint is where it stopped (logs every 10)
