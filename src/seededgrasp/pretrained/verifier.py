"""The shipped verifier: found beside the default model, used only with its own generator.

Order: ``$SEEDEDGRASP_VERIFIER`` (a file, or ``none`` to turn it off), the file packaged
here (checked against ``verifier.json``: size, SHA-256, and the SHA-256 of the generator it
was trained for), the user cache when it matches the pin. A verifier pinned to another
generator is not used (the predict ranking falls back to the geometric cost).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from seededgrasp.errors import SeededGraspError
from seededgrasp.io import sha256_file
from seededgrasp.pretrained import default as dm

VERIFIER_ENV = "SEEDEDGRASP_VERIFIER"
PIN_NAME = "verifier.json"


def load_verifier_pin(path: str | os.PathLike | None = None) -> dict | None:
    """The verifier pin (``file``, ``size``, ``sha256``, ``generator_sha256``), None if none."""
    p = Path(path or dm.HERE / PIN_NAME)
    return json.loads(p.read_text()) if p.is_file() else None


def default_verifier(generator_sha256: str, packaged_dir: Path | None = None) -> Path | None:
    """Path of the verifier for the generator with this SHA-256, or None (no verifier)."""
    env = os.environ.get(VERIFIER_ENV)
    if env:
        if env.strip().lower() == "none":
            return None
        path = Path(env).expanduser()
        if not path.is_file():
            raise SeededGraspError(
                f"{VERIFIER_ENV}={env} is not a file; point it at a verifier.pt "
                "(`seededgrasp verifier train`), set it to none, or unset it"
            )
        return path
    here = Path(packaged_dir or dm.HERE)
    pin = load_verifier_pin(here / PIN_NAME)
    if pin is None or pin.get("generator_sha256") != generator_sha256:
        return None
    for candidate in (here / pin["file"], dm.cache_dir() / pin["file"]):
        if not candidate.is_file():
            continue
        if candidate.stat().st_size > dm.MAX_PACKAGED_BYTES:
            raise SeededGraspError(f"verifier {candidate} is over 25 MB; reinstall the package")
        size_ok = candidate.stat().st_size == pin.get("size")
        if size_ok and sha256_file(candidate) == pin.get("sha256"):
            return candidate
        if candidate.parent == here:
            raise SeededGraspError(
                f"packaged verifier {candidate} does not match the SHA-256/size in "
                f"{PIN_NAME}; reinstall the package"
            )
    return None
