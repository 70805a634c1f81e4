"""The grasp dataset: a sharded Zarr v3 store, the build runner, stats and the reader.

The format is written down in docs/dataset.md. Importing this package is light (numpy);
zarr, MuJoCo and the task functions load only when used.
"""

from seededgrasp.dataset.reader import Dataset, SplitReader, grasp_source, open_dataset
from seededgrasp.dataset.recipes import RECIPES, Recipe, TaskFunctions, get_recipe
from seededgrasp.dataset.schema import FORMAT_VERSION
from seededgrasp.dataset.store import ShardError, read_shard, verify_shard, write_shard

__all__ = [
    "FORMAT_VERSION",
    "RECIPES",
    "Dataset",
    "Recipe",
    "ShardError",
    "SplitReader",
    "TaskFunctions",
    "get_recipe",
    "grasp_source",
    "open_dataset",
    "read_shard",
    "verify_shard",
    "write_shard",
]
