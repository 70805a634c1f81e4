"""Spawned pools give each worker its share of the cores for math threads."""

from __future__ import annotations

import os

from seededgrasp.parallel import process_pool, threads_per_worker


def _threads(_: int) -> tuple[str | None, int]:
    import torch

    return os.environ.get("OMP_NUM_THREADS"), torch.get_num_threads()


def test_threads_per_worker_splits_the_cores():
    assert threads_per_worker(1, cores=16) == 16
    assert threads_per_worker(4, cores=16) == 4
    assert threads_per_worker(3, cores=2) == 1  # never 0
    assert threads_per_worker(2) >= 1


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
