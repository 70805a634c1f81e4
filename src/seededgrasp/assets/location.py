"""Where the asset files (gripper URDFs + meshes, YCB objects) are found.

Order: ``$SEEDEDGRASP_ASSETS`` if set; else ``../shared/assets`` beside the project
(the project root, or the current directory); else the per-user cache
(``~/.cache/seededgrasp`` on Linux), which ``seededgrasp assets download`` fills.
"""

from __future__ import annotations

import os
from pathlib import Path

import platformdirs

from seededgrasp.errors import SeededGraspError

ENV_VAR = "SEEDEDGRASP_ASSETS"
PROJECT_ROOT = Path(__file__).resolve().parents[3]


def cache_dir() -> Path:
    """The per-user cache folder that ``assets download`` fills."""
    return Path(platformdirs.user_cache_dir("seededgrasp", appauthor=False))


def candidates() -> list[tuple[str, Path]]:
    """Every place looked at, in order, with the rule that gave it."""
    out: list[tuple[str, Path]] = []
    if os.environ.get(ENV_VAR):
        out.append((f"${ENV_VAR}", Path(os.environ[ENV_VAR]).expanduser()))
        return out
    if (PROJECT_ROOT / "pyproject.toml").exists():
        out.append(("beside the project", PROJECT_ROOT.parent / "shared" / "assets"))
    out.append(("beside the current directory", Path.cwd().parent / "shared" / "assets"))
    out.append(("user cache", cache_dir()))
    return out


def _looks_like_assets(path: Path) -> bool:
    return (path / "grippers").is_dir()


def find_root() -> Path | None:
    """The asset root, or None when no candidate holds assets."""
    for rule, path in candidates():
        if rule.startswith("$"):
            return path.resolve()
        if _looks_like_assets(path):
            return path.resolve()
    return None


def root() -> Path:
    """The asset root; raises with what to do when there is none."""
    found = find_root()
    if found is None:
        looked = "; ".join(f"{p} ({rule})" for rule, p in candidates())
        raise SeededGraspError(
            f"no asset root found (looked at: {looked}); run `seededgrasp assets download` "
            f"or set {ENV_VAR} to a folder with grippers/ and objects/"
        )
    if not found.is_dir():
        raise SeededGraspError(f"{ENV_VAR}={found} is not a folder; point it at the asset root")
    return found
