"""Where the grasps under test come from: the model and the reference rows.

- ``ground-truth``: a dataset in-scene grasp of the target (they passed the data filter, so
  this row measures how well the filter and the evaluation agree);
- ``canonical``: the sampler's starting grasp next to the seed with no model (the floor);
- ``retrieval``: for seen objects, the training mid-air grasp of the target nearest to the
  seed, moved into the scene with the object's pose;
- ``model``: a trained checkpoint (``--checkpoint``), or any callable with the
  :data:`Predictor` signature.

A policy's ``propose(job, target, seed, rng)`` returns one :class:`Grasp` (or ``None`` when
it has nothing for this target: the trial is recorded as skipped, not failed).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.evaluation.seeding import SeedChoice
from seededgrasp.grasps.world import Grasp
from seededgrasp.predict.refine import RefineConfig
from seededgrasp.registry import Registry

Predictor = Callable[[Any, int, str, int, int], list[Grasp]]
"""``predict(scene, seed_index, gripper, k, seed) -> K grasps`` (the model's interface)."""


@dataclass
class Job:
    """What a policy may look at for one (scene, gripper): the scene, and the dataset's
    in-scene arrays of that scene (``gt``; used by ``ground-truth`` and the oracle seeder)."""

    scene: Any
    split: str
    name: str
    gripper: str
    gt: dict[str, np.ndarray]
    data: Path | None = None
    seen_objects: frozenset[str] = field(default_factory=frozenset)

    @property
    def scene_id(self) -> str:
        return f"{self.split}/{self.name}"

    def gt_rows(self, target: int) -> np.ndarray:
        if not self.gt or len(self.gt.get("object_index", ())) == 0:
            return np.zeros(0, np.int64)
        return np.flatnonzero(np.asarray(self.gt["object_index"]) == target)


class Policy(Protocol):
    name: str
    uses_seed: bool

    def propose(
        self, job: Job, target: int, seed: SeedChoice | None, rng: np.random.Generator
    ) -> Grasp | None: ...


class GroundTruthPolicy:
    """A uniformly drawn dataset in-scene grasp of the target (its own seeds are ignored)."""

    name = "ground-truth"
    uses_seed = False

    def propose(self, job, target, seed, rng):
        rows = job.gt_rows(target)
        if len(rows) == 0:
            return None
        r = int(rows[int(rng.integers(len(rows)))])
        return Grasp(
            np.asarray(job.gt["palm_pos"][r], np.float64),
            np.asarray(job.gt["quat"][r], np.float64),
            np.asarray(job.gt["joints"][r], np.float64),
        )


class CanonicalPolicy:
    """The model's fixed start grasp at the seed (open hand, palm on the seed normal)."""

    name = "canonical"
    uses_seed = True

    def __init__(self, standoff: float | None = None) -> None:
        if standoff is None:
            from seededgrasp.model.config import FlowConfig

            standoff = FlowConfig().standoff
        check(standoff >= 0, f"standoff must be >= 0 m, got {standoff}")
        self.standoff = float(standoff)

    def propose(self, job, target, seed, rng):
        from seededgrasp.representation import canonical_grasp, gripper_spec

        spec = gripper_spec(job.gripper)
        normal = np.asarray(job.scene.normals[seed.index], np.float64)
        palm, rot, joints = canonical_grasp(seed.point, normal, spec, self.standoff)
        return Grasp.from_rotation(palm, rot, joints)


class RetrievalPolicy:
    """Nearest training grasp to the seed: the target's passing mid-air grasps (seen objects
    only) in the scene via the object's pose, those pointing down at least
    ``approach_min_angle`` preferred, the palm nearest the seed point chosen."""

    name = "retrieval"
    uses_seed = True

    def __init__(self, approach_min_angle: float = 0.5) -> None:
        self.approach_min_angle = approach_min_angle
        self._cache: dict[tuple[str, str], dict[str, np.ndarray]] = {}

    def _midair(self, data: Path, gripper: str, oid: str) -> dict[str, np.ndarray] | None:
        from seededgrasp.dataset import schema
        from seededgrasp.dataset.store import read_shard

        key = (gripper, oid)
        if key not in self._cache:
            path = data / schema.midair_path(gripper, oid)
            self._cache[key] = read_shard(path) if path.exists() else None
        return self._cache[key]

    def propose(self, job, target, seed, rng):
        from seededgrasp.geometry import pose_to_matrix
        from seededgrasp.grasps.transfer import approach_angles
        from seededgrasp.grippers import load

        obj = job.scene.objects[target]
        if job.data is None or obj.id not in job.seen_objects:
            return None
        arrays = self._midair(job.data, job.gripper, obj.id)
        if arrays is None:
            return None
        rows = np.flatnonzero(np.asarray(arrays["passed"], bool))
        if len(rows) == 0:
            return None
        g = load(job.gripper)
        T = np.asarray(obj.pose, np.float64) @ pose_to_matrix(np.asarray(arrays["pose"])[rows])
        R = T[:, :3, :3]
        palm = np.einsum("bij,j->bi", R, g.palm_point) + T[:, :3, 3]
        angle = approach_angles(R, g.approach_axis, np.array([0.0, 0.0, 1.0]))
        dist = np.linalg.norm(palm - np.asarray(seed.point, np.float64), axis=1)
        dist = dist + np.where(angle >= self.approach_min_angle, 0.0, 1e3)  # prefer top-down
        k = int(np.argmin(dist))
        return Grasp.from_rotation(palm[k], R[k], np.asarray(arrays["joints"])[rows[k]])


class ModelPolicy:
    """Grasps from the model: ``predictor`` (scene, seed index, gripper, k, seed) -> grasps,
    best first; the first of ``k`` is tested."""

    name = "model"
    uses_seed = True

    def __init__(self, predictor: Predictor, k: int = 1) -> None:
        check(k >= 1, f"k must be >= 1, got {k}")
        self.predictor, self.k = predictor, k

    def candidates(self, job, target, seed, rng) -> list[Grasp]:
        """All ``k`` grasps, best first (``--every-sample`` tests each)."""
        return list(
            self.predictor(
                job.scene, int(seed.index), job.gripper, self.k, int(rng.integers(2**31))
            )
        )

    def propose(self, job, target, seed, rng):
        grasps = self.candidates(job, target, seed, rng)
        return grasps[0] if grasps else None


def checkpoint_predictor(
    checkpoint: str | Path,
    guidance: float | None = None,
    refine: RefineConfig | None = None,
    verifier: str | None = "auto",
    flow_step: float | None = None,
    x0_noise: float | None = None,
    spread_first: bool = False,
    verifier_precision: str = "float32",
) -> Predictor:
    """A :data:`Predictor` from a training checkpoint through the same seam as ``predict``
    (:meth:`seededgrasp.predict.SeededGrasp.grasps_at`): K samples, refined against the
    scene cloud and table with ``refine`` (its settings; None: raw), returned in the predict ranking's order (best
    first, by the verifier when one is loaded; K = 1 is the raw sample). ``guidance`` overrides the checkpoint's weight (1.0 =
    no classifier-free guidance), ``flow_step`` the sampler's Euler step, ``x0_noise`` the
    spread of its starts around the canonical grasp; ``spread_first`` spreads start 0 too;
    ``verifier_precision`` how the verifier's nets compute."""
    import dataclasses

    from seededgrasp.predict.pipeline import SeededGrasp

    model = SeededGrasp.load(
        checkpoint, refine=refine, verifier=verifier, verifier_precision=verifier_precision
    )
    overrides = {
        "step": flow_step,
        "x0_noise": x0_noise,
        "exact_first": False if spread_first else None,
    }
    overrides = {k: v for k, v in overrides.items() if v is not None}
    if overrides:
        model.sampler.flow = dataclasses.replace(model.sampler.flow, **overrides)

    def predict(scene, seed_index, gripper, k, seed):
        b = model.grasps_at(scene, seed_index, gripper, k=k, seed=seed, guidance=guidance)
        return [Grasp.from_rotation(b.palm[i], b.rot[i], b.joints[i]) for i in range(len(b))]

    return predict


# every policy gets make_policy's options and takes the ones it uses
POLICIES: Registry[Policy] = Registry("policy")
POLICIES.register("ground-truth", lambda **kw: GroundTruthPolicy())
POLICIES.register("canonical", lambda standoff=None, **kw: CanonicalPolicy(standoff))
POLICIES.register("retrieval", lambda **kw: RetrievalPolicy())


def _model(
    checkpoint=None,
    guidance=None,
    predictor=None,
    k=1,
    refine=None,
    verifier="auto",
    flow_step=None,
    x0_noise=None,
    spread_first=False,
    verifier_precision="float32",
    **kw,
) -> ModelPolicy:
    if predictor is None:
        if not checkpoint:
            raise SeededGraspError(
                "the model policy needs --checkpoint PATH (a file or folder "
                "written by `seededgrasp train`)"
            )
        predictor = checkpoint_predictor(
            checkpoint,
            guidance,
            refine,
            verifier,
            flow_step,
            x0_noise,
            spread_first,
            verifier_precision,
        )
    return ModelPolicy(predictor, k)


POLICIES.register("model", _model)


def make_policy(name: str, **options: Any) -> Policy:
    """Policy ``name`` (ground-truth | canonical | retrieval | model) with its options
    (``checkpoint``, ``guidance``, ``predictor``, ``k``, ``standoff``)."""
    return POLICIES.get(name, **options)
