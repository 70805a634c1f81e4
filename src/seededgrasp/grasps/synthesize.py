"""Mid-air grasp synthesis per (gripper, object): sample, close, 6-axis filter, arrays out.

Grasp ``i`` of ``(seed, object, gripper)`` draws only from ``rng_for(seed, object_id,
gripper, i)`` and runs on a freshly reset simulation, so any index range gives the same rows
whichever process makes it. Every candidate is stored with its flags (``started``: the
open hand found a penetration-free start; ``closed``: the contact threshold was met; the six
axis flags; ``passed``: all six).
"""

from __future__ import annotations

import dataclasses
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.grasps.candidates import CandidateConfig, CandidateSampler
from seededgrasp.grasps.config import AXES, SynthesisConfig
from seededgrasp.grasps.filter import FilterConfig, GraspSim
from seededgrasp.rng import rng_for


@dataclass(frozen=True)
class ScenePrior:
    """Resting poses of one object in a set of scenes, in the object frame: the table's up
    direction ``up[k]`` and the table height ``floor[k]`` along it (the object's lowest
    point), one row per occurrence of the object in a scene."""

    up: np.ndarray  # (K, 3) unit
    floor: np.ndarray  # (K,)

    def __len__(self) -> int:
        return len(self.up)

    @classmethod
    def from_poses(cls, rotations: np.ndarray, table_normal, vertices: np.ndarray) -> ScenePrior:
        """From the object's world rotations (K, 3, 3) and its (collision) vertices."""
        n = np.asarray(table_normal, np.float64)
        n = n / np.linalg.norm(n)
        up = np.einsum("kji,j->ki", np.asarray(rotations, np.float64).reshape(-1, 3, 3), n)
        floor = (np.asarray(vertices, np.float64) @ up.T).min(axis=0) if len(up) else up[:, 0]
        return cls(up, floor)

    @classmethod
    def from_scene_files(cls, files, object_id: str, vertices: np.ndarray) -> ScenePrior:
        """The resting poses of ``object_id`` in scene files (metadata and poses only)."""
        import json

        rots, normal = [], (0.0, 0.0, 1.0)
        for f in files:
            with np.load(f, allow_pickle=False) as npz:
                meta = json.loads(npz["meta"].tobytes().decode())
                poses = npz["object_poses"]
            normal = meta["table"]["plane"][:3]
            rots += [
                poses[i, :3, :3] for i, o in enumerate(meta["objects"]) if o["id"] == object_id
            ]
        return cls.from_poses(np.array(rots).reshape(-1, 3, 3), normal, vertices)


def load_object(objects, object_id: str):
    from seededgrasp.objects import ObjectSet, ObjectSpec, load_set

    if isinstance(objects, ObjectSpec):
        return objects
    objs = objects if isinstance(objects, ObjectSet) else load_set(objects)
    return objs.get(object_id)


