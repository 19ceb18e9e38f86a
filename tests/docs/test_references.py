"""Every Markdown path under docs/ cited in the code and docs exists, with its section.

A citation is a path from the checkout root (``docs/ARCHITECTURE.md``), optionally followed
by a quoted section title (``docs/ARCHITECTURE.md "The data path"``), which must be one of
that file's headings. Markdown links between the docs (``](../decisions/README.md#x)``)
resolve from the file they are in, anchors included.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SUFFIXES = {".py", ".toml", ".sh", ".yaml", ".yml", ".cpp", ".hpp", ".md", ".json5", ".cfg"}
# not the project's text: environments, caches, build and run outputs, fetched wheels
SKIP = {".git", ".venv", ".mypy_cache", ".pytest_cache", ".ruff_cache", ".hypothesis"}
SKIP |= {"__pycache__", "build", "results", "quick", "wheels"}
# the section may run on to the next line of a comment or docstring
CITATION = re.compile(r"(?<![\w/.])(docs/[\w./-]+\.md)(?:\s+(?:#\s*)?\"([^\"]+)\")?")
LINK = re.compile(r"\]\(([^)\s]+?\.md)?(#[\w-]+)?\)")


def sources() -> list[Path]:
    """The project's text files: code, tests, configuration, scripts and docs."""
    found = [ROOT / ".ci" / "run", ROOT / "docker" / "Dockerfile"]
    for folder, dirs, files in os.walk(ROOT):
        dirs[:] = [d for d in dirs if d not in SKIP and not d.endswith(".egg-info")]
        found += [Path(folder) / f for f in files if Path(f).suffix in SUFFIXES]
    return [p for p in found if p.is_file()]


def headings(doc: Path) -> list[str]:
    """The titles of a Markdown file's headings, as written."""
    text = doc.read_text(encoding="utf-8")
    return [m.strip() for m in re.findall(r"^#{1,6} (.+)$", text, flags=re.MULTILINE)]


def slug(title: str) -> str:
    """GitHub's anchor for a heading."""
    title = re.sub(r"[^\w\- ]", "", title.lower())
    return title.replace(" ", "-")


def broken_citations() -> list[str]:
    broken = []
    for source in sources():
        text = source.read_text(encoding="utf-8", errors="replace")
        for match in CITATION.finditer(text):
            cited, section = match.group(1), match.group(2)
            if section is not None:
                section = " ".join(section.replace("#", " ").split())
            where = f"{source.relative_to(ROOT)}: {match.group(0)}"
            doc = ROOT / cited
            if not doc.is_file():
                broken.append(f"{where} (no such file)")
            elif section is not None and section not in headings(doc):
                broken.append(f"{where} (no such section)")
    return broken


def broken_links() -> list[str]:
    broken = []
    for source in sources():
        if source.suffix != ".md":
            continue
        for match in LINK.finditer(source.read_text(encoding="utf-8")):
            target, anchor = match.group(1), match.group(2)
            doc = source if target is None else (source.parent / target).resolve()
            where = f"{source.relative_to(ROOT)}: {match.group(0)}"
            if not doc.is_file():
                broken.append(f"{where} (no such file)")
            elif anchor and anchor[1:] not in {slug(h) for h in headings(doc)}:
                broken.append(f"{where} (no such heading)")
    return broken


def test_every_cited_docs_path_exists_with_its_section():
    assert broken_citations() == []


def test_every_link_between_the_docs_resolves():
    assert broken_links() == []


def test_the_reader_finds_the_files_it_checks():
    names = {p.relative_to(ROOT).as_posix() for p in sources()}
    assert {"README.md", "docs/ARCHITECTURE.md", "wavebed/api.py", "pyproject.toml"} <= names
    assert "docker/compose.yaml" in names and ".ci/run" in names


def test_no_citation_of_the_old_design_notes_remains():
    design = "DESIGN" + " §"  # split so that this file does not cite it
    stale = [str(p.relative_to(ROOT)) for p in sources() if design in p.read_text(errors="replace")]
    assert stale == []
