"""Helpers for the gripper tests (a world with a fixed box for closing).

mujoco is imported inside the function: ``seededgrasp`` (imported here first) must set
``MUJOCO_GL=egl`` before mujoco is imported, or the picture test cannot render headless.
"""

from __future__ import annotations

import numpy as np

import seededgrasp.grippers as grippers

JOINT_COUNTS = {"franka_panda": 2, "robotiq_3finger": 11, "allegro": 16}


def box_world(gripper, size, center_in_hand, pos=(0.0, 0.0, 0.5)):
    """A world with ``gripper`` floating (open) at ``pos`` and a fixed box in its hand frame."""
    import mujoco

    world = mujoco.MjSpec()
    hand = grippers.attach_floating(gripper, world, "h/", pos=pos)
    body = world.worldbody.add_body(name="box", pos=np.add(pos, center_in_hand))
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[s / 2 for s in size])
    model = world.compile()
    data = mujoco.MjData(model)
    hand.set_joints(model, data, gripper.open_joints)
    mujoco.mj_forward(model, data)
    return model, data, hand, model.body("box").id
