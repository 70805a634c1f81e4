"""A small Diffusion Transformer over grasp tokens (after DiT's models.py).

Blocks are adaLN-Zero conditioned on the flow time and cross-attend to the condition
tokens (robot f_r and scene f_c). Modulation and output layers start at zero, so a fresh
model predicts zero velocity and each block starts as the identity.
"""

from __future__ import annotations

import math

import torch
from torch import nn


def modulate(x: torch.Tensor, shift: torch.Tensor, scale: torch.Tensor) -> torch.Tensor:
    return x * (1 + scale[:, None]) + shift[:, None]


class TimestepEmbedder(nn.Module):
    """Flow time t in [0, 1] -> (B, hidden) via sinusoids of 1000 t and an MLP."""

    def __init__(self, hidden: int, freq_dim: int = 256) -> None:
        super().__init__()
        self.freq_dim = freq_dim
        self.mlp = nn.Sequential(nn.Linear(freq_dim, hidden), nn.SiLU(), nn.Linear(hidden, hidden))

    def forward(self, t: torch.Tensor) -> torch.Tensor:
        half = self.freq_dim // 2
        freqs = torch.exp(-math.log(10000.0) * torch.arange(half, device=t.device) / half)  # (H/2,)
        ang = 1000.0 * t[:, None].float() * freqs[None]  # (B, H/2)
        emb = torch.cat([ang.cos(), ang.sin()], dim=-1)  # (B, 2*(H/2))
        if self.freq_dim % 2:
            emb = torch.cat([emb, torch.zeros_like(emb[:, :1])], dim=-1)  # (B, freq_dim)
        return self.mlp(emb.to(t.dtype))  # (B, hidden)


class DiTBlock(nn.Module):
    """Self-attention, cross-attention to the conditions, MLP; each adaLN-Zero gated."""

    def __init__(self, hidden: int, heads: int, mlp_ratio: float = 4.0) -> None:
        super().__init__()
        self.norm1 = nn.LayerNorm(hidden, elementwise_affine=False, eps=1e-6)
        self.attn = nn.MultiheadAttention(hidden, heads, batch_first=True)
        self.norm2 = nn.LayerNorm(hidden, elementwise_affine=False, eps=1e-6)
        self.cross = nn.MultiheadAttention(hidden, heads, batch_first=True)
        self.norm3 = nn.LayerNorm(hidden, elementwise_affine=False, eps=1e-6)
        width = int(hidden * mlp_ratio)
        self.mlp = nn.Sequential(
            nn.Linear(hidden, width), nn.GELU(approximate="tanh"), nn.Linear(width, hidden)
        )
        self.adaLN_modulation = nn.Sequential(nn.SiLU(), nn.Linear(hidden, 9 * hidden))
        nn.init.zeros_(self.adaLN_modulation[-1].weight)
        nn.init.zeros_(self.adaLN_modulation[-1].bias)

    def cross_attend(self, h: torch.Tensor, memory: torch.Tensor) -> torch.Tensor:
        """Cross-attention of h (B*M, T, H) to memory (B, n_mem, H); rows b*M .. b*M + M-1
        share memory b, so their M*T queries attend together (the same values as repeating
        the memory M times, with its keys and values projected once)."""
        n, T, H = h.shape
        m = n // memory.shape[0]
        q = h.reshape(memory.shape[0], m * T, H)  # (B, M*T, H)
        out = self.cross(q, memory, memory, need_weights=False)[0]  # (B, M*T, H)
        return out.reshape(n, T, H)  # (B*M, T, H)

    def forward(self, x: torch.Tensor, c: torch.Tensor, memory: torch.Tensor) -> torch.Tensor:
        """x (B*M, T, H) grasp tokens, c (B*M, H) time embedding (or (1, H): one time for
        all rows, broadcast), memory (B, n_mem, H)."""
        (sh1, sc1, g1, sh2, sc2, g2, sh3, sc3, g3) = self.adaLN_modulation(c).chunk(
            9, dim=-1
        )  # 9 x (B or 1, H)
        h = modulate(self.norm1(x), sh1, sc1)  # (B, T, H)
        x = x + g1[:, None] * self.attn(h, h, h, need_weights=False)[0]  # (B, T, H)
        h = modulate(self.norm2(x), sh2, sc2)  # (B, T, H)
        x = x + g2[:, None] * self.cross_attend(h, memory)  # (B, T, H)
        h = modulate(self.norm3(x), sh3, sc3)  # (B, T, H)
        return x + g3[:, None] * self.mlp(h)  # (B, T, H)


class FinalLayer(nn.Module):
    """adaLN-modulated LayerNorm before the per-token output heads."""

    def __init__(self, hidden: int) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(hidden, elementwise_affine=False, eps=1e-6)
        self.adaLN_modulation = nn.Sequential(nn.SiLU(), nn.Linear(hidden, 2 * hidden))
        nn.init.zeros_(self.adaLN_modulation[-1].weight)
        nn.init.zeros_(self.adaLN_modulation[-1].bias)

    def forward(self, x: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        shift, scale = self.adaLN_modulation(c).chunk(2, dim=-1)  # 2 x (B, H)
        return modulate(self.norm(x), shift, scale)  # (B, T, H)
