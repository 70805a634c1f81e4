"""`scenes generate --workers 2` stopped with SIGTERM: it exits at once, its workers with
it, no half-written scene is visible, and a rerun finishes the same set."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time


def _children(pid: int) -> list[int]:
    out = []
    for task in os.listdir(f"/proc/{pid}/task"):
        with open(f"/proc/{pid}/task/{task}/children") as fh:
            out += [int(x) for x in fh.read().split()]
    return out


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


def test_sigterm_stops_the_workers_and_a_rerun_finishes(tmp_path):
    out = tmp_path / "scenes"
    cmd = [sys.executable, "-m", "seededgrasp.cli", "scenes", "generate", "--out", str(out)]
    cmd += ["--count", "8", "--objects", "procedural", "--workers", "2", "--seed", "5"]
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    workers: list[int] = []
    while time.time() < deadline and p.poll() is None:  # wait for the first scene
        workers = workers or [c for c in _children(p.pid) if _alive(c)]
        if out.is_dir() and any(f.suffix == ".npz" for f in out.iterdir()):
            break
        time.sleep(0.1)
    assert p.poll() is None, "generated all scenes before the signal; make the job longer"
    workers = [c for c in _children(p.pid) if _alive(c)] or workers
    p.send_signal(signal.SIGTERM)
    p.wait(timeout=30)
    _, err = p.communicate()
    assert p.returncode == 130, err
    assert "Traceback" not in err
    time.sleep(1)
    assert not [w for w in workers if _alive(w)]  # no worker goes on
    done = sorted(f.name for f in out.iterdir() if f.suffix == ".npz")
    assert len(done) < 8
    assert not [f for f in out.iterdir() if f.name.startswith(".")]  # nothing half-written
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert len([f for f in out.iterdir() if f.suffix == ".npz"]) == 8
