"""Deterministic random streams: every random step takes a seed."""

from __future__ import annotations

import hashlib

import numpy as np


def stable_hash(*parts: object) -> int:
    """A 64-bit hash of ``parts`` that is the same on every machine and Python run."""
    text = "\x1f".join(str(p) for p in parts).encode()
    return int.from_bytes(hashlib.sha256(text).digest()[:8], "little")


def rng_for(*parts: object) -> np.random.Generator:
    """A generator seeded from ``parts`` (e.g. ``(seed, object_id, gripper, index)``)."""
    return np.random.default_rng(np.random.SeedSequence(stable_hash(*parts)))
