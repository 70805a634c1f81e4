"""Grasps per gripper: settings, MGG's JSON format (synthesis, filter and transfer live in
their own modules and import MuJoCo only when used)."""

from seededgrasp.grasps.config import AXES, SynthesisConfig, TransferConfig

__all__ = ["AXES", "SynthesisConfig", "TransferConfig"]
