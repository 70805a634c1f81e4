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
import signal
import sys
import time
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


def math_threads() -> int:
    """Threads this process's numeric work may use: ``OMP_NUM_THREADS`` when set (a pool
    worker's share, or the user's choice), else every core."""
    try:
        return max(1, int(os.environ.get("OMP_NUM_THREADS", "")))
    except ValueError:
        return threads_per_worker(1)


def _die_with_parent() -> None:
    """Linux: the kernel sends this process SIGTERM when its parent dies (even by SIGKILL)."""
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass


class _Terminated(SystemExit):
    """SIGTERM in a worker: unwinds the running task, so its atomic writes remove their temp
    files (a SystemExit, so an idle worker exits without a traceback)."""


# Repeats of the first SIGTERM within this many seconds are echoes of it (the pool's
# manager terminates the other workers again once one has exited, and the kernel sends
# PDEATHSIG when the parent exits): ignored, so the unwinding and the finalizers finish.
SIGTERM_ECHO_S = 2.0
_first_sigterm: float | None = None


def _on_sigterm(signum: int, frame: object) -> None:
    global _first_sigterm
    now = time.monotonic()
    if _first_sigterm is None:
        _first_sigterm = now
        raise _Terminated(128 + signum)
    if now - _first_sigterm >= SIGTERM_ECHO_S:
        os._exit(128 + signum)  # a later SIGTERM kills at once


def _call(fn, /, *args, **kwargs):
    """A task in a worker; after a SIGTERM has unwound it, the worker exits (the pool's
    loop would otherwise report the task and wait for the next one)."""
    try:
        return fn(*args, **kwargs)
    except _Terminated as stop:
        # os._exit skips the finalizers that unlink this process's semaphores (a zarr
        # codec's lock): run them first, or the parent's exit reports them "leaked"
        from multiprocessing import util

        util._run_finalizers(0)
        os._exit(int(stop.code))


def _init_worker(threads: int) -> None:
    # a user's OMP_NUM_THREADS wins and also fills the unset others (torch follows MKL's)
    n = os.environ.get("OMP_NUM_THREADS") or str(threads)
    for var in THREAD_VARS:
        os.environ.setdefault(var, n)
    _die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    signal.signal(signal.SIGTERM, _on_sigterm)


class Pool(ProcessPoolExecutor):
    """A spawn pool that stops its workers at once when its ``with`` block ends in an
    exception (Ctrl-C, SIGTERM turned into KeyboardInterrupt, an error): queued tasks are
    cancelled and running ones stopped by SIGTERM, which unwinds them (their atomic writes
    remove their temp files) before the worker exits; nothing half-written is left and a
    rerun redoes them."""

    def submit(self, fn, /, *args, **kwargs):
        return super().submit(_call, fn, *args, **kwargs)

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            return super().__exit__(exc_type, exc, tb)
        self.stop()
        return False

    def stop(self) -> None:
        procs = list((getattr(self, "_processes", None) or {}).values())
        self.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(timeout=5)


def process_pool(workers: int) -> Pool:
    """A process pool of ``workers`` spawned (never forked) processes that die with their
    parent and stop when its ``with`` block is interrupted."""
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    return Pool(
        max_workers=workers,
        mp_context=mp.get_context("spawn"),
        initializer=_init_worker,
        initargs=(threads_per_worker(workers),),
    )
