"""Pure flow-matching math: the straight path, time sampling, guided Euler sampling."""

from seededgrasp.flow.path import interpolate, sample_time, target_velocity
from seededgrasp.flow.solver import euler_solve, guided_velocity, num_steps

__all__ = [
    "euler_solve",
    "guided_velocity",
    "interpolate",
    "num_steps",
    "sample_time",
    "target_velocity",
]
