"""What the model and the VLM see: cameras, headless rendering, fused and sampled clouds,
and the bird's-eye-view pixel <-> point mapping."""

from seededgrasp.perception.cameras import BEV_NAME, VIEW_NAMES, Camera, CameraLayout
from seededgrasp.perception.fusion import SceneCloud, SceneCloudConfig
from seededgrasp.perception.pixels import SeedPoint, pixel_to_point, point_to_pixel

__all__ = [
    "BEV_NAME",
    "VIEW_NAMES",
    "Camera",
    "CameraLayout",
    "SceneCloudConfig",
    "SceneCloud",
    "SeedPoint",
    "pixel_to_point",
    "point_to_pixel",
]
