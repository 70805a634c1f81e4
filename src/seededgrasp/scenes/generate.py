"""Making scenes: drop a clutter, render five cameras, build the cloud, write one file each.

Scene ``i`` of a run with seed ``S`` draws everything from ``rng_for("scene", S, i, attempt)``
so it does not depend on which other scenes exist: a resumed run makes the same files.
A drop that fails (an object off the table, or no rest in time) is resampled with the next
attempt; after ``max_attempts`` the scene is dropped. Both are counted in ``summary.json``.
A resumed run must use the same settings: ``--objects-dir`` is compared as the folder it
resolves to, with its catalog's SHA-256.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import mujoco
import numpy as np

import seededgrasp
from seededgrasp.errors import SeededGraspError, check
from seededgrasp.io import settings_digest, sha256_file, write_json
from seededgrasp.labels import IGNORE, TABLE
from seededgrasp.objects import ObjectSet, load_set
from seededgrasp.perception.cameras import (
    BEV_NAME,
    VIEW_NAMES,
    CameraLayout,
    add_cameras,
    cameras_from_model,
)
from seededgrasp.perception.fusion import SceneCloudConfig, label_image, scene_cloud
from seededgrasp.perception.render import SceneRenderer
from seededgrasp.rng import rng_for, stable_hash
from seededgrasp.scenes.drop import Drop, DropConfig, body_name, build_world, run_drop, sample_drop
from seededgrasp.scenes.format import read_scene, scene_name, write_scene
from seededgrasp.sim import SimSettings, check_resume, publish_config


@dataclass
class SceneConfig:
    """Everything that decides what a scene looks like (saved in every file)."""

    drop: DropConfig = field(default_factory=DropConfig)
    cameras: CameraLayout = field(default_factory=CameraLayout)
    cloud: SceneCloudConfig = field(default_factory=SceneCloudConfig)
    sim: SimSettings = field(default_factory=SimSettings)
    headlight: float = 0.35


@dataclass
class Made:
    """One scene's result: arrays + metadata to write, or ``None`` arrays if it was dropped."""

    index: int
    arrays: dict[str, np.ndarray] | None
    meta: dict
    failures: list[tuple[str, str]]  # per failed drop: ("attempt N: <reason>", its kind)
    timings: dict[str, float]

    @property
    def reasons(self) -> list[str]:
        """``"attempt N: <reason>"`` of each failed drop, as the scene's metadata keeps them."""
        return [reason for reason, _ in self.failures]


def set_key(objects: str, objects_dir: Path | None) -> str:
    """The string recorded in the file and given to ``load_set`` to rebuild the world."""
    return str(Path(objects_dir).expanduser().resolve()) if objects_dir else objects


def geom_labels(model: mujoco.MjModel, count: int) -> np.ndarray:
    """Label per geom id: object index for the geoms of ``obj<i>``, ``TABLE``, else ``IGNORE``."""
    labels = np.full(model.ngeom, IGNORE, np.int16)
    bodies = {
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name(i)): i for i in range(count)
    }
    for g in range(model.ngeom):
        if bodies.get(int(model.geom_bodyid[g])) is not None:
            labels[g] = bodies[int(model.geom_bodyid[g])]
    table = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "table")
    if table >= 0:
        labels[table] = TABLE
    return labels


def _compile(objects: ObjectSet, drop: Drop, cfg: SceneConfig) -> mujoco.MjModel:
    spec = build_world(
        objects, drop.ids, drop.start_pos, drop.start_quat, cfg.sim, cfg.drop.rolling_friction
    )
    add_cameras(spec, cfg.cameras)
    # Soft light for the cameras: a downward light's highlight washes out the BEV table.
    spec.visual.headlight.diffuse = [cfg.headlight] * 3
    spec.visual.headlight.ambient = [0.25] * 3
    spec.visual.headlight.specular = [0.0] * 3
    for light in spec.lights:
        light.specular = [0.05] * 3
    return spec.compile()


