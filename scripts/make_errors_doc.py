"""Write the tables of docs/errors.md and docs/success.md from pinleg itself, so that the pages say what the
code does.

docs/errors.md:

- ``errors-classes``: every exception class of :mod:`pinleg.errors`, the built-in classes it also is, and its
  docstring;
- ``errors-checks``: for each check of a public entry point (what is given, what is wrong), the exception and its
  message, got by running the entry point on that bad input (in a temporary folder, so that file names are short
  and the same on every machine);
- ``errors-command-line``: the same for ``pinleg`` commands: the exit status and the one line on stderr.

docs/success.md:

- ``errors-reasons``: every member of :class:`pinleg.StopReason`, its string and what sets it;
- ``errors-options``: every method of ``pinleg.METHODS``, whether it respects the limits, its default ``tol`` and
  ``max_iterations`` (from the solver classes) and what they count.

    PYTHONPATH=src python scripts/make_errors_doc.py           # rewrite the two pages
    PYTHONPATH=src python scripts/make_errors_doc.py --check   # exit 1 if a page is not what it would write

``tests/test_errors_doc.py`` runs :func:`regions` and compares them with the pages.
"""

from __future__ import annotations

import argparse
import contextlib
import inspect
import io
import os
import re
import shutil
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import NamedTuple

import numpy as np

import pinleg
from pinleg import errors
from pinleg.io.atomic import replace_regions, write_atomic

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
#: The page of each region.
PAGES = {"errors-classes": "errors.md", "errors-checks": "errors.md", "errors-command-line": "errors.md",
         "errors-reasons": "success.md", "errors-options": "success.md"}
#: The bundled trials the command-line checks spoil (examples/data).
DATA = ROOT / "examples" / "data"
TRC, C3D, CSV = "fukuchi2018_healthy.trc", "vancriekinge2023_stroke.c3d", "fukuchi2018_healthy_rtoe.csv"
#: Messages longer than this are cut (with " ...") to keep the table readable.
MAX_MESSAGE = 170


class Case(NamedTuple):
    """One check: the entry point, the bad input in words, and a call that gives that input."""

    entry: str
    condition: str
    call: Callable[[], object]


class Outcome(NamedTuple):
    """What a check gave: the exception's class name (or "warning") and its message."""

    kind: str
    message: str


# ------------------------------------------------------------------------------------------------ classes
def error_classes() -> list[type]:
    """The exception classes of pinleg.errors, in the order the module defines them."""
    found = [c for _, c in inspect.getmembers(errors, inspect.isclass)
             if issubclass(c, errors.PinlegError) and c.__module__ == errors.__name__]
    return sorted(found, key=lambda c: inspect.getsourcelines(c)[1])


def builtin_bases(cls: type) -> list[str]:
    """The built-in exception classes ``cls`` also is (besides Exception)."""
    return [b.__name__ for b in cls.__mro__[1:] if b.__module__ == "builtins" and b not in (Exception, BaseException,
                                                                                            object)]


def classes_region() -> str:
    rows = ["| Exception | also a | means |", "|---|---|---|"]
    for cls in error_classes():
        doc = " ".join(inspect.getdoc(cls).split())
        rows.append(f"| `{cls.__name__}` | {', '.join(f'`{b}`' for b in builtin_bases(cls)) or '—'} | {doc} |")
    return "\n".join(rows)


def pinleg_class(cls: type) -> type:
    """The nearest class of pinleg.errors that ``cls`` is (``cls`` itself for other exceptions)."""
    return next((c for c in cls.__mro__ if c.__module__ == errors.__name__), cls)


