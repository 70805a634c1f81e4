"""What an object is: identity (id, name, description, colour) plus collision and visual parts.

A part is a MuJoCo primitive (box, cylinder, sphere, capsule) or a mesh, posed in the object
frame. Collision parts are convex (primitives or V-HACD hulls); visual parts are what the
cameras see. The same data builds the MuJoCo body and the trimesh surface used for geometry.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import trimesh

from seededgrasp.errors import SeededGraspError

PRIMITIVES = ("box", "cylinder", "sphere", "capsule", "mesh")


@dataclass(frozen=True)
class Part:
    """One geom in the object frame. ``size`` follows MuJoCo (half sizes, radius, half length)."""

    kind: str
    size: tuple[float, ...] = ()
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    vertices: np.ndarray | None = field(default=None, compare=False, repr=False)
    faces: np.ndarray | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.kind not in PRIMITIVES:
            raise ValueError(f"unknown part kind {self.kind!r}; valid: {', '.join(PRIMITIVES)}")
        if self.kind == "mesh" and (self.vertices is None or self.faces is None):
            raise ValueError("a mesh part needs vertices and faces")

    def to_trimesh(self) -> trimesh.Trimesh:
        """The part's surface as a mesh in the object frame."""
        if self.kind == "mesh":
            mesh = trimesh.Trimesh(self.vertices, self.faces, process=False)
        elif self.kind == "box":
            mesh = trimesh.creation.box(extents=2 * np.asarray(self.size[:3]))
        elif self.kind == "sphere":
            mesh = trimesh.creation.icosphere(subdivisions=3, radius=self.size[0])
        elif self.kind == "cylinder":
            mesh = trimesh.creation.cylinder(
                radius=self.size[0], height=2 * self.size[1], sections=32
            )
        else:  # capsule
            mesh = trimesh.creation.capsule(
                radius=self.size[0], height=2 * self.size[1], count=[16, 16]
            )
        T = np.eye(4)
        T[:3, :3] = trimesh.transformations.quaternion_matrix(self.quat)[:3, :3]
        T[:3, 3] = self.pos
        return mesh.apply_transform(T)


@dataclass(frozen=True, eq=False)
class ObjectSpec:
    """A graspable object: identity, colour, and how to build it.

    ``collision`` parts are convex and carry the mass (``density`` in kg/m^3);
    ``visual`` parts are rendered (empty: the collision parts are rendered).
    """

    id: str
    name: str
    description: str
    rgb: tuple[float, float, float]
    source: str
    collision: tuple[Part, ...]
    visual: tuple[Part, ...] = ()
    density: float = 400.0

    def __post_init__(self) -> None:
        if not self.collision:
            raise SeededGraspError(f"object {self.id!r} has no collision parts")
        if len(self.rgb) != 3 or not all(0.0 <= c <= 1.0 for c in self.rgb):
            raise SeededGraspError(
                f"object {self.id!r}: rgb must be three values in [0, 1], not {list(self.rgb)}"
            )
        if not self.density > 0:
            raise SeededGraspError(f"object {self.id!r}: density must be > 0, not {self.density}")

    @cached_property
    def surface(self) -> trimesh.Trimesh:
        """The visible surface (visual parts, else collision parts) as one mesh."""
        parts = self.visual or self.collision
        return trimesh.util.concatenate([p.to_trimesh() for p in parts])

    @cached_property
    def collision_mesh(self) -> trimesh.Trimesh:
        """All collision parts as one mesh (convex pieces, possibly overlapping)."""
        return trimesh.util.concatenate([p.to_trimesh() for p in self.collision])

    @cached_property
    def volume(self) -> float:
        """Volume of the collision parts (m^3), summed per convex piece."""
        return float(sum(abs(p.to_trimesh().convex_hull.volume) for p in self.collision))

    @property
    def mass(self) -> float:
        return self.density * self.volume

    @property
    def extents(self) -> np.ndarray:
        """Axis-aligned size (3,) of the collision geometry in the object frame."""
        return self.collision_mesh.extents

    def __repr__(self) -> str:
        return f"ObjectSpec(id={self.id!r}, name={self.name!r}, source={self.source!r})"
