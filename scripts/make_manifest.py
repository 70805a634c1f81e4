"""Regenerate src/seededgrasp/assets/manifest.json (and the packaged YCB catalog) from a
reference asset tree: every file's path, size, SHA-256 and published source.

    python scripts/make_manifest.py [--assets ../shared/assets]
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from seededgrasp.assets import manifest as mf
from seededgrasp.io import write_text

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "seededgrasp" / "assets"


def to_text(man: mf.Manifest) -> str:
    """The manifest as JSON with one line per file, so diffs show which files changed."""
    data = man.to_json()
    files = data.pop("files")
    head = json.dumps(data, indent=1)[:-2]
    rows = ",\n".join("  " + json.dumps(f, separators=(", ", ": ")) for f in files)
    return f'{head},\n "files": [\n{rows}\n ]\n}}\n'


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--assets",
        type=Path,
        default=PACKAGE.parents[3] / "shared" / "assets",
        help="reference asset root (default: ../shared/assets beside the project)",
    )
    ap.add_argument("--out", type=Path, default=PACKAGE / "manifest.json")
    args = ap.parse_args()
    man = mf.build(args.assets)
    write_text(args.out, to_text(man))
    args.out.chmod(0o644)
    catalog = args.assets / "objects" / "ycb" / "catalog.json"
    shutil.copyfile(catalog, args.out.parent / mf.PACKAGED_CATALOG)
    kinds: dict[str, int] = {}
    for e in man.entries:
        kinds[e.kind] = kinds.get(e.kind, 0) + 1
    total = sum(e.size for e in man.entries)
    print(f"{args.out}: {len(man.entries)} files, {total / 1e6:.1f} MB, sources {kinds}")


if __name__ == "__main__":
    main()
