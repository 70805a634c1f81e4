"""The straight (rectified) conditional flow path and its time distribution.

x_t = (1 - t) x0 + t x1 with target velocity u = x1 - x0 (conditional flow matching with
sigma_min = 0). Time is drawn from Beta(a, b); the method's (1.5, 1.0) biases toward t -> 1,
near the data, where the fine corrections are learnt.
"""

from __future__ import annotations

import numpy as np
import torch

from seededgrasp.errors import SeededGraspError


def interpolate(x0: torch.Tensor, x1: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
    """Point on the straight path at time t: (B, D) x0, x1 and (B,) t -> (B, D)."""
    t = t.reshape(-1, *([1] * (x0.dim() - 1)))
    return (1.0 - t) * x0 + t * x1


def target_velocity(x0: torch.Tensor, x1: torch.Tensor) -> torch.Tensor:
    """The constant velocity of the straight path, x1 - x0 (B, D)."""
    return x1 - x0


def sample_time(
    rng: np.random.Generator, n: int, alpha: float = 1.5, beta: float = 1.0
) -> np.ndarray:
    """(n,) flow times in [0, 1] drawn from Beta(alpha, beta) with ``rng``."""
    if not (alpha > 0 and beta > 0):
        raise SeededGraspError(f"Beta time parameters must be > 0, got ({alpha}, {beta})")
    return rng.beta(alpha, beta, size=n)
