"""Objects from a folder in the YCB layout: ``catalog.json`` + ``<id>/textured.obj``
(+ optional ``<id>/collision_vhacd.obj`` with one convex hull per ``o`` block).

``catalog.json`` maps each id to ``{"name", "description", "rgb"}`` and optionally
``"density"`` (kg/m^3) and ``"scale"`` (multiplies the mesh coordinates, e.g. 0.001 for mm).
Without ``collision_vhacd.obj`` the convex hull of the visual mesh is the collider.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import trimesh

from seededgrasp.errors import SeededGraspError, missing_path
from seededgrasp.objects.spec import ObjectSpec, Part

CATALOG = "catalog.json"
VISUAL_FILE = "textured.obj"
COLLISION_FILE = "collision_vhacd.obj"
DEFAULT_DENSITY = 400.0  # kg/m^3: gives YCB-like masses for solid scans (coffee can ~0.45 kg)


def read_obj_blocks(path: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """(vertices, faces) per ``o`` block of an OBJ whose vertex indices are global.

    trimesh merges the blocks of a V-HACD file into one mesh; each hull must stay its own
    convex geom (loaded as one mesh, the simulation blows up).
    """
    verts: list[list[float]] = []
    blocks: list[list[list[int]]] = [[]]
    for line in path.read_text().splitlines():
        if line.startswith("v "):
            verts.append([float(x) for x in line.split()[1:4]])
        elif line.startswith("o ") and blocks[-1]:
            blocks.append([])
        elif line.startswith("f "):
            blocks[-1].append([int(tok.split("/")[0]) - 1 for tok in line.split()[1:]])
    V = np.asarray(verts, dtype=np.float64)
    out = []
    for faces in blocks:
        if not faces:
            continue
        tri = [[f[0], f[i], f[i + 1]] for f in faces for i in range(1, len(f) - 1)]
        F = np.asarray(tri, dtype=np.int64)
        used, inverse = np.unique(F, return_inverse=True)
        out.append((V[used], inverse.reshape(F.shape)))
    return out


def read_catalog(folder: Path) -> dict[str, dict]:
    path = folder / CATALOG
    if not folder.is_dir():
        raise SeededGraspError(
            f"object folder {folder} {missing_path(folder, 'folder')}; give a folder with "
            f"{CATALOG} and one sub-folder per object (docs/objects.md)"
        )
    if not path.is_file():
        raise SeededGraspError(
            f"{folder} has no {CATALOG}; an object folder needs {CATALOG} mapping each object id "
            'to {"name", "description", "rgb"} (see docs/objects.md)'
        )
    try:
        catalog = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise SeededGraspError(f"{path} is not valid JSON ({exc}); fix the file") from None
    if not isinstance(catalog, dict):
        raise SeededGraspError(f"{path} must be a JSON object mapping object ids to entries")
    for oid, entry in catalog.items():
        missing = [k for k in ("name", "description", "rgb") if k not in entry]
        if missing:
            raise SeededGraspError(f"{path}: entry {oid!r} lacks {', '.join(missing)}")
    return catalog


def load_object(folder: Path, oid: str, entry: dict, source: str) -> ObjectSpec:
    """Build one object from ``folder/oid`` and its catalog entry."""
    obj_dir = folder / oid
    visual_path = obj_dir / VISUAL_FILE
    if not visual_path.is_file():
        raise SeededGraspError(f"object {oid!r}: {visual_path} is missing")
    scale = float(entry.get("scale", 1.0))
    mesh = trimesh.load(visual_path, force="mesh", process=False)
    visual = Part("mesh", vertices=np.asarray(mesh.vertices) * scale, faces=np.asarray(mesh.faces))
    col_path = obj_dir / COLLISION_FILE
    if col_path.is_file():
        hulls = [(v * scale, f) for v, f in read_obj_blocks(col_path) if len(v) >= 4]
    else:
        hull = trimesh.Trimesh(visual.vertices, visual.faces, process=False).convex_hull
        hulls = [(np.asarray(hull.vertices), np.asarray(hull.faces))]
    collision = tuple(Part("mesh", vertices=v, faces=f) for v, f in hulls)
    return ObjectSpec(
        id=oid,
        name=str(entry["name"]),
        description=str(entry["description"]),
        rgb=tuple(float(c) for c in entry["rgb"]),
        source=source,
        collision=collision,
        visual=(visual,),
        density=float(entry.get("density", DEFAULT_DENSITY)),
    )
