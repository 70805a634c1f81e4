"""Point-cloud encoders: Fourier point features and EdgeConv over k nearest neighbours.

EdgeConv (DGCNN) computes h_i = max_j sigma(W [x_i, x_j - x_i]) over i's k neighbours. With
a one-layer edge MLP and a monotone sigma this equals sigma(A x_i + max_j B x_j) with
A = W_1 - W_2 and B = W_2, which is what :class:`EdgeConv` evaluates: the same function,
k times fewer multiply-adds. The graph is the static xyz k-NN graph (computed once).
"""

from __future__ import annotations

import math

import torch
from torch import nn


def fourier_features(xyz: torch.Tensor, freqs: int, base: float) -> torch.Tensor:
    """[xyz, sin(2 pi f xyz), cos(2 pi f xyz)] for f = base * 2^k, k < freqs: (..., 3 + 6F)."""
    if freqs == 0:
        return xyz
    f = base * (2.0 ** torch.arange(freqs, dtype=xyz.dtype, device=xyz.device))  # (F,)
    ang = 2 * math.pi * xyz[..., None] * f  # (..., 3, F)
    enc = torch.cat([ang.sin(), ang.cos()], dim=-1).flatten(-2)  # (..., 6F)
    return torch.cat([xyz, enc], dim=-1)  # (..., 3 + 6F)


def knn_indices(xyz: torch.Tensor, k: int) -> torch.Tensor:
    """Indices (B, N, k) of each point's k nearest neighbours (itself included)."""
    d = torch.cdist(xyz, xyz)  # (B, N, N)
    return d.topk(k, dim=-1, largest=False).indices  # (B, N, k)


def gather_max(x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
    """max over neighbours: x (B, N, C), idx (B, N, k) -> (B, N, C).

    With autograd, the argmax is found without it, then the winners are gathered, so the
    backward pass is one scatter instead of amax's tie-splitting over the (B, N, k, C)
    tensor. Without (sampling, eval), the values alone: amax, the same numbers (a max is
    exact), about ten times faster than finding the argmax at cpu-small's widths (twice at
    256 channels).
    """
    B, N, C = x.shape
    k = idx.shape[-1]
    flat = (idx + torch.arange(B, device=x.device)[:, None, None] * N).reshape(-1)  # (B*N*k,)
    if not (torch.is_grad_enabled() and x.requires_grad):
        return x.reshape(B * N, C).index_select(0, flat).reshape(B, N, k, C).amax(dim=2)
    with torch.no_grad():
        nbr = x.reshape(B * N, C).index_select(0, flat).reshape(B, N, k, C)  # (B, N, k, C)
        arg = nbr.max(
            dim=2
        ).indices  # (B, N, C) neighbour slot of each channel's max (max() beats argmax() here)
        winner = idx.gather(2, arg)  # (B, N, C) point index of each channel's max
    return x.gather(1, winner)  # (B, N, C)


class EdgeConv(nn.Module):
    """One EdgeConv layer, max aggregation, then LayerNorm and LeakyReLU per point."""

    def __init__(self, c_in: int, c_out: int) -> None:
        super().__init__()
        self.center = nn.Linear(c_in, c_out)  # W_1 - W_2 (+ bias)
        self.neighbour = nn.Linear(c_in, c_out, bias=False)  # W_2
        self.norm = nn.LayerNorm(c_out)
        self.act = nn.LeakyReLU(0.2)

    def forward(self, x: torch.Tensor, idx: torch.Tensor) -> torch.Tensor:
        h = self.center(x) + gather_max(self.neighbour(x), idx)  # (B, N, C_out)
        return self.act(self.norm(h))  # (B, N, C_out)


class PointEncoder(nn.Module):
    """Stacked EdgeConvs; all layer outputs concatenated and mixed to ``out_dim`` per point."""

    def __init__(self, c_in: int, channels: tuple[int, ...], out_dim: int, k: int) -> None:
        super().__init__()
        self.k = k
        widths = (c_in, *channels)
        self.layers = nn.ModuleList(
            EdgeConv(a, b) for a, b in zip(widths[:-1], widths[1:], strict=True)
        )
        self.mix = nn.Sequential(
            nn.Linear(sum(channels), out_dim),
            nn.LayerNorm(out_dim),
            nn.LeakyReLU(0.2),
            nn.Linear(out_dim, out_dim),
        )

    def forward(
        self, feats: torch.Tensor, xyz: torch.Tensor, idx: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Per-point features (B, N, D); ``idx`` (B, N, k) is the k-NN graph if precomputed."""
        if idx is None:
            idx = knn_indices(xyz, self.k)  # (B, N, k)
        outs, h = [], feats  # (B, N, C_in)
        for layer in self.layers:
            h = layer(h, idx)  # (B, N, C_l)
            outs.append(h)
        return self.mix(torch.cat(outs, dim=-1))  # (B, N, D)


def point_inputs(
    xyz: torch.Tensor,
    normals: torch.Tensor,
    curvature: torch.Tensor,
    freqs: int,
    base: float,
    seed_xyz: torch.Tensor | None = None,
) -> torch.Tensor:
    """Per-point input features: Fourier(xyz), normal, curvature [, distance to the seed]."""
    parts = [fourier_features(xyz, freqs, base), normals, curvature[..., None]]  # (B, N, *)
    if seed_xyz is not None:
        parts.append((xyz - seed_xyz[:, None, :]).norm(dim=-1, keepdim=True))  # (B, N, 1)
    return torch.cat(parts, dim=-1)  # (B, N, 3 + 6F + 4 [+ 1])


def input_dim(freqs: int, with_seed: bool) -> int:
    return 3 + 6 * freqs + 4 + int(with_seed)
