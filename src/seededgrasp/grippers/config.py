"""Gripper descriptions: the MGG fields plus how to build the hand, from JSON files.

Built-ins take their build facts from the packaged ``builtin.json`` and their grasp settings
from MGG's ``gripper_isaac_info.json`` + ``controller_info.json`` in the asset root. A user
gripper is a folder with its URDF and a ``gripper.json`` holding the same fields.
"""

from __future__ import annotations

import dataclasses
import json
import os
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from seededgrasp.errors import SeededGraspError, check, missing_path
from seededgrasp.inputs import PLAIN_NAME_RULE, is_number, is_plain_name

CONFIG_FILE = "gripper.json"
ENV_VAR = "SEEDEDGRASP_GRIPPERS"
MGG_FIELDS = (
    "EF_axis",
    "contact_names",
    "contact_th",
    "opened_dofs",
    "palm_pose",
    "close_dir",
    "transfer_close_dir",
)
JOINT_ORDERS = ("isaac", "urdf")
COLLIDERS = ("collision", "visual")
BUILD_FIELDS = ("urdf", "name", "joint_order", "colliders", "mesh_scale", "density", "actuator")
MGG_IGNORED = ("physics_frequency", "links")
"""MGG ``gripper_isaac_info.json`` fields a ``gripper.json`` may carry over; not used."""
FOLDER_FIELDS = (*MGG_FIELDS, *BUILD_FIELDS, *MGG_IGNORED)
"""Every field a ``gripper.json`` may hold (docs/grippers.md, "Adding a gripper without code")."""
ACTUATOR_SETTINGS = ("kp", "force", "armature", "damping")


@dataclasses.dataclass(frozen=True)
class ActuatorSettings:
    """Position-actuator gain, force limit and joint armature/damping for one joint type."""

    kp: float
    force: float
    armature: float
    damping: float

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            check(
                is_number(value) and value >= 0,
                f"actuator setting {f.name}={value!r} must be a finite number >= 0",
            )
        check(self.kp > 0 and self.force > 0, "actuator kp and force must be > 0")


@dataclasses.dataclass(frozen=True)
class GripperInfo:
    """Everything needed to build a :class:`~seededgrasp.grippers.Gripper` (MGG order arrays)."""

    name: str
    folder: Path
    urdf: str
    ef_axis: int
    contact_names: tuple[str, ...]
    contact_threshold: int
    opened_dofs: tuple[float, ...]
    palm_pose: tuple[float, ...]
    close_dir: tuple[float, ...]
    transfer_close_dir: tuple[float, ...]
    joint_order: str = "isaac"
    colliders: str = "collision"
    mesh_scale: float | None = None
    density: float = 1000.0
    actuator: dict[str, ActuatorSettings] = dataclasses.field(default_factory=dict)
    source: str = "built-in"

    def __post_init__(self) -> None:
        where = f"gripper {self.name!r} ({self.source})"
        check(
            self.ef_axis in (1, 2, 3, -1, -2, -3),
            f"{where}: EF_axis must be one of 1, 2, 3, -1, -2, -3 (x/y/z), got {self.ef_axis}",
        )
        check(len(self.palm_pose) == 7, f"{where}: palm_pose needs 7 numbers (x y z qw qx qy qz)")
        n = len(self.opened_dofs)
        for field in ("close_dir", "transfer_close_dir"):
            got = len(getattr(self, field))
            check(got == n, f"{where}: {field} has {got} values but opened_dofs has {n}")
        check(self.contact_threshold >= 1, f"{where}: contact_th must be >= 1")
        check(len(self.contact_names) >= 1, f"{where}: contact_names must list at least one link")
        links = len(set(self.contact_names))
        check(
            self.contact_threshold <= links,
            f"{where}: contact_th is {self.contact_threshold} but contact_names lists {links} "
            "distinct links, so a grasp could never be ready; lower contact_th to at most "
            f"{links} or list more contact links",
        )
        for field in ("opened_dofs", "palm_pose", "close_dir", "transfer_close_dir"):
            values = getattr(self, field)
            check(
                all(is_number(v) for v in values),
                f"{where}: {field} must be a list of finite numbers, got {list(values)!r}",
            )
            object.__setattr__(self, field, tuple(float(v) for v in values))
        check(
            self.joint_order in JOINT_ORDERS,
            f"{where}: joint_order must be one of {', '.join(JOINT_ORDERS)}, "
            f"got {self.joint_order!r}",
        )
        check(
            self.colliders in COLLIDERS,
            f"{where}: colliders must be one of {', '.join(COLLIDERS)}, got {self.colliders!r}",
        )
        check(
            self.mesh_scale is None or is_number(self.mesh_scale) and self.mesh_scale > 0,
            f"{where}: mesh_scale must be null or a finite number > 0 (e.g. 0.001 for meshes "
            f"in mm), got {self.mesh_scale!r}",
        )
        check(
            is_number(self.density) and self.density > 0,
            f"{where}: density must be a finite number > 0 (kg/m^3), got {self.density!r}",
        )
        object.__setattr__(self, "density", float(self.density))
        check(
            (self.folder / self.urdf).is_file(),
            f"{where}: URDF {self.folder / self.urdf} not found",
        )

    @property
    def urdf_path(self) -> Path:
        return self.folder / self.urdf


