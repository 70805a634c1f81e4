"""Cluttered table scenes: generation (physics drop), the scene file, and its loader."""

from seededgrasp.scenes.format import SCHEMA_VERSION, list_dir
from seededgrasp.scenes.scene import Scene, SceneObject, load

__all__ = ["SCHEMA_VERSION", "Scene", "SceneObject", "list_dir", "load"]
