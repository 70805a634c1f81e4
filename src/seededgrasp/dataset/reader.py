"""Reading a dataset for training: per split, per gripper index, uniform sampling.

``open_dataset(dir)`` indexes the in-scene shards (metadata and ``object_index`` only);
arrays and scene files are read when first used, checked against their checksums, and
kept in small per-process caches. The reader pickles without its caches, so each
DataLoader worker opens the files it touches itself. A split reader is a
:class:`seededgrasp.dataset.source.GraspSource` (``grippers``/``scenes``/``objects``/
``grasps``) and also a flat sequence (``len``, ``sample(i)``, ``uniform_index(rng)``).
"""

from __future__ import annotations

import os
import warnings
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from seededgrasp.dataset import schema
from seededgrasp.dataset.source import SceneGrasps
from seededgrasp.dataset.stats import read_json_object
from seededgrasp.dataset.store import ShardError, find_shards, read_shard, shard_info
from seededgrasp.errors import SeededGraspError, missing_path
from seededgrasp.geometry import quat_to_matrix


def _default_scene_loader(path: Path) -> Any:
    from seededgrasp.scenes import load

    return load(path)


def _scene_field(scene: Any, name: str) -> np.ndarray:
    return np.asarray(scene[name] if isinstance(scene, dict) else getattr(scene, name))


def _scene_object_ids(scene: Any) -> list[str]:
    objs = scene["objects"] if isinstance(scene, dict) else scene.objects
    return [str(o["id"] if isinstance(o, dict) else o.id) for o in objs]


class _LRU(OrderedDict):
    def __init__(self, size: int) -> None:
        super().__init__()
        self.size = size

    def get_or(self, key: Any, make: Callable[[], Any]) -> Any:
        if key in self:
            self.move_to_end(key)
            return self[key]
        value = make()
        self[key] = value
        while len(self) > self.size:
            self.popitem(last=False)
        return value


@dataclass
class _Shard:
    gripper: str
    scene: str  # scene name within the split (e.g. scene_00012)
    path: Path
    rows: int
    start: int  # flat index of its first row within the split
    groups: dict[int, np.ndarray]  # object index -> row indices


class GraspIndexError(SeededGraspError, IndexError):
    """A grasp index outside a split: a user mistake (one line) and an ``IndexError``."""


