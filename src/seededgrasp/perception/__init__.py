"""What the model and the VLM see: cameras, headless rendering, fused and sampled clouds,
and the bird's-eye-view pixel <-> point mapping."""

from seededgrasp.perception.cameras import BEV_NAME, VIEW_NAMES, Camera, CameraLayout
from seededgrasp.perception.fusion import TABLE, CloudConfig, SceneCloud
from seededgrasp.perception.pixels import SeedPoint, pixel_to_point, point_to_pixel

__all__ = [
    "BEV_NAME",
    "TABLE",
    "VIEW_NAMES",
    "Camera",
    "CameraLayout",
    "CloudConfig",
    "SceneCloud",
    "SeedPoint",
    "pixel_to_point",
    "point_to_pixel",
]
