"""Training: config, data interface, synthetic data, augmentation, loss, loop, checkpoints."""