# ------------------------------------------------------------------------------------------------ checks
def outcome(call: Callable[[], object]) -> Outcome:
    """Run ``call``: the pinleg error (or OSError) it raises, or the warning it gives; a call that does
    neither is a ``RuntimeError`` (the page would promise a check that does not happen)."""
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        try:
            got = call()
        except (errors.PinlegError, OSError) as e:
            return Outcome(pinleg_class(type(e)).__name__, str(e))
    if isinstance(got, Outcome):
        return got
    user = [w for w in seen if issubclass(w.category, UserWarning)]
    if user:
        return Outcome("warning", str(user[0].message))
    raise RuntimeError(f"{call} raised no pinleg error and gave no warning")


def cell(message: str) -> str:
    """A message as one Markdown table cell of inline code (a cache file's key shown as KEY)."""
    text = re.sub(r"-[0-9a-f]{16}\.npz", "-KEY.npz", " ".join(message.split()).replace("`", "'"))
    if len(text) > MAX_MESSAGE:
        text = text[:MAX_MESSAGE].rstrip() + " ..."
    return "`" + text.replace("|", "\\|") + "`"


def checks_region(cases: list[Case], outcome_column: str = "Exception") -> str:
    rows = [f"| Entry point | Condition | {outcome_column} | Message |", "|---|---|---|---|"]
    last = None
    for case in cases:
        got = outcome(case.call)
        kind = {"warning": "warning (the start is clipped)"}.get(got.kind, f"`{got.kind}`")
        entry = "" if case.entry == last else case.entry
        rows.append(f"| {entry} | {case.condition} | {kind} | {cell(got.message)} |")
        last = case.entry
    return "\n".join(rows)


@contextlib.contextmanager
def scratch() -> Iterator[Path]:
    """A temporary working folder (file names in messages stay short and machine-independent)."""
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as folder:
        os.chdir(folder)
        try:
            yield Path(folder)
        finally:
            os.chdir(here)


def model_cases() -> list[Case]:
    from_urdf = pinleg.Leg.from_urdf
    Path("bad.urdf").write_text("not xml <")
    Path("fixed.urdf").write_text('<robot name="r"><link name="a"/><link name="b"/>'
                                  '<joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint></robot>')
    Path("nolimit.urdf").write_text('<robot name="r"><link name="a"/><link name="b"/><joint name="j" '
                                    'type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>'
                                    '</joint></robot>')
    one = '<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="{}"><parent link="a"/>' \
          '<child link="b"/><axis xyz="0 0 1"/>{}</joint></robot>'
    Path("wheel.urdf").write_text(one.format("continuous", ""))
    Path("upside.urdf").write_text(one.format("revolute", '<limit lower="1" upper="0" effort="1" velocity="1"/>'))
    text = pinleg.build_leg_urdf()
    knee = text.index('<joint name="knee"')
    comfort_text = text[:knee] + text[knee:].replace('<pinleg:comfort lower="0.0"', '<pinleg:comfort lower="x"', 1)
    return [
        Case("`Leg.from_urdf(path)`", "file missing (and not URDF text either)", lambda: from_urdf("nope.urdf")),
        Case("`Leg.from_urdf(path)`", "not XML, empty, binary", lambda: from_urdf("bad.urdf")),
        Case("`Leg.from_urdf(path)`", "XML that urdfdom rejects (its reason, kept off the terminal)",
             lambda: from_urdf("nolimit.urdf")),
        Case("`Leg.from_urdf(path)`", "`path` not a string, path or URDF text", lambda: from_urdf(5)),
        Case("`Leg.from_urdf(path)`", "tip frame not in the URDF", lambda: from_urdf(tip="nose", warm=False)),
        Case("`Leg.from_urdf(path)`", "`tip` not a string", lambda: from_urdf(tip=None, warm=False)),
        Case("`Leg.from_urdf(path)`", "a kept joint that cannot move the tip (the tip on its axis)",
             lambda: from_urdf(tip="ankle", warm=False)),
        Case("`Leg.from_urdf(path)`", "`tip_offset` or a `points` offset not three finite numbers",
             lambda: from_urdf(tip_offset=(1, 2), warm=False)),
        Case("`Leg.from_urdf(path)`", "a joint of `joints` not movable in the URDF",
             lambda: from_urdf(joints=["elbow"], warm=False)),
        Case("`Leg.from_urdf(path)`", "`joints` a string, a number, or empty",
             lambda: from_urdf(joints="hip", warm=False)),
        Case("`Leg.from_urdf(path)`", "`tip_name` or a point's name already a frame; a point on a frame that is "
             "not there", lambda: from_urdf(tip_offset=(0, 0, 0.01), tip_name="knee", warm=False)),
        Case("`Leg.from_urdf(path)`", "a `<pinleg:comfort>` element without numeric `lower` and `upper`",
             lambda: from_urdf(comfort_text, warm=False)),
        Case("`Leg.from_urdf(path)`", "no movable joint (only fixed joints)",
             lambda: from_urdf("fixed.urdf", tip="b")),
        Case("`Leg.from_urdf(path)`", "continuous, floating or planar joints",
             lambda: from_urdf("wheel.urdf", tip="b")),
        Case("`Leg.from_urdf(path)`", "a moving joint without finite limits lower < upper",
             lambda: from_urdf("upside.urdf", tip="b")),
        Case("`Leg.from_urdf(path)`", "comfort zones outside the limits, not (lower, upper), or naming joints not "
             "in the chain; `comfort_share` not in (0, 1]",
             lambda: from_urdf(comfort={"hip": (1.0, 0.0)}, warm=False)),
        Case("`build_leg_urdf`", "height not in [0.5, 2.5] m, mass not in [10, 300] kg (bools refused)",
             lambda: pinleg.build_leg_urdf(height_m=3)),
        Case("`build_leg_urdf`", "side not `\"right\"`/`\"left\"`", lambda: pinleg.build_leg_urdf(side="up")),
        Case("`build_leg_urdf`", "`comfort` zones outside the limits, not (lower, upper), or naming joints other "
             "than hip, knee, ankle", lambda: pinleg.build_leg_urdf(comfort={"knee": (0.5, 0.1)})),
        Case("`build_leg_urdf`", "`lengths` not a dict, naming other segments than thigh, shank, foot, or outside "
             "0.02-1 m; `heel` not (x, y), or over 0.3 m from the ankle",
             lambda: pinleg.build_leg_urdf(lengths={"foot": 2.0})),
    ]


