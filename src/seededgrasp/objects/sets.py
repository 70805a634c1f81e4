"""Named object sets (``ycb``, ``ycb-train``, ``ycb-eval``, ``procedural``) and folders.

Objects of a folder are built lazily on first access, so listing a set is cheap.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from functools import cache, lru_cache
from importlib import resources
from pathlib import Path

from seededgrasp.errors import SeededGraspError, check, missing_path
from seededgrasp.objects.folder import CATALOG, VISUAL_FILE, load_object, read_catalog
from seededgrasp.objects.procedural import procedural_objects
from seededgrasp.objects.spec import ObjectSpec

SET_NAMES = ("ycb", "ycb-train", "ycb-eval", "procedural")


class ObjectSet:
    """An ordered collection of objects, addressable by id."""

    def __init__(self, name: str, ids: list[str], loader, entries: dict[str, dict]) -> None:
        self.name = name
        self.ids = list(ids)
        self._loader = loader
        self._entries = entries
        self._cache: dict[str, ObjectSpec] = {}

    def get(self, oid: str) -> ObjectSpec:
        if oid not in self._entries:
            raise SeededGraspError(
                f"unknown object id {oid!r} in set {self.name!r}; valid ids: {', '.join(self.ids)}"
            )
        if oid not in self._cache:
            self._cache[oid] = self._loader(oid)
        return self._cache[oid]

    def entry(self, oid: str) -> dict:
        """Catalog entry (name, description, rgb) without building the object."""
        if oid not in self._entries:
            self.get(oid)  # raises the unknown-id error
        return self._entries[oid]

    def __len__(self) -> int:
        return len(self.ids)

    def __iter__(self) -> Iterator[ObjectSpec]:
        return (self.get(i) for i in self.ids)

    def __contains__(self, oid: object) -> bool:
        return oid in self._entries

    def __repr__(self) -> str:
        return f"ObjectSet({self.name!r}, {len(self)} objects)"


@cache
def eval_ids() -> tuple[str, ...]:
    """The fixed ycb-eval ids (never trained on)."""
    data = json.loads(resources.files("seededgrasp.objects").joinpath("splits.json").read_text())
    return tuple(data["ycb-eval"])


def ycb_folder() -> Path:
    from seededgrasp.assets import root

    return root() / "objects" / "ycb"


def _check_listed_folders(folder: Path, catalog: dict[str, dict]) -> None:
    """Refuse a catalog id of a user folder that has no ``<id>/textured.obj``."""
    for oid in sorted(catalog):
        obj_dir, mesh = folder / oid, folder / oid / VISUAL_FILE
        check(
            obj_dir.is_dir(),
            f"{folder / CATALOG} lists {oid!r} but its folder {obj_dir} "
            f"{missing_path(obj_dir, 'folder')}; add {oid}/{VISUAL_FILE} or remove {oid!r} "
            f"from {CATALOG}",
        )
        check(
            mesh.is_file(),
            f"{folder / CATALOG} lists {oid!r} but {mesh} {missing_path(mesh)}; "
            f"put the object's surface mesh there or remove {oid!r} from {CATALOG}",
        )


def _folder_set(name: str, folder: Path, split: str | None = None) -> ObjectSet:
    """The objects of ``folder``. Built-in sets keep only the ids whose folder is there (a
    partial ``assets download --only`` is fine); a user folder must hold every id it lists."""
    catalog = read_catalog(folder)
    if name in SET_NAMES:
        ids = [oid for oid in sorted(catalog) if (folder / oid).is_dir()]
    else:
        _check_listed_folders(folder, catalog)
        ids = sorted(catalog)
    if split is not None:
        held_out = set(eval_ids())
        ids = [oid for oid in ids if (oid in held_out) == (split == "eval")]
    entries = {oid: catalog[oid] for oid in ids}
    source = name if name in SET_NAMES else str(folder)
    return ObjectSet(name, ids, lambda oid: load_object(folder, oid, entries[oid], source), entries)


@lru_cache(maxsize=32)
def _cached_folder_set(name: str, folder: Path, split: str | None, stamp: tuple) -> ObjectSet:
    return _folder_set(name, folder, split)


def _catalog_stamp(folder: Path) -> tuple | None:
    try:
        st = (folder / CATALOG).stat()
    except OSError:
        return None
    return (st.st_mtime_ns, st.st_size, st.st_ino)


def _shared_folder_set(name: str, folder: Path, split: str | None = None) -> ObjectSet:
    """One ObjectSet per folder and process, so meshes (and what is derived from them, e.g.
    convex pieces) load once however many scenes or tasks use them; a changed catalog.json
    gives a fresh set."""
    stamp = _catalog_stamp(folder)
    if stamp is None:
        return _folder_set(name, folder, split)  # raises the missing-catalog error
    return _cached_folder_set(name, folder.resolve(), split, stamp)


@cache
def _procedural_set() -> ObjectSet:
    objs = procedural_objects()
    entries = {
        o.id: {"name": o.name, "description": o.description, "rgb": list(o.rgb)} for o in objs
    }
    by_id = {o.id: o for o in objs}
    return ObjectSet("procedural", [o.id for o in objs], by_id.__getitem__, entries)


def load_set(name_or_dir: str | os.PathLike[str]) -> ObjectSet:
    """A named set or any folder in the YCB layout (``catalog.json`` + one folder per id).

    Sets are shared within a process: loading the same set again returns the same object.
    """
    key = os.fspath(name_or_dir)
    if key == "procedural":
        return _procedural_set()
    if key in ("ycb", "ycb-train", "ycb-eval"):
        split = {"ycb": None, "ycb-train": "train", "ycb-eval": "eval"}[key]
        return _shared_folder_set(key, ycb_folder(), split)
    path = Path(key).expanduser()
    if path.exists() or os.sep in key or key.startswith("."):
        return _shared_folder_set(key, path)
    raise SeededGraspError(
        f"unknown object set {key!r}; valid sets: {', '.join(SET_NAMES)}, or a folder with catalog.json"
    )
