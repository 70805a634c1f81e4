"""Pixels on objects / the table of a scene, and VLM answer texts, for the seeder tests."""

from __future__ import annotations

import json

import numpy as np


def on_object_pixel(scene, label: int) -> tuple[float, float]:
    """A BEV pixel (0..1000) in the middle of object ``label``'s visible region."""
    rows, cols = np.nonzero(scene.bev_labels == label)
    h, w = scene.bev_labels.shape
    # the visible pixel nearest the region's median: inside the region even for odd shapes
    k = np.argmin((rows - np.median(rows)) ** 2 + (cols - np.median(cols)) ** 2)
    return (rows[k] + 0.5) / h * 1000, (cols[k] + 0.5) / w * 1000


def table_pixel(scene) -> tuple[float, float]:
    rows, cols = np.nonzero(scene.bev_labels == -1)
    h, w = scene.bev_labels.shape
    return (rows[0] + 0.5) / h * 1000, (cols[0] + 0.5) / w * 1000


def answer(entries: dict[int, tuple[float, float]], obj: str = "thing") -> str:
    return json.dumps(
        {
            str(k): {"object": obj, "coords": [y, x], "explanation": "stable"}
            for k, (y, x) in entries.items()
        }
    )