class Synthesizer:
    """Sampler + simulation of one (gripper, object), reused over many grasp indices."""

    def __init__(
        self,
        gripper_name: str,
        obj,
        synthesis: SynthesisConfig | None = None,
        candidates: CandidateConfig | None = None,
        physics: FilterConfig | None = None,
        prior: ScenePrior | None = None,
    ) -> None:
        from seededgrasp.grippers import load

        self.gripper = load(gripper_name)
        self.gripper_name = gripper_name
        self.obj = obj
        self.synthesis = synthesis or SynthesisConfig()
        self.candidates = candidates or CandidateConfig()
        self.sim = GraspSim(self.gripper, obj, synthesis, physics)
        self.sampler = CandidateSampler(self.gripper, obj, self.candidates)
        self.prior = prior if prior is not None and len(prior) else None

    def start_pose(
        self, rng: np.random.Generator, cone=None
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """A candidate pose whose open hand does not start in penetration (or the last one
        tried, with False); approaches within ``cone`` (see ``CandidateSampler.sample``)."""
        c = self.candidates
        pos, quat = None, None
        for _ in range(c.start_attempts):
            cand = self.sampler.sample(rng, cone)
            steps = int(np.floor(cand.max_backoff / c.backoff_step + 1e-9))
            for k in range(steps + 1):
                pos, quat = cand.backed_off(k * c.backoff_step)
                if self.sim.starts_free(pos, quat):
                    return pos, quat, True
        return pos, quat, False

    def grasp(self, seed: int, object_id: str, index: int) -> dict[str, np.ndarray]:
        """Row ``index``: pose (7,), joints (J,), axis_pass (6,), passed, started, closed."""
        rng = rng_for(seed, object_id, self.gripper_name, index)
        s = self.synthesis
        rest = None
        if self.prior is not None and rng.uniform() < s.scene_prior:
            rest = int(rng.integers(len(self.prior)))
        if rest is None:
            pos, quat, free = self.start_pose(rng)
            t = self.sim.trial(pos, quat) if free else None
        else:  # approach from inside this resting pose's cone, fingers above its table
            cone = (-self.prior.up[rest], np.sin(s.prior_min_angle + s.prior_margin))
            for _ in range(s.prior_redraws):
                pos, quat, free = self.start_pose(rng, cone)
                if not free:
                    t = None
                    continue
                t = self.sim.close(pos, quat)
                if t.closed and self.clearance(t.pose, t.joints, rest) >= s.prior_clearance:
                    break
            if t is not None and t.started and t.closed:
                t.axis_pass, _ = self.sim.axis_tests()
        if t is not None:
            pose, joints, axis, closed = t.pose, t.joints, t.axis_pass, t.closed
            free = True
        else:
            pose = np.concatenate([pos, quat])
            joints, axis, closed = self.gripper.open_joints.copy(), np.zeros(len(AXES), bool), False
        return {
            "pose": pose,
            "joints": joints,
            "axis_pass": axis,
            "passed": bool(axis.all()),
            "started": free,
            "closed": closed,
        }

    def clearance(self, pose: np.ndarray, joints: np.ndarray, rest: int) -> float:
        """Lowest point (m) of the hand at ``pose``/``joints`` (object frame) above the table
        of resting pose ``rest``."""
        from seededgrasp.geometry import quat_to_matrix

        pts = self.gripper.surface_points(joints, 256, 0) @ quat_to_matrix(pose[3:]).T + pose[:3]
        return float((pts @ self.prior.up[rest]).min() - self.prior.floor[rest])


def synthesize_object(
    gripper_name: str,
    objects,
    object_id: str,
    n: int,
    seed: int,
    cfg: SynthesisConfig | None = None,
    *,
    candidates: CandidateConfig | None = None,
    physics: FilterConfig | None = None,
    start: int = 0,
    progress=None,
    prior: ScenePrior | None = None,
) -> dict[str, np.ndarray]:
    """Synthesize and physics-filter grasps ``start .. start + n - 1`` of one object.

    ``objects`` is a set name, a folder or an ``ObjectSet``. Returns the mid-air arrays:
    ``pose`` (n, 7) hand in the object frame (x y z qw qx qy qz, after closing), ``joints``
    (n, J) after closing (our order), ``axis_pass`` (n, 6) in ``AXES`` order, ``passed`` (n,),
    plus ``started`` and ``closed`` (n,) flags. ``progress`` is called once per grasp.
    ``prior``: the object's resting poses, used when ``cfg.scene_prior > 0``.
    """
    check(n >= 0, f"number of grasps must be >= 0, got {n}")
    cfg = cfg or SynthesisConfig()
    synth = Synthesizer(
        gripper_name,
        load_object(objects, object_id),
        cfg,
        candidates,
        physics,
        prior if cfg.scene_prior > 0 else None,
    )
    rows = []
    for i in range(start, start + n):
        rows.append(synth.grasp(seed, object_id, i))
        if progress is not None:
            progress(rows[-1])
    J = synth.gripper.num_joints
    if not rows:
        return {
            "pose": np.zeros((0, 7)),
            "joints": np.zeros((0, J)),
            "axis_pass": np.zeros((0, len(AXES)), bool),
            "passed": np.zeros(0, bool),
            "started": np.zeros(0, bool),
            "closed": np.zeros(0, bool),
        }
    return {
        "pose": np.stack([r["pose"] for r in rows]).astype(np.float64),
        "joints": np.stack([r["joints"] for r in rows]).astype(np.float64),
        "axis_pass": np.stack([r["axis_pass"] for r in rows]).astype(bool),
        "passed": np.array([r["passed"] for r in rows], bool),
        "started": np.array([r["started"] for r in rows], bool),
        "closed": np.array([r["closed"] for r in rows], bool),
    }


# command line ----------------------------------------------------------------------------


@dataclass
class SynthesizeArgs:
    """Synthesize physics-filtered mid-air grasps; one MGG JSON file per object."""

    gripper: str
    """Gripper name (``seededgrasp grippers list``) or gripper folder."""
    objects: str
    """Object set name (ycb, ycb-train, ycb-eval, procedural) or a folder with catalog.json."""
    out: Path
    """Folder for <gripper>-<object>.json (MGG format) and config.json."""
    per_object: int = 200
    """Candidates per object (overrides synthesis.per_object)."""
    ids: tuple[str, ...] = ()
    """Only these object ids (default: the whole set)."""
    seed: int = 0
    workers: int = 1
    """Processes (one object per task)."""
    synthesis: SynthesisConfig = field(default_factory=SynthesisConfig)
    candidates: CandidateConfig = field(default_factory=CandidateConfig)
    physics: FilterConfig = field(default_factory=FilterConfig)

    def __post_init__(self) -> None:
        check(self.per_object >= 1, f"--per-object must be >= 1, got {self.per_object}")
        check(self.workers >= 1, f"--workers must be >= 1, got {self.workers}")
        check(self.seed >= 0, f"--seed must be >= 0, got {self.seed}")


def _one(
    args: tuple[str, str, str, int, SynthesisConfig, CandidateConfig, FilterConfig, str],
) -> tuple[str, int, int]:
    from seededgrasp.grasps.mgg import from_midair, write_mgg

    gripper, objects, oid, seed, syn, cand, phys, path = args
    arrays = synthesize_object(
        gripper, objects, oid, syn.per_object, seed, syn, candidates=cand, physics=phys
    )
    grasps = from_midair(arrays, Path(gripper).name, oid)  # a folder gripper by its name
    grasps.extra["started"] = arrays["started"].astype(int).tolist()
    grasps.extra["closed"] = arrays["closed"].astype(int).tolist()
    grasps.extra["test_duration"] = syn.axis_test_duration
    write_mgg(path, grasps)
    return oid, int(arrays["passed"].sum()), len(arrays["passed"])


def synthesize_command(cfg: SynthesizeArgs) -> dict[str, tuple[int, int]]:
    """``seededgrasp grasps synthesize``: resumable (objects whose file exists are skipped)."""
    from tqdm import tqdm

    from seededgrasp.grasps.mgg import mgg_name, read_mgg
    from seededgrasp.grippers import load
    from seededgrasp.io import save_config
    from seededgrasp.objects import load_set
    from seededgrasp.parallel import process_pool

    load(cfg.gripper)  # a clear error for an unknown gripper before any work
    objs = load_set(cfg.objects)
    ids = list(cfg.ids) or list(objs.ids)
    for oid in ids:
        objs.entry(oid)  # unknown id -> error listing the valid ones
    syn = dataclasses.replace(cfg.synthesis, per_object=cfg.per_object)
    cfg.out.mkdir(parents=True, exist_ok=True)
    save_config(dataclasses.replace(cfg, synthesis=syn), cfg.out)
    done: dict[str, tuple[int, int]] = {}
    todo = []
    for oid in ids:
        path = cfg.out / f"{mgg_name(Path(cfg.gripper).name)}-{oid}.json"
        if path.is_file():
            try:
                g = read_mgg(path)
                if len(g) == syn.per_object:
                    done[oid] = (int(g.passed.sum()), len(g))
                    continue
            except (SeededGraspError, ValueError, TypeError) as exc:  # unreadable: remake it
                warnings.warn(f"remaking {path}: {exc}", stacklevel=2)
        todo.append(
            (
                cfg.gripper,
                os.fspath(cfg.objects),
                oid,
                cfg.seed,
                syn,
                cfg.candidates,
                cfg.physics,
                os.fspath(path),
            )
        )
    bar = tqdm(total=len(ids), initial=len(done), desc=f"synthesize {cfg.gripper}", unit="obj")
    if cfg.workers == 1:
        results = map(_one, todo)
        for oid, passed, total in results:
            done[oid] = (passed, total)
            bar.update(1)
            bar.set_postfix(passed=sum(p for p, _ in done.values()))
    else:
        with process_pool(cfg.workers) as pool:
            for oid, passed, total in pool.map(_one, todo):
                done[oid] = (passed, total)
                bar.update(1)
                bar.set_postfix(passed=sum(p for p, _ in done.values()))
    bar.close()
    passed = sum(p for p, _ in done.values())
    total = sum(t for _, t in done.values())
    print(f"{passed}/{total} grasps passed the 6-axis filter over {len(done)} objects -> {cfg.out}")
    return done
