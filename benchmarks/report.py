"""Markdown for the benchmark: number formats, tables, the report, and its region of docs/benchmarks.md."""

from __future__ import annotations

import math
from pathlib import Path

from pinleg.io.atomic import rewrite_regions

from .registry import Goal, Section, Table
from .runner import ROOT

#: The file ``--docs`` writes and the name of its marked region.
DOCS = ROOT / "docs" / "benchmarks.md"
REGION = "benchmarks"
GIB = 2**30


def fmt_time(s: float | None) -> str:
    """Seconds with a unit that keeps three significant digits ("-" for none)."""
    if s is None or not math.isfinite(s):
        return "-"
    for scale, unit in ((1.0, "s"), (1e-3, "ms"), (1e-6, "µs")):
        if s >= scale:
            return f"{s / scale:.3g} {unit}"
    return f"{s * 1e9:.3g} ns"


def fmt_m(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.2e}"


def fmt_ratio(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.3g}x"


def fmt_share(x: float | None) -> str:
    """A fraction as a percentage; one decimal unless it is exactly 0 or 100 % (99.6 % is not "100 %")."""
    if x is None:
        return "-"
    return f"{100 * x:.0f} %" if x in (0.0, 1.0) else f"{100 * x:.1f} %"


def fmt_gib(b: float) -> str:
    return f"{b / GIB:.2f} GiB"


def table(t: Table) -> str:
    lines = ["| " + " | ".join(t.headers) + " |", "|" + "|".join("---" for _ in t.headers) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in t.rows]
    return "\n".join(lines)


def section(s: Section) -> str:
    parts = [f"### {s.title}", "", s.text, ""]
    for t in s.tables:
        parts += [table(t), ""]
    return "\n".join(parts)


def goals(gs: list[Goal]) -> str:
    rows = [[g.goal, g.measured, "yes" if g.met else "**no**"] for g in gs]
    return table(Table(["goal", "measured", "met"], rows))


def render(machine: dict[str, str], command: str, sections: list[Section], total_s: float) -> str:
    """The report: the machine, the goals of every section, then the sections."""
    rows = [["command", f"`{command}`"], *([k, v] for k, v in machine.items())]
    lines = ["## Machine and run", "", table(Table(["", ""], rows)), "",
             f"Whole run: {fmt_time(total_s)}.", "", "## Goals", "",
             goals([g for s in sections for g in s.goals]), "", "## Measurements", ""]
    lines += [section(s) for s in sections]
    return "\n".join(lines).rstrip() + "\n"


def write_docs(text: str, path: Path = DOCS) -> Path:
    """Put ``text`` into the marked region of docs/benchmarks.md (the rest of the file is left as it is)."""
    return rewrite_regions(path, {REGION: text})
