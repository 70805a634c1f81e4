"""``seededgrasp scenes generate|show``: make cluttered scenes, draw one as a PNG."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import tyro

from seededgrasp.scenes.generate import GenerateConfig


def generate(cfg: Annotated[GenerateConfig, tyro.conf.arg(name="")], progress: bool = True) -> None:
    """Drop 1-10 objects per scene on the table, render 4 RGB-D views + BEV, write scene files.

    Resumable: scenes already in --out are kept, only the missing ones are made.

    Args:
        cfg: What to make.
        progress: Show a progress bar (--no-progress for logs and batch jobs).
    """
    from seededgrasp.scenes.generate import generate as run
    from seededgrasp.scenes.generate import summary_line

    print(summary_line(run(cfg, progress=progress), cfg.out))


def show(scene: tyro.conf.Positional[Path], out: Path = Path("scene.png")) -> None:
    """Draw SCENE (a scene file): the BEV image, the four side views and the labelled cloud."""
    from seededgrasp.scenes.scene import load
    from seededgrasp.scenes.show import render_figure

    print(render_figure(load(scene), out))


COMMANDS = {"generate": generate, "show": show}
