"""The predict pipeline: scene + instruction + gripper in, ranked grasps out.

``SeededGrasp.load(checkpoint).predict(scene, instruction, gripper, k, seeder)`` seeds (a
seeder from :mod:`seededgrasp.seeders`), samples K grasps at the seed in one batch
(:class:`~seededgrasp.model.sampler.GraspSampler`), ranks them against the scene cloud and
the table (:mod:`seededgrasp.predict.rank`) and returns a :class:`Prediction` (``to_json``).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from seededgrasp.errors import SeededGraspError
from seededgrasp.geometry import matrix_to_quat
from seededgrasp.labels import TABLE
from seededgrasp.predict.cloud import (
    CLOUD_SUFFIXES,
    CloudConfig,
    CloudScene,
    load_cloud,
    prepare_cloud,
)
from seededgrasp.predict.output import PREGRASP_M, grasp_json
from seededgrasp.predict.rank import RankConfig, Ranking, rank_grasps
from seededgrasp.predict.refine import RefineConfig, refine_grasps
from seededgrasp.predict.verify import Verifier
from seededgrasp.predict.view import Poses, SceneView
from seededgrasp.seeders.base import OFF_OBJECT

DEFAULT_REFINE = RefineConfig()
"""What :meth:`SeededGrasp.load` refines with unless told otherwise: with the verifier it
delivers more lifts than unrefined samples (paired, Panda) and far more for the hands."""
NEEDS_NAMED_OBJECTS = ("label", "oracle")  # seeders that need a generated scene's objects
NEEDS_BEV = ("pixel", "vlm")  # seeders that need a BEV image


def seeder_kind(seeder) -> str:
    """``pixel``, ``point``, ``label``, ``oracle`` or ``vlm`` for a spec or a Seeder."""
    name = seeder if isinstance(seeder, str) else getattr(seeder, "name", "")
    return str(name).strip().partition(":")[0]


def resolve_scene(scene, cloud: CloudConfig | None = None, bev_image=None, camera=None):
    """A Scene or CloudScene from a scene file (.npz), a cloud file (.ply/.npy), an (N, 3)
    array, or an already loaded scene (returned as is)."""
    if isinstance(scene, str | os.PathLike):
        path = Path(scene)
        if path.suffix.lower() in CLOUD_SUFFIXES:
            return load_cloud(path, cloud, bev_image, camera)
        if bev_image is not None or camera is not None:
            raise SeededGraspError(
                "--bev-image/--camera are for a .ply/.npy cloud; a scene file has its own"
            )
        import seededgrasp.scenes as scenes

        return scenes.load(path)
    if isinstance(scene, np.ndarray):
        return prepare_cloud(scene, cloud)
    if not all(hasattr(scene, a) for a in ("points", "normals", "curvature", "labels")):
        raise SeededGraspError(
            f"scene must be a scene/cloud file, an (N, 3) array or a Scene, "
            f"got {type(scene).__name__}"
        )
    return scene


def check_seeder_fits(scene, seeder) -> None:
    """One-line error when ``seeder`` cannot work on a user's cloud (no names, no image)."""
    if not isinstance(scene, CloudScene):
        return
    kind = seeder_kind(seeder)
    if kind in NEEDS_NAMED_OBJECTS:
        raise SeededGraspError(
            f"the {kind} seeder needs a generated scene's known objects; for "
            "your own cloud use point:X,Y,Z (or pixel:Y,X / vlm:... with "
            "--bev-image and --camera)"
        )
    if kind in NEEDS_BEV and not scene.has_bev:
        raise SeededGraspError(
            f"the {kind} seeder needs a BEV image: pass --bev-image and "
            "--camera with a cloud (--rgb with --depth), or use --seeder point:X,Y,Z"
        )


@dataclass
class Prediction:
    """Ranked grasps for one instruction: ``grasps`` best first (JSON-ready dicts)."""

    gripper: str
    joint_names: list[str]
    seed: Any  # seededgrasp.seeders.Seed
    grasps: list[dict[str, Any]]
    timings_ms: dict[str, float]
    instruction: str = ""
    k: int = 0
    scene: str | None = None
    checkpoint: str | None = None
    frame: str = "world"
    extra: dict[str, Any] = field(default_factory=dict)
    cloud: Any = field(default=None, repr=False)
    """The loaded scene (Scene or CloudScene) the grasps were predicted on, for views such as
    ``predict --html``; not part of the JSON."""

    def to_json(self) -> dict[str, Any]:
        """The documented output (docs/predict.md)."""
        return {
            "gripper": self.gripper,
            "joint_names": list(self.joint_names),
            "instruction": self.instruction,
            "scene": self.scene,
            "checkpoint": self.checkpoint,
            "k": self.k,
            "frame": self.frame,
            "seed": self.seed.to_json(),
            "grasps": self.grasps,
            "timings_ms": dict(self.timings_ms),
            **self.extra,
        }


