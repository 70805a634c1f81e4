"""A training split held in memory as tensors: scenes, k-NN graphs, grasps and groups.

:func:`load_split` reads a :class:`~seededgrasp.dataset.source.GraspSource` once (scene-major,
so each scene file is read once) into flat arrays, so that drawing a batch is tensor
indexing with no per-sample Python (:mod:`seededgrasp.train.tensor_batch`). The arrays
can live on any device; a CUDA run keeps the whole split on the GPU.

Layout. Scenes ``(S, N, ...)``; grasp rows ``(R, ...)`` sorted by *group* = one (gripper,
scene, object); groups sorted by gripper then scene, so the (gripper, scene) *cells* and
each gripper's cells are contiguous ranges. That is what the uniform draw over grippers,
then scenes, then objects, then grasps (the old :func:`~seededgrasp.train.data.draw_sample`)
needs.
"""

from __future__ import annotations

import warnings
import zipfile
import zlib
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import torch

from seededgrasp.dataset.source import NUM_SEEDS, GraspSource
from seededgrasp.errors import SeededGraspError, check
from seededgrasp.geometry import knn_graph
from seededgrasp.io import atomic_path
from seededgrasp.representation.spec import MAX_JOINTS, GripperSpec
from seededgrasp.representation.vector import pose_to_vector


def _ranges(keys: np.ndarray, n_keys: int) -> tuple[np.ndarray, np.ndarray]:
    """Start and length of each key's run in a sorted key array (empty runs have length 0)."""
    start = np.searchsorted(keys, np.arange(n_keys), side="left")
    end = np.searchsorted(keys, np.arange(n_keys), side="right")
    return start.astype(np.int64), (end - start).astype(np.int64)


@dataclass
class TensorData:
    """One split in memory (see the module docstring for the layout)."""

    grippers: tuple[str, ...]
    """Gripper names in model order; ``*_gripper`` arrays index this tuple."""
    scene_ids: list[str]
    xyz: torch.Tensor  # (S, N, 3) float32, world (table) frame
    normals: torch.Tensor  # (S, N, 3) float32
    curvature: torch.Tensor  # (S, N) float32
    knn: torch.Tensor  # (S, N, k) int32, xyz k-NN graph (itself included)
    palm: torch.Tensor  # (R, 3) float32 palm point, world
    euler: torch.Tensor  # (R, 3) float32 approach-frame Euler angles ("xyz"), world
    joints: torch.Tensor  # (R, 16) float32, zero-padded
    seeds: torch.Tensor  # (R, 8) int64 ground-truth seed indices into the scene cloud
    group_start: torch.Tensor  # (Q,) first row of each group
    group_len: torch.Tensor  # (Q,) rows of each group (>= 1)
    group_scene: torch.Tensor  # (Q,) scene index
    group_gripper: torch.Tensor  # (Q,) gripper id
    cell_start: torch.Tensor  # (C,) first group of each (gripper, scene) cell
    cell_len: torch.Tensor  # (C,) groups per cell
    gripper_cell_start: torch.Tensor  # (G,) first cell of each gripper
    gripper_cell_len: torch.Tensor  # (G,) cells per gripper (0: gripper absent)

    @property
    def rows(self) -> int:
        return int(self.palm.shape[0])

    @property
    def present(self) -> torch.Tensor:
        """Ids of the grippers with at least one grasp (long)."""
        return torch.nonzero(self.gripper_cell_len > 0).flatten()

    def counts(self) -> dict[str, int]:
        """Grasp rows per gripper."""
        per = torch.zeros(len(self.grippers), dtype=torch.long)
        per.index_add_(0, self.group_gripper.cpu(), self.group_len.cpu())
        return {g: int(n) for g, n in zip(self.grippers, per.tolist(), strict=True) if n}

    def to(self, device: torch.device | str) -> TensorData:
        """The same split with every tensor on ``device``."""
        values = {}
        for f in fields(self):
            v = getattr(self, f.name)
            values[f.name] = v.to(device) if isinstance(v, torch.Tensor) else v
        return TensorData(**values)

    def save(self, path: str | Path, specs: dict[str, GripperSpec]) -> Path:
        """Write the split and the gripper specs as one ``.npz`` (no pickle; normals and
        curvature in float16, no k-NN graph: :func:`load_packed` rebuilds it), atomically.
        About 50 MB for the ``default`` train split, and training from it needs no gripper
        assets or simulator: small enough to carry to a GPU machine."""
        path = Path(path)
        arrays = {"grippers": np.array(self.grippers), "scene_ids": np.array(self.scene_ids)}
        for g in self.grippers:
            for name in SPEC_ARRAYS:
                arrays[f"spec.{g}.{name}"] = np.asarray(getattr(specs[g], name))
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, torch.Tensor) and f.name != "knn":
                a = v.cpu().numpy()
                arrays[f.name] = a.astype(np.float16) if f.name in _HALF else a
        arrays["knn_k"] = np.array(self.knn.shape[-1])
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        return path

    def nbytes(self) -> int:
        return sum(
            getattr(self, f.name).numel() * getattr(self, f.name).element_size()
            for f in fields(self)
            if isinstance(getattr(self, f.name), torch.Tensor)
        )


