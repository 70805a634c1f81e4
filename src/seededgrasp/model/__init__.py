"""The SeededGrasp generator: configs/presets, encoders, DiT, the network and the sampler."""

from seededgrasp.model.config import PRESETS, FlowConfig, ModelConfig, model_preset
from seededgrasp.model.sampler import GraspSampler, SampledGrasps
from seededgrasp.model.seededgrasp_net import SeededGraspNet, count_parameters

__all__ = [
    "PRESETS",
    "FlowConfig",
    "GraspSampler",
    "ModelConfig",
    "SampledGrasps",
    "SeededGraspNet",
    "count_parameters",
    "model_preset",
]
