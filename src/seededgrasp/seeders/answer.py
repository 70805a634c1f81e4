"""Reading a VLM answer: JSON (also inside a ```json fence or surrounded by prose), one entry
per scene number with ``coords`` [y, x] inside the convention's range, projected onto the
scene cloud and required to land on an object's surface."""

from __future__ import annotations

import json
import re
from dataclasses import dataclass

from seededgrasp.seeders.base import TABLE, object_at_pixel
from seededgrasp.seeders.prompt import Convention, Image

_FENCE = re.compile(r"```(?:json|JSON)?\s*\n?(.*?)```", re.S)


class AnswerProblem(ValueError):
    """What is wrong with an answer, in words the VLM is shown when re-asked."""


def extract_json(text: str | None) -> dict:
    """The first JSON object in ``text``: a fenced block's, else the first ``{...}``."""
    if text is None or not text.strip():
        raise AnswerProblem("the answer was empty")
    candidates = [m.group(1) for m in _FENCE.finditer(text)] + [text]
    last = "no JSON object found"
    for cand in candidates:
        start = cand.find("{")
        while start != -1:
            try:
                obj, _ = json.JSONDecoder().raw_decode(cand[start:])
            except json.JSONDecodeError as exc:
                last = f"the answer is not valid JSON ({exc.msg} at char {exc.pos})"
                start = cand.find("{", start + 1)
                continue
            if isinstance(obj, dict):
                return obj
            start = cand.find("{", start + 1)
    raise AnswerProblem(last)


@dataclass(frozen=True)
class Entry:
    """One scene's answer: (y, x) normalised to 0..1000 of the original image."""

    y: float
    x: float
    object: str
    explanation: str
    raw_coords: tuple[float, float]


def read_entry(
    answer: dict, number: int, n_scenes: int, convention: Convention, image: Image
) -> Entry:
    """Scene ``number``'s entry, coordinates checked and mapped to 0..1000."""
    key = str(number)
    if key in answer:
        item = answer[key]
    elif n_scenes == 1 and "coords" in answer:
        item = answer  # a lone entry without its scene number
    else:
        raise AnswerProblem(f"scene {number} has no entry (keys must be scene numbers)")
    if not isinstance(item, dict):
        raise AnswerProblem(
            f"scene {number}: the entry must be an object with object, coords, explanation"
        )
    coords = item.get("coords")
    if isinstance(coords, dict) and {"y", "x"} <= set(coords):
        coords = [coords["y"], coords["x"]]
    if (
        not isinstance(coords, list | tuple)
        or len(coords) != 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in coords)
    ):
        raise AnswerProblem(f"scene {number}: coords must be two numbers [y, x], got {coords!r}")
    y, x = float(coords[0]), float(coords[1])
    ymax, xmax = convention.limits(image)
    if not (0.0 <= y <= ymax and 0.0 <= x <= xmax):
        raise AnswerProblem(
            f"scene {number}: coords [{y:g}, {x:g}] are outside the image "
            f"(y in 0..{ymax:g}, x in 0..{xmax:g})"
        )
    ny, nx = convention.to_norm(y, x, image)
    return Entry(
        min(ny, 1000.0),
        min(nx, 1000.0),
        str(item.get("object", "")),
        str(item.get("explanation", "")),
        (y, x),
    )


def project_entry(scene, entry: Entry, number: int, max_snap: float):
    """The cloud point under the entry's pixel; AnswerProblem when it is off every object
    (the table, empty space) or far from any cloud point of the object seen there."""
    seen = object_at_pixel(scene, entry.y, entry.x)
    hit = scene.pixel_to_point(entry.y, entry.x)
    at = f"scene {number}: pixel [{entry.raw_coords[0]:g}, {entry.raw_coords[1]:g}]"
    if seen < 0 or hit.label == TABLE:
        where = "the table" if seen == TABLE else "empty space"
        raise AnswerProblem(
            f"{at} is off every object (it shows {where}); choose a pixel on the described object"
        )
    if hit.distance > max_snap:
        name = scene.object_of(hit.label).name
        raise AnswerProblem(
            f"{at} is not on the surface of the {name} ({hit.distance * 100:.1f} "
            "cm from its nearest visible point; e.g. inside a hollow object); "
            "choose a point on its rim or outer surface"
        )
    return hit
