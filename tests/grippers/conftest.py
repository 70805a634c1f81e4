"""Shared fixtures: each built-in gripper in turn.

The helpers import ``seededgrasp`` (which sets ``MUJOCO_GL=egl``) before mujoco.
"""

from __future__ import annotations

import pytest
from gripper_helpers import JOINT_COUNTS

import seededgrasp.grippers as grippers


@pytest.fixture(params=sorted(JOINT_COUNTS))
def gripper(request) -> grippers.Gripper:
    return grippers.load(request.param)
