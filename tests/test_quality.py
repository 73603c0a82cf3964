"""The code-quality gate CI enforces through the test suite: ruff (pyproject's rules, including the complexity
limits C901 <= 10 branches and PLR0915 <= 50 statements a function) on all the Python in the repository, and
mypy clean on ``src/`` (pyproject's ``[tool.mypy]``). Both run as the test tools a developer installs with the
``test`` extra, in subprocesses of this interpreter."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINTED = ["src", "tests", "scripts", "benchmarks", "examples"]


def _run(args: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *args], cwd=ROOT, capture_output=True, text=True, timeout=600)


def _lint_section() -> str:
    text = (ROOT / "pyproject.toml").read_text()
    section = re.search(r"^\[tool\.ruff\.lint\]\n(.*?)(?=^\[|\Z)", text, re.M | re.S)
    assert section, "pyproject.toml has no [tool.ruff.lint] section"
    return section.group(1)


def test_complexity_rules_are_selected_with_their_limits():
    select = re.search(r"^select = \[(.*?)\]", _lint_section(), re.M | re.S)
    assert select and {"C901", "PLR0915"} <= set(re.findall(r'"([A-Z]+\d*)"', select.group(1)))
    text = (ROOT / "pyproject.toml").read_text()
    assert re.search(r"^\[tool\.ruff\.lint\.mccabe\]\nmax-complexity = 10$", text, re.M)
    assert re.search(r"^\[tool\.ruff\.lint\.pylint\]\nmax-statements = 50$", text, re.M)


def test_ruff_passes():
    run = _run(["ruff", "check", "--no-cache", *[d for d in LINTED if (ROOT / d).is_dir()]])
    assert run.returncode == 0, f"ruff check failed:\n{run.stdout}{run.stderr}"


def test_mypy_passes_on_src(request: pytest.FixtureRequest, tmp_path: Path):
    # pytest's own cache directory keeps mypy's cache between runs (a warm run takes seconds, a cold one ~20 s);
    # without the cache plugin, a fresh directory
    pytest_cache = getattr(request.config, "cache", None)  # absent under -p no:cacheprovider
    cache = pytest_cache.mkdir("mypy") if pytest_cache is not None else tmp_path
    run = _run(["mypy", "src", "--cache-dir", str(cache)])
    assert run.returncode == 0, f"mypy src failed:\n{run.stdout}{run.stderr}"