_HALF = ("normals", "curvature")
SPEC_ARRAYS = ("joint_limits", "open_joints", "palm_point", "approach_axis", "cloud")
PACKED_SUFFIX = ".npz"


def load_packed(
    path: str | Path, knn: int | None = None
) -> tuple[TensorData, dict[str, GripperSpec]]:
    """A split and the gripper specs written by :meth:`TensorData.save` (k-NN graph
    rebuilt with ``knn`` neighbours)."""
    path = Path(path)
    z = _open_pack(path)
    try:
        with z:
            data, specs = _unpack(z, path, knn)
    except (KeyError, ValueError, EOFError, OSError, zipfile.BadZipFile, zlib.error) as exc:
        raise SeededGraspError(
            f"{path} is a damaged packed split ({type(exc).__name__}: {exc}); pack it again "
            "with `seededgrasp train --data DIR --pack FILE`"
        ) from None
    xyz = data.xyz
    check(
        xyz.ndim == 3 and xyz.shape[-1] == 3 and data.normals.shape == xyz.shape,
        f"{path}: scene clouds are {tuple(xyz.shape)}, normals {tuple(data.normals.shape)}",
    )
    return data, specs


def packed_grippers(path: str | Path) -> tuple[str, ...]:
    """The grippers a split was packed for (the model that trains on it serves these)."""
    with _open_pack(Path(path)) as z:
        return tuple(str(g) for g in z["grippers"])


def _open_pack(path: Path):
    try:
        return np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise SeededGraspError(f"{path} is not a packed training split ({exc})") from None


def _unpack(z, path: Path, knn: int | None) -> tuple[TensorData, dict[str, GripperSpec]]:
    names = {f.name for f in fields(TensorData)} - {"grippers", "scene_ids", "knn"}
    missing = sorted(names - set(z.files))
    if missing:
        raise SeededGraspError(
            f"{path} lacks arrays {missing}; write it with `seededgrasp train --data DIR --pack FILE`"
        )
    values: dict = {n: torch.as_tensor(z[n]) for n in names}
    for n in _HALF:
        values[n] = values[n].float()
    k = int(z["knn_k"]) if knn is None else knn
    pts = z["xyz"]
    check(bool(np.isfinite(pts).all()), f"{path}: scene clouds hold NaN or inf")
    values["knn"] = torch.as_tensor(knn_graph(pts, k).astype(np.int32))
    grippers = tuple(str(g) for g in z["grippers"])
    specs = {
        g: GripperSpec(name=g, **{n: z[f"spec.{g}.{n}"] for n in SPEC_ARRAYS}) for g in grippers
    }
    data = TensorData(grippers=grippers, scene_ids=[str(s) for s in z["scene_ids"]], **values)
    return data, specs


