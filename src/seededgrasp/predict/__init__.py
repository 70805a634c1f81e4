"""Predict: scene + instruction + gripper in, ranked grasps out (docs/predict.md).

``SeededGrasp.load(checkpoint).predict(scene, instruction, gripper, k=32, seeder="label")``;
CLI ``seededgrasp predict``. User clouds (.ply/.npy) are prepared by
:mod:`seededgrasp.predict.cloud`, grasps ranked by :mod:`seededgrasp.predict.rank`.
"""

from seededgrasp.predict.cloud import CloudConfig, CloudScene, load_cloud, prepare_cloud
from seededgrasp.predict.pipeline import Prediction, SeededGrasp
from seededgrasp.predict.rank import RankConfig, Ranking, rank_grasps

__all__ = [
    "CloudConfig",
    "CloudScene",
    "Prediction",
    "RankConfig",
    "Ranking",
    "SeededGrasp",
    "load_cloud",
    "prepare_cloud",
    "rank_grasps",
]