@dataclass
class GraspBatch:
    """K grasps at one seed, best first: palm (K, 3), world-from-hand rotation (K, 3, 3),
    joints (K, J); ``sample`` the index of each in the sampler's draw, ``stage`` what made
    them (``sampled`` or ``refined``), ``refined`` / ``backoff`` (m) per grasp, and the
    ranking's checks in the same (ranked) order; ``p_lift`` when a verifier ranked them."""

    gripper: str
    palm: np.ndarray
    rot: np.ndarray
    joints: np.ndarray
    sample: np.ndarray
    stage: str
    refined: np.ndarray
    backoff: np.ndarray
    ranking: Ranking
    timings_ms: dict[str, float] = field(default_factory=dict)
    p_lift: np.ndarray | None = None
    """The verifier's P(lift) per grasp (ranked order) when one ranked them, else None."""

    @cached_property
    def quat(self) -> np.ndarray:
        """Unit quaternions (K, 4) (w, x, y, z) of ``rot``, converted once for all K grasps."""
        return matrix_to_quat(self.rot)

    @property
    def ranked_by(self) -> str:
        """``verifier`` (learned P(lift)) or ``geometry`` (the cloud/table cost, the fallback)."""
        return "geometry" if self.p_lift is None else "verifier"

    def __len__(self) -> int:
        return len(self.palm)