def make_scene(objects: ObjectSet, set_name: str, seed: int, index: int, cfg: SceneConfig) -> Made:
    """Drop (with resampling), render, fuse and sample scene ``index`` of run ``seed``."""
    timings = {"drop": 0.0, "render": 0.0, "cloud": 0.0}
    failures: list[tuple[str, str]] = []
    for attempt in range(cfg.drop.max_attempts):
        t0 = time.perf_counter()
        rng = rng_for("scene", seed, index, attempt)
        drop = sample_drop(objects, cfg.drop, rng)
        model = _compile(objects, drop, cfg)
        data = mujoco.MjData(model)
        run_drop(drop, model, data, cfg.drop, cfg.sim.table_half_size)
        timings["drop"] += time.perf_counter() - t0
        if drop.ok:
            break
        failures.append((f"attempt {attempt}: {drop.reason}", drop.kind))
    else:
        return Made(index, None, {"index": index, "seed": seed}, failures, timings)

    t0 = time.perf_counter()
    mujoco.mj_forward(model, data)
    cams = cameras_from_model(model, data)
    with SceneRenderer(model) as renderer:
        frames = [renderer.render(data, f"cam_{c.name}") for c in cams]
    timings["render"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    labels_of_geom = geom_labels(model, len(drop.ids))
    cloud = scene_cloud(
        frames[:4],
        cams[:4],
        labels_of_geom,
        cfg.cloud,
        seed=stable_hash("cloud", seed, index) % (2**31),
    )
    bev = frames[4]
    timings["cloud"] = time.perf_counter() - t0

    poses = np.zeros((len(drop.ids), 4, 4))
    for i in range(len(drop.ids)):
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name(i))
        poses[i, :3, :3] = data.xmat[b].reshape(3, 3)
        poses[i, :3, 3] = data.xpos[b]
        poses[i, 3, 3] = 1.0
    arrays = {
        "points": cloud.points,
        "normals": cloud.normals,
        "curvature": cloud.curvature,
        "labels": cloud.labels,
        "point_view": cloud.view,
        "bev_rgb": bev.rgb,
        "bev_depth": bev.depth.astype(np.float32),
        "bev_labels": label_image(bev, labels_of_geom).astype(np.int16),
        "view_rgb": np.stack([f.rgb for f in frames[:4]]),
        "cam_K": np.stack([c.K for c in cams]),
        "cam_T": np.stack([c.T_world_cam for c in cams]),
        "object_poses": poses,
    }
    meta = {
        "seed": seed,
        "index": index,
        "attempt": attempt,
        "failed_attempts": [reason for reason, _ in failures],
        "object_set": set_name,
        "objects": [
            {
                "label": i,
                "id": oid,
                **{k: objects.entry(oid)[k] for k in ("name", "description")},
                "rgb": [float(c) for c in objects.entry(oid)["rgb"]],
                "pos": drop.pos[i].tolist(),
                "quat": drop.quat[i].tolist(),
            }
            for i, oid in enumerate(drop.ids)
        ],
        "table": {
            "plane": [0.0, 0.0, 1.0, 0.0],
            "half_size": list(cfg.sim.table_half_size),
            "thickness": cfg.sim.table_thickness,
        },
        "cameras": [{"name": c.name, "width": c.width, "height": c.height} for c in cams],
        "camera_convention": "cam_T is camera-to-world with OpenCV axes (x right, y down, "
        "z forward); cam_K maps camera xyz to pixel (col, row), centres at integers",
        "labels": {"table": TABLE, "background": IGNORE},
        "num_points": int(len(cloud.points)),
        "dense_points": int(cloud.dense_count),
        "sim_time": drop.sim_time,
        "config": dataclasses.asdict(cfg),
        "versions": {"seededgrasp": seededgrasp.__version__, "mujoco": mujoco.__version__},
    }
    assert BEV_NAME == cams[4].name and tuple(c.name for c in cams[:4]) == VIEW_NAMES
    return Made(index, arrays, meta, failures, timings)


