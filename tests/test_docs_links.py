"""The docs' cross-references resolve: every relative Markdown link names a file of the
repository, and every `docs/X.md, "Section"` reference names text that X.md holds (so a
section moved to docs/log/ or renamed breaks a test, not a reader)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = sorted([ROOT / "README.md", *(ROOT / "docs").rglob("*.md")])
LINK = re.compile(r"\]\(([^)\s]+)\)")
# docs/model.md, "Presets" / docs/log/model.md's "Outcome guidance" (across line breaks)
SECTION = re.compile(r"(docs/(?:log/)?[\w-]+\.md)(?:'s|,)? (?:section )?\"([^\"]{3,80})\"")


def _links(path: Path) -> list[str]:
    return [m.group(1) for m in LINK.finditer(path.read_text())]


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_exist(doc: Path) -> None:
    missing = []
    for target in _links(doc):
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue  # a URL or an anchor of this page
        if not (doc.parent / target.split("#")[0]).exists():
            missing.append(target)
    assert not missing, f"{doc.relative_to(ROOT)} links to missing files: {missing}"


def _flat(text: str) -> str:
    return " ".join(text.split())


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: str(p.relative_to(ROOT)))
def test_section_references_exist(doc: Path) -> None:
    bad = []
    for m in SECTION.finditer(_flat(doc.read_text())):
        target, section = ROOT / m.group(1), m.group(2)
        if not target.exists() or section not in _flat(target.read_text()):
            bad.append(f'{m.group(1)}, "{section}"')
    assert not bad, f"{doc.relative_to(ROOT)} names sections that are not there: {bad}"


def test_the_checks_can_fail(tmp_path: Path) -> None:
    """The two patterns see a broken link and a missing section (a known truth)."""
    page = tmp_path / "page.md"
    page.write_text('See [x](nowhere.md) and docs/model.md, "No such\nsection here".')
    assert _links(page) == ["nowhere.md"]
    refs = [(m.group(1), m.group(2)) for m in SECTION.finditer(_flat(page.read_text()))]
    assert refs == [("docs/model.md", "No such section here")]
    assert "No such section here" not in _flat((ROOT / "docs" / "model.md").read_text())
