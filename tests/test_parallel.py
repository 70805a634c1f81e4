"""Spawned pools give each worker its share of the cores for math threads."""

from __future__ import annotations

import os

import pytest

from seededgrasp.parallel import math_threads, process_pool, threads_per_worker


def _threads(_: int) -> tuple[str | None, int]:
    import torch

    return os.environ.get("OMP_NUM_THREADS"), torch.get_num_threads()


def test_threads_per_worker_splits_the_cores():
    assert threads_per_worker(1, cores=16) == 16
    assert threads_per_worker(4, cores=16) == 4
    assert threads_per_worker(3, cores=2) == 1  # never 0
    assert threads_per_worker(2) >= 1


def test_numeric_work_uses_the_threads_it_was_given(monkeypatch):
    """The cloud queries use a pool worker's share (OMP_NUM_THREADS), else every core."""
    monkeypatch.setenv("OMP_NUM_THREADS", "3")
    assert math_threads() == 3
    monkeypatch.delenv("OMP_NUM_THREADS")
    assert math_threads() == threads_per_worker(1)
    monkeypatch.setenv("OMP_NUM_THREADS", "many")  # not a number: every core, no error
    assert math_threads() == threads_per_worker(1)


def test_workers_get_their_share_and_torch_uses_it(monkeypatch):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    want = threads_per_worker(2)
    with process_pool(2) as pool:
        got = list(pool.map(_threads, range(2)))
    assert got == [(str(want), want)] * 2


def test_a_users_thread_setting_wins(monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    with process_pool(1) as pool:
        assert list(pool.map(_threads, [0])) == [("1", 1)]


def _pid_after_sleep(seconds: float) -> int:
    import time

    time.sleep(seconds)
    return os.getpid()


def _worker_pids(pool, n: int) -> list[int]:
    import time

    deadline = time.time() + 30
    while time.time() < deadline:
        procs = getattr(pool, "_processes", None) or {}
        if len(procs) >= n and all(p.pid for p in procs.values()):
            return [p.pid for p in procs.values()]
        time.sleep(0.05)
    raise AssertionError("workers did not start")


def _gone(pids: list[int], within: float) -> bool:
    import time

    deadline = time.time() + within
    while time.time() < deadline:
        alive = []
        for pid in pids:
            try:
                os.kill(pid, 0)
                with open(f"/proc/{pid}/stat") as fh:  # a zombie is dead too
                    if fh.read().split()[2] != "Z":
                        alive.append(pid)
            except (ProcessLookupError, FileNotFoundError):
                pass
        if not alive:
            return True
        time.sleep(0.1)
    return False


def test_an_interrupted_pool_kills_its_workers_at_once():
    import time

    t0 = time.time()
    try:
        with process_pool(2) as pool:
            futs = [pool.submit(_pid_after_sleep, 60) for _ in range(4)]
            pids = _worker_pids(pool, 2)
            raise KeyboardInterrupt
    except KeyboardInterrupt:
        pass
    assert _gone(pids, within=10)
    assert time.time() - t0 < 40  # not the 60 s the tasks would take
    import concurrent.futures

    # the running ones are failed by the pool's manager thread once it sees its workers gone
    # (asynchronously: under load it can take a moment after they are)
    concurrent.futures.wait(futs, timeout=10)
    assert all(f.cancelled() or f.done() for f in futs)


def test_workers_die_with_their_parent_even_on_sigkill(tmp_path):
    import signal
    import subprocess
    import sys

    script = tmp_path / "parent.py"
    script.write_text(
        "import sys, time\n"
        f"sys.path.insert(0, {os.path.dirname(__file__)!r})\n"
        "from seededgrasp.parallel import process_pool\n"
        "from test_parallel import _pid_after_sleep, _worker_pids\n"
        "pool = process_pool(2)\n"
        "futs = [pool.submit(_pid_after_sleep, 60) for _ in range(2)]\n"
        "print(*_worker_pids(pool, 2), flush=True)\n"
        "time.sleep(120)\n"
    )
    p = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    try:
        pids = [int(x) for x in p.stdout.readline().split()]
        assert len(pids) == 2
        p.send_signal(signal.SIGKILL)
        p.wait(timeout=10)
        assert _gone(pids, within=10)
    finally:
        p.kill()


def _lock_then_sleep(folder: str, seconds: float) -> int:
    """A task whose library made a semaphore (as zarr's codec does), says so, then sleeps
    until it is stopped."""
    import multiprocessing
    import time

    lock = multiprocessing.Lock()
    open(os.path.join(folder, f"started-{os.getpid()}"), "w").close()
    time.sleep(seconds)
    return int(lock.acquire())


def test_a_stopped_worker_leaves_no_leaked_semaphore(tmp_path):
    """A worker stopped mid-task unlinks its semaphores before it exits: the parent's exit
    prints no "resource_tracker: ... leaked semaphore objects" warning after Ctrl-C."""
    import subprocess
    import sys

    script = tmp_path / "parent.py"
    script.write_text(
        "import os, sys, time\n"
        f"sys.path.insert(0, {os.path.dirname(__file__)!r})\n"
        "from seededgrasp.parallel import process_pool\n"
        "from test_parallel import _lock_then_sleep\n"
        "if __name__ == '__main__':\n"
        f"    folder = {str(tmp_path)!r}\n"
        "    try:\n"
        "        with process_pool(2) as pool:\n"
        "            futs = [pool.submit(_lock_then_sleep, folder, 120) for _ in range(2)]\n"
        "            deadline = time.time() + 90  # both tasks hold their lock\n"
        "            while time.time() < deadline and sum(\n"
        "                n.startswith('started-') for n in os.listdir(folder)) < 2:\n"
        "                time.sleep(0.05)\n"
        "            raise KeyboardInterrupt\n"
        "    except KeyboardInterrupt:\n"
        "        print('interrupted', file=sys.stderr)\n"
    )
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=150)
    assert r.returncode == 0 and r.stderr.startswith("interrupted"), r.stderr
    assert sum(p.name.startswith("started-") for p in tmp_path.iterdir()) == 2
    assert "leaked" not in r.stderr, r.stderr


def _sleep_then_clean_up(folder: str, seconds: float) -> None:
    """A task whose unwinding takes a while (a slow ``finally``), as a cleanup may."""
    import time

    open(os.path.join(folder, f"started-{os.getpid()}"), "w").close()
    try:
        time.sleep(seconds)
    finally:
        time.sleep(0.5)
        open(os.path.join(folder, f"cleaned-{os.getpid()}"), "w").close()


def test_a_repeated_sigterm_lets_the_unwinding_finish(tmp_path):
    """A second SIGTERM soon after the first (the pool's manager sends one to the remaining
    workers once one has exited; the kernel another when the parent exits) is an echo: the
    worker's unwinding still runs to its end instead of being killed half-way."""
    import signal
    import time

    with pytest.raises(KeyboardInterrupt), process_pool(1) as pool:
        pool.submit(_sleep_then_clean_up, str(tmp_path), 60)
        deadline = time.time() + 60
        while time.time() < deadline and not any(tmp_path.glob("started-*")):
            time.sleep(0.05)
        (pid,) = list(pool._processes)
        os.kill(pid, signal.SIGTERM)
        time.sleep(0.1)  # inside the task's slow finally
        os.kill(pid, signal.SIGTERM)
        deadline = time.time() + 10
        while time.time() < deadline and not any(tmp_path.glob("cleaned-*")):
            time.sleep(0.05)
        raise KeyboardInterrupt
    assert [p.name for p in tmp_path.glob("cleaned-*")] == [f"cleaned-{pid}"]