class SeededGrasp:
    """A loaded grasp generator plus refinement and ranking; :meth:`grasps_at` is the one
    seed -> grasps seam (predict, eval and the demo use it), :meth:`predict` the whole job."""

    def __init__(
        self,
        sampler,
        checkpoint: str | None = None,
        rank: RankConfig | None = None,
        cloud: CloudConfig | None = None,
        refine: RefineConfig | None = None,
        verifier: Verifier | None = None,
    ) -> None:
        self.sampler, self.checkpoint = sampler, checkpoint
        self.rank_cfg, self.cloud_cfg = rank or RankConfig(), cloud or CloudConfig()
        self.refine_cfg, self.verifier = refine, verifier

    def grasps_at(
        self,
        scene,
        seed_index: int,
        gripper: str,
        k: int = 32,
        seed: int = 0,
        guidance: float | None = None,
        hand=None,
    ) -> GraspBatch:
        """K grasps at scene point ``seed_index``: sampled in one batch, refined against the
        cloud and table when the model has a refine config, ranked best first (by the
        verifier's P(lift) when one is loaded for this gripper, else by the geometric cost)."""
        hand = hand if hand is not None else self.gripper(gripper)
        t0 = time.perf_counter()
        g = self.sampler.sample(
            scene.points,
            scene.normals,
            scene.curvature,
            int(seed_index),
            hand.name,
            k=k,
            seed=seed,
            guidance=guidance,
        )
        poses = Poses(g.palm_position, g.hand_rotation, g.joints)
        t1 = time.perf_counter()
        view = SceneView.of(scene)  # one k-d tree for refinement, ranking and the verifier
        seed_point = scene.points[int(seed_index)]
        refined, backoff, stage = np.zeros(len(poses), bool), np.zeros(len(poses)), "sampled"
        if self.refine_cfg is not None:
            r = refine_grasps(hand, poses, view, self.refine_cfg)
            poses, refined, backoff, stage = r.poses, r.refined, r.backoff, "refined"
        t2 = time.perf_counter()
        ranking = rank_grasps(hand, poses, view, seed_point, self.rank_cfg)
        p_lift, o = None, ranking.order
        if self.verifier is not None and self.verifier.knows(hand.name):
            p_lift = self.verifier.score(hand, poses, view, seed_point)
            o = np.argsort(-p_lift, kind="stable")
        ranked = ranking.take(o)
        t3 = time.perf_counter()
        timings = {"encode_sample": 1e3 * (t1 - t0), "rank": 1e3 * (t3 - t2)}
        if self.refine_cfg is not None:
            timings["refine"] = 1e3 * (t2 - t1)
        best = poses.take(o)
        return GraspBatch(
            hand.name,
            best.palm,
            best.rot,
            best.joints,
            o,
            stage,
            refined[o],
            backoff[o],
            ranked,
            timings,
            None if p_lift is None else p_lift[o],
        )

    @classmethod
    def load(
        cls,
        checkpoint: str | os.PathLike | None = None,
        device: str = "cpu",
        rank: RankConfig | None = None,
        cloud: CloudConfig | None = None,
        refine: RefineConfig | None = DEFAULT_REFINE,
        verifier: str | os.PathLike | None = "auto",
        verifier_precision: str = "auto",
    ) -> SeededGrasp:
        """Load a checkpoint (run folder or checkpoint.pt); None = the shipped default model.
        ``refine``: refinement of every sample (:mod:`seededgrasp.predict.refine`; on by
        default, None turns it off: docs/RESULTS.md, "Selection"). ``verifier``: a
        verifier file (refused unless trained for this checkpoint), ``"auto"`` (the shipped
        verifier when it was trained for this checkpoint, else none) or None (geometric
        ranking); ``verifier_precision``: how its nets compute (auto: bfloat16 where
        the CPU has it natively, else float32; :data:`~seededgrasp.predict.verify.Precision`)."""
        if checkpoint is None:  # the shipped default (env var > packaged > cache > download)
            from seededgrasp.pretrained import default_checkpoint

            checkpoint = default_checkpoint()
        from seededgrasp.model.checkpoint import load_sampler

        sampler = load_sampler(checkpoint, device)
        return cls(
            sampler,
            str(checkpoint),
            rank,
            cloud,
            refine,
            load_verifier(verifier, checkpoint, verifier_precision),
        )

    @property
    def grippers(self) -> list[str]:
        """Grippers the model was trained for."""
        return list(self.sampler.net.cfg.grippers)

    def gripper(self, name: str):
        """The :class:`~seededgrasp.grippers.Gripper` ``name``, checked against the model."""
        import seededgrasp.grippers as grippers

        g = grippers.load(name)  # unknown name -> one-line error listing the valid ones
        if g.name not in self.grippers or g.name not in self.sampler.specs:
            raise SeededGraspError(
                f"the model knows grippers {', '.join(self.grippers)}, "
                f"not {g.name!r}; pick one of them or another --checkpoint"
            )
        joints = len(self.sampler.specs[g.name].joint_limits)
        if joints != g.num_joints:
            raise SeededGraspError(
                f"the model's {g.name} has {joints} joints but the gripper "
                f"asset has {g.num_joints}; retrain with the current assets"
            )
        return g

    def predict(
        self,
        scene,
        instruction: str,
        gripper: str,
        k: int = 32,
        seeder="label",
        *,
        top: int | None = None,
        seed: int = 0,
        seeder_options: dict[str, Any] | None = None,
        bev_image=None,
        camera=None,
        pregrasp_m: float = PREGRASP_M,
    ) -> Prediction:
        """Seed, sample ``k`` grasps in one batch, rank them; the ``top`` best (all if None).

        ``scene``: a scene file, a user's cloud (.ply/.npy path or (N, 3) array, optionally
        with ``bev_image`` and ``camera`` JSON paths) or a loaded Scene/CloudScene.
        ``seeder``: a spec (``label``, ``point:X,Y,Z``, ``pixel:Y,X``, ``vlm:gemini``...)
        or a Seeder. ``seed`` drives every random step (same seed -> same grasps).
        ``pregrasp_m``: the pre-grasp standoff along the approach (docs/predict.md)."""
        t_start = time.perf_counter()
        if k < 1:
            raise SeededGraspError(f"k (grasps to sample) must be >= 1, got {k}")
        if top is not None and top < 1:
            raise SeededGraspError(f"top must be >= 1, got {top}")
        hand = self.gripper(gripper)
        scene_label = str(scene) if isinstance(scene, str | os.PathLike) else None
        scene = resolve_scene(scene, self.cloud_cfg, bev_image, camera)
        check_seeder_fits(scene, seeder)
        if isinstance(seeder, str):
            from seededgrasp import seeders

            seeder = seeders.get(seeder, **(seeder_options or {}))
        t_scene = time.perf_counter()
        s = seeder.seed(scene, instruction, hand.name, np.random.default_rng(seed))
        if int(s.label) == TABLE:
            raise SeededGraspError(
                f"{OFF_OBJECT}: {s.seeder} chose a table point; name or point at an object"
            )
        t_seed = time.perf_counter()
        batch = self.grasps_at(scene, int(s.index), hand.name, k=k, seed=seed, hand=hand)
        n = len(batch) if top is None else min(top, len(batch))
        grasps = [grasp_json(hand, batch, r, pregrasp_m) for r in range(n)]
        t_end = time.perf_counter()
        timings = {
            "scene": 1e3 * (t_scene - t_start),
            "seed": 1e3 * (t_seed - t_scene),
            **batch.timings_ms,
            "total": 1e3 * (t_end - t_start),
        }
        return Prediction(
            hand.name,
            list(hand.joint_names),
            s,
            grasps,
            timings,
            instruction,
            k,
            scene_label,
            self.checkpoint,
            cloud=scene,
        )


def load_verifier(verifier, checkpoint, precision: str = "auto") -> Verifier | None:
    """The verifier for ``checkpoint``: a path (checked against the generator's SHA-256),
    ``"auto"`` (the shipped one if it belongs to this generator) or None; its nets compute
    in ``precision``."""
    if verifier is None or str(verifier) == "none":
        return None
    from seededgrasp.model.checkpoint import checkpoint_sha256

    sha = checkpoint_sha256(checkpoint)
    if str(verifier) != "auto":
        return Verifier.load(verifier, sha, precision)
    from seededgrasp.pretrained import default_verifier

    path = default_verifier(sha)
    return None if path is None else Verifier.load(path, sha, precision)
