"""SeededGrasp: language-guided grasping in clutter for several grippers.

A VLM picks a seed point; a flow-matching model generates the full grasp for the chosen
gripper. Importing the package sets ``MUJOCO_GL=egl`` (headless rendering) unless the user
chose another backend, so it must happen before MuJoCo is imported.
"""

import os as _os

_os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"

from seededgrasp.errors import SeededGraspError  # noqa: E402

__all__ = ["SeededGrasp", "SeededGraspError", "__version__"]


def __getattr__(name: str):
    """``seededgrasp.SeededGrasp`` without importing torch at package import."""
    if name == "SeededGrasp":
        from seededgrasp.predict import SeededGrasp

        return SeededGrasp
    raise AttributeError(f"module 'seededgrasp' has no attribute {name!r}")
