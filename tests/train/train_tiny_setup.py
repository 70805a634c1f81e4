"""Tiny configs and data so the training tests run in seconds (uniquely named module)."""

from seededgrasp.model.run_config import TrainConfig
from seededgrasp.train.synthetic import SyntheticConfig
from shared_helpers import TINY_MODEL

TINY_DATA = SyntheticConfig(train_scenes=6, eval_scenes=2, points=256)


def tiny_config(**kw) -> TrainConfig:
    base = dict(
        preset="tiny",
        model=TINY_MODEL,
        batch_size=4,
        steps=4,
        checkpoint_every=2,
        log_every=1,
        val_every=0,
        val_groups=2,
        val_k=2,
        warmup_steps=2,
        lr=1e-3,
    )
    base.update(kw)
    return TrainConfig(**base)