@cache
def builtin_table() -> dict[str, Any]:
    """The packaged built-in facts (``builtin.json``)."""
    text = resources.files("seededgrasp.grippers").joinpath("builtin.json").read_text()
    return json.loads(text)


def builtin_names() -> list[str]:
    return sorted(builtin_table()["grippers"])


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError as exc:
        raise SeededGraspError(f"{path} not found; is the asset root complete?") from exc
    except json.JSONDecodeError as exc:
        raise SeededGraspError(f"{path} is not valid JSON: {exc.msg} at line {exc.lineno}") from exc


def _actuators(overrides: Any, where: str) -> dict[str, ActuatorSettings]:
    defaults = builtin_table()["defaults"]["actuator"]
    overrides = {} if overrides is None else overrides
    check(
        isinstance(overrides, dict),
        f"{where}: actuator must be an object keyed by joint type ({', '.join(defaults)})",
    )
    _known(f"{where}: actuator", "joint type", overrides, tuple(defaults))
    out = {}
    for kind, base in defaults.items():
        given = overrides.get(kind) or {}
        check(
            isinstance(given, dict),
            f"{where}: actuator.{kind} must be an object with {', '.join(ACTUATOR_SETTINGS)}",
        )
        _known(f"{where}: actuator.{kind}", "setting", given, ACTUATOR_SETTINGS)
        try:
            out[kind] = ActuatorSettings(**{**base, **given})
        except SeededGraspError as exc:
            raise SeededGraspError(f"{where}: actuator.{kind}: {exc}") from None
    return out


def _numbers(where: str, field: str, value: Any) -> tuple:
    """A JSON list as a tuple (:class:`GripperInfo` checks its numbers), or a one-line error
    naming ``field``."""
    check(
        isinstance(value, list | tuple),
        f"{where}: {field} must be a list of finite numbers, got {value!r}",
    )
    return tuple(value)


def _integer(where: str, field: str, value: Any) -> int:
    """A whole JSON number, or a one-line error naming ``field``."""
    check(
        is_number(value) and value == int(value),
        f"{where}: {field} must be a whole number, got {value!r}",
    )
    return int(value)


def _known(where: str, what: str, given: dict[str, Any], valid: tuple[str, ...]) -> None:
    """Refuse keys of ``given`` outside ``valid`` (a misspelling would be ignored), naming
    the closest valid key and listing them all."""
    import difflib

    unknown = [k for k in given if k not in valid]
    if not unknown:
        return
    close = [m for u in unknown for m in difflib.get_close_matches(str(u), valid, 1)]
    hint = f" (did you mean {', '.join(map(repr, close))}?)" if close else ""
    raise SeededGraspError(
        f"{where}: unknown {what} {', '.join(map(repr, unknown))}{hint}; valid: {', '.join(valid)}"
    )


