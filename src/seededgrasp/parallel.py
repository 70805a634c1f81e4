"""Process pools that use the ``spawn`` start method, with one core's share of threads each.

A forked worker hangs once the parent has created a MuJoCo renderer (EGL context), so
every pool in the project is made here. Each worker gets ``cores // workers`` math-library
threads (``OMP_NUM_THREADS`` / ``MKL_NUM_THREADS``, unless the user set them): K workers
each running torch on every core oversubscribe the machine, and a K=1 model call in an
evaluation worker measured 1.5 s instead of 0.07 s.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from concurrent.futures import ProcessPoolExecutor

THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


def threads_per_worker(workers: int, cores: int | None = None) -> int:
    """Math threads for each of ``workers`` processes sharing ``cores`` (>= 1)."""
    if cores is None:
        cores = (
            len(os.sched_getaffinity(0))
            if hasattr(os, "sched_getaffinity")
            else os.cpu_count() or 1
        )
    return max(1, cores // max(1, workers))


def _init_worker(threads: int) -> None:
    # a user's OMP_NUM_THREADS wins and also fills the unset others (torch follows MKL's)
    n = os.environ.get("OMP_NUM_THREADS") or str(threads)
    for var in THREAD_VARS:
        os.environ.setdefault(var, n)


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A process pool of ``workers`` spawned (never forked) processes."""
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    return ProcessPoolExecutor(
        max_workers=workers,
        mp_context=mp.get_context("spawn"),
        initializer=_init_worker,
        initargs=(threads_per_worker(workers),),
    )
