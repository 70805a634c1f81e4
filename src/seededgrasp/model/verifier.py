"""The grasp verifier network: P(lift) of one grasp from what a robot sees around it.

A discriminator in the manner of GraspGen's: it scores a generator's own samples so that
the best of K can be picked. Inputs (built by :mod:`seededgrasp.predict.verify`):

- ``hand`` (B, P, 6): gripper surface points in the palm frame, with their signed depth
  behind the cloud, distance to the cloud and height above the table;
- ``patch`` (B, M, 7): the cloud points nearest the palm in the palm frame, with their
  normals and distance to the seed;
- ``extra`` (B, E): seed distance, approach cosine, deepest penetration, lowest point,
  the seed in the palm frame, the joints scaled to their limits (padded) and the gripper
  one-hot;
- ``closing`` (B, S, P, 6): the hand points again at S fractions of the way from the
  grasp's joints to the closed joints, with the same per-point features: where the fingers
  sweep when the lift test closes them (what the open pre-shape alone does not show);
- ``contact`` (B, P, 9): the hand closed in steps until each finger first touches the cloud
  or the table: where each point is then, the cloud normal there, whether it touches, how
  far its finger closed and its depth; with a per-grasp summary of how those contacts
  oppose each other appended to ``extra`` (:mod:`seededgrasp.predict.contacts`).

Shared-MLP point encoders (max-pooled) and an MLP head give one logit per grasp.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from seededgrasp.errors import check

HAND_FEATURES = 6
PATCH_FEATURES = 7
GLOBAL_FEATURES = 7
MAX_JOINTS = 16
CONTACT_FEATURES = 9
CONTACT_SUMMARY = 5


@dataclass(frozen=True)
class VerifierConfig:
    """Sizes of the verifier (the defaults make a ~0.2 M-parameter net, < 1 MB)."""

    grippers: tuple[str, ...] = ("franka_panda", "robotiq_3finger", "allegro")
    hand_points: int = 64
    patch_points: int = 128
    width: int = 128
    head: int = 256
    closing: tuple[float, ...] = (0.5, 1.0)
    """Fractions of the way to the closed joints at which the hand points are also shown
    (() for none, as in verifiers saved before this field)."""
    contact_steps: int = 8
    """Increments in which the hand is closed to find where each finger first touches
    (0 for no contact features, as in verifiers saved before this field)."""
    closing_path: str = "lift"
    """How the closing sweep closes the hand: "lift", as the lift test does; "linear",
    straight toward the closed joints (verifiers saved before this field)."""

    def __post_init__(self) -> None:
        check(len(self.grippers) >= 1, "verifier needs at least one gripper")
        check(self.hand_points >= 1 and self.patch_points >= 1, "verifier point counts >= 1")
        check(self.width >= 8 and self.head >= 8, "verifier widths must be >= 8")
        check(
            all(0 < f <= 1 for f in self.closing),
            f"verifier closing fractions must be in (0, 1], got {self.closing}",
        )
        check(
            self.contact_steps >= 0,
            f"verifier contact_steps must be >= 0, got {self.contact_steps}",
        )
        check(
            self.closing_path in ("lift", "linear"),
            f"verifier closing_path must be lift or linear, got {self.closing_path!r}",
        )

    @property
    def extra_dim(self) -> int:
        summary = CONTACT_SUMMARY if self.contact_steps else 0
        return GLOBAL_FEATURES + MAX_JOINTS + len(self.grippers) + summary

    def to_json(self) -> dict:
        return {**asdict(self), "grippers": list(self.grippers), "closing": list(self.closing)}

    @classmethod
    def from_json(cls, d: dict) -> VerifierConfig:
        closing = tuple(d.get("closing", ()))  # files from before the closing sweep: none
        old = {"contact_steps": 0, "closing_path": "linear"}  # ... and from before these
        return cls(**{**old, **d, "grippers": tuple(d["grippers"]), "closing": closing})


class PointEncoder(nn.Module):
    """Shared MLP over points, max-pooled: (B, N, C) -> (B, W)."""

    def __init__(self, c_in: int, width: int) -> None:
        super().__init__()
        self.mlp = nn.Sequential(
            nn.Linear(c_in, width // 2),
            nn.GELU(),
            nn.Linear(width // 2, width),
            nn.GELU(),
            nn.Linear(width, width),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.mlp(x).amax(dim=1)  # (B, N, C) -> (B, N, W) -> (B, W)


class VerifierNet(nn.Module):
    """Logit of P(lift) per grasp; see the module docstring for the inputs."""

    def __init__(self, cfg: VerifierConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.hand = PointEncoder(HAND_FEATURES, cfg.width)
        self.patch = PointEncoder(PATCH_FEATURES, cfg.width)
        S = len(cfg.closing)  # the closing sets share one encoder, told apart by a one-hot
        self.closing = PointEncoder(HAND_FEATURES + S, cfg.width) if S else None
        C = cfg.contact_steps > 0
        self.contact = PointEncoder(CONTACT_FEATURES, cfg.width) if C else None
        self.head = nn.Sequential(
            nn.Linear((2 + (S > 0) + C) * cfg.width + cfg.extra_dim, cfg.head),
            nn.GELU(),
            nn.Linear(cfg.head, cfg.head // 2),
            nn.GELU(),
            nn.Linear(cfg.head // 2, 1),
        )

    def forward(
        self,
        hand: torch.Tensor,
        patch: torch.Tensor,
        extra: torch.Tensor,
        closing: torch.Tensor | None = None,
        contact: torch.Tensor | None = None,
    ) -> torch.Tensor:
        parts = [self.hand(hand), self.patch(patch)]  # (B, P, 6), (B, M, 7) -> 2 x (B, W)
        if self.closing is not None:
            B, S, P, _ = closing.shape  # (B, S, P, 6)
            which = (
                torch.eye(S, dtype=closing.dtype, device=closing.device)
                .view(1, S, 1, S)
                .expand(B, S, P, S)
            )
            sets = torch.cat([closing, which], -1).reshape(B, S * P, -1)  # (B, S*P, 6 + S)
            parts.append(self.closing(sets))  # (B, W)
        if self.contact is not None:
            parts.append(self.contact(contact))  # (B, P, 9) -> (B, W)
        z = torch.cat([*parts, extra], dim=-1)  # (B, (2 to 4) W + E)
        return self.head(z).squeeze(-1)  # (B,)
