"""``seededgrasp grasps synthesize|import-mgg|export-mgg``: mid-air grasps and MGG files."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import tyro

from seededgrasp.grasps.synthesize import synthesize_command


def import_mgg(files: Annotated[tuple[Path, ...], tyro.conf.Positional], out: Path) -> None:
    """Store MGG grasp files (one per gripper and object) as a dataset's mid-air grasps.

    Args:
        files: MGG JSON files.
        out: Dataset folder to write midair/<gripper>/<object>.zarr into.
    """
    from seededgrasp.dataset.mgg import import_mgg as run

    shards = run(list(files), out)
    for s in shards:
        print(s)
    print(f"imported {len(shards)} MGG files into {out}")


def export_mgg(dir: Annotated[Path, tyro.conf.Positional], out: Path) -> None:
    """Write a dataset's mid-air grasps as MGG JSON files (<gripper>-<object>.json).

    Args:
        dir: Dataset folder.
        out: Folder for the JSON files.
    """
    from seededgrasp.dataset.mgg import export_mgg as run

    n = run(dir, out)
    print(f"wrote {n} MGG files into {out}")


COMMANDS = {
    "synthesize": synthesize_command,
    "import-mgg": import_mgg,
    "export-mgg": export_mgg,
}
