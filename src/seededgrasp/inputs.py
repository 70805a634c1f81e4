"""Predicates for user input that several readers share: plain names and finite numbers.

One rule each, so a gripper, an object id and an MGG file's names are refused alike.
"""

from __future__ import annotations

import math
import re

PLAIN_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")
"""A gripper name or object id: it names files and folders (``midair/<gripper>/<object>``)
and is typed after flags, so letters, digits, ``_ - .``, starting with a letter or digit:
no path separator, no ``..``, no leading ``-`` read as a flag, no hidden ``.`` file."""

PLAIN_NAME_RULE = "use only letters, digits, '_', '-' and '.', starting with a letter or digit"
""":data:`PLAIN_NAME` in words, for messages."""


def is_plain_name(value: object) -> bool:
    """``value`` is a string matching :data:`PLAIN_NAME`."""
    return isinstance(value, str) and PLAIN_NAME.fullmatch(value) is not None


def is_number(value: object) -> bool:
    """A finite int or float (a JSON number), not a bool, NaN or infinity."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