def leg_cases(leg: pinleg.Leg) -> list[Case]:
    q = leg.comfort_center if hasattr(leg, "comfort_center") else np.zeros(leg.nq)
    walk = {k: np.tile(v, (20, 1)) for k, v in
            {"hip": [0.0, 0.0], "knee": [0.4, 0.02], "ankle": [0.8, 0.0], "heel": [0.85, -0.05],
             "toe": [0.85, 0.15]}.items()}
    knee_nan = dict(walk, knee=walk["knee"].copy())
    knee_nan["knee"][3:5] = np.nan
    mm = {k: v * 1000 for k, v in walk.items()}
    swapped = {k: v.copy() for k, v in walk.items()}
    swapped["knee"][::3] = [0.7, 0.0]
    return [
        Case("`scale_leg`", "markers not a dict of (N, 2) arrays of one N, NaN, a frame other than hip, knee, "
             "ankle, heel, toe", lambda: pinleg.scale_leg(knee_nan)),
        Case("`scale_leg`", "a segment without its two markers, and no `height_m`",
             lambda: pinleg.scale_leg({k: v for k, v in walk.items() if k != "ankle"})),
        Case("`scale_leg`", "a length whose 10th-90th percentile over the frames spans more than `max_spread` "
             "(15 %) of its median: mislabelled or swapped markers", lambda: pinleg.scale_leg(swapped)),
        Case("`scale_leg`", "a length outside a human segment's (thigh, shank 0.15-0.6 m; foot 0.05-0.35 m), or a "
             "heel more than 0.2 m from the ankle", lambda: pinleg.scale_leg(mm)),
        Case("`Leg.frame_position`, `frame_positions`, `frame_jacobian(s)`, `frame_fk`", "a frame name not in the "
             "chain", lambda: leg.frame_position("nose", q)),
        Case("`Leg.human`", "side not `\"left\"`/`\"right\"`; example-robot-data not installed",
             lambda: pinleg.Leg.human(side="up")),
    ]


