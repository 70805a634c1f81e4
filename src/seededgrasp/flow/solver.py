"""Forward-Euler integration of a velocity field, with classifier-free guidance.

The solver knows nothing about the model: it takes any ``velocity(x, t) -> v`` callable.
:func:`guided_velocity` combines a conditional and an unconditional field as
``v = v_u + w (v_c - v_u)``; w = 1 is the conditional field, w > 1 extrapolates away
from the unconditional one (the method uses w = 1.1).
"""

from __future__ import annotations

from collections.abc import Callable

import torch

from seededgrasp.errors import SeededGraspError

Velocity = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def num_steps(step: float, t0: float = 0.0, t1: float = 1.0) -> int:
    """How many Euler steps of size ``step`` cover [t0, t1] (0.2 over [0, 1] -> 5)."""
    if not step > 0:
        raise SeededGraspError(f"the Euler step must be > 0, got {step}")
    n = round((t1 - t0) / step)
    if n < 1 or abs(n * step - (t1 - t0)) > 1e-6:
        raise SeededGraspError(f"step {step} does not divide [{t0}, {t1}] into whole steps")
    return n


def guided_velocity(v_cond: torch.Tensor, v_uncond: torch.Tensor, w: float) -> torch.Tensor:
    """Classifier-free guidance: v_u + w (v_c - v_u)."""
    return v_uncond + w * (v_cond - v_uncond)


def euler_solve(
    velocity: Velocity,
    x0: torch.Tensor,
    step: float = 0.2,
    t0: float = 0.0,
    t1: float = 1.0,
    on_step: Callable[[int, torch.Tensor, torch.Tensor], None] | None = None,
) -> torch.Tensor:
    """Integrate dx/dt = velocity(x, t) from t0 to t1 with forward Euler; returns x(t1).

    ``velocity`` gets x (B, D) and t (B,); ``on_step(i, t, x)`` is called before step i.
    """
    n = num_steps(step, t0, t1)
    x = x0
    for i in range(n):
        t = torch.full((x.shape[0],), t0 + i * step, dtype=x.dtype, device=x.device)
        if on_step is not None:
            on_step(i, t, x)
        x = x + step * velocity(x, t)
    return x
