"""Point and pixel labels, the one convention of every stage (scenes, perception, seeders,
predict, viz): an object's index 0..K-1 in its scene, or one of these."""

TABLE = -1
"""Label of table points (objects are 0..K-1)."""
IGNORE = -2
"""Background, or anything that is neither an object nor the table."""
