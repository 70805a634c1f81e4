"""A learned verifier: P(lift) for each of K grasps, from the cloud, its normals, the table
plane and the seed (what a robot has; no meshes, no simulator state).

:func:`grasp_features` turns K grasps into the inputs of
:class:`~seededgrasp.model.verifier.VerifierNet`; :class:`Verifier` is the loaded net with
the generator it was trained for (the SHA-256 of that checkpoint file: a verifier refuses
to load beside another generator, since it learned that generator's mistakes). It is
trained by ``seededgrasp verifier train`` on the generator's own samples, labelled by the
lift test, and stored as ``seededgrasp-verifier/1`` (a torch file, weights only).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np

from seededgrasp.errors import SeededGraspError, check, missing_path
from seededgrasp.predict.contacts import PosedHand, closing_fractions, contacts_of, pose_hand
from seededgrasp.predict.rank import RankConfig, signed_depth
from seededgrasp.predict.view import Poses, SceneView

FORMAT = "seededgrasp-verifier/1"
VERIFIER_FILE = "verifier.pt"
"""The file ``seededgrasp verifier train --out DIR`` writes in DIR."""


def verifier_file(path: str | os.PathLike) -> Path:
    """The verifier of ``path``: the file itself, or a ``verifier train --out`` folder's
    verifier.pt; one line saying what is missing otherwise."""
    path = Path(path)
    file = path / VERIFIER_FILE if path.is_dir() else path
    if not file.is_file():
        raise SeededGraspError(
            f"verifier {file} {missing_path(file, 'file')}; train one with `seededgrasp "
            "verifier train --out DIR` and give DIR or DIR/verifier.pt"
        )
    return file


POINT_SEED = 7  # the hand points the verifier sees (fixed: same grasp -> same score)
Precision = Literal["auto", "float32", "bfloat16"]
"""How the nets compute: bfloat16 (autocast) is about twice as fast on a CPU that has it
natively (AVX512-BF16 or AMX) and several times slower on one without; ``auto`` takes it
where it is native, else float32 (docs/verifier.md, "What it costs")."""
PRECISIONS: tuple[str, ...] = get_args(Precision)


def native_bf16() -> bool:
    """Whether this CPU computes bfloat16 natively (AVX512-BF16 or AMX), as torch sees it."""
    import torch

    checks = ("_is_avx512_bf16_supported", "_is_amx_tile_supported")  # private: may go
    return any(bool(getattr(torch.cpu, c, lambda: False)()) for c in checks)


def resolve_precision(precision: str) -> str:
    """``precision`` with ``auto`` made concrete for this CPU (bfloat16 where native)."""
    check(
        precision in PRECISIONS,
        f"verifier precision must be one of {', '.join(PRECISIONS)}, got {precision!r}",
    )
    if precision == "auto":
        return "bfloat16" if native_bf16() else "float32"
    return precision


CM = 0.01


@dataclass
class Features:
    """Verifier inputs for K grasps: hand (K, P, 6), patch (K, M, 7), extra (K, E), the
    closing sweep (K, S, P, 6) and the closing contacts (K, C, 9) (S, C = 0 for a verifier
    without them)."""

    hand: np.ndarray
    patch: np.ndarray
    extra: np.ndarray
    closing: np.ndarray
    contact: np.ndarray

    KEYS = ("hand", "patch", "extra", "closing", "contact")

    def __len__(self) -> int:
        return len(self.hand)

    def __getitem__(self, idx) -> Features:
        """The grasps ``idx`` (an index array or a slice)."""
        return Features(*(getattr(self, k)[idx] for k in self.KEYS))

    @staticmethod
    def concat(parts: list[Features]) -> Features:
        return Features(*(np.concatenate([getattr(p, k) for p in parts]) for k in Features.KEYS))


def _hand_features(posed: PosedHand, palm: np.ndarray, rot: np.ndarray):
    """Hand surface points (K, n, 6) in the palm frame with their signed depth behind the
    cloud, distance to it and height above the table, from the hand posed at one joint set
    (K, 1, n, ...); also the depth and height (K, n)."""
    band = RankConfig().lateral_band
    pts, off, height = posed.pts[:, 0], posed.off[:, 0], posed.height[:, 0]  # (K, n, ...)
    signed = signed_depth(posed.depth[:, 0], posed.lateral[:, 0], band)  # (K, n)
    local = (pts - palm[:, None]) @ rot  # (K, n, 3) palm frame
    hand = np.concatenate(
        [
            local / (10 * CM),
            np.clip(signed / CM, -3, 3)[..., None],
            np.clip(np.linalg.norm(off, axis=-1) / CM, 0, 5)[..., None],
            np.clip(height / CM, -3, 10)[..., None],
        ],
        axis=-1,
    )
    return hand, signed, height


def closing_joints(gripper, joints: np.ndarray, fractions, path: str = "lift") -> np.ndarray:
    """Joints (K, S, J) at ``fractions`` of the way closed from ``joints`` (K, J): "lift",
    the path the lift test's closing takes (:meth:`Gripper.closing_path`); "linear", straight
    toward ``closed_joints`` (verifiers saved before the lift path: for the Allegro it
    curls only the knuckles, while the lift test curls every finger joint)."""
    if path == "lift":
        return gripper.closing_path(joints, fractions)
    closed = np.asarray(gripper.closed_joints, np.float64)
    f = np.asarray(fractions, np.float64)[None, :, None]
    return joints[:, None] + f * (closed - joints)[:, None]


def grasp_features(
    gripper,
    gripper_names: tuple[str, ...],
    poses: Poses,
    view: SceneView,
    seed_point: np.ndarray,
    hand_points: int = 64,
    patch_points: int = 128,
    closing: tuple[float, ...] = (),
    contact_steps: int = 0,
    closing_path: str = "lift",
) -> Features:
    """The verifier's view of K grasps on a scene view (cloud, normals, table plane) and
    the seed; ``closing``: fractions of the way closed at which the hand is also shown,
    along ``closing_path`` (:func:`closing_joints`); ``contact_steps``: increments in which
    the hand is closed to find where its fingers stop
    (:func:`~seededgrasp.predict.contacts.closing_contacts`; 0: not shown)."""
    from seededgrasp.model.verifier import CONTACT_FEATURES, MAX_JOINTS

    palm, rot, joints = poses.palm, poses.rot, poses.joints
    K = len(palm)
    cloud, normals, tree = view.cloud, view.normals, view.tree
    # every joint set the features look at, posed once: the grasp, its closing sweep and
    # the contacts' closing steps (the sweep's 0.5 and 1.0 are steps 4 and 8 of 8)
    sets = {("grasp", 0.0): joints}
    at = closing_joints(gripper, joints, closing, closing_path)  # (K, S, J)
    sets.update({(closing_path, f): at[:, s] for s, f in enumerate(closing)})
    steps = closing_fractions(contact_steps)  # (C,), empty for none
    on_path = gripper.closing_path(joints, steps)  # (K, C, J)
    for s, f in enumerate(steps):
        sets.setdefault(("lift", f), on_path[:, s])
    keys = list(sets)
    every = np.stack(list(sets.values()), 1)  # (K, U, J)
    posed = pose_hand(gripper, palm, rot, every, view, hand_points, POINT_SEED)  # (K, U, P, ...)
    hand, signed, height = _hand_features(posed.take([0]), palm, rot)  # (K, P, 6)
    sweep = [
        _hand_features(posed.take([keys.index((closing_path, f))]), palm, rot)[0] for f in closing
    ]
    sweep = np.stack(sweep, 1) if sweep else np.zeros((K, 0, hand_points, 6))  # (K, S, P, 6)

    m = min(patch_points, len(cloud))
    _, near = tree.query(palm, k=m)  # (K, M)
    near = np.asarray(near).reshape(K, m)
    seed_point = np.asarray(seed_point, np.float64)
    p_local = (cloud[near] - palm[:, None]) @ rot  # (K, M, 3) palm frame
    n_local = normals[near] @ rot
    to_seed = np.linalg.norm(cloud[near] - seed_point, axis=-1, keepdims=True)
    patch = np.concatenate(
        [p_local / (10 * CM), n_local, np.clip(to_seed / (5 * CM), 0, 5)], axis=-1
    )
    if m < patch_points:  # a tiny cloud: repeat the nearest points (max-pool is unchanged)
        patch = np.concatenate([patch, np.repeat(patch[:, :1], patch_points - m, axis=1)], 1)

    seed_vec = seed_point - palm
    seed_dist = np.linalg.norm(seed_vec, axis=1)
    approach = rot @ np.asarray(gripper.approach_axis, np.float64)
    cos = np.einsum("ki,ki->k", approach, seed_vec) / np.maximum(seed_dist, 1e-6)
    lo, hi = np.asarray(gripper.joint_limits, np.float64).T
    q = np.zeros((K, MAX_JOINTS))
    q[:, : joints.shape[1]] = 2 * (joints - lo) / np.maximum(hi - lo, 1e-6) - 1
    onehot = np.zeros((K, len(gripper_names)))
    onehot[:, gripper_names.index(gripper.name)] = 1.0
    extra = np.concatenate(
        [
            np.clip(seed_dist / (5 * CM), 0, 5)[:, None],
            cos[:, None],
            np.clip(np.maximum(signed, 0).max(axis=1) / CM, 0, 3)[:, None],
            np.clip(height.min(axis=1) / CM, -3, 10)[:, None],
            np.einsum("kji,kj->ki", rot, seed_vec) / (10 * CM),
            q,
            onehot,
        ],
        axis=1,
    )
    contact = np.zeros((K, 0, CONTACT_FEATURES))
    if contact_steps:
        closing_sets = posed.take([keys.index(("lift", f)) for f in steps])  # (K, C, P)
        contact, summary = contacts_of(gripper, palm, rot, normals, closing_sets, POINT_SEED)
        # (K, P, 9), (K, 5)
        extra = np.concatenate([extra, summary], axis=1)
    f32 = np.float32
    return Features(*(a.astype(f32) for a in (hand, patch, extra, sweep, contact)))


class Verifier:
    """Trained verifier net(s) and the generator they belong to; :meth:`score` -> P(lift).

    Several nets of one config (an ensemble, e.g. fits from different seeds) share the
    features and average their logits (docs/verifier.md). ``net_grippers`` gives, per net,
    the grippers it scores (None: all): a net fitted with more of one gripper's labels can
    join the ensemble for that gripper only."""

    def __init__(
        self,
        net,
        generator_sha256: str | None,
        info: dict[str, Any] | None = None,
        net_grippers: list[tuple[str, ...] | None] | None = None,
        precision: Precision = "float32",
    ) -> None:
        self.precision = resolve_precision(precision)  # float32 or bfloat16
        self.nets = [n.eval() for n in (net if isinstance(net, list | tuple) else [net])]
        self.net = self.nets[0]
        self.cfg = self.net.cfg
        check(
            all(n.cfg == self.cfg for n in self.nets),
            "the nets of one verifier must share one config (sizes, grippers, sweep, contacts)",
        )
        scopes = list(net_grippers) if net_grippers is not None else [None] * len(self.nets)
        check(
            len(scopes) == len(self.nets),
            f"net_grippers has {len(scopes)} entries for {len(self.nets)} nets; give one per net",
        )
        self.net_grippers = [None if s is None else tuple(s) for s in scopes]
        for s in self.net_grippers:
            bad = sorted(set(s or ()) - set(self.cfg.grippers))
            check(
                not bad,
                f"verifier nets cannot score {', '.join(bad)}: the verifier's grippers are "
                f"{', '.join(self.cfg.grippers)}",
            )
        self.generator_sha256 = generator_sha256
        self.info = info or {}

    @property
    def grippers(self) -> tuple[str, ...]:
        return self.cfg.grippers

    def members(self, gripper: str) -> list[int]:
        """Indices of the nets that score ``gripper``'s grasps."""
        return [i for i, s in enumerate(self.net_grippers) if s is None or gripper in s]

    def knows(self, gripper: str) -> bool:
        """Whether the verifier was trained on this gripper's grasps and has a net for it
        (else: geometric ranking)."""
        trained = gripper in self.info.get("trained_grippers", self.cfg.grippers)
        return trained and bool(self.members(gripper))

    def features(self, gripper, poses: Poses, view: SceneView, seed_point) -> Features:
        """The inputs of this verifier's nets for K grasps (:func:`grasp_features`)."""
        c = self.cfg
        return grasp_features(
            gripper,
            c.grippers,
            poses,
            view,
            seed_point,
            c.hand_points,
            c.patch_points,
            c.closing,
            c.contact_steps,
            c.closing_path,
        )

    def score_features(self, f: Features, batch: int = 1024) -> np.ndarray:
        """P(lift) (K,) for precomputed features: the mean logit of the nets that score each
        grasp's gripper (read from the features' gripper one-hot)."""
        from seededgrasp.model.verifier import GLOBAL_FEATURES, MAX_JOINTS

        if all(s is None for s in self.net_grippers):
            return self._score(f, list(range(len(self.nets))), batch)
        start = GLOBAL_FEATURES + MAX_JOINTS
        which = np.argmax(f.extra[:, start : start + len(self.grippers)], axis=1)  # (K,)
        out = np.zeros(len(f))
        for g in np.unique(which):
            rows = np.flatnonzero(which == g)
            members = self.members(self.grippers[g])
            check(bool(members), f"no verifier net scores {self.grippers[g]} grasps")
            out[rows] = self._score(f[rows], members, batch)
        return out

    def _score(self, f: Features, members: list[int], batch: int) -> np.ndarray:
        import torch

        nets = [self.nets[i] for i in members]
        bf16 = self.precision == "bfloat16"
        out = []
        with torch.inference_mode(), torch.autocast("cpu", torch.bfloat16, enabled=bf16):
            for i in range(0, len(f), batch):
                x = [torch.from_numpy(getattr(f[i : i + batch], k)) for k in Features.KEYS]
                logits = torch.stack([net(*x).float() for net in nets]).mean(0)  # (M, B) -> (B,)
                out.append(torch.sigmoid(logits).numpy())
        return np.concatenate(out).astype(np.float64) if out else np.zeros(0)

    def score(self, gripper, poses: Poses, view: SceneView, seed_point) -> np.ndarray:
        """P(lift) (K,) for K grasps on a scene view, at a seed point (3,)."""
        return self.score_features(self.features(gripper, poses, view, seed_point))

    def save(self, path: str | os.PathLike) -> Path:
        """Write the verifier atomically (weights, config, generator pin, training info)."""
        from seededgrasp.model.checkpoint import write_torch

        return write_torch(
            Path(path),
            {
                "format": FORMAT,
                "config": self.cfg.to_json(),
                "state": self.net.state_dict(),  # the first net (files before ensembles)
                "more_states": [n.state_dict() for n in self.nets[1:]],
                "net_grippers": [None if g is None else list(g) for g in self.net_grippers],
                "generator_sha256": self.generator_sha256,
                "info": self.info,
            },
        )

    @classmethod
    def load(
        cls,
        path: str | os.PathLike,
        generator_sha256: str | None = None,
        precision: Precision = "float32",
    ) -> Verifier:
        """Load ``path``; with ``generator_sha256``, refuse a verifier trained for another
        generator (one-line error saying what to do); ``precision``: one of
        :data:`PRECISIONS`."""
        import torch

        from seededgrasp.model.verifier import VerifierConfig, VerifierNet

        path = verifier_file(path)
        try:
            d = torch.load(path, map_location="cpu", weights_only=True)
            if not isinstance(d, dict) or d.get("format") != FORMAT:
                raise ValueError(f"not a {FORMAT} file")
            cfg = VerifierConfig.from_json(d["config"])
            nets = []
            for state in [d["state"], *d.get("more_states", [])]:
                nets.append(VerifierNet(cfg))
                nets[-1].load_state_dict(state)
        except SeededGraspError:
            raise
        except Exception as exc:  # a damaged or foreign file: one line, not a traceback
            raise SeededGraspError(
                f"verifier {path} cannot be read ({type(exc).__name__}: {str(exc)[:120]}); "
                "retrain it with `seededgrasp verifier train`"
            ) from None
        pin = d.get("generator_sha256")
        if generator_sha256 is not None and pin != generator_sha256:
            raise SeededGraspError(
                f"verifier {path} was trained for generator sha256 {str(pin)[:12]}..., not for "
                f"this checkpoint ({generator_sha256[:12]}...); retrain it for this generator "
                "(`seededgrasp verifier train --checkpoint ...`) or drop --verifier"
            )
        return cls(nets, pin, d.get("info") or {}, d.get("net_grippers"), precision)