@dataclass
class GenerateConfig:
    """``seededgrasp scenes generate``: make ``count`` scenes in ``out`` (resumable)."""

    out: Path
    """Folder for the scene files (scene_NNNNN.npz), summary.json and config.json."""
    count: int = 10
    """Scenes to make (the ones already in OUT are kept)."""
    objects: str = "procedural"
    """Object set name (`seededgrasp objects list`) the scenes draw from."""
    objects_dir: Path | None = None
    """A folder of your own objects (with catalog.json), used instead of OBJECTS. Recorded
    as the absolute folder it resolves to: a resume names the folder, not what was typed."""
    seed: int = 0
    """Root seed: scene i depends only on (seed, i)."""
    workers: int = 1
    """Processes (one scene per task)."""
    scene: SceneConfig = field(default_factory=SceneConfig)
    objects_sha256: str | None = field(default=None, init=False)
    """Set by :func:`generate` (not a flag): SHA-256 of ``objects_dir/catalog.json``, so a
    folder whose catalog was edited is not resumed with the old scenes."""

    def __post_init__(self) -> None:
        check(self.count >= 1, f"--count must be >= 1, got {self.count}")
        check(self.workers >= 1, f"--workers must be >= 1, got {self.workers}")
        check(self.seed >= 0, f"--seed must be >= 0, got {self.seed}")
        if self.objects_dir is not None:
            folder = Path(self.objects_dir).expanduser()
            check(folder.is_dir(), f"--objects-dir {self.objects_dir} is not a folder")
            self.objects_dir = folder.resolve()


def catalog_sha256(objects_dir: Path) -> str:
    """SHA-256 of the folder's ``catalog.json`` (read after ``load_set`` accepted it)."""
    return sha256_file(Path(objects_dir) / "catalog.json")


def _made_from(out: Path) -> str | None:
    """The object set (``object_set``: the resolved folder) of the first readable scene file
    in ``out``; None when there is none."""
    for path in sorted(out.glob("scene_*.npz")):
        try:
            return str(read_scene(path)[1]["object_set"])
        except SeededGraspError:
            continue
    return None


def _upgrade(cfg: GenerateConfig):
    """Saved configs from before ``objects_dir`` was recorded resolved, read as they ran.

    An absolute path resolves the same from anywhere. A relative one is what was typed, in
    a working directory no longer known: the folder the scenes recorded (each file's
    ``object_set`` is the resolved folder) stands for it; with no scene file yet there is
    nothing to mix, so the folder now given does. Such folders have no catalog SHA-256: the
    one now given is taken."""

    def upgrade(old: dict) -> None:
        recorded = old.get("objects_dir")
        if recorded:
            path = Path(recorded).expanduser()
            if path.is_absolute():
                old["objects_dir"] = str(path.resolve())
            else:
                old["objects_dir"] = _made_from(cfg.out) or str(cfg.objects_dir)
        old.setdefault("objects_sha256", cfg.objects_sha256)

    return upgrade


def _made(path: Path, settings: str) -> bool:
    """Whether scene file ``path`` is made: it reads back (an empty or truncated one is
    redone) and was made with these settings. One made with others (copied in from another
    folder: its ``settings`` digest differs) is refused, not kept or overwritten; files from
    before the digest carry none and count as made, as their folder's config.json did. (A
    future config field that ``_upgrade`` fills in for old folders changes the digest too:
    leave it out of the digest, as :data:`RESUME_MAY_CHANGE` is.)"""
    try:
        made_with = read_scene(path)[1].get("settings", settings)
    except SeededGraspError:
        return False
    check(
        made_with == settings,
        f"{path} was made with other settings than {path.parent}'s config.json (another "
        "seed, object set or scene config: copied in from another folder?); move it out, or "
        "generate into a new --out",
    )
    return True


