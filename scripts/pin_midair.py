"""Pin a built dataset's mid-air grasps into the package (src/seededgrasp/dataset/pinned/).

    python scripts/pin_midair.py /path/to/dataset [--out FOLDER]

A later `seededgrasp dataset build` with the same recipe then restores these shards
instead of synthesizing them (docs/dataset.md, "Pinned mid-air grasps").
"""

from __future__ import annotations

import argparse
from pathlib import Path

from seededgrasp.dataset.pinned import PIN_DIR, pack_midair


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset", type=Path)
    ap.add_argument("--out", type=Path, default=PIN_DIR)
    a = ap.parse_args()
    npz, side = pack_midair(a.dataset, a.out)
    print(f"wrote {npz} ({npz.stat().st_size / 1e6:.1f} MB) and {side}")


if __name__ == "__main__":
    main()
