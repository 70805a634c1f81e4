"""Pinned mid-air grasps: the expensive stage of a recipe shipped as one small file.

Synthesizing and physics-filtering the mid-air grasps is most of a build (about 80 of
100 minutes for ``default`` on 2 cores); scenes and the in-scene transfer are cheap and
deterministic. A *pin* is an ``.npz`` of every mid-air shard's arrays (no pickle) with a
JSON sidecar holding the exact recipe it was built with, each shard's key and rows, and the
archive's SHA-256 (the shards' metadata travel inside the archive). A pin may hold only some
of a recipe's shards (a build stopped part way); the rest are synthesized. :func:`restore_midair` writes the shards of a pin whose recipe
equals the one being built (through the store, atomically) before the stages run, so a
fresh machine rebuilds the ``default`` dataset from scenes and transfer alone.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from seededgrasp.dataset import schema
from seededgrasp.dataset.recipes import Recipe, stored_recipe
from seededgrasp.dataset.store import find_shards, read_shard, shard_info, write_shard
from seededgrasp.errors import SeededGraspError
from seededgrasp.io import write_json

META_KEY = "__shard_meta__"
"""The npz entry holding every shard's metadata as UTF-8 JSON (compressed with the rest)."""
PIN_DIR = Path(__file__).parent / "pinned"
"""Pins shipped in the package: ``<recipe>-midair.npz`` + ``<recipe>-midair.json``."""


def pin_paths(name: str, folder: Path | None = None) -> tuple[Path, Path]:
    folder = PIN_DIR if folder is None else Path(folder)
    return folder / f"{name}-midair.npz", folder / f"{name}-midair.json"


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def pack_midair(root: str | Path, folder: str | Path | None = None) -> tuple[Path, Path]:
    """Write the pin of dataset ``root``'s mid-air shards into ``folder``; return its paths."""
    root = Path(root)
    meta_file = root / schema.DATASET_FILE
    if not meta_file.is_file():
        raise SeededGraspError(f"{root} is not a dataset folder (no {schema.DATASET_FILE})")
    desc = json.loads(meta_file.read_text())
    recipe = Recipe.from_dict(desc["recipe_config"])
    arrays: dict[str, np.ndarray] = {}
    shards: dict[str, dict] = {}
    metas: dict[str, dict] = {}
    for path in find_shards(root, "midair"):
        rel = path.relative_to(root).as_posix()
        info = shard_info(path)
        for name, a in read_shard(path).items():
            arrays[f"{rel}/{name}"] = a
        shards[rel] = {"key": info.key, "rows": info.rows}
        metas[rel] = info.meta
    if not shards:
        raise SeededGraspError(f"{root} has no mid-air shards to pin; build it first")
    npz, side = pin_paths(recipe.name, folder)
    npz.parent.mkdir(parents=True, exist_ok=True)
    tmp = npz.with_name(f"{schema.TMP_PREFIX}{npz.name}")
    arrays[META_KEY] = np.frombuffer(json.dumps(metas, sort_keys=True).encode(), np.uint8)
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    tmp.replace(npz)
    write_json(
        side,
        {
            "recipe": recipe.name,
            "recipe_config": recipe.to_dict(),
            "sha256": _sha256(npz),
            "shards": shards,
        },
    )
    return npz, side


def find_pin(recipe: Recipe, folder: Path | None = None) -> tuple[Path, dict] | None:
    """The pin made with exactly ``recipe`` (archive path, sidecar), or None."""
    npz, side = pin_paths(recipe.name, folder)
    if not (npz.is_file() and side.is_file()):
        return None
    doc = json.loads(side.read_text())
    if stored_recipe(doc.get("recipe_config")) != recipe.to_dict():
        return None
    return npz, doc


def restore_midair(recipe: Recipe, root: Path, folder: Path | None = None) -> int:
    """Write the pinned mid-air shards that ``root`` lacks; return how many were written."""
    from seededgrasp.dataset.runner import output_done

    found = find_pin(recipe, folder)
    if found is None:
        return 0
    npz, doc = found
    todo = [rel for rel in doc["shards"] if not output_done(root, "midair", rel)]
    if not todo:
        return 0
    if _sha256(npz) != doc["sha256"]:
        raise SeededGraspError(
            f"{npz} does not match its SHA-256 in {npz.with_suffix('.json').name}; "
            "reinstall seededgrasp (or delete the pin to synthesize the grasps instead)"
        )
    with np.load(npz, allow_pickle=False) as z:
        metas = json.loads(z[META_KEY].tobytes().decode())
        for rel in todo:
            shard = doc["shards"][rel]
            names = [k for k in z.files if k.rsplit("/", 1)[0] == rel]
            arrays = {k.rsplit("/", 1)[1]: z[k] for k in names}
            write_shard(root, rel, "midair", shard["key"], arrays, metas[rel], recipe.chunk_rows)
    return len(todo)
