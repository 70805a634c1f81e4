"""The VLM request, provider-neutral: the method's prompt (kept as data in ``prompts/``),
the BEV images at a known size, the answer's JSON schema, and coordinate conventions.

A request is a system message plus one user message holding, per scene, the text
"Scene number i: Object description: <instruction>" followed by that scene's BEV image.
Provider adapters (:mod:`seededgrasp.seeders.providers`) turn it into their API's shape.
"""

from __future__ import annotations

import base64
import io
import json
import math
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources

import numpy as np

from seededgrasp.errors import SeededGraspError

NORM = 1000.0


@lru_cache(maxsize=1)
def prompt_data() -> dict:
    """``prompts/prompt.json`` plus the system template ``prompts/system.txt``."""
    folder = resources.files("seededgrasp.seeders") / "prompts"
    data = json.loads((folder / "prompt.json").read_text(encoding="utf-8"))
    data["system"] = (folder / "system.txt").read_text(encoding="utf-8").strip()
    return data


@dataclass(frozen=True)
class Image:
    """An encoded image as sent (``height`` x ``width`` pixels)."""

    data: bytes
    mime: str
    height: int
    width: int

    @property
    def b64(self) -> str:
        return base64.b64encode(self.data).decode("ascii")

    def data_url(self) -> str:
        return f"data:{self.mime};base64,{self.b64}"


@dataclass(frozen=True)
class Convention:
    """How a model states pixel coordinates. ``norm1000``: (y, x) in 0..1000 of the image
    (Gemini's convention). ``qwen``: absolute pixels of the image after Qwen2.5-VL's
    processor resized it (sides rounded to multiples of ``factor`` within ``min_pixels`` ..
    ``max_pixels``); the image is sent already at that size, so the server does not resize
    it again and the answer maps back as y / H_sent * 1000."""

    name: str = "norm1000"
    factor: int = 28
    min_pixels: int = 56 * 56
    max_pixels: int = 28 * 28 * 1280

    def __post_init__(self) -> None:
        if self.name not in ("norm1000", "qwen"):
            raise SeededGraspError(
                f"unknown coordinate convention {self.name!r}; valid: norm1000, qwen"
            )

    @property
    def rule(self) -> str:
        key = "norm1000" if self.name == "norm1000" else "pixels"
        return prompt_data()["coordinate_rules"][key]

    def send_size(self, height: int, width: int) -> tuple[int, int]:
        if self.name == "norm1000":
            return height, width
        return smart_resize(height, width, self.factor, self.min_pixels, self.max_pixels)

    def limits(self, image: Image) -> tuple[float, float]:
        """The (y, x) range of an answer about ``image`` (as sent)."""
        if self.name == "norm1000":
            return NORM, NORM
        return float(image.height), float(image.width)

    def to_norm(self, y: float, x: float, image: Image) -> tuple[float, float]:
        """An answer's (y, x) -> (y, x) in 0..1000 of the original image."""
        ymax, xmax = self.limits(image)
        return y / ymax * NORM, x / xmax * NORM


def smart_resize(
    height: int,
    width: int,
    factor: int = 28,
    min_pixels: int = 56 * 56,
    max_pixels: int = 28 * 28 * 1280,
) -> tuple[int, int]:
    """Qwen2.5-VL's image resize rule (qwen-vl-utils / its image processor): both sides
    rounded to multiples of ``factor``, the area brought inside ``min_pixels..max_pixels``
    keeping the aspect ratio."""
    if max(height, width) / min(height, width) > 200:
        raise SeededGraspError(f"image aspect ratio {height}x{width} is too extreme for Qwen")
    h = max(factor, round(height / factor) * factor)
    w = max(factor, round(width / factor) * factor)
    if h * w > max_pixels:
        beta = math.sqrt(height * width / max_pixels)
        h = max(factor, math.floor(height / beta / factor) * factor)
        w = max(factor, math.floor(width / beta / factor) * factor)
    elif h * w < min_pixels:
        beta = math.sqrt(min_pixels / (height * width))
        h = math.ceil(height * beta / factor) * factor
        w = math.ceil(width * beta / factor) * factor
    return h, w


def encode_image(rgb: np.ndarray, size: tuple[int, int] | None = None, fmt: str = "png") -> Image:
    """An (H, W, 3) uint8 image -> PNG/JPEG bytes, resized to ``size`` (h, w) if given."""
    from PIL import Image as PILImage

    arr = np.asarray(rgb)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.dtype != np.uint8:
        raise SeededGraspError(
            f"the BEV image must be (H, W, 3) uint8, got {arr.shape} {arr.dtype}"
        )
    img = PILImage.fromarray(arr, "RGB")
    if size is not None and (size[0], size[1]) != arr.shape[:2]:
        img = img.resize((size[1], size[0]), PILImage.Resampling.BICUBIC)
    buf = io.BytesIO()
    fmt = fmt.lower()
    if fmt not in ("png", "jpeg"):
        raise SeededGraspError(f"image format must be png or jpeg, got {fmt!r}")
    img.save(buf, format=fmt.upper(), **({"quality": 95} if fmt == "jpeg" else {}))
    return Image(buf.getvalue(), f"image/{fmt}", img.height, img.width)


@dataclass
class Request:
    """A chat: ``system`` text and ``turns`` of (role, parts); parts are str or Image.
    ``schema`` is the answer's JSON schema; ``images[i]`` is scene number i + 1's image."""

    system: str
    turns: list[tuple[str, list]] = field(default_factory=list)
    schema: dict = field(default_factory=dict)
    images: list[Image] = field(default_factory=list)


def build_request(
    bev_images: list[np.ndarray],
    instructions: list[str],
    convention: Convention,
    image_format: str | None = None,
) -> Request:
    """The method's request for several scenes (numbered from 1) in one user message."""
    data = prompt_data()
    fmt = image_format or data.get("image_format", "png")
    system = data["system"].replace("{coordinate_rule}", convention.rule)
    parts: list = []
    images = []
    for i, (rgb, text) in enumerate(zip(bev_images, instructions, strict=True), start=1):
        if not text or not str(text).strip():
            raise SeededGraspError(f"scene {i} has an empty instruction; describe the object")
        img = encode_image(rgb, convention.send_size(*np.asarray(rgb).shape[:2]), fmt)
        parts.append(data["scene_text"].format(number=i, instruction=str(text).strip()))
        parts.append(img)
        images.append(img)
    return Request(system, [("user", parts)], answer_schema(len(images)), images)


def answer_schema(n_scenes: int) -> dict:
    """JSON schema of the answer: keys "1".."n", each {object, coords [y, x], explanation}."""
    entry = {
        "type": "object",
        "properties": {
            "object": {"type": "string"},
            "coords": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2},
            "explanation": {"type": "string"},
        },
        "required": ["object", "coords", "explanation"],
    }
    keys = [str(i) for i in range(1, n_scenes + 1)]
    return {"type": "object", "properties": {k: entry for k in keys}, "required": keys}


def reask_text(problems: list[str]) -> str:
    return prompt_data()["reask"].format(problems="; ".join(problems))