def solver_cases(leg: pinleg.Leg) -> list[Case]:
    entry = "`solve`, `solve_many`, `solve_trajectory`, `make_solver`"
    solve = pinleg.solve
    other = pinleg.Leg.from_urdf(pinleg.build_leg_urdf(height_m=1.6), warm=False)
    spatial = pinleg.Leg.human(joints=["left_hip_Z", "left_hip_X", "left_hip_Y", "left_knee_Z", "left_ankle_Z"],
                               warm=False)
    return [
        Case(entry, "`leg` is not a `Leg`", lambda: solve("leg.urdf", [0.8, 0.1])),
        Case(entry, "unknown method (or not a string)", lambda: solve(leg, [0.8, 0.1], method="nope")),
        Case(entry, "unknown option", lambda: solve(leg, [0.8, 0.1], bogus=1)),
        Case(entry, "option of the wrong type: flags take True/False, counts an integer (not a bool, not 2.5), "
             "reals a finite number", lambda: solve(leg, [0.8, 0.1], method="analytical", fallback="yes")),
        Case(entry, "`tol` <= 0, `max_iterations` < 1, `seed` < 0", lambda: solve(leg, [0.8, 0.1], tol=-1)),
        Case(entry, "method-specific ranges (`branch`, `grid`, `up` > 1 > `down`, `pop_size` >= 4, `samples` >= "
             "20, `objective`, `training`, ...)", lambda: solve(leg, [0.8, 0.1], up=0.5)),
        Case(entry, "`solver=` not a Solver", lambda: pinleg.solve_many(leg, [[0.8, 0.1]], solver="lmdls")),
        Case(entry, "`solver=` made for another leg, or given with options",
             lambda: pinleg.solve_many(other, [[0.8, 0.1]], solver=pinleg.make_solver(leg, "lmdls"))),
        Case(entry, "target NaN or infinite", lambda: solve(leg, [np.nan, 0.1])),
        Case(entry, "target of the wrong shape, or not numbers", lambda: solve(leg, [0.8])),
        Case(entry, "a coordinate beyond ±1e9 m (its squared error would overflow)", lambda: solve(leg, [1e300, 0.1])),
        Case(entry, "targets (N, d): N = 0, d not 2 or 3, ragged, or bad rows",
             lambda: pinleg.solve_many(leg, [[np.nan, 0.1], [0.8, 0.1]])),
        Case(entry, "targets given one per column, (2, N) or (3, N)",
             lambda: pinleg.solve_many(leg, np.full((2, 50), 0.5))),
        Case(entry, "`progress` not True, False or a callable",
             lambda: pinleg.solve_many(leg, [[0.8, 0.1]], progress="yes")),
        Case(entry, "a 2-D target for a chain that is not planar", lambda: solve(spatial, [0.8, 0.1])),
        Case(entry, "`analytical` for a chain that is not a planar serial 3R (e.g. the 5-joint human leg)",
             lambda: pinleg.make_solver(spatial, "analytical")),
        Case(entry, "a 3-D target for `analytical` / the networks",
             lambda: solve(leg, [0.8, 0.1, 0.0], method="analytical")),
        Case(entry, "`q0` of the wrong length or shape, NaN or infinite, not numbers",
             lambda: solve(leg, [0.8, 0.1], q0=[0.1, 0.2])),
        Case(entry, "`q0` outside the joint limits (not an error: "
             "[success.md](success.md#q0-clip-and-warn))",
             lambda: solve(leg, [0.8, 0.1], q0=[0.1, -1.0, 1.5])),
    ]


