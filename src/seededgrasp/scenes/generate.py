"""Making scenes: drop a clutter, render five cameras, build the cloud, write one file each.

Scene ``i`` of a run with seed ``S`` draws everything from ``rng_for("scene", S, i, attempt)``
so it does not depend on which other scenes exist: a resumed run makes the same files.
A drop that fails (an object off the table, or no rest in time) is resampled with the next
attempt; after ``max_attempts`` the scene is dropped. Both are counted in ``summary.json``.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

import seededgrasp
from seededgrasp.errors import check
from seededgrasp.io import save_config, write_json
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
from seededgrasp.scenes.format import scene_name, scene_ok, write_scene
from seededgrasp.sim import SimSettings, check_resume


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
    failures: list[str]
    timings: dict[str, float]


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
    failures: list[str] = []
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
        failures.append(f"attempt {attempt}: {drop.reason}")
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
        "failed_attempts": failures,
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
    """A folder of your own objects (with catalog.json), used instead of OBJECTS."""
    seed: int = 0
    """Root seed: scene i depends only on (seed, i)."""
    workers: int = 1
    """Processes (one scene per task)."""
    scene: SceneConfig = field(default_factory=SceneConfig)

    def __post_init__(self) -> None:
        check(self.count >= 1, f"--count must be >= 1, got {self.count}")
        check(self.workers >= 1, f"--workers must be >= 1, got {self.workers}")
        check(self.seed >= 0, f"--seed must be >= 0, got {self.seed}")
        if self.objects_dir is not None:
            check(
                Path(self.objects_dir).expanduser().is_dir(),
                f"--objects-dir {self.objects_dir} is not a folder",
            )


def _work(args: tuple[str, int, int, SceneConfig, Path]) -> tuple[int, list[str], dict, bool]:
    key, seed, index, cfg, out = args
    made = make_scene(load_set(key), key, seed, index, cfg)
    if made.arrays is not None:
        write_scene(out / scene_name(index), made.arrays, made.meta)
    return index, made.failures, made.timings, made.arrays is not None


def generate(cfg: GenerateConfig, progress: bool = True) -> dict:
    """Make scenes ``0..count-1`` that are not in ``cfg.out`` yet; return the run summary."""
    from tqdm import tqdm

    key = set_key(cfg.objects, cfg.objects_dir)
    objects = load_set(key)
    check(len(objects) > 0, f"object set {key!r} is empty")
    cfg.out.mkdir(parents=True, exist_ok=True)
    check_resume(cfg, cfg.out, "scenes made", ignore=("count", "workers", "out"))
    save_config(cfg, cfg.out)
    # a file counts as made only when it reads back (an empty or truncated one is redone)
    todo = [i for i in range(cfg.count) if not scene_ok(cfg.out / scene_name(i))]
    summary = {
        "requested": cfg.count,
        "existing": cfg.count - len(todo),
        "written": 0,
        "resampled_attempts": 0,
        "dropped": {},
        "seconds": {},
    }
    jobs = [(key, cfg.seed, i, cfg.scene, cfg.out) for i in todo]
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
        for index, failures, timings, ok in results:
            summary["resampled_attempts"] += len(failures) if ok else 0
            if ok:
                summary["written"] += 1
            else:
                summary["dropped"][str(index)] = failures
            for k, v in timings.items():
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
