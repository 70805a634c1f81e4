"""Import the package first so MUJOCO_GL=egl is set before any test imports mujoco."""

import seededgrasp  # noqa: F401