def other_cases(leg: pinleg.Leg) -> list[Case]:
    t = np.linspace(0.0, 0.5, 5)
    return [
        Case("`min_jerk`, `paper_trajectory`", "duration not a number, <= 0, non-finite, or outside [1e-6, 1e6] s "
             "(eq. 6 is singular in double precision outside)", lambda: pinleg.min_jerk([0, 0], [1, 1], 0.0)),
        Case("`min_jerk`, `paper_trajectory`", "fewer than two samples, or a non-integer count",
             lambda: pinleg.paper_trajectory(samples=1)),
        Case("`min_jerk`, `paper_trajectory`", "start/end/velocities/accelerations not numbers, empty, of "
             "mismatched dimension or non-finite; non-finite `t0`", lambda: pinleg.min_jerk([0, 0], [1], 1.0)),
        Case("`sample_workspace`", "`n` not a positive integer", lambda: pinleg.sample_workspace(leg, 0)),
        Case("`sample_workspace`, `Leg.random_configurations`", "`seed` (or `n`) not a non-negative integer",
             lambda: leg.random_configurations(5, seed=-1)),
        Case("`comfort_index`", "time grid too short or not increasing; `q`/`t` mismatched; weights not finite "
             "non-negative numbers", lambda: pinleg.comfort_index(leg, np.zeros((5, leg.nq)), t)),
    ]


def reader_cases() -> list[Case]:
    """The marker and path readers (the command line's file checks are in :func:`command_cases`)."""
    from pinleg.io.readers import read_markers, read_path_csv

    unit = edited_trc("unit.trc", lambda lines: lines.__setitem__(2, lines[2].replace("\tmm\t", "\tinch\t")))
    Path("words.csv").write_text("t,x,y\n0,a,b\n")
    return [
        Case("`pinleg.io.readers.read_markers` (TRC, C3D)", "a unit other than mm, cm, m (also: empty, truncated, "
             "not numbers, a marker missing, a gap too long: the command-line table below)",
             lambda: read_markers(unit)),
        Case("`pinleg.io.readers.read_path_csv`", "values that are not numbers", lambda: read_path_csv("words.csv")),
    ]


def batch_cases() -> list[Case]:
    """``pinleg.batch.run``: the jobs file is checked before anything runs (no cluster starts)."""
    from pinleg.batch import run

    ik = "solve --markers a.trc --map RHip=hip,RToe=toe --out"
    return [
        Case("`pinleg.batch.run`", "a line that is not a batch job (also: a missing or empty jobs file, arguments "
             "the command refuses, unbalanced quotes)", lambda: run(["reproduce --out r"], "out", say=None)),
        Case("`pinleg.batch.run`", "a job that writes no file", lambda: run(["solve 0.8 0.2"], "out", say=None)),
        Case("`pinleg.batch.run`", "two jobs writing one file (also: a job reading what another writes, or "
             "writing the summary)", lambda: run([f"{ik} a.mot", f"{ik} ./a.mot"], "out", say=None)),
    ]


def cache_cases(leg: pinleg.Leg) -> list[Case]:
    """The network cache: a small network trained into ``cache/``, then that file spoilt or moved."""
    small = {"samples": 600, "max_iter": 60, "cache_dir": "cache"}
    first = pinleg.make_solver(leg, "nn", **small).cache_path
    second = pinleg.make_solver(leg, "nn", **dict(small, samples=700)).cache_path
    Path("corrupt").mkdir()
    Path("corrupt", first.name).write_bytes(first.read_bytes()[:100])
    second.write_bytes(first.read_bytes())
    Path("a_file").write_text("")
    return [
        Case("`nn`, `nn+lmdls`", "cached network unreadable (truncated, not a zip, missing arrays)",
             lambda: pinleg.make_solver(leg, "nn", **dict(small, cache_dir="corrupt"))),
        Case("`nn`, `nn+lmdls`", "`cache_dir` not a path, or an existing file",
             lambda: pinleg.make_solver(leg, "nn", **dict(small, cache_dir="a_file"))),
        Case("`nn`, `nn+lmdls`", "the cache file cannot be written (a read-only folder, a file in the way)",
             lambda: pinleg.make_solver(leg, "nn", **dict(small, cache_dir="a_file/sub"))),
        Case("`nn`, `nn+lmdls`", "cached network of another model or other options (its stored key does not match)",
             lambda: pinleg.make_solver(leg, "nn", **dict(small, samples=700))),
    ]


