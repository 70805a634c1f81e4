"""The asset manifest: every file of an asset root with its size, SHA-256 and where it comes from.

``manifest.json`` (shipped in the package) is generated from a reference asset tree by
``scripts/make_manifest.py``; ``download`` fetches against it and ``verify`` checks against it.
Source kinds: ``url`` (one file at a URL), ``tgz`` (one member of a tar.gz archive),
``packaged`` (a copy shipped inside this package) and ``derived`` (computed locally from
another asset file; its hash is the reference copy's, which a local run need not reproduce).
"""

from __future__ import annotations

import dataclasses
import fnmatch
import hashlib
import json
import os
from collections.abc import Iterable, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from seededgrasp.errors import SeededGraspError
from seededgrasp.io import sha256_file

MANIFEST_VERSION = 1
SOURCE_KINDS = ("url", "tgz", "packaged", "derived")

# The MultiGripperGrasp toolkit, pinned. The assets README gives the short sha ee00ac4; the
# full sha is the one the repository's own history shows for that prefix.
MGG_REPO = "IRVLUTD/isaac_sim_grasping"
MGG_COMMIT = "ee00ac4ef8dc5541d4b56c4eb516c09352f66e7f"
MGG_URL = "https://raw.githubusercontent.com/{repo}/{commit}/{path}"
# Local gripper folder -> folder in the toolkit repository (upstream spells Allegro with a capital).
MGG_FOLDERS = {
    "franka_panda": "grippers/franka_panda",
    "robotiq_3finger": "grippers/robotiq_3finger",
    "allegro": "grippers/Allegro",
}
MGG_TOP_FILES = ("gripper_isaac_info.json", "controller_info.json")
# The toolkit's licence text is the unmodified GNU GPL-3.0, published by the FSF.
GPL3_URL = "https://www.gnu.org/licenses/gpl-3.0.txt"
YCB_URL = "http://ycb-benchmarks.s3-website-us-east-1.amazonaws.com/data/google/{id}_google_16k.tgz"
YCB_MEMBER = "{id}/google_16k/textured.obj"
# The texture images are not shipped, so textured.obj is kept without its material lines.
STRIP_MTL = "strip-mtl"
PACKAGED_CATALOG = "ycb_catalog.json"
VHACD_TOOL = "trimesh.decomposition.convex_decomposition (V-HACD via vhacdx)"


@dataclasses.dataclass(frozen=True)
class Entry:
    """One file of the asset tree: relative POSIX path, size in bytes, SHA-256 and source."""

    path: str
    size: int
    sha256: str
    source: dict[str, Any]

    @property
    def kind(self) -> str:
        return str(self.source["kind"])


@dataclasses.dataclass(frozen=True)
class Manifest:
    """All entries plus the pins they were made against (commit, URL templates)."""

    entries: tuple[Entry, ...]
    upstream: dict[str, Any]

    def select(self, only: Sequence[str] = ()) -> list[Entry]:
        """Entries whose path matches any glob (or folder prefix) in ``only``; all if empty."""
        if not only:
            return list(self.entries)
        out = [e for e in self.entries if any(_matches(e.path, pat) for pat in only)]
        if not out:
            raise SeededGraspError(
                f"--only {' '.join(only)} matches no file of the manifest; use globs such as "
                "'grippers/*' or folder prefixes such as objects/ycb/025_mug"
            )
        return out

    def by_path(self) -> dict[str, Entry]:
        return {e.path: e for e in self.entries}

    def to_json(self) -> dict[str, Any]:
        return {
            "version": MANIFEST_VERSION,
            "upstream": self.upstream,
            "files": [dataclasses.asdict(e) for e in self.entries],
        }


def _matches(path: str, pattern: str) -> bool:
    pattern = pattern.strip("/")
    return fnmatch.fnmatchcase(path, pattern) or path.startswith(pattern + "/") or path == pattern


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def strip_mtl(data: bytes) -> bytes:
    """Drop ``mtllib``/``usemtl`` lines from an OBJ (its texture files are not shipped)."""
    lines = data.splitlines(keepends=True)
    keep = [ln for ln in lines if not ln.lstrip().startswith((b"mtllib", b"usemtl"))]
    return b"".join(keep)


def parse(data: dict[str, Any]) -> Manifest:
    """Check and convert the JSON form of a manifest."""
    if data.get("version") != MANIFEST_VERSION or not isinstance(data.get("files"), list):
        raise SeededGraspError(
            f"asset manifest has version {data.get('version')!r}, expected {MANIFEST_VERSION}; "
            "regenerate it with scripts/make_manifest.py"
        )
    entries = []
    for raw in data["files"]:
        entry = Entry(str(raw["path"]), int(raw["size"]), str(raw["sha256"]), dict(raw["source"]))
        if entry.kind not in SOURCE_KINDS:
            raise SeededGraspError(
                f"asset manifest entry {entry.path} has source kind {entry.kind!r}; "
                f"valid kinds: {', '.join(SOURCE_KINDS)}"
            )
        entries.append(entry)
    return Manifest(tuple(entries), dict(data.get("upstream", {})))


def load(path: str | os.PathLike[str] | None = None) -> Manifest:
    """The manifest shipped in the package, or the one at ``path``."""
    if path is None:
        text = resources.files("seededgrasp.assets").joinpath("manifest.json").read_text()
    else:
        text = Path(path).read_text()
    return parse(json.loads(text))


