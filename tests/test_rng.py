"""Seeded streams are reproducible and independent of process state."""

import subprocess
import sys

from seededgrasp.rng import rng_for, stable_hash


def test_same_parts_same_stream_other_parts_other_stream():
    a = rng_for(0, "mug", "allegro", 3).random(5)
    b = rng_for(0, "mug", "allegro", 3).random(5)
    c = rng_for(0, "mug", "allegro", 4).random(5)
    assert (a == b).all() and not (a == c).all()


def test_hash_is_stable_across_processes():
    code = "from seededgrasp.rng import stable_hash; print(stable_hash(1, 'x', 2.5))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert int(out.stdout) == stable_hash(1, "x", 2.5)