def cases(leg: pinleg.Leg) -> list[Case]:
    """Every check of the table, in the order of the page (call it inside :func:`scratch`)."""
    return (model_cases() + leg_cases(leg) + solver_cases(leg) + other_cases(leg) + reader_cases() + batch_cases()
            + cache_cases(leg))


def command(argv: list[str]) -> Callable[[], Outcome]:
    """A call of ``pinleg ARGV``: its exit status and its one line on stderr."""
    from pinleg.app.cli import main

    def run() -> Outcome:
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                status = main(argv)
            except SystemExit as exc:
                status = exc.code
        lines = err.getvalue().strip().splitlines()
        if status == 0 or len(lines) != 1:
            raise RuntimeError(f"pinleg {' '.join(argv)}: status {status}, stderr {lines}")
        return Outcome(str(status), lines[0])
    return run


def cut(name: str, keep: float) -> str:
    """The first ``keep`` share of the bytes of examples/data/``name``, as a file of the same suffix here."""
    data = (DATA / name).read_bytes()
    short = ("e" if keep == 0 else "t") + Path(name).suffix
    Path(short).write_bytes(data[: int(len(data) * keep)])
    return short


def edited_trc(name: str, edit: Callable[[list[str]], None]) -> str:
    """The example TRC with its lines changed by ``edit``, saved as ``name``."""
    lines = (DATA / TRC).read_text().splitlines()
    edit(lines)
    Path(name).write_text("\n".join(lines) + "\n")
    return name


def gap(lines: list[str]) -> None:
    for i in range(40, 60):  # data rows start at line 7; the RToe columns are 14-16
        fields = lines[6 + i].split("\t")
        fields[14:17] = ["", "", ""]
        lines[6 + i] = "\t".join(fields)


def metres(lines: list[str]) -> None:
    lines[2] = lines[2].replace("\tmm\t", "\tm\t")


