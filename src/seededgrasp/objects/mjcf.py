"""Putting objects into a MuJoCo ``MjSpec``: a free body, convex collision geoms, visual geoms."""

from __future__ import annotations

import mujoco
import numpy as np

from seededgrasp.objects.spec import ObjectSpec, Part

# Geom groups: visual geoms are drawn (group 1); collision geoms are hidden (group 3).
VISUAL_GROUP = 1
COLLISION_GROUP = 3

_GEOM_TYPES = {
    "box": mujoco.mjtGeom.mjGEOM_BOX,
    "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
    "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
    "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE,
    "mesh": mujoco.mjtGeom.mjGEOM_MESH,
}


def _add_part(
    spec: mujoco.MjSpec, body: mujoco.MjsBody, part: Part, name: str, collide: bool
) -> mujoco.MjsGeom:
    kwargs: dict = {
        "name": name,
        "type": _GEOM_TYPES[part.kind],
        "pos": list(part.pos),
        "quat": list(part.quat),
    }
    if part.kind == "mesh":
        spec.add_mesh(
            name=f"{name}_mesh",
            uservert=np.asarray(part.vertices, np.float32).ravel().tolist(),
            userface=np.asarray(part.faces, np.int32).ravel().tolist(),
        )
        kwargs["meshname"] = f"{name}_mesh"
    else:
        size = list(part.size) + [0.0] * (3 - len(part.size))
        kwargs["size"] = size
    return body.add_geom(**kwargs)


def add_object(
    spec: mujoco.MjSpec,
    obj: ObjectSpec,
    name: str,
    pos: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 0.0),
    quat: np.ndarray | tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0),
    free: bool = True,
    friction: tuple[float, float, float] = (1.0, 0.005, 0.0001),
    condim: int = 4,
) -> mujoco.MjsBody:
    """Add ``obj`` as body ``name`` (with a free joint unless ``free=False``) to ``spec``.

    Collision geoms carry the mass from ``obj.density`` and are hidden from cameras when
    visual parts exist; all geoms share the object's colour, so renders show catalog colours.
    """
    body = spec.worldbody.add_body(name=name, pos=list(pos), quat=list(quat))
    if free:
        body.add_freejoint(name=f"{name}_free")
    rgba = [*obj.rgb, 1.0]
    has_visual = bool(obj.visual)
    for i, part in enumerate(obj.collision):
        g = _add_part(spec, body, part, f"{name}_col{i}", collide=True)
        g.density = obj.density
        g.rgba = rgba
        g.condim = condim
        g.friction = list(friction)
        g.group = COLLISION_GROUP if has_visual else VISUAL_GROUP
    for i, part in enumerate(obj.visual):
        g = _add_part(spec, body, part, f"{name}_vis{i}", collide=False)
        g.contype = 0
        g.conaffinity = 0
        g.density = 0.0
        g.rgba = rgba
        g.group = VISUAL_GROUP
    return body
