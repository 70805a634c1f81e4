"""MuJoCo world settings shared by every simulation (drops, grasp synthesis, lift tests),
and the check that a simulated output resumes only under the same physics and settings.

The settings are the ones that held grasps well in MuJoCo (see the assets README): 2 ms
steps, Newton solver, implicitfast integrator, elliptic friction cone, impratio 10, condim 4.
The table top is the plane z = 0 of the world frame.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.io import as_saved, changed_fields, save_config


def check_same_physics(recorded: str | None, what: str, fix: str) -> None:
    """Refuse to add to an output (``what``) made under another MuJoCo release than this
    one (``recorded``; None: made before releases were recorded, nothing to compare).
    A release can change every simulated result (docs/dataset.md, "Which MuJoCo")."""
    if recorded is not None and recorded != mujoco.__version__:
        raise SeededGraspError(
            f"{what} was simulated with MuJoCo {recorded} and this is MuJoCo "
            f"{mujoco.__version__}: resuming would mix their physics; install "
            f"mujoco=={recorded} (constraints.txt) or {fix}"
        )


def check_resume(
    cfg: Any,
    out_dir: str | os.PathLike[str],
    what: str,
    ignore: tuple[str, ...] = (),
    only: tuple[str, ...] | None = None,
    upgrade: Callable[[dict[str, Any]], None] | None = None,
) -> None:
    """Refuse to add to ``out_dir`` when the config saved there (``io.save_config``) is not
    ``cfg``: any field but ``ignore`` differs (with ``only``: any of those fields), or the
    output was simulated under another MuJoCo release. ``upgrade(old)`` fills in fields of
    folders written before they existed. Nothing saved yet: nothing to compare."""
    path = Path(out_dir) / "config.json"
    if not path.is_file():
        return
    try:
        saved = json.loads(path.read_text())
        old = dict(saved.get("config", {}))
    except (ValueError, AttributeError):
        raise SeededGraspError(
            f"{path} is not a config this project wrote (unreadable JSON); use a new --out "
            "folder, or delete the folder to start over"
        ) from None
    check_same_physics(saved.get("versions", {}).get("mujoco"), str(out_dir), "use a new --out")
    if upgrade is not None:
        upgrade(old)
    changed = changed_fields(old, as_saved(cfg), ignore, only)
    if changed:
        raise SeededGraspError(
            f"{out_dir} holds {what} with other settings ({', '.join(changed)} differ; see its "
            "config.json); use a new --out folder or the same settings to resume"
        )


def publish_config(cfg: Any, out_dir: str | os.PathLike[str], check: Callable[[], None]) -> None:
    """Write ``cfg`` as ``out_dir/config.json`` after ``check()`` (the caller's
    :func:`check_resume`) passes. It is published with a hard link, which fails if a config
    is there: one saved before, or by a run that started together with this one on a new
    folder; ``check()`` then runs against it (the second of two such runs with other
    settings is refused, rather than both passing on an empty folder) before the rewrite."""
    import tempfile

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    check()
    fd, tmp = tempfile.mkstemp(dir=out, prefix=".config-", suffix=".json")
    os.close(fd)
    try:
        save_config(cfg, out, Path(tmp).name)
        os.link(tmp, out / "config.json")
    except FileExistsError:  # a config is there: its settings must be these
        check()
        save_config(cfg, out)
    except OSError:  # a file system without hard links: the plain write
        save_config(cfg, out)
    finally:
        Path(tmp).unlink(missing_ok=True)


@dataclass
class SimSettings:
    """Physics options for every world the project builds."""

    timestep: float = 0.002
    impratio: float = 10.0
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    table_half_size: tuple[float, float] = (0.4, 0.4)
    table_thickness: float = 0.04
    table_rgb: tuple[float, float, float] = (0.62, 0.55, 0.48)
    friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)

    def __post_init__(self) -> None:
        check(0 < self.timestep <= 0.01, f"timestep must be in (0, 0.01] s, got {self.timestep}")
        check(self.impratio >= 1, f"impratio must be >= 1, got {self.impratio}")
        check(min(self.table_half_size) > 0, "table_half_size must be positive")


def apply_options(spec: mujoco.MjSpec, settings: SimSettings) -> None:
    """Set the solver options of ``settings`` on ``spec``."""
    opt = spec.option
    opt.timestep = settings.timestep
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = settings.impratio
    opt.gravity = list(settings.gravity)


def new_world(settings: SimSettings | None = None, table: bool = True) -> mujoco.MjSpec:
    """An empty world with the project's physics options, a light and (by default) a table
    whose top surface is the plane z = 0."""
    settings = settings or SimSettings()
    spec = mujoco.MjSpec()
    apply_options(spec, settings)
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    spec.worldbody.add_light(
        name="sun",
        pos=[0, 0, 2.0],
        dir=[0, 0, -1],
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        castshadow=False,
    )
    if table:
        hx, hy = settings.table_half_size
        spec.worldbody.add_geom(
            name="table",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[hx, hy, settings.table_thickness / 2],
            pos=[0, 0, -settings.table_thickness / 2],
            rgba=[*settings.table_rgb, 1.0],
            friction=list(settings.friction),
            condim=4,
            group=1,
        )
    return spec


def body_pose(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    """4x4 world pose of body ``name``."""
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    check(bid >= 0, f"no body named {name!r} in the model")
    T = np.eye(4)
    T[:3, :3] = data.xmat[bid].reshape(3, 3)
    T[:3, 3] = data.xpos[bid]
    return T


def settle(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    max_time: float = 4.0,
    lin_tol: float = 0.01,
    ang_tol: float = 0.1,
    check_every: float = 0.05,
    calm_checks: int = 4,
) -> bool:
    """Step until every free body stays at rest (speeds below tolerances at ``calm_checks``
    checks in a row) or ``max_time`` passes. Returns True when the world came to rest.
    """
    steps = max(1, int(round(check_every / model.opt.timestep)))
    calm = 0
    while data.time < max_time:
        mujoco.mj_step(model, data, nstep=steps)
        if not np.isfinite(data.qvel).all():
            return False
        if model.nv == 0:
            return True
        qvel = data.qvel.reshape(-1)
        free = [
            model.jnt_dofadr[j]
            for j in range(model.njnt)
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE
        ]
        if not free:
            return True
        lin = max(np.linalg.norm(qvel[a : a + 3]) for a in free)
        ang = max(np.linalg.norm(qvel[a + 3 : a + 6]) for a in free)
        calm = calm + 1 if (lin < lin_tol and ang < ang_tol) else 0
        if calm >= calm_checks:
            return True
    return False
