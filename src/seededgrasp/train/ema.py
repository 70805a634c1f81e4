"""Exponential moving average (EMA) of the weights: the copy that validation and sampling use.

Raw weights under a constant learning rate move a lot between checkpoints; as in DiT, the
grasps come from an average of recent weights. The decay warms up as
``min(decay, (1 + n) / (10 + n))`` after ``n`` updates, so a short run is not dominated by
its random initial weights.
"""

from __future__ import annotations

from typing import Any

import torch
from torch.optim.swa_utils import AveragedModel


def warmup_decay(decay: float, updates: int) -> float:
    """The decay used for the update after ``updates`` earlier ones."""
    return min(decay, (1.0 + updates) / (10.0 + updates))


def ema_of(net: torch.nn.Module, decay: float) -> AveragedModel | None:
    """An EMA copy of ``net`` (buffers kept equal to the net's), or None when ``decay`` is 0."""
    if decay == 0:
        return None

    def update(avg: list[torch.Tensor], cur: list[torch.Tensor], n: torch.Tensor) -> None:
        torch._foreach_lerp_(avg, cur, 1.0 - warmup_decay(decay, int(n)))

    return AveragedModel(net, multi_avg_fn=update).requires_grad_(False)


def ema_state(ema: AveragedModel | None) -> dict[str, Any] | None:
    """What a checkpoint stores: the averaged weights and how many updates made them."""
    if ema is None:
        return None
    return {"weights": ema.module.state_dict(), "updates": int(ema.n_averaged)}


def load_ema_state(ema: AveragedModel | None, state: dict[str, Any] | None) -> None:
    """Restore :func:`ema_state` into ``ema``; without a saved state, the EMA restarts."""
    if ema is None or state is None:
        return
    ema.module.load_state_dict(state["weights"])
    ema.n_averaged.fill_(int(state["updates"]))