Group = tuple[int, int, int, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""One group's rows: (gripper id, scene index, key within the scene, palm (M, 3), Euler
angles (M, 3), joints (M, 16), seed indices (M, 8)); groups are ordered by these first three."""


def load_split(
    source: GraspSource,
    specs: dict[str, GripperSpec],
    grippers: tuple[str, ...],
    knn: int,
    progress: bool = False,
) -> TensorData:
    """Every grasp of ``source`` whose gripper is in ``grippers`` (model order), as tensors."""
    used = [g for g in source.grippers() if g in grippers]
    unknown = [g for g in source.grippers() if g not in grippers]
    if not used:
        raise SeededGraspError(
            f"the training data has grasps of {', '.join(source.grippers()) or 'no gripper'}, "
            f"none of which the model serves ({', '.join(grippers)}); train a model for them "
            f"with `seededgrasp train --grippers {' '.join(source.grippers())}`"
        )
    if unknown:
        warnings.warn(
            f"the training data also has grasps of {', '.join(unknown)}, which the model does "
            f"not serve ({', '.join(grippers)}): they are left out; add them with --grippers",
            stacklevel=2,
        )
    scenes_of = {g: set(source.scenes(g)) for g in used}
    order = list(dict.fromkeys(s for g in used for s in source.scenes(g)))  # first-seen order
    scene_index: dict[str, int] = {}
    xyz, nrm, cur = [], [], []
    recs: list[Group] = []
    it = order
    if progress:
        from tqdm import tqdm

        it = tqdm(order, desc="load train split", unit="scene", dynamic_ncols=True)
    for scene in it:
        for g in used:
            if scene not in scenes_of[g]:
                continue
            for k, obj in enumerate(source.objects(g, scene)):
                block = source.grasps(g, scene, obj)
                if scene not in scene_index:
                    scene_index[scene] = len(xyz)
                    xyz.append(np.asarray(block.scene_points, np.float32))
                    nrm.append(np.asarray(block.scene_normals, np.float32))
                    cur.append(np.asarray(block.scene_curvature, np.float32))
                spec = specs[g]
                vec = pose_to_vector(
                    block.palm_positions, block.hand_rotations, block.joints, np.zeros(3), spec
                )  # (M, 22) with the palm in world coordinates
                recs.append(
                    (
                        grippers.index(g),
                        scene_index[scene],
                        k,
                        vec[:, :3],
                        vec[:, 3:6],
                        vec[:, 6:],
                        np.asarray(block.seed_indices, np.int64),
                    )
                )
    return assemble(recs, list(scene_index), xyz, nrm, cur, grippers, knn)


def assemble(
    recs: list[Group],
    scene_ids: list[str],
    xyz: list[np.ndarray],
    nrm: list[np.ndarray],
    cur: list[np.ndarray],
    grippers: tuple[str, ...],
    knn: int,
) -> TensorData:
    """The :class:`TensorData` layout (module docstring) of grasp groups on scenes: groups
    sorted, cells and each gripper's cells as ranges, the scenes' k-NN graphs built."""
    n_points = {len(p) for p in xyz}
    if len(n_points) != 1:
        raise SeededGraspError(f"training scenes have different point counts: {sorted(n_points)}")
    recs.sort(key=lambda r: (r[0], r[1], r[2]))
    group_gripper = np.array([r[0] for r in recs], np.int64)
    group_scene = np.array([r[1] for r in recs], np.int64)
    group_len = np.array([len(r[3]) for r in recs], np.int64)
    group_start = np.concatenate([[0], np.cumsum(group_len)[:-1]]).astype(np.int64)
    # cells: runs of equal (gripper, scene) among the sorted groups
    key = group_gripper * (len(xyz) + 1) + group_scene
    new_cell = np.r_[True, key[1:] != key[:-1]]
    cell_of_group = np.cumsum(new_cell) - 1
    n_cells = int(cell_of_group[-1]) + 1
    cell_start, cell_len = _ranges(cell_of_group, n_cells)
    cell_gripper = group_gripper[cell_start]
    gripper_cell_start, gripper_cell_len = _ranges(cell_gripper, len(grippers))
    pts = np.stack(xyz)
    graphs = knn_graph(pts, knn).astype(np.int32)
    f32 = torch.float32
    cat = np.concatenate
    return TensorData(
        grippers=tuple(grippers),
        scene_ids=list(scene_ids),
        xyz=torch.as_tensor(pts, dtype=f32),
        normals=torch.as_tensor(np.stack(nrm), dtype=f32),
        curvature=torch.as_tensor(np.stack(cur), dtype=f32),
        knn=torch.as_tensor(graphs),
        palm=torch.as_tensor(cat([r[3] for r in recs]), dtype=f32),
        euler=torch.as_tensor(cat([r[4] for r in recs]), dtype=f32),
        joints=torch.as_tensor(cat([r[5] for r in recs]), dtype=f32).reshape(-1, MAX_JOINTS),
        seeds=torch.as_tensor(cat([r[6] for r in recs])).reshape(-1, NUM_SEEDS),
        group_start=torch.as_tensor(group_start),
        group_len=torch.as_tensor(group_len),
        group_scene=torch.as_tensor(group_scene),
        group_gripper=torch.as_tensor(group_gripper),
        cell_start=torch.as_tensor(cell_start),
        cell_len=torch.as_tensor(cell_len),
        gripper_cell_start=torch.as_tensor(gripper_cell_start),
        gripper_cell_len=torch.as_tensor(gripper_cell_len),
    )