class SplitReader:
    """The in-scene grasps of one split (``train`` or ``eval``)."""

    def __init__(
        self,
        root: Path,
        split: str,
        grippers: list[str],
        scene_loader: Callable[[Path], Any] | None = None,
        on_corrupt: str = "raise",
        cache_size: int = 16,
    ) -> None:
        if split not in schema.SPLITS:
            raise SeededGraspError(f"unknown split {split!r}; valid: {', '.join(schema.SPLITS)}")
        self.root, self.split = root, split
        self._what = f"{grippers[0]} grasps" if len(grippers) == 1 else "grasps"
        self.scene_loader = scene_loader or _default_scene_loader
        self.cache_size = cache_size
        self.corrupt: list[ShardError] = []
        self._shards: list[_Shard] = []
        self._by_scene: dict[tuple[str, str], _Shard] = {}
        start = 0
        for g in grippers:
            for path in find_shards(root, f"inscene/{g}/{split}"):
                try:
                    info = shard_info(path)
                    if info.rows == 0:
                        continue
                    obj = read_shard(path, ["object_index"])["object_index"].astype(np.int64)
                except ShardError as exc:
                    if on_corrupt == "raise":
                        raise
                    warnings.warn(str(exc), stacklevel=2)
                    self.corrupt.append(exc)
                    continue
                order = np.argsort(obj, kind="stable")
                uniq, first = np.unique(obj[order], return_index=True)
                groups = {
                    int(u): order[a:b]
                    for u, a, b in zip(uniq, first, [*first[1:], len(obj)], strict=True)
                }
                scene = path.name[: -len(schema.SHARD_SUFFIX)]
                shard = _Shard(g, scene, path, info.rows, start, groups)
                self._shards.append(shard)
                self._by_scene[(g, scene)] = shard
                start += info.rows
        self._starts = np.array([s.start for s in self._shards], np.int64)
        self._total = start
        self._caches()

    def _caches(self) -> None:
        self._arrays = _LRU(self.cache_size)
        self._scenes = _LRU(self.cache_size)

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state.pop("_arrays")
        state.pop("_scenes")
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._caches()

    # GraspSource ------------------------------------------------------------------------
    def grippers(self) -> list[str]:
        return sorted({s.gripper for s in self._shards})

    def scenes(self, gripper: str) -> list[str]:
        return [s.scene for s in self._shards if s.gripper == gripper]

    def objects(self, gripper: str, scene: str) -> list[str]:
        shard = self._shard(gripper, scene)
        ids = _scene_object_ids(self.scene(scene))
        return [self._object_key(ids, k) for k in sorted(shard.groups)]

    def grasps(self, gripper: str, scene: str, obj: str) -> SceneGrasps:
        shard = self._shard(gripper, scene)
        ids = _scene_object_ids(self.scene(scene))
        keys = {self._object_key(ids, k): k for k in shard.groups}
        if obj not in keys:
            raise SeededGraspError(
                f"scene {scene} has no {gripper} grasps on {obj!r}; objects "
                f"with grasps: {', '.join(keys)}"
            )
        rows = shard.groups[keys[obj]]
        a = self._shard_arrays(shard)
        sc = self.scene(scene)
        return SceneGrasps(
            gripper,
            _scene_field(sc, "points"),
            _scene_field(sc, "normals"),
            _scene_field(sc, "curvature"),
            a["palm_pos"][rows],
            quat_to_matrix(a["quat"][rows]),
            a["joints"][rows],
            a["seeds"][rows].astype(np.int64),
        )

    # flat access ------------------------------------------------------------------------
    def __len__(self) -> int:
        return self._total

    def sample(self, i: int) -> dict[str, Any]:
        """Grasp ``i`` of the split with its scene cloud, as numpy arrays."""
        if not 0 <= i < self._total:
            n, what = self._total, self._what
            pick = "another split" if what == "grasps" else "another split or gripper"
            has = f"{n} {what}; give an index in 0..{n - 1}" if n else f"no {what}; pick {pick}"
            raise GraspIndexError(
                f"grasp index {i} is out of range: the {self.split} split of {self.root} has {has}"
            )
        k = int(np.searchsorted(self._starts, i, side="right") - 1)
        shard = self._shards[k]
        r = i - shard.start
        a = self._shard_arrays(shard)
        sc = self.scene(shard.scene)
        obj = int(a["object_index"][r])
        return {
            "gripper": shard.gripper,
            "scene": f"{self.split}/{shard.scene}",
            "object_index": obj,
            "object_id": _scene_object_ids(sc)[obj],
            "points": _scene_field(sc, "points"),
            "normals": _scene_field(sc, "normals"),
            "curvature": _scene_field(sc, "curvature"),
            "palm_pos": a["palm_pos"][r],
            "quat": a["quat"][r],
            "rotation": quat_to_matrix(a["quat"][r]),
            "joints": a["joints"][r],
            "seeds": a["seeds"][r],
            "approach_angle": float(a["approach_angle"][r]),
            "min_link_height": float(a["min_link_height"][r]),
            "max_penetration": float(a["max_penetration"][r]),
        }

    __getitem__ = sample

    def uniform_index(self, rng: np.random.Generator) -> int:
        """A flat index drawn uniformly over grippers, then scenes, then objects, then grasps."""
        if not self._total:
            raise SeededGraspError(f"the {self.split} split of {self.root} has no grasps")
        grippers = self.grippers()
        g = grippers[int(rng.integers(len(grippers)))]
        shards = [s for s in self._shards if s.gripper == g]
        shard = shards[int(rng.integers(len(shards)))]
        objs = sorted(shard.groups)
        rows = shard.groups[objs[int(rng.integers(len(objs)))]]
        return shard.start + int(rows[int(rng.integers(len(rows)))])

    def counts(self) -> dict[str, int]:
        """Grasps per gripper in this split."""
        out: dict[str, int] = {}
        for s in self._shards:
            out[s.gripper] = out.get(s.gripper, 0) + s.rows
        return out

    # internals --------------------------------------------------------------------------
    @staticmethod
    def _object_key(ids: list[str], k: int) -> str:
        return ids[k] if ids.count(ids[k]) == 1 else f"{ids[k]}#{k}"

    def _shard(self, gripper: str, scene: str) -> _Shard:
        if (gripper, scene) not in self._by_scene:
            raise SeededGraspError(f"no {gripper} grasps in {self.split} scene {scene!r}")
        return self._by_scene[(gripper, scene)]

    def _shard_arrays(self, shard: _Shard) -> dict[str, np.ndarray]:
        return self._arrays.get_or(shard.path, lambda: read_shard(shard.path))

    def scene(self, scene: str) -> Any:
        """The scene (loaded by the scene loader, cached) of a scene name in this split."""
        path = self.root / schema.scene_path(self.split, scene)
        return self._scenes.get_or(path, lambda: self.scene_loader(path))


