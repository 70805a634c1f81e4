"""``seededgrasp grippers list|show``: the grippers found, their joints, and a picture."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import numpy as np
import tyro


def list_grippers() -> None:
    """List every gripper found: name, number of joints, where it comes from.

    A gripper folder that cannot be read is named with why after the others (exit 2)."""
    from seededgrasp import grippers
    from seededgrasp.assets import root
    from seededgrasp.errors import SeededGraspError
    from seededgrasp.grippers.config import builtin_info, builtin_names

    good, bad = grippers.found()  # a bad folder does not hide the others
    builtins = [builtin_info(name, root()) for name in builtin_names()]
    infos = builtins + sorted(good, key=lambda i: i.name)
    rows = [(i.name, str(len(i.opened_dofs)), i.source) for i in infos]
    width = max(len(r[0]) for r in rows)
    print(f"{'name':<{width}}  joints  source")
    for name, joints, source in rows:
        print(f"{name:<{width}}  {joints:>6}  {source}")
    for folder, exc in bad:
        print(f"skipped: {exc} ({grippers.fix_hint(folder)})", file=sys.stderr)
    if bad:
        raise SeededGraspError(
            f"{len(bad)} gripper folder(s) could not be read (above); until fixed, "
            "loading a gripper by name fails"
        )


def joint_table(gripper) -> str:
    """The joint table of ``gripper``: name, limits, open and closed values, close directions."""
    width = max(len(n) for n in gripper.joint_names)
    lines = [
        f"{'joint':<{width}}  {'lower':>8} {'upper':>8} {'open':>8} {'closed':>8}  close transfer"
    ]
    for i, name in enumerate(gripper.joint_names):
        lo, hi = gripper.joint_limits[i]
        lines.append(
            f"{name:<{width}}  {lo:8.4f} {hi:8.4f} {gripper.open_joints[i]:8.4f} "
            f"{gripper.closed_joints[i]:8.4f}  {gripper.close_dir[i]:5g} {gripper.transfer_close_dir[i]:8g}"
        )
    return "\n".join(lines)


def show(
    name: Annotated[str, tyro.conf.Positional],
    out: Path | None = None,
    width: int = 320,
    height: int = 240,
) -> None:
    """Print a gripper's joints (limits, open/closed values); with --out, write a PNG.

    Args:
        name: gripper name (see `seededgrasp grippers list`) or a folder with gripper.json.
        out: PNG to write: the hand open (left) and closed (right), from two views.
        width: width of one view in pixels (16..2048).
        height: height of one view in pixels (16..2048).
    """
    from seededgrasp import grippers
    from seededgrasp.grippers.render import check_size
    from seededgrasp.io import png_path

    check_size(width, height)  # refused before the work, not after
    g = grippers.load(name)
    out = None if out is None else png_path(out)  # likewise
    np.set_printoptions(precision=4, suppress=True)
    print(f"gripper {g.name} ({g.info.source}): {g.num_joints} joints, hand frame = {g.root_body}")
    print(joint_table(g))
    print(f"palm point (hand frame): {g.palm_point}   approach axis: {g.approach_axis}")
    print(
        f"contact links (>= {g.contact_threshold} make a grasp ready): {', '.join(g.contact_links)}"
    )
    if out is not None:
        from seededgrasp.grippers.render import render_open_closed, save_png

        path = save_png(render_open_closed(g, width=width, height=height), out)
        print(f"wrote {path}")


COMMANDS = {"list": list_grippers, "show": show}
