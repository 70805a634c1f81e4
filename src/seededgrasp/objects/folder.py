"""Objects from a folder in the YCB layout: ``catalog.json`` + ``<id>/textured.obj``
(+ optional ``<id>/collision_vhacd.obj`` with one convex hull per ``o`` block).

``catalog.json`` maps each id to ``{"name", "description", "rgb"}`` and optionally
``"density"`` (kg/m^3) and ``"scale"`` (multiplies the mesh coordinates, e.g. 0.001 for mm).
Without ``collision_vhacd.obj`` the convex hull of the visual mesh is the collider.
Every entry is checked when the catalog is read, every mesh when it is loaded: a mistake is
a one-line :class:`SeededGraspError` naming the file and the key.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import trimesh

from seededgrasp.errors import SeededGraspError, check, missing_path
from seededgrasp.inputs import PLAIN_NAME_RULE, is_number, is_plain_name
from seededgrasp.objects.spec import ObjectSpec, Part

CATALOG = "catalog.json"
VISUAL_FILE = "textured.obj"
COLLISION_FILE = "collision_vhacd.obj"
DEFAULT_DENSITY = 400.0  # kg/m^3: gives YCB-like masses for solid scans (coffee can ~0.45 kg)
REQUIRED_KEYS = ("name", "description", "rgb")
OPTIONAL_KEYS = ("density", "scale")
MAX_SIZE = 1.0  # m across: no YCB object is over 0.5 m, so a larger mesh is in mm or cm
MIN_SIZE = 0.005  # m across: the smallest YCB object (the dice) is 17 mm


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
    """``folder/catalog.json``, every entry checked (:func:`check_entry`)."""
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
        check_entry(path, oid, entry)
    return catalog


def _json(value: object, limit: int = 40) -> str:
    """``value`` as (at most ``limit`` characters of) one line of JSON, for messages."""
    text = json.dumps(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def check_entry(path: Path, oid: str, entry: object) -> None:
    """Raise a one-line error naming ``path``, the id and the key unless ``entry`` is valid."""
    where = f"{path}: entry {oid!r}"
    check(
        is_plain_name(oid),
        f"{path}: object id {oid!r} must be the name of a sub-folder; {PLAIN_NAME_RULE}",
    )
    if not isinstance(entry, dict):
        raise SeededGraspError(
            f'{where} must be an object like {{"name": ..., "description": ..., "rgb": [r, g, b]}}'
            f", not {_json(entry)}"
        )
    missing = [k for k in REQUIRED_KEYS if k not in entry]
    check(not missing, f"{where} lacks {', '.join(missing)}")
    unknown = [k for k in entry if k not in REQUIRED_KEYS + OPTIONAL_KEYS]
    check(
        not unknown,
        f"{where} has unknown key {', '.join(map(repr, unknown))}; "
        f"valid keys: {', '.join(REQUIRED_KEYS + OPTIONAL_KEYS)}",
    )
    for key in ("name", "description"):
        value = entry[key]
        check(
            isinstance(value, str) and bool(value.strip()),
            f'{where}: "{key}" must be a non-empty string, not {_json(value)}',
        )
    rgb = entry["rgb"]
    check(
        isinstance(rgb, list) and len(rgb) == 3 and all(is_number(c) and 0 <= c <= 1 for c in rgb),
        f'{where}: "rgb" must be a list of three numbers in [0, 1] such as [0.8, 0.1, 0.1], '
        f"not {_json(rgb)}",
    )
    hints = {
        "density": f"kg/m^3, default {DEFAULT_DENSITY:g}",
        "scale": "e.g. 0.001 for a mesh in millimetres",
    }
    for key, hint in hints.items():
        if key in entry:
            value = entry[key]
            check(
                is_number(value) and value > 0,
                f'{where}: "{key}" must be a number > 0 ({hint}), not {_json(value)}',
            )


def check_mesh(path: Path, oid: str, vertices: np.ndarray, faces: np.ndarray, scale: float) -> None:
    """Raise a one-line error naming ``path`` unless the (scaled) mesh is a usable 3-D surface."""
    where, catalog = f"object {oid!r}: {path}", path.parent.parent / CATALOG
    check(
        len(vertices) > 0 and len(faces) > 0,
        f"{where} has no triangles (empty, or not a Wavefront OBJ with 'v' and 'f' lines); "
        "export the object's surface as a triangle mesh",
    )
    check(
        bool(np.isfinite(vertices).all()),
        f"{where} has non-finite vertex coordinates (nan or inf); fix or re-export the mesh",
    )
    centred = vertices - vertices.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False) if len(vertices) >= 3 else np.zeros(3)
    check(
        len(sv) == 3 and sv[2] > 1e-6 * sv[0],
        f"{where} is flat ({len(vertices)} vertices in one plane); "
        "an object needs a closed 3-D surface",
    )
    ext = vertices.max(axis=0) - vertices.min(axis=0)
    size = " x ".join(f"{e:.3g}" for e in ext)
    check(
        ext.max() <= MAX_SIZE,
        f"{where} is {size} m (scale {scale:g}), over {MAX_SIZE:g} m across; if the mesh is in "
        f'millimetres set "scale": 0.001 for {oid!r} in {catalog} (0.01 for centimetres)',
    )
    check(
        ext.max() >= MIN_SIZE,
        f"{where} is {size} m (scale {scale:g}), under {MIN_SIZE * 1000:g} mm across; "
        f'check "scale" for {oid!r} in {catalog} (a mesh in metres needs none)',
    )


def _load_visual(path: Path, oid: str, scale: float) -> Part:
    try:
        mesh = trimesh.load(path, force="mesh", process=False)
        vertices = np.asarray(mesh.vertices, dtype=np.float64) * scale
        faces = np.asarray(mesh.faces, dtype=np.int64)
    except Exception as exc:  # trimesh raises many kinds on a malformed file
        raise SeededGraspError(
            f"object {oid!r}: {path} is not a readable OBJ mesh ({type(exc).__name__}: "
            f"{str(exc).splitlines()[0] if str(exc) else 'no detail'}); fix or re-export it"
        ) from None
    check_mesh(path, oid, vertices, faces, scale)
    return Part("mesh", vertices=vertices, faces=faces)


def _load_hulls(path: Path, oid: str, scale: float) -> list[tuple[np.ndarray, np.ndarray]]:
    try:
        blocks = read_obj_blocks(path)
    except (ValueError, IndexError) as exc:
        raise SeededGraspError(
            f"object {oid!r}: {path} is not a readable OBJ of convex pieces ({exc}); "
            f"fix it, or delete it to use the convex hull of {VISUAL_FILE}"
        ) from None
    hulls = [(v * scale, f) for v, f in blocks if len(v) >= 4]
    check(
        bool(hulls),
        f"object {oid!r}: {path} holds no convex piece with 4 or more vertices; "
        f"regenerate it, or delete it to use the convex hull of {VISUAL_FILE}",
    )
    return hulls


def load_object(folder: Path, oid: str, entry: dict, source: str) -> ObjectSpec:
    """Build one object from ``folder/oid`` and its catalog entry (checked by :func:`check_entry`)."""
    obj_dir = folder / oid
    visual_path = obj_dir / VISUAL_FILE
    if not visual_path.is_file():
        raise SeededGraspError(
            f"object {oid!r}: {visual_path} {missing_path(visual_path)}; "
            f"each catalog id needs <id>/{VISUAL_FILE}"
        )
    scale = float(entry.get("scale", 1.0))
    visual = _load_visual(visual_path, oid, scale)
    col_path = obj_dir / COLLISION_FILE
    if col_path.is_file():
        hulls = _load_hulls(col_path, oid, scale)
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
