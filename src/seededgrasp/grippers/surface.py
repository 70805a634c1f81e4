"""The hand's collision surface as triangle meshes per body, and area-weighted sampling.

Every collision geom (mesh or primitive) becomes a ``trimesh`` in its body's frame; points
are sampled once over the whole surface (area-weighted, from a seed) and remembered as
(body, local point, local normal), so a configuration only costs one FK and a transform.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import trimesh

from seededgrasp.geometry import quat_to_matrix

G = mujoco.mjtGeom


@dataclass(frozen=True)
class SurfaceSample:
    """Points on the surface in their body frames: body index per point, point, normal."""

    body: np.ndarray  # (n,) index into the list of body names
    local: np.ndarray  # (n, 3)
    normal: np.ndarray  # (n, 3) unit face normals in the body frame


def geom_mesh(model: mujoco.MjModel, g: int) -> trimesh.Trimesh:
    """The surface of geom ``g`` in its own frame."""
    t, size = model.geom_type[g], model.geom_size[g]
    if t == G.mjGEOM_MESH:
        m = model.geom_dataid[g]
        v0, nv = model.mesh_vertadr[m], model.mesh_vertnum[m]
        f0, nf = model.mesh_faceadr[m], model.mesh_facenum[m]
        return trimesh.Trimesh(
            model.mesh_vert[v0 : v0 + nv].copy(),
            model.mesh_face[f0 : f0 + nf].copy(),
            process=False,
        )
    if t == G.mjGEOM_BOX:
        return trimesh.creation.box(extents=2 * size)
    if t == G.mjGEOM_SPHERE:
        return trimesh.creation.icosphere(subdivisions=3, radius=size[0])
    if t == G.mjGEOM_CAPSULE:
        return trimesh.creation.capsule(height=2 * size[1], radius=size[0], count=[24, 24])
    if t == G.mjGEOM_CYLINDER:
        return trimesh.creation.cylinder(radius=size[0], height=2 * size[1], sections=32)
    if t == G.mjGEOM_ELLIPSOID:
        sphere = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
        sphere.apply_scale(size)
        return sphere
    raise ValueError(f"geom type {G(t).name} has no surface to sample")


def body_meshes(model: mujoco.MjModel, bodies: list[int]) -> dict[int, trimesh.Trimesh]:
    """One mesh per body (collision geoms only), in the body frame; bodies without geoms omitted."""
    parts: dict[int, list[trimesh.Trimesh]] = {}
    for g in range(model.ngeom):
        b = int(model.geom_bodyid[g])
        if b not in bodies or (model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0):
            continue
        mesh = geom_mesh(model, g)
        T = np.eye(4)
        T[:3, :3] = quat_to_matrix(model.geom_quat[g])
        T[:3, 3] = model.geom_pos[g]
        mesh.apply_transform(T)
        parts.setdefault(b, []).append(mesh)
    return {b: trimesh.util.concatenate(ms) for b, ms in parts.items()}


def sample_surface(meshes: list[trimesh.Trimesh], n: int, seed: int) -> SurfaceSample:
    """``n`` points over all ``meshes`` together, area-weighted and deterministic for ``seed``."""
    owner = np.concatenate([np.full(len(m.faces), i) for i, m in enumerate(meshes)])
    combined = trimesh.util.concatenate(meshes)
    rng = np.random.default_rng(seed)
    points, faces = trimesh.sample.sample_surface(combined, n, seed=rng)
    normals = combined.face_normals[faces]
    return SurfaceSample(body=owner[faces], local=np.asarray(points), normal=np.asarray(normals))