def packaged_bytes(resource: str) -> bytes:
    """A data file shipped inside ``seededgrasp.assets`` (e.g. the YCB catalog)."""
    return resources.files("seededgrasp.assets").joinpath(resource).read_bytes()


# ---------------------------------------------------------------- building the manifest


def source_for(rel: str) -> dict[str, Any]:
    """Where the file at ``rel`` (relative to the asset root) is published."""
    parts = rel.split("/")
    if parts[0] == "grippers":
        if len(parts) == 2 and parts[1] in MGG_TOP_FILES:
            return {"kind": "url", "url": _mgg_url(rel)}
        if len(parts) == 2 and parts[1] == "LICENSE-MultiGripperGrasp-toolkit.txt":
            return {"kind": "url", "url": GPL3_URL}
        if len(parts) > 2 and parts[1] in MGG_FOLDERS:
            upstream = "/".join([MGG_FOLDERS[parts[1]], *parts[2:]])
            return {"kind": "url", "url": _mgg_url(upstream)}
    elif parts[:2] == ["objects", "ycb"]:
        if len(parts) == 3 and parts[2] == "catalog.json":
            return {"kind": "packaged", "resource": PACKAGED_CATALOG}
        if len(parts) == 4 and parts[3] == "textured.obj":
            oid = parts[2]
            return {
                "kind": "tgz",
                "url": YCB_URL.format(id=oid),
                "member": YCB_MEMBER.format(id=oid),
                "transform": STRIP_MTL,
            }
        if len(parts) == 4 and parts[3] == "collision_vhacd.obj":
            return {
                "kind": "derived",
                "from": "/".join([*parts[:3], "textured.obj"]),
                "tool": VHACD_TOOL,
            }
    raise SeededGraspError(
        f"no source rule for asset file {rel}; add one to seededgrasp.assets.manifest.source_for"
    )


def _mgg_url(path: str) -> str:
    return MGG_URL.format(repo=MGG_REPO, commit=MGG_COMMIT, path=path)


def _walk(root: Path, top: Iterable[str]) -> list[str]:
    rels = []
    for sub in top:
        for p in sorted((root / sub).rglob("*")):
            if p.is_file():
                rels.append(p.relative_to(root).as_posix())
    return sorted(rels)


def build(
    root: str | os.PathLike[str], top: Iterable[str] = ("grippers", "objects/ycb")
) -> Manifest:
    """The manifest of the asset tree at ``root`` (its ``grippers/`` and ``objects/ycb/``)."""
    root = Path(root)
    rels = _walk(root, top)
    if not rels:
        raise SeededGraspError(f"{root} holds no grippers/ or objects/ycb/ files to list")
    entries = tuple(
        Entry(rel, (root / rel).stat().st_size, sha256_file(root / rel), source_for(rel))
        for rel in rels
    )
    upstream = {
        "mgg": {"repo": MGG_REPO, "commit": MGG_COMMIT, "url": MGG_URL},
        "ycb": {"url": YCB_URL, "member": YCB_MEMBER},
        "mirror_layout": "same relative paths as the asset root",
    }
    return Manifest(entries, upstream)


# ---------------------------------------------------------------- verifying an asset root


@dataclasses.dataclass
class VerifyReport:
    """Result of checking an asset root: relative paths by outcome."""

    root: Path
    ok: list[str] = dataclasses.field(default_factory=list)
    derived: list[str] = dataclasses.field(default_factory=list)
    missing: list[str] = dataclasses.field(default_factory=list)
    wrong_size: list[str] = dataclasses.field(default_factory=list)
    wrong_hash: list[str] = dataclasses.field(default_factory=list)

    @property
    def problems(self) -> list[str]:
        return [*self.missing, *self.wrong_size, *self.wrong_hash]

    def summary(self) -> str:
        text = f"{self.root}: {len(self.ok)} ok"
        if self.derived:
            text += f", {len(self.derived)} derived locally (differ from the reference copy)"
        for label, paths in (
            ("missing", self.missing),
            ("wrong size", self.wrong_size),
            ("wrong sha256", self.wrong_hash),
        ):
            if paths:
                text += f", {len(paths)} {label}"
        return text

    def raise_for_problems(self) -> None:
        """One-line SeededGraspError when any file is missing or differs."""
        if self.problems:
            raise SeededGraspError(
                f"asset root fails verification ({self.summary()}; first: {self.problems[0]}); "
                f"repair it with `seededgrasp assets download --dest {self.root}`"
            )


def verify(
    root: str | os.PathLike[str], only: Sequence[str] = (), manifest: Manifest | None = None
) -> VerifyReport:
    """Check every manifest file under ``root``: present, right size, right SHA-256.

    A ``derived`` file that exists but differs from the reference copy is reported as derived
    (it was computed locally), not as a problem.
    """
    root = Path(root)
    if not root.is_dir():
        raise SeededGraspError(
            f"asset root {root} is not a folder; give the assets folder (--root DIR)"
        )
    man = manifest or load()
    report = VerifyReport(root)
    for e in man.select(only):
        p = root / e.path
        if not p.is_file():
            report.missing.append(e.path)
            continue
        size = p.stat().st_size
        if e.kind == "derived" and size > 0:
            (report.ok if size == e.size and sha256_file(p) == e.sha256 else report.derived).append(
                e.path
            )
        elif size != e.size:
            report.wrong_size.append(e.path)
        elif sha256_file(p) != e.sha256:
            report.wrong_hash.append(e.path)
        else:
            report.ok.append(e.path)
    return report
