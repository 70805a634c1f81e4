"""URDF -> simulation-ready MuJoCo hand (MjSpec): colliders, inertias, actuators, options.

Steps (see the notes in the asset README): the URDF gets a ``<mujoco><compiler>`` block
(mesh folder, keep paths, keep visuals when they are the colliders) and a floating joint on
its root link so the root stays a body of its own. A first compile fuses fixed links into
their parents; then the floating joint is removed, fusing is switched off, the colliders
are set up, inertia is computed from the collision geometry and a density, and a position
actuator is added on every joint.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import mujoco

from seededgrasp.errors import SeededGraspError, check
from seededgrasp.grippers.config import GripperInfo
from seededgrasp.sim import SimSettings, apply_options

FLOAT_JOINT = "seededgrasp_float"
# Settings that held grasps in MuJoCo (asset README): 2 ms, Newton, implicitfast, elliptic
# friction cone, impratio 10, condim 4.
CONDIM = 4
HAND_CONTYPE = 2
HAND_CONAFFINITY = 1
GEOM_RGBA = (0.72, 0.74, 0.78, 1.0)


@dataclass(frozen=True)
class UrdfTree:
    """Link/joint structure of a URDF: the root link and child -> (parent, joint type)."""

    root: str
    parent: dict[str, tuple[str, str]]


def read_urdf_tree(text: str, where: str) -> UrdfTree:
    try:
        robot = ET.fromstring(text)
    except ET.ParseError as exc:
        raise SeededGraspError(f"{where} is not valid URDF XML: {exc}") from exc
    links = [link.get("name", "") for link in robot.findall("link")]
    parent: dict[str, tuple[str, str]] = {}
    for joint in robot.findall("joint"):
        p, c = joint.find("parent"), joint.find("child")
        if p is not None and c is not None:
            parent[c.get("link", "")] = (p.get("link", ""), joint.get("type", "fixed"))
    roots = [name for name in links if name not in parent]
    check(len(roots) == 1, f"{where} must have exactly one root link, found {roots}")
    return UrdfTree(root=roots[0], parent=parent)


def _prepare_urdf(info: GripperInfo, tree: UrdfTree, text: str) -> str:
    discard = "false" if info.colliders == "visual" else "true"
    block = (
        f'<mujoco><compiler meshdir={quoteattr(str(info.folder))} strippath="false" '
        f'discardvisual="{discard}"/></mujoco>'
    )
    # a floating joint from MuJoCo's world keeps the root link a body of its own
    check(tree.root != "world", f"{info.urdf_path}: the root link must be the hand, not 'world'")
    world = "world"
    block += (
        f'<link name="{world}"/><joint name="{FLOAT_JOINT}" type="floating">'
        f'<parent link="{world}"/><child link={quoteattr(tree.root)}/></joint>'
    )
    # drop any <mujoco> block of the file itself: ours decides the compiler settings
    text = re.sub(r"<mujoco>.*?</mujoco>", "", text, flags=re.S)
    out, n = re.subn(r"(<robot\b[^>]*>)", lambda m: m.group(1) + block, text, count=1)
    check(n == 1, f"{info.urdf_path} has no <robot> element")
    return out


def _setup_colliders(spec: mujoco.MjSpec, info: GripperInfo) -> None:
    geoms = list(spec.geoms)
    if info.colliders == "visual":
        # visual geoms arrive with contype = conaffinity = 0 and density 0; collision geoms
        # (if any) are dropped so that the visual meshes alone are the colliders
        for g in geoms:
            if g.contype != 0 or g.conaffinity != 0:
                spec.delete(g)
        geoms = list(spec.geoms)
    check(geoms, f"gripper {info.name!r}: no {info.colliders} geometry in {info.urdf_path}")
    for g in geoms:
        # no self-collision (as in MGG's Isaac setup): hand geoms have contype 2 and
        # conaffinity 1, so they touch every default geom (contype 1) but not each other
        g.contype = HAND_CONTYPE
        g.conaffinity = HAND_CONAFFINITY
        g.group = 0
        g.density = info.density
        g.condim = CONDIM
        g.rgba = GEOM_RGBA
        g.material = ""


def _add_actuators(spec: mujoco.MjSpec, info: GripperInfo) -> None:
    kinds = {mujoco.mjtJoint.mjJNT_HINGE: "hinge", mujoco.mjtJoint.mjJNT_SLIDE: "slide"}
    for joint in spec.joints:
        check(
            joint.type in kinds,
            f"gripper {info.name!r}: joint {joint.name!r} is {joint.type.name}; only revolute "
            "and prismatic joints are supported",
        )
        s = info.actuator[kinds[joint.type]]
        joint.armature = s.armature
        joint.damping = [s.damping, 0.0, 0.0]  # MuJoCo 4: polynomial coefficients
        act = spec.add_actuator(name=joint.name, target=joint.name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=s.kp, inheritrange=True)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-s.force, s.force]


def set_sim_options(spec: mujoco.MjSpec) -> None:
    """Apply the project's grasp solver settings (:mod:`seededgrasp.sim`) to ``spec``."""
    apply_options(spec, SimSettings())


def build_spec(info: GripperInfo) -> tuple[mujoco.MjSpec, UrdfTree]:
    """The hand as an editable spec whose first body is the URDF root link (the hand frame)."""
    text = info.urdf_path.read_text()
    tree = read_urdf_tree(text, str(info.urdf_path))
    try:
        spec = mujoco.MjSpec.from_string(_prepare_urdf(info, tree, text))
        if info.mesh_scale is not None:
            for mesh in spec.meshes:
                mesh.scale = [info.mesh_scale] * 3
        spec.compile()  # fuses fixed links into their parents (in the spec)
    except ValueError as exc:
        raise SeededGraspError(f"MuJoCo cannot load {info.urdf_path}: {exc}") from exc
    spec.delete(spec.joint(FLOAT_JOINT))
    spec.compiler.fusestatic = False
    spec.modelname = info.name
    _setup_colliders(spec, info)
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_TRUE
    _add_actuators(spec, info)
    set_sim_options(spec)
    try:
        spec.compile()
    except ValueError as exc:
        raise SeededGraspError(f"gripper {info.name!r} does not compile: {exc}") from exc
    return spec, tree
