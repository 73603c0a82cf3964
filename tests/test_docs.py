"""The documentation as reference: every page of docs/ at most 25,000 bytes, no measurement history in docs/ or
README.md, and every relative link (and its #anchor) of those pages resolving to a file of the repository."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted((ROOT / "docs").rglob("*.md")) + [ROOT / "README.md"]
MAX_BYTES = 25_000

#: Phrases that tell how a figure came to be rather than what it is (measurement history belongs in commit
#: messages): each a case-insensitive regular expression.
HISTORY = (r"\bat load\b", r"\bthis session\b", r"\bsame session\b", r"side by side with the code before",
           r"\bthe code before\b", r"\ba first version\b", r"\(was\b", r"\bbefore the kernel\b",
           r"\bbefore these changes\b", r"\b(an )?earlier version\b", r"\bprevious version\b",
           r"\bcommit [0-9a-f]{7,40}\b", r"\bthe old (code|kernel|path|version|search|table)\b",
           r"\bbefore the (change|changes|refactor\w*)\b")

LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
FENCE = re.compile(r"^(```|~~~).*?^\1", re.S | re.M)
CODE = re.compile(r"`[^`\n]*`")


def _name(path: Path) -> str:
    return str(path.relative_to(ROOT))


def prose(text: str) -> str:
    """The text without fenced code blocks and inline code (a link or phrase there is not prose)."""
    return CODE.sub("", FENCE.sub("", text))


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, inline markup and punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*_]", "", heading.strip().lower())
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(path: Path) -> set[str]:
    heads = re.findall(r"^#{1,6}\s+(.+?)\s*#*\s*$", FENCE.sub("", path.read_text()), re.M)
    seen: dict[str, int] = {}
    out = set()
    for h in heads:
        s = slug(h)
        out.add(s if s not in seen else f"{s}-{seen[s]}")
        seen[s] = seen.get(s, 0) + 1
    return out


def test_slug_follows_github():
    assert slug("Every method on the paper path") == "every-method-on-the-paper-path"
    assert slug("`pinleg solve` on files") == "pinleg-solve-on-files"
    assert slug('"inf" in results.json') == "inf-in-resultsjson"
    assert slug("nn+lmdls") == "nnlmdls"


def test_prose_drops_code():
    assert "at load" not in prose("a\n```\nat load 3\n```\nb `at load 4` c")
    assert LINK.findall("see [x](a.md#b) and ![f](figures/f.png)") == ["a.md#b", "figures/f.png"]


@pytest.mark.parametrize("page", PAGES, ids=_name)
def test_page_is_at_most_25000_bytes(page):
    size = page.stat().st_size
    assert size <= MAX_BYTES, f"{_name(page)} is {size:,} bytes: split it by topic (at most {MAX_BYTES:,})"


@pytest.mark.parametrize("page", PAGES, ids=_name)
def test_page_has_no_measurement_history(page):
    text = prose(page.read_text())
    found = [(m.group(0), text.count("\n", 0, m.start()) + 1) for p in HISTORY
             for m in re.finditer(p, text, re.I)]
    assert not found, f"{_name(page)}: measurement history {found} (keep the current figure and how to rerun it)"


@pytest.mark.parametrize("page", PAGES, ids=_name)
def test_relative_links_resolve(page):
    broken = []
    for target in LINK.findall(prose(page.read_text())):
        if re.match(r"[a-z][a-z0-9+.-]*:", target, re.I):      # http:, https:, mailto:
            continue
        file, _, anchor = target.partition("#")
        dest = (page.parent / file).resolve() if file else page
        if not dest.exists() or ROOT not in dest.parents and dest != ROOT:
            broken.append(target)
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            broken.append(target)
    assert not broken, f"{_name(page)}: links that do not resolve: {broken}"


def test_every_page_of_docs_is_linked_from_readme_or_another_page():
    linked = set()
    for page in PAGES:
        for target in LINK.findall(prose(page.read_text())):
            file = target.partition("#")[0]
            if file and not re.match(r"[a-z][a-z0-9+.-]*:", file, re.I):
                linked.add((page.parent / file).resolve())
    orphans = [_name(p) for p in PAGES if p.name != "README.md" and p.resolve() not in linked
               and p.parent == ROOT / "docs"]
    assert not orphans, f"pages no other page links to: {orphans}"


# ------------------------------------------------------------------------------ errors.md and success.md
def _errors_script():
    """scripts/make_errors_doc.py as a module (a script of the repository, not part of pinleg)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_errors_doc", ROOT / "scripts" / "make_errors_doc.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def errors_doc():
    """The script and the regions it writes from this code (it runs every check it documents)."""
    script = _errors_script()
    return script, script.regions()