def command_cases() -> list[Case]:
    """``pinleg solve`` on bad files and arguments, ``pinleg reproduce`` and ``pinleg animate``."""
    shutil.copy(DATA / TRC, TRC)
    Path("mm.csv").write_text("t,x,y\n0,800,100\n0.01,810,110\n")
    Path("notes").mkdir()
    Path("notes", "todo.txt").write_text("")
    solve = ["solve", "--out", "a.mot", "--path"]
    marker = ["--marker", "RToe"]
    ik = ["solve", "--out", "ik.mot", "--markers", TRC]
    Path("far.csv").write_text("t,x,y\n0,0.8,0.1\n0.01,2.5,0.0\n0.02,0.8,0.1\n")
    return [
        Case("`pinleg solve`", "a target not solved (not bad input: the answer is still written)",
             command(["solve", "--path", "far.csv", "--out", "far.mot", "--quiet"])),
        Case("`pinleg solve`", "an unknown method (argparse's own checks, pinleg's checks and `OSError`s alike)",
             command(["solve", "0.8", "0.1", "--method", "nope"])),
        Case("`pinleg solve --path`", "an empty TRC, C3D or CSV", command(solve + [cut(TRC, 0)] + marker)),
        Case("`pinleg solve --path`", "a truncated TRC", command(solve + [cut(TRC, 0.5)] + marker)),
        Case("`pinleg solve --path`", "a truncated C3D", command(solve + [cut(C3D, 0.7)] + marker)),
        Case("`pinleg solve --path`", "a truncated CSV", command(solve + [cut(CSV, 0.5)])),
        Case("`pinleg solve --path`", "a marker not in the file", command(solve + [TRC, "--marker", "RTOE"])),
        Case("`pinleg solve --path`", "a gap longer than 10 frames (or at the start or end)",
             command(solve + [edited_trc("gap.trc", gap)] + marker)),
        Case("`pinleg solve --path`", "a marker farther than 1.5 m from the hip (millimetres read as metres)",
             command(solve + [edited_trc("metres.trc", metres)] + marker)),
        Case("`pinleg solve --path`", "a target more than 10 times the leg's reach from the hip (a CSV in "
             "millimetres)", command(solve + ["mm.csv"])),
        Case("`pinleg solve --path`", "no `--out`", command(["solve", "--path", "mm.csv"])),
        Case("`pinleg solve --path`", "a TRC/C3D `--path` without `--marker`", command(solve + [TRC])),
        Case("`pinleg solve --markers`", "`--map` without a marker on `hip` (also: malformed, a marker twice, a "
             "frame not in the leg)", command(ik + ["--map", "RKnee=knee,RToe=toe"])),
        Case("`pinleg solve --markers`", "`--weights` naming a marker not mapped, or a weight < 0",
             command(ik + ["--map", "RHip=hip,RToe=toe", "--weights", "RKnee=2"])),
        Case("`pinleg solve --markers`", "`--scale` with `--urdf`, `--tip`, `--joints` or `--tip-offset`",
             command(ik + ["--map", "RHip=hip,RToe=toe", "--scale", "--urdf", "leg.urdf"])),
        Case("`pinleg reproduce --out DIR`", "DIR is a file, its parent is a file, or DIR is a non-empty folder "
             "without `results.json`", command(["reproduce", "--out", "notes"])),
        Case("`pinleg reproduce --out DIR`", "`--methods` empty, or with an empty item",
             command(["reproduce", "--out", "r", "--methods", "ccd,,lmdls"])),
        Case("`pinleg animate`", "no `--out` and no `--serve`; `--out` a folder or under a file; unknown or "
             "repeated methods (checked before solving)", command(["animate", "--methods", "ccd,ccd", "--out",
                                                                   "a.html"])),
        Case("`pinleg batch JOBS`", "a bad jobs file (docs/batch.md: every line is checked before anything runs)",
             command(["batch", _jobs_file("jobs.txt", [f"solve --markers {TRC} --map RHip=hip --out a.mot"] * 2),
                      "--out", "out"])),
    ]


def _jobs_file(name: str, lines: list[str]) -> str:
    Path(name).write_text("".join(line + "\n" for line in lines))
    return name


# ------------------------------------------------------------------------------------------------ reasons, options
#: Which part of pinleg sets each stop reason (every member of pinleg.StopReason needs its line).
SET_BY = {
    "CONVERGED": "every method, within its tolerance",
    "OUT_OF_REACH": "the verdict: a failed target beyond the leg's reach (or nearer than it can fold); the message "
                    "gives the distance, the reach and the method's own reason",
    "MAX_ITERATIONS": "ccd, mppi, lmdls, nn+lmdls",
    "STALLED": "lmdls, nn+lmdls",
    "STALLED_BLOCKED": "ccd",
    "STALLED_SINGULAR": "mppi",
    "LEFT_LIMITS": "the verdict: within tolerance, outside the limits, for a method that claims them",
    "ABOVE_TOL": "the verdict: a method said converged, the error says not",
    "DIVERGED": "the verdict: a non-finite q (replaced by its clip into the limits)",
    "NO_CLOSED_FORM": "analytical (and human, which falls back to it)",
    "NO_CLOSED_FORM_THETA0": "analytical with `theta0`",
    "CLOSEST_BY_LEAST_SQUARES": "analytical's `fallback`",
    "CONSTRAINTS_NOT_MET": "optimization",
    "OPTIMIZER_ABOVE_TOL": "optimization; the message gives the interior point's own stop",
    "GENERATION_CAP": "moga (the cap is its `max_iterations`)",
    "NETWORK_ABOVE_TOL": "nn",
    "FIT_CONVERGED_GRADIENT": "marker IK",
    "FIT_CONVERGED_STEP": "marker IK",
    "FIT_ITERATION_LIMIT": "marker IK",
}

