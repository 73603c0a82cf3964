"""The repository explains itself: no file refers to notes, people or issue trackers a reader does not have, and
the tests that docs/paper-errata.md names exist."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: What a reader of the repository cannot look up (built from parts, so that this file does not match itself).
FORBIDDEN = re.compile("|".join([r"engin" + "eer", r"NOTES" + r"\.md", r"\.\./" + "shared", r"[Ii]ssue" + r" [0-9]"]))
PLACES = ("src", "tests", "docs", "scripts", "benchmarks", "examples")
SUFFIXES = {".py", ".md", ".toml", ".txt", ".json", ".urdf", ".sh", ".cfg", ".ini", ".yml", ".yaml"}


def _text_files():
    yield ROOT / "README.md"
    yield ROOT / "pyproject.toml"
    for place in PLACES:
        for path in sorted((ROOT / place).rglob("*")):
            if path.is_file() and path.suffix in SUFFIXES and "__pycache__" not in path.parts:
                yield path


def test_no_file_refers_to_what_a_reader_does_not_have():
    hits = []
    for path in _text_files():
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if FORBIDDEN.search(line):
                hits.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()[:80]}")
    assert not hits, "\n".join(hits)


def test_the_tests_named_in_the_errata_exist():
    named = set(re.findall(r"(tests/\w+\.py)::(\w+)", (ROOT / "docs" / "paper-errata.md").read_text()))
    assert len(named) >= 10
    missing = [f"{f}::{name}" for f, name in sorted(named)
               if not re.search(rf"^def {name}\(", (ROOT / f).read_text(), re.M)]
    assert not missing, missing
