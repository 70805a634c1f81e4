"""The shipped default model: where ``SeededGrasp.load()`` finds a checkpoint when given none.

See :func:`default_checkpoint` (order: ``$SEEDEDGRASP_MODEL``, the file packaged here, the
user cache, a pinned checksummed download) and ``default.json`` (the pin).
"""

from __future__ import annotations

from seededgrasp.pretrained.default import (
    ENV_VAR,
    URL_ENV,
    NoDefaultModel,
    Pin,
    default_checkpoint,
    find_default,
    load_pin,
)
from seededgrasp.pretrained.verifier import VERIFIER_ENV, default_verifier

__all__ = [
    "ENV_VAR",
    "URL_ENV",
    "NoDefaultModel",
    "Pin",
    "default_checkpoint",
    "find_default",
    "load_pin",
    "VERIFIER_ENV",
    "default_verifier",
]