def summary_line(summary: dict, out: Path) -> str:
    """The run in one line: scenes written and kept, failed drops by reason, and how many of
    them were resampled into written scenes or ended in a dropped one."""
    line = f"{summary['written']} scene(s) written, {summary['existing']} already there"
    failed = summary["resampled_attempts"]
    if failed:
        why = ", ".join(f"{n} x {k}" for k, n in summary["failed_drop_reasons"].items())
        in_dropped = sum(len(f) for f in summary["dropped"].values())
        fates = []
        if failed > in_dropped:
            fates.append(f"{failed - in_dropped} resampled into written scenes")
        if summary["dropped"]:
            fates.append(
                f"{len(summary['dropped'])} scene(s) dropped after {in_dropped} of them "
                f"(reasons in {out / 'summary.json'})"
            )
        line += f"; {failed} failed drop(s) ({why}): {', '.join(fates)}"
    return f"{line} -> {out}"


RESUME_MAY_CHANGE = ("count", "workers", "out")
"""GenerateConfig fields a resume may change: they say how many scenes and where, not what
a scene is. The rest is the digest each scene file carries (``settings``)."""


def _work(args: tuple[str, int, int, SceneConfig, Path, str]) -> tuple[int, Made, bool]:
    """Make and write one scene: its index, its result without the arrays, and whether it
    was written."""
    key, seed, index, cfg, out, settings = args
    made = make_scene(load_set(key), key, seed, index, cfg)
    written = made.arrays is not None
    if written:
        write_scene(out / scene_name(index), made.arrays, {**made.meta, "settings": settings})
    return index, dataclasses.replace(made, arrays=None, meta={}), written


def generate(cfg: GenerateConfig, progress: bool = True) -> dict:
    """Make scenes ``0..count-1`` that are not in ``cfg.out`` yet; return the run summary."""
    from tqdm import tqdm

    key = set_key(cfg.objects, cfg.objects_dir)
    objects = load_set(key)
    check(len(objects) > 0, f"object set {key!r} is empty")
    cfg.objects_sha256 = catalog_sha256(cfg.objects_dir) if cfg.objects_dir else None
    publish_config(
        cfg,
        cfg.out,
        partial(
            check_resume,
            cfg,
            cfg.out,
            "scenes made",
            ignore=RESUME_MAY_CHANGE,
            upgrade=_upgrade(cfg),
        ),
    )
    settings = settings_digest(cfg, RESUME_MAY_CHANGE)
    todo = [i for i in range(cfg.count) if not _made(cfg.out / scene_name(i), settings)]
    summary = {
        "requested": cfg.count,
        "existing": cfg.count - len(todo),
        "written": 0,
        "resampled_attempts": 0,  # every failed drop, in written and in dropped scenes
        "failed_drop_reasons": {},
        "dropped": {},
        "seconds": {},
    }
    jobs = [(key, cfg.seed, i, cfg.scene, cfg.out, settings) for i in todo]
    t0 = time.perf_counter()
    bar = tqdm(total=len(jobs), desc="scenes", unit="scene", disable=not progress)
    if cfg.workers == 1:
        results = map(_work, jobs)
    else:
        from seededgrasp.parallel import process_pool

        pool = process_pool(cfg.workers)
        results = pool.map(_work, jobs)
    ok_exit = False
    try:
        for index, made, written in results:
            summary["resampled_attempts"] += len(made.failures)
            for _, kind in made.failures:
                reasons = summary["failed_drop_reasons"]
                reasons[kind] = reasons.get(kind, 0) + 1
            if written:
                summary["written"] += 1
            else:
                summary["dropped"][str(index)] = made.reasons
            for k, v in made.timings.items():
                summary["seconds"][k] = summary["seconds"].get(k, 0.0) + v
            bar.update(1)
            bar.set_postfix(dropped=len(summary["dropped"]))
        ok_exit = True
    finally:
        bar.close()
        if cfg.workers > 1:
            if ok_exit:
                pool.shutdown()
            else:
                pool.stop()
    summary["seconds"]["total"] = time.perf_counter() - t0
    write_json(cfg.out / "summary.json", summary)
    return summary