class Dataset:
    """A dataset folder: its description and a reader per split."""

    def __init__(
        self,
        root: str | os.PathLike[str],
        scene_loader: Callable[[Path], Any] | None = None,
        on_corrupt: str = "raise",
    ) -> None:
        self.root = Path(root)
        meta = self.root / schema.DATASET_FILE
        if not self.root.is_dir():
            raise SeededGraspError(
                f"dataset folder {self.root} {missing_path(self.root, 'folder')}; give the "
                "folder `seededgrasp dataset build --out` wrote"
            )
        if not meta.is_file():
            raise SeededGraspError(
                f"{self.root} is not a dataset folder (no "
                f"{schema.DATASET_FILE}); build one with `seededgrasp "
                "dataset build`"
            )
        description, problem = read_json_object(meta)
        if description is None:
            raise SeededGraspError(
                f"{meta} {problem}; rerun `seededgrasp dataset build` with the same "
                "settings to rewrite it"
            )
        self.description = description
        version = self.description.get("format_version")
        if version != schema.FORMAT_VERSION:
            raise SeededGraspError(
                f"{self.root} has dataset format_version {version!r}; this "
                f"version of seededgrasp reads {schema.FORMAT_VERSION}"
            )
        if on_corrupt not in ("raise", "skip"):
            raise SeededGraspError(f"on_corrupt must be 'raise' or 'skip', got {on_corrupt!r}")
        self.grippers: list[str] = list(self.description.get("grippers", []))
        self._scene_loader = scene_loader
        self._on_corrupt = on_corrupt
        self._splits: dict[tuple[str, str | None], SplitReader] = {}

    def split(self, name: str, gripper: str | None = None) -> SplitReader:
        """The reader of split ``name``: every gripper's grasps, or only ``gripper``'s (whose
        shards alone are opened; its flat indices start at 0)."""
        if gripper is not None and gripper not in self.grippers:
            raise SeededGraspError(
                f"unknown gripper {gripper!r}: {self.root} has grasps of "
                f"{', '.join(self.grippers) or 'no gripper'}"
            )
        key = (name, gripper)
        if key not in self._splits:
            grippers = self.grippers if gripper is None else [gripper]
            self._splits[key] = SplitReader(
                self.root, name, grippers, self._scene_loader, self._on_corrupt
            )
        return self._splits[key]

    def midair(self, gripper: str, object_id: str) -> dict[str, np.ndarray]:
        """The mid-air arrays of one (gripper, object)."""
        path = self.root / schema.midair_path(gripper, object_id)
        if not path.exists():
            raise SeededGraspError(f"no mid-air shard for {gripper}/{object_id} in {self.root}")
        return read_shard(path)


def open_dataset(
    root: str | os.PathLike[str],
    scene_loader: Callable[[Path], Any] | None = None,
    on_corrupt: str = "raise",
) -> Dataset:
    """Open a dataset folder (``on_corrupt='skip'`` warns about bad shards instead)."""
    return Dataset(root, scene_loader, on_corrupt)


def grasp_source(root: str | os.PathLike[str], split: str) -> SplitReader:
    """The trainer's hook (``seededgrasp.train.data.open_source``): one split as a source."""
    return open_dataset(root).split(split)
