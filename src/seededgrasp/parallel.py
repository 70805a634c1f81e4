"""Process pools that use the ``spawn`` start method.

A forked worker hangs once the parent has created a MuJoCo renderer (EGL context), so
every pool in the project is made here.
"""

from __future__ import annotations

import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A process pool of ``workers`` spawned (never forked) processes."""
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    return ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"))
