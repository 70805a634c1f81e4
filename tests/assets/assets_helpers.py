"""Helpers shared by the asset tests (a unique module name: tests have no __init__.py)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from seededgrasp.assets import manifest as mf

SHARED = Path(__file__).resolve().parents[3] / "shared" / "assets"


def redirect(man: mf.Manifest, old: str, new: str) -> mf.Manifest:
    """The manifest with every source URL starting with ``old`` moved to ``new``."""
    entries = tuple(
        dataclasses.replace(e, source={**e.source, "url": new + e.source["url"][len(old) :]})
        if str(e.source.get("url", "")).startswith(old)
        else e
        for e in man.entries
    )
    return dataclasses.replace(man, entries=entries)


def files_under(root: Path) -> set[str]:
    """Every file below ``root`` (hidden temp files included), as relative POSIX paths."""
    return {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()}
