"""Dropping objects onto the table: sample a clutter, let MuJoCo settle it, check the result.

Objects start in mid-air above the table with uniformly random orientations, spaced so their
bounding spheres do not overlap; MuJoCo steps until every body is at rest. A drop whose
objects end off the table (or below it), or that does not come to rest in time, is reported
as failed with the reason, and the caller resamples it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from seededgrasp.errors import check
from seededgrasp.objects import ObjectSet, ObjectSpec, add_object
from seededgrasp.sim import SimSettings, new_world, settle

MAX_OBJECTS = 10


@dataclass
class DropConfig:
    """How a clutter is sampled and dropped (lengths in metres, times in simulated seconds)."""

    min_objects: int = 1
    """Fewest objects in a scene (the count is drawn uniformly in min..max)."""
    max_objects: int = 10
    """Most objects in a scene."""
    spawn_half_size: float = 0.16
    """Half side (m) of the square about the table centre that the objects start above."""
    spawn_height: tuple[float, float] = (0.02, 0.5)
    """Range (m) of the start heights of the objects' bounding spheres above the table."""
    settle_time: float = 4.0
    """Simulated seconds the drop may take to come to rest (else the attempt fails)."""
    settle_lin_tol: float = 0.01
    """At rest: every object slower than this (m/s)..."""
    settle_ang_tol: float = 0.1
    """...and turning slower than this (rad/s)."""
    table_margin: float = 0.01
    """An object whose centre of mass ends closer than this (m) to the table edge fails the
    drop."""
    max_attempts: int = 8
    """Drops tried per scene before the scene is given up."""
    # Rolling resistance (m) for the objects (contact condim 6): without it balls and cans
    # lying on their side roll for seconds or off the table. The scene's rebuilt world keeps it.
    rolling_friction: float = 0.002

    def __post_init__(self) -> None:
        check(
            1 <= self.min_objects <= MAX_OBJECTS,
            f"min_objects must be in 1..{MAX_OBJECTS}, got {self.min_objects}",
        )
        check(
            self.min_objects <= self.max_objects <= MAX_OBJECTS,
            f"max_objects must be in min_objects..{MAX_OBJECTS} ({self.min_objects}..{MAX_OBJECTS}),"
            f" got {self.max_objects}",
        )
        check(self.spawn_half_size > 0, "spawn_half_size must be positive")
        lo, hi = self.spawn_height
        check(
            0 <= lo <= hi,
            f"spawn_height must be (low, high) with 0 <= low <= high, got {self.spawn_height}",
        )
        check(self.settle_time > 0, "settle_time must be positive")
        check(self.max_attempts >= 1, "max_attempts must be >= 1")
        check(self.rolling_friction >= 0, "rolling_friction must be >= 0")


@dataclass
class Drop:
    """The outcome of one drop: which objects, where they started and ended, and whether it passed."""

    ids: list[str]
    start_pos: np.ndarray  # (K, 3)
    start_quat: np.ndarray  # (K, 4) wxyz
    pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # final body positions
    quat: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))  # final, wxyz
    ok: bool = False
    reason: str = ""  # what went wrong, naming the object (kept in the scene's record)
    kind: str = ""  # the same without the object, e.g. "an object ended off the table" (counted)
    sim_time: float = 0.0

    def fail(self, kind: str, reason: str | None = None) -> Drop:
        """Mark the drop failed: ``kind`` (counted) and ``reason`` (recorded; the kind when
        no object is to be named)."""
        self.kind, self.reason = kind, reason or kind
        return self


def body_name(i: int) -> str:
    return f"obj{i}"


