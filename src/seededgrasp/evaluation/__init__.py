"""Simulated grasp evaluation: lift/disturbance tests, policies, success tables (docs/evaluation.md).

Importing this package is light; MuJoCo, the dataset reader and torch load when used.
"""

from seededgrasp.evaluation.config import DisturbanceConfig, EvalConfig, LanguageConfig, LiftConfig
from seededgrasp.evaluation.stats import rate_entry, wilson_interval

__all__ = [
    "DisturbanceConfig",
    "EvalConfig",
    "LanguageConfig",
    "LiftConfig",
    "rate_entry",
    "wilson_interval",
]
