"""The code-quality gate CI enforces through the test suite: ruff (pyproject's rules, including the complexity
limits C901 <= 10 branches and PLR0915 <= 50 statements a function) on all the Python in the repository, and
mypy clean on ``src/`` (pyproject's ``[tool.mypy]``). Both run as the test tools a developer installs with the
``test`` extra, in subprocesses of this interpreter."""

from __future__ import annotations

import ast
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


# ---------------------------------------------------------------------------- parameters and the public API
#: At most this many parameters a function in src/ (``self`` and ``cls`` not counted; ``*args`` and ``**kwargs``
#: one each): a function that needs more takes a record (a NamedTuple of arrays for the compiled kernels).
MAX_PARAMETERS = 10
#: The methods of a named tuple: public API although their names start with an underscore.
NAMEDTUPLE_API = {"_replace", "_fields", "_asdict", "_make", "_field_defaults"}
#: Calls whose string argument names an attribute.
ATTRIBUTE_CALLS = {"getattr", "setattr", "hasattr", "delattr"}


def _parameters(node: ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda) -> int:
    a = node.args
    names = [p.arg for p in (*a.posonlyargs, *a.args, *a.kwonlyargs)]
    own = 1 if names and names[0] in ("self", "cls") and not isinstance(node, ast.Lambda) else 0
    return len(names) - own + (a.vararg is not None) + (a.kwarg is not None)


def over_parameter_limit(root: Path) -> list[str]:
    """``path:line name (count)`` of every function in the Python files under ``root`` with more than
    :data:`MAX_PARAMETERS` parameters."""
    found = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                n = _parameters(node)
                if n > MAX_PARAMETERS:
                    name = getattr(node, "name", "lambda")
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno} {name} ({n})")
    return found


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__") and name not in NAMEDTUPLE_API


def _private_module(module: str) -> bool:
    return module.split(".")[0] == "pinleg" and any(_private(part) for part in module.split("."))


def _private_string(node: ast.Call) -> list[str]:
    """The private names a call reaches by string: getattr-like calls and monkeypatch's setattr/delattr (an
    attribute name, or a dotted ``pinleg...`` path)."""
    func = node.func
    name = func.id if isinstance(func, ast.Name) else func.attr if isinstance(func, ast.Attribute) else ""
    if name not in ATTRIBUTE_CALLS:
        return []
    strings = [a.value for a in node.args if isinstance(a, ast.Constant) and isinstance(a.value, str)]
    return [s for s in strings if _private(s) or _private_module(s)]


def private_uses(source: str) -> list[tuple[int, str]]:
    """(line, what) of every private name of pinleg that the test module ``source`` reaches: imported (a private
    name, or from a private module), read as an attribute, or named in a string to getattr, setattr, hasattr,
    delattr or monkeypatch."""
    found: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "pinleg":
            if _private_module(node.module or ""):
                found.append((node.lineno, f"from {node.module} import"))
            found += [(node.lineno, f"import {a.name}") for a in node.names if _private(a.name)]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, f"import {a.name}") for a in node.names if _private_module(a.name)]
        elif isinstance(node, ast.Attribute) and _private(node.attr):
            found.append((node.lineno, f".{node.attr}"))
        elif isinstance(node, ast.Call):
            found += [(node.lineno, f"{s!r}") for s in _private_string(node)]
    return found


def test_no_function_in_src_takes_more_than_ten_parameters():
    found = over_parameter_limit(ROOT / "src")
    assert not found, "functions over the parameter limit (pass a record):\n" + "\n".join(found)


def test_the_parameter_count_counts_what_it_should():
    source = ("def f(a, b, /, c, *d, e, **f): pass\nclass C:\n    def m(self, a): pass\n"
              "    @classmethod\n    def k(cls, a, b): pass\n")
    counts = [_parameters(n) for n in ast.walk(ast.parse(source)) if isinstance(n, ast.FunctionDef)]
    assert counts == [6, 1, 2]


def test_no_test_reaches_a_private_name_of_pinleg():
    found = [f"{path.name}:{line} {what}" for path in sorted((ROOT / "tests").glob("test_*.py"))
             for line, what in private_uses(path.read_text())]
    assert not found, "tests reaching private names (test through the public API):\n" + "\n".join(found)


def test_the_private_use_check_sees_each_kind():
    source = ("from pinleg.solvers.base import _x, Solver\nfrom pinleg import _interrupt\nimport pinleg._io\n"
              "from pinleg.solvers._common import clip\ns._grow(1)\nr._replace(a=1)\ngetattr(s, '_table')\n"
              "monkeypatch.setattr('pinleg.app.reproduce._compile', f)\nmonkeypatch.setattr(m, 'name', f)\n")
    assert [what for _, what in sorted(private_uses(source))] == [
        "import _x", "import _interrupt", "import pinleg._io", "from pinleg.solvers._common import", "._grow",
        "'_table'", "'pinleg.app.reproduce._compile'"]


# ---------------------------------------------------------------------------- no code that only the tests call
def unused_functions(package: Path) -> list[str]:
    """``module name`` of every public module-level function of ``package``'s solvers/ and kernels/ whose name
    nothing in the package uses (a call, an attribute, an import, a string): code only the tests could call."""
    used: set[str] = set()
    defined: list[tuple[str, str]] = []
    for path in sorted(package.rglob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        rel = path.relative_to(package).as_posix()
        if rel.split("/")[0] in ("solvers", "kernels"):
            defined += [(rel, n.name) for n in tree.body if isinstance(n, ast.FunctionDef) and not _private(n.name)
                        and not n.name.startswith("__")]
        for node in ast.walk(tree):
            if isinstance(node, ast.Name):
                used.add(node.id)
            elif isinstance(node, ast.Attribute):
                used.add(node.attr)
            elif isinstance(node, ast.alias):
                used.add(node.name.split(".")[-1])
            elif isinstance(node, ast.Constant) and isinstance(node.value, str) and re.fullmatch(r"[\w.:]+",
                                                                                              node.value):
                used.update(re.split(r"[.:]", node.value))   # a name or a dotted path in a string, not prose
    return [f"{rel} {name}" for rel, name in defined if name not in used]


def test_no_function_of_the_methods_is_called_by_the_tests_only():
    found = unused_functions(ROOT / "src" / "pinleg")
    assert not found, "functions nothing in src/pinleg uses (remove them, or make them public API):\n" + "\n".join(
        found)


def test_the_unused_check_sees_an_unused_function(tmp_path: Path):
    (tmp_path / "kernels").mkdir()
    (tmp_path / "kernels" / "k.py").write_text('def used(): pass\ndef lonely(): pass\ndef _private(): pass\n'
                                               'def named(): """lonely is only named in prose here."""\n')
    (tmp_path / "y.py").write_text("getattr(m, 'named')\n")
    (tmp_path / "x.py").write_text("from .kernels.k import used\n")
    assert unused_functions(tmp_path) == ["kernels/k.py lonely"]
