"""Simulation-ready grippers built from the MGG URDFs (and user folders) with MuJoCo.

``names()`` lists the built-ins (allegro, franka_panda, robotiq_3finger) and any gripper
folders found in ``<asset root>/grippers/*/gripper.json`` or ``$SEEDEDGRASP_GRIPPERS``;
``load(name_or_folder)`` builds (once per name) a :class:`Gripper`. See docs/grippers.md.
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

from seededgrasp.assets import find_root, root
from seededgrasp.errors import SeededGraspError, check
from seededgrasp.grippers.config import (
    CONFIG_FILE,
    ENV_VAR,
    GripperInfo,
    builtin_info,
    builtin_names,
    folder_info,
    user_folders,
)
from seededgrasp.grippers.gripper import Gripper
from seededgrasp.grippers.sim import FloatingHand, attach_floating, close_fingers, contact_links
from seededgrasp.registry import Registry

__all__ = [
    "FloatingHand",
    "Gripper",
    "GripperInfo",
    "attach_floating",
    "close_fingers",
    "contact_links",
    "found",
    "info",
    "load",
    "names",
]

_cache: dict[str, Gripper] = {}
_lock = threading.Lock()


def found() -> tuple[list[GripperInfo], list[tuple[Path, SeededGraspError]]]:
    """The user gripper folders found: their settings, and each folder that could not be
    read with why (a bad ``gripper.json``, a name taken by a built-in or an earlier folder)."""
    good: list[GripperInfo] = []
    bad: list[tuple[Path, SeededGraspError]] = []
    for folder in user_folders(find_root()):
        try:
            info = folder_info(folder)
            for g in good:
                check(
                    g.name != info.name,
                    f"gripper folders {g.folder} and {folder} are both named {info.name!r}; "
                    f'set another "name" in the {CONFIG_FILE} of one of them',
                )
        except SeededGraspError as exc:
            bad.append((folder, exc))
        else:
            good.append(info)
    return good, bad


def _registry() -> Registry[GripperInfo]:
    """Built-ins plus discovered folders (scanned on every call: folders may appear). A
    folder that cannot be read is an error naming it: fix it or take it off the path."""
    reg: Registry[GripperInfo] = Registry("gripper")
    for name in builtin_names():
        reg.register(name, lambda name=name: builtin_info(name, root()))
    good, bad = found()
    if bad:
        folder, exc = bad[0]
        raise SeededGraspError(f"{exc} ({fix_hint(folder)})")
    for info in good:
        reg.register(info.name, lambda info=info: info)
    return reg


def fix_hint(folder: Path) -> str:
    """How to stop a found gripper folder from being read: fix it or take it off the path."""
    asset_root = find_root()
    base = None if asset_root is None else (asset_root / "grippers").resolve()
    if base is not None and folder.parent == base:
        return f"fix its {CONFIG_FILE}, or move the folder out of {base}"
    return f"fix its {CONFIG_FILE}, or take {folder} off ${ENV_VAR}"


def names() -> list[str]:
    """Built-in gripper names, then the user grippers found, sorted within each group."""
    reg = _registry()
    builtins = builtin_names()
    return builtins + [n for n in reg.names() if n not in builtins]


def info(name_or_folder: str | os.PathLike[str]) -> GripperInfo:
    """The settings of a gripper (by name or folder) without building it."""
    path = Path(name_or_folder)
    if (path / CONFIG_FILE).is_file():
        return folder_info(path)
    if isinstance(name_or_folder, os.PathLike) or os.sep in str(name_or_folder):
        raise SeededGraspError(f"{path} is not a gripper folder (no {CONFIG_FILE} in it)")
    return _registry().get(str(name_or_folder))


def load(name_or_folder: str | os.PathLike[str]) -> Gripper:
    """The :class:`Gripper` for a registered name or a folder with ``gripper.json`` (cached)."""
    i = info(name_or_folder)
    key = f"{i.name}@{i.folder}"
    with _lock:
        if key not in _cache:
            _cache[key] = Gripper(i)
        return _cache[key]