#: What ``max_iterations`` counts, and a note, per method (every method of pinleg.METHODS needs its line).
METHOD_NOTES = {
    "analytical": ("slope evaluations of each Newton refinement of the foot angle",
                   "exact to rounding (~1e-15 m); bounded least squares (`fallback`) for targets with no in-limit "
                   "closed form"),
    "ccd": ("sweeps per start", "seeded restarts (`restarts`, `seed`)"),
    "mppi": ("Newton steps", "no joint limits, as in the paper: may succeed on targets only reachable outside them"),
    "lmdls": ("steps per start", "seeded restarts"),
    "optimization": ("Newton steps (trust-constr iterations in 3-D)",
                     "bounded least squares from seeded restarts when the interior point misses"),
    "moga": ("generations", "a GA: success within a tenth of a millimetre"),
    "nn": ("(one forward pass)", "outputs clipped into the limits; rarely within 1 mm: a 2-input network for a "
                             "redundant leg averages postures"),
    "nn+lmdls": ("LMDLS steps per start", "the network's guess refined by LMDLS"),
    "human": ("levels of the grid search over the foot angle",
              "the exact closed form nearest a posture predicted from recorded gait"),
}


def reasons_region() -> str:
    rows = ["| `StopReason` | string | set by |", "|---|---|---|"]
    missing = [r.name for r in pinleg.StopReason if r.name not in SET_BY]
    if missing:
        raise RuntimeError(f"SET_BY has no line for the stop reasons {missing}")
    rows += [f"| `{r.name}` | `{r.value}` | {SET_BY[r.name]} |" for r in pinleg.StopReason]
    return "\n".join(rows)


def options_region() -> str:
    from pinleg.solvers import solver_class

    rows = ["| Method | respects limits | default `tol` (m) | default `max_iterations` | notes |",
            "|---|---|---|---|---|"]
    for method in pinleg.METHODS:
        if method not in METHOD_NOTES:
            raise RuntimeError(f"METHOD_NOTES has no line for the method {method!r}")
        cls, (counts, note) = solver_class(method), METHOD_NOTES[method]
        limits = "yes" if cls.respects_limits else "**no**"
        rows.append(f"| `{method}` | {limits} | {cls.defaults['tol']:g} | {cls.defaults['max_iterations']} {counts} "
                    f"| {note} |")
    return "\n".join(rows)


def regions() -> dict[str, str]:
    """{region name: Markdown} for the pages of :data:`PAGES`."""
    leg = pinleg.Leg.from_urdf()
    with scratch():
        checks = checks_region(cases(leg))
    with scratch():
        commands = checks_region(command_cases(), "Exit status")
    return {"errors-classes": classes_region(), "errors-checks": checks, "errors-command-line": commands,
            "errors-reasons": reasons_region(), "errors-options": options_region()}


def pages(parts: dict[str, str]) -> dict[Path, tuple[str, str]]:
    """{page: (its text now, its text with the regions ``parts`` written)}."""
    out = {}
    for name in sorted(set(PAGES.values())):
        path = DOCS / name
        old = path.read_text()
        out[path] = (old, replace_regions(old, {r: parts[r] for r, page in PAGES.items() if page == name},
                                          where=str(path)))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if a page differs from what would be written")
    args = ap.parse_args(argv)
    stale = []
    for path, (old, new) in pages(regions()).items():
        if new != old:
            stale.append(path)
            if not args.check:
                write_atomic(path, new)
        print(f"{path}: {'out of date' if new != old and args.check else 'written' if new != old else 'up to date'}")
    return 1 if args.check and stale else 0


if __name__ == "__main__":
    sys.exit(main())