def random_quat(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random unit quaternion (w, x, y, z) with w >= 0."""
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def bounding_sphere(obj: ObjectSpec) -> tuple[np.ndarray, float]:
    """Centre (object frame) and radius of a sphere that holds the collision geometry."""
    lo, hi = obj.collision_mesh.bounds
    return (lo + hi) / 2, float(np.linalg.norm(hi - lo) / 2)


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    out = np.zeros(3)
    mujoco.mju_rotVecQuat(out, v, q)
    return out


def sample_drop(objects: ObjectSet, cfg: DropConfig, rng: np.random.Generator) -> Drop:
    """Choose min..max objects (no repeats while the set allows) and mid-air start poses.

    Start poses are drawn one by one so bounding spheres do not overlap: sphere centres in
    the ``spawn_half_size`` square, sphere bottoms ``spawn_height`` above the table; when
    200 draws fail the object goes on top of everything placed so far.
    """
    count = int(rng.integers(cfg.min_objects, cfg.max_objects + 1))
    replace = count > len(objects)
    ids = [objects.ids[i] for i in rng.choice(len(objects), size=count, replace=replace)]
    placed: list[tuple[np.ndarray, float]] = []
    positions, quats = [], []
    lo, hi = cfg.spawn_height
    for oid in ids:
        centre_obj, r = bounding_sphere(objects.get(oid))
        quat = random_quat(rng)
        for _ in range(200):
            xy = rng.uniform(-cfg.spawn_half_size, cfg.spawn_half_size, size=2)
            centre = np.array([xy[0], xy[1], r + rng.uniform(lo, hi)])
            if all(np.linalg.norm(centre - c) > r + rc + 0.005 for c, rc in placed):
                break
        else:  # crowded: stack above everything placed so far
            centre = np.array([xy[0], xy[1], max(c[2] + rc for c, rc in placed) + r + 0.01])
        placed.append((centre, r))
        positions.append(centre - _rotate(quat, centre_obj))
        quats.append(quat)
    return Drop(ids, np.array(positions), np.array(quats))


def build_world(
    objects: ObjectSet,
    ids: list[str],
    pos: np.ndarray,
    quat: np.ndarray,
    settings: SimSettings | None = None,
    rolling_friction: float = 0.002,
) -> mujoco.MjSpec:
    """A world with the table and objects ``ids`` (bodies ``obj0..``) at the given poses.

    Object contacts get ``rolling_friction`` (condim 6) so round objects stop rolling.
    """
    settings = settings or SimSettings()
    spec = new_world(settings)
    slide, torsion, _ = settings.friction
    for i, oid in enumerate(ids):
        add_object(
            spec,
            objects.get(oid),
            body_name(i),
            pos=pos[i],
            quat=quat[i],
            friction=(slide, torsion, rolling_friction),
            condim=6 if rolling_friction > 0 else 4,
        )
    return spec


def _body_ids(model: mujoco.MjModel, count: int) -> list[int]:
    return [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name(i)) for i in range(count)]


def run_drop(
    drop: Drop,
    model: mujoco.MjModel,
    data: mujoco.MjData,
    cfg: DropConfig,
    table_half_size: tuple[float, float],
) -> Drop:
    """Settle ``model`` (built by :func:`build_world` from ``drop``) and fill in the result."""
    bids = _body_ids(model, len(drop.ids))
    rested, t = False, 0.0
    while not rested and t < cfg.settle_time:  # in chunks, to stop early once one falls off
        t = min(t + 0.5, cfg.settle_time)
        rested = settle(
            model, data, max_time=t, lin_tol=cfg.settle_lin_tol, ang_tol=cfg.settle_ang_tol
        )
        if (data.xipos[bids, 2] < -0.05).any():
            break
    drop.sim_time = float(data.time)
    mujoco.mj_forward(model, data)  # poses of the final qpos (mj_step leaves them one step old)
    drop.pos = np.array([data.xpos[b] for b in bids])
    drop.quat = np.array([data.xquat[b] for b in bids])
    drop.quat[drop.quat[:, 0] < 0] *= -1.0
    hx, hy = table_half_size
    for i, b in enumerate(bids):
        com = data.xipos[b]
        oid = drop.ids[i]
        if not np.isfinite(com).all():
            return drop.fail("an object left the simulation", f"object {oid} left the simulation")
        if abs(com[0]) > hx - cfg.table_margin or abs(com[1]) > hy - cfg.table_margin or com[2] < 0:
            return drop.fail("an object ended off the table", f"object {oid} ended off the table")
    if not rested:
        return drop.fail(f"did not come to rest within {cfg.settle_time} s")
    drop.ok = True
    return drop
