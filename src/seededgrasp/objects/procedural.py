"""A built-in object set made of MuJoCo primitives: it needs no files, so the demo and the
tests run with the gripper assets alone. Sizes suit all three grippers (the Panda opens 8 cm).
"""

from __future__ import annotations

import math

from seededgrasp.objects.spec import ObjectSpec, Part


def _quat_axis_angle(axis: tuple[float, float, float], angle: float) -> tuple[float, ...]:
    s = math.sin(angle / 2)
    n = math.sqrt(sum(a * a for a in axis))
    return (math.cos(angle / 2), *(a / n * s for a in axis))


def _ring(
    radius: float, half_height: float, thickness: float, count: int, z: float, tilt: float = 0.0
) -> list[Part]:
    """A hollow wall of ``count`` boxes around the z axis (mugs, bowls)."""
    half_width = radius * math.tan(math.pi / count) + thickness / 2
    parts = []
    for i in range(count):
        a = 2 * math.pi * i / count
        qz = _quat_axis_angle((0, 0, 1), a)
        if tilt:
            # tilt outward about the box's local y axis, then yaw into place
            qt = _quat_axis_angle((0, 1, 0), tilt)
            w1, x1, y1, z1 = qz
            w2, x2, y2, z2 = qt
            q = (
                w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            )
        else:
            q = qz
        parts.append(
            Part(
                "box",
                (thickness / 2, half_width, half_height),
                (radius * math.cos(a), radius * math.sin(a), z),
                q,
            )
        )
    return parts


def _mug() -> tuple[Part, ...]:
    wall = _ring(0.038, 0.045, 0.006, 12, 0.045)
    bottom = Part("cylinder", (0.04, 0.004), (0, 0, 0.004))
    handle = [
        Part("box", (0.012, 0.006, 0.005), (0.052, 0, 0.072)),
        Part("box", (0.012, 0.006, 0.005), (0.052, 0, 0.022)),
        Part("box", (0.005, 0.006, 0.03), (0.062, 0, 0.047)),
    ]
    return (*wall, bottom, *handle)


def _bowl() -> tuple[Part, ...]:
    wall = _ring(0.062, 0.025, 0.006, 16, 0.028, tilt=-0.45)
    return (*wall, Part("cylinder", (0.045, 0.004), (0, 0, 0.004)))


def _objects() -> list[ObjectSpec]:
    P = Part
    rows: list[tuple[str, str, str, tuple[float, float, float], tuple[Part, ...]]] = [
        (
            "p01_red_box",
            "red box",
            "small red cardboard box",
            (0.85, 0.12, 0.1),
            (P("box", (0.03, 0.025, 0.05)),),
        ),
        (
            "p02_blue_can",
            "blue can",
            "blue metal can",
            (0.15, 0.3, 0.8),
            (P("cylinder", (0.033, 0.06)),),
        ),
        (
            "p03_green_ball",
            "green ball",
            "green rubber ball",
            (0.2, 0.7, 0.25),
            (P("sphere", (0.035,)),),
        ),
        (
            "p04_yellow_capsule",
            "yellow capsule",
            "yellow rounded pill bottle",
            (0.95, 0.85, 0.15),
            (P("capsule", (0.022, 0.045)),),
        ),
        ("p05_white_mug", "white mug", "white mug with a handle", (0.92, 0.92, 0.9), _mug()),
        ("p06_orange_bowl", "orange bowl", "shallow orange bowl", (0.95, 0.5, 0.1), _bowl()),
        (
            "p07_purple_cube",
            "purple cube",
            "small purple cube",
            (0.55, 0.2, 0.7),
            (P("box", (0.022, 0.022, 0.022)),),
        ),
        (
            "p08_brown_plank",
            "wooden plank",
            "long brown wooden plank",
            (0.55, 0.35, 0.2),
            (P("box", (0.1, 0.022, 0.015)),),
        ),
        (
            "p09_gray_hammer",
            "hammer",
            "gray hammer with a long handle",
            (0.5, 0.5, 0.52),
            (P("box", (0.012, 0.012, 0.1), (0, 0, 0)), P("box", (0.05, 0.016, 0.016), (0, 0, 0.1))),
        ),
        (
            "p10_pink_dumbbell",
            "dumbbell",
            "pink dumbbell",
            (0.95, 0.45, 0.7),
            (
                P("capsule", (0.012, 0.05), (0, 0, 0), _quat_axis_angle((0, 1, 0), math.pi / 2)),
                P("sphere", (0.03,), (-0.07, 0, 0)),
                P("sphere", (0.03,), (0.07, 0, 0)),
            ),
        ),
        (
            "p11_teal_bottle",
            "bottle",
            "teal bottle with a narrow neck",
            (0.1, 0.6, 0.6),
            (P("cylinder", (0.032, 0.06), (0, 0, 0)), P("cylinder", (0.014, 0.025), (0, 0, 0.085))),
        ),
        (
            "p12_black_tube",
            "black tube",
            "thin black tube lying flat",
            (0.12, 0.12, 0.12),
            (P("cylinder", (0.015, 0.09), (0, 0, 0), _quat_axis_angle((1, 0, 0), math.pi / 2)),),
        ),
    ]
    return [
        ObjectSpec(id=i, name=n, description=d, rgb=c, source="procedural", collision=parts)
        for i, n, d, c, parts in rows
    ]


def procedural_objects() -> list[ObjectSpec]:
    """The built-in procedural objects, in a fixed order."""
    return _objects()
