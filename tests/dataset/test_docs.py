"""docs/dataset.md states the schema the store writes (array names, dtypes, version)."""

from __future__ import annotations

import re
from pathlib import Path

from seededgrasp.dataset import schema

DOC = Path(__file__).resolve().parents[2] / "docs" / "dataset.md"


def _table(section: str) -> dict[str, str]:
    text = DOC.read_text().split(section, 1)[1].split("\n### ", 1)[0].split("\n## ", 1)[0]
    rows = re.findall(r"^\| `(\w+)` \| (\w+) \|", text, flags=re.M)
    return dict(rows)


def test_documented_arrays_match_the_schema():
    assert f"format_version {schema.FORMAT_VERSION}" in DOC.read_text()
    for section, fields in (
        ("### Mid-air shard", schema.MIDAIR_FIELDS),
        ("### In-scene shard", schema.INSCENE_FIELDS),
    ):
        assert _table(section) == {k: f.dtype for k, f in fields.items()}