def _error_classes():
    import inspect

    from pinleg import errors

    return [c for _, c in inspect.getmembers(errors, inspect.isclass)
            if issubclass(c, errors.PinlegError) and c.__module__ == errors.__name__]


def test_errors_pages_are_what_the_script_writes(errors_doc):
    script, parts = errors_doc
    for path, (old, new) in script.pages(parts).items():
        assert old == new, f"{path.name} is out of date: run `PYTHONPATH=src python scripts/make_errors_doc.py`"


def test_every_error_class_is_in_the_tables(errors_doc):
    from pinleg.errors import PinlegError, ViewerError

    _, parts = errors_doc
    classes = _error_classes()
    assert len(classes) >= 9
    for cls in classes:
        assert f"| `{cls.__name__}` |" in parts["errors-classes"], cls
        assert " ".join(cls.__doc__.split()) in parts["errors-classes"], cls
    checked = parts["errors-checks"]
    for cls in set(classes) - {PinlegError, ViewerError}:   # ViewerError needs a meshcat server that times out
        assert f"| `{cls.__name__}` |" in checked, f"no check in docs/errors.md raises {cls.__name__}"
    assert "`ViewerError`" in (ROOT / "docs" / "errors.md").read_text()


def test_every_stop_reason_and_method_default_is_in_the_tables(errors_doc):
    import pinleg
    from pinleg.solvers import solver_class

    _, parts = errors_doc
    for reason in pinleg.StopReason:
        assert f"| `{reason.name}` | `{reason.value}` |" in parts["errors-reasons"]
    for method in pinleg.METHODS:
        cls = solver_class(method)
        row = next(r for r in parts["errors-options"].splitlines() if r.startswith(f"| `{method}` |"))
        cells = [c.strip() for c in row.split("|")[1:-1]]
        assert float(cells[2]) == cls.defaults["tol"], method
        assert cells[3].split()[0] == str(cls.defaults["max_iterations"]), method
        assert (cells[1] == "yes") == cls.respects_limits, method


def test_a_check_that_raises_nothing_stops_the_script():
    script = _errors_script()
    with pytest.raises(RuntimeError, match="raised no pinleg error"):
        script.outcome(lambda: None)

    def far():
        raise script.errors.TargetError("far | away `x`")

    got = script.outcome(far)
    assert got == script.Outcome("TargetError", "far | away `x`")
    assert script.cell(got.message) == "`far \\| away 'x'`"
    assert script.cell("x" * 500).endswith(" ...`") and len(script.cell("x" * 500)) < 200


# ------------------------------------------------------------------------------ marked regions
REGION = re.compile(r"<!-- BEGIN ([\w-]+) \(written by `([^`]+)`[^>]*-->")


@pytest.mark.parametrize("page", PAGES, ids=_name)
def test_marked_regions_open_and_close_once(page):
    text = page.read_text()
    names = REGION.findall(text)
    assert len({n for n, _ in names}) == len(names), f"{_name(page)}: a region marked twice"
    for name, _ in names:
        assert text.count(f"<!-- END {name} -->") == 1, f"{_name(page)}: region {name} has no single END"
        assert text.index(f"<!-- BEGIN {name} ") < text.index(f"<!-- END {name} -->")


def test_the_scripts_that_write_regions_find_them_on_their_pages():
    """The page names that reproduce_docs and scripts/measure_kernels.py write hold the regions they write."""
    import importlib.util

    from pinleg.app import reproduce_docs

    written = {(page, r) for page, regions in reproduce_docs.REGIONS.items() for r in regions}
    spec = importlib.util.spec_from_file_location("measure_kernels", ROOT / "scripts" / "measure_kernels.py")
    measure = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(measure)
    written |= {(page, region) for region, page in measure.PAGES.items()}
    written |= {(page, region) for region, page in _errors_script().PAGES.items()}
    for page, region in sorted(written):
        names = [n for n, _ in REGION.findall((ROOT / "docs" / page).read_text())]
        assert region in names, f"docs/{page} has no region {region}"
    assert ("methods-learned.md", "reproduce-nn") in written and len(written) >= 15