def _from_fields(
    name: str, folder: Path, fields: dict[str, Any], build: dict[str, Any], source: str
) -> GripperInfo:
    missing = [f for f in MGG_FIELDS if f not in fields]
    check(not missing, f"gripper {name!r} ({source}): missing fields {', '.join(missing)}")
    check(
        "urdf" in build, f"gripper {name!r} ({source}): missing field 'urdf' (the URDF file name)"
    )
    defaults = builtin_table()["defaults"]
    where = f"gripper {name!r} ({source})"
    names = fields["contact_names"]
    check(
        isinstance(names, list | tuple) and all(isinstance(c, str) for c in names),
        f"{where}: contact_names must be a list of link names, got {names!r}",
    )
    try:
        return GripperInfo(
            name=name,
            folder=folder,
            urdf=str(build["urdf"]),
            ef_axis=_integer(where, "EF_axis", fields["EF_axis"]),
            contact_names=tuple(names),
            contact_threshold=_integer(where, "contact_th", fields["contact_th"]),
            opened_dofs=_numbers(where, "opened_dofs", fields["opened_dofs"]),
            palm_pose=_numbers(where, "palm_pose", fields["palm_pose"]),
            close_dir=_numbers(where, "close_dir", fields["close_dir"]),
            transfer_close_dir=_numbers(where, "transfer_close_dir", fields["transfer_close_dir"]),
            joint_order=str(build.get("joint_order", defaults["joint_order"])),
            colliders=str(build.get("colliders", defaults["colliders"])),
            mesh_scale=build.get("mesh_scale", defaults["mesh_scale"]),
            density=build.get("density", defaults["density"]),
            actuator=_actuators(build.get("actuator"), where),
            source=source,
        )
    except (TypeError, ValueError) as exc:
        raise SeededGraspError(f"{where}: bad value: {exc}") from exc


def builtin_info(name: str, asset_root: Path) -> GripperInfo:
    """Info for a built-in gripper: MGG's JSON (asset root) + the packaged build facts."""
    build = builtin_table()["grippers"][name]
    grippers = asset_root / "grippers"
    isaac = _read_json(grippers / "gripper_isaac_info.json")
    controller = _read_json(grippers / "controller_info.json")
    key = build["mgg_key"]
    check(
        key in isaac and key in controller,
        f"MGG JSON in {grippers} has no entry {key!r}; re-run `seededgrasp assets download`",
    )
    fields = {**isaac[key], **controller[key]}
    return _from_fields(name, grippers / build["folder"], fields, build, "built-in")


def folder_info(folder: str | os.PathLike[str]) -> GripperInfo:
    """Info for a user gripper folder holding a URDF and ``gripper.json``."""
    path = Path(folder).expanduser().resolve()
    cfg = path / CONFIG_FILE
    check(
        path.is_dir(),
        f"gripper folder {path} {missing_path(path, 'folder')}; give a folder with a URDF "
        f"and {CONFIG_FILE} (docs/grippers.md), or a built-in gripper name",
    )
    check(cfg.is_file(), f"{path} has no {CONFIG_FILE}; see docs/grippers.md for its fields")
    fields = _read_json(cfg)
    check(isinstance(fields, dict), f"{cfg} must hold a JSON object")
    _known(str(cfg), "field", fields, FOLDER_FIELDS)
    name = fields.get("name", path.name)
    check(
        "name" not in fields or is_plain_name(name),
        f"{cfg}: name {name!r} is not a gripper name (it names folders); {PLAIN_NAME_RULE}, "
        'or drop "name" to use the folder name',
    )
    check(
        name not in builtin_names(),
        f'gripper folder {path} is named {name!r}, like the built-in gripper; set "name" in '
        f"{cfg} to another name (e.g. 'my_{name}')",
    )
    return _from_fields(name, path, fields, fields, str(path))


def user_folders(asset_root: Path | None) -> list[Path]:
    """Gripper folders found in ``<asset root>/grippers/*/`` and ``$SEEDEDGRASP_GRIPPERS``."""
    bases: list[Path] = []
    if asset_root is not None:
        bases.append(asset_root / "grippers")
    for part in os.environ.get(ENV_VAR, "").split(os.pathsep):
        if part.strip():
            bases.append(Path(part).expanduser())
    found: list[Path] = []
    for base in bases:
        if (base / CONFIG_FILE).is_file():  # the variable may name a gripper folder itself
            found.append(base.resolve())
        elif base.is_dir():
            found += sorted(p.parent.resolve() for p in base.glob(f"*/{CONFIG_FILE}"))
    return list(dict.fromkeys(found))  # a folder reached twice counts once
