"""OpenSim IK setups: ``pinleg.osim.run_setup`` against OpenSim's ``InverseKinematicsTool`` on the same setup.

Pipelines: the gait2392 example of examples/data (``subject01_Setup_IK.xml``: 121 frames, 31 markers, 23
coordinates), and any other ``InverseKinematicsTool`` setup listed in the environment variable
``PINLEG_OSIM_SETUPS`` (paths separated by ``os.pathsep``). Each runs in a temporary copy of the files it names
(both tools write beside the setup), from a working directory that is not the setup's, in one warm process.
Per pipeline, the runs alternated in rounds, each whole run followed by its one-frame run (OpenSim's once a
round, then ``OURS`` pairs of pinleg's ``run_setup`` and ``OURS`` pairs of its solve alone):

- the whole run: OpenSim's ``tool.run()`` on the setup as it is (its own ``accuracy``) and pinleg's
  ``run_setup(path)`` (reading the model and markers, solving, writing the same files);
- the frame loop: (whole run - one-frame run) / (frames - 1), the one-frame run being the same setup with its
  ``time_range`` cut to its first frame (on both sides); and pinleg's :func:`pinleg.osim.solve_ik` on the
  inputs in memory, the same difference (the solve alone);
- the answer: every coordinate of ``run_setup`` against OpenSim's tool run to convergence (``accuracy`` 1e-9):
  the largest RMS and the largest deviation over the coordinates (rotations in degrees, translations in mm).

Whole runs: the median of the wall times, and the best run (the least disturbed by other processes) in
brackets. Per frame: the median over the pairs of their difference, and the difference of the best runs in
brackets; and the per-frame ratio of the same medians of the processes' CPU times (steadier on a loaded
machine).
``python -m benchmarks.osim_ik [--quick] [--docs]``; ``--docs`` writes the table into its region of
docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .registry import FULL, QUICK, Context, Goal, Section, Table
from .runner import ROOT

EXAMPLE = ROOT / "examples" / "data" / "opensim_gait2392" / "subject01_Setup_IK.xml"
DOCS = ROOT / "docs" / "benchmarks.md"
REGION = "osim-ik-speed"
#: pinleg runs per OpenSim run (they are short: more of them steady the medians of their differences).
OURS = 10


@contextlib.contextmanager
def quiet_stdout():
    """Silence file descriptor 1 (OpenSim prints the model's summary from C++)."""
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        try:
            yield
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)


def pipelines() -> list[Path]:
    extra = [Path(p) for p in os.environ.get("PINLEG_OSIM_SETUPS", "").split(os.pathsep) if p.strip()]
    return [EXAMPLE, *extra]


def copy_pipeline(setup_path: Path, into: Path) -> Path:
    """Copy the setup and the files it names (model, markers, coordinates, task set) into ``into``, in the same
    layout under their common folder; returns the copied setup's path."""
    from pinleg.osim import read_setup

    setup = read_setup(setup_path)
    refs = (setup.model_file, setup.marker_file, setup.coordinate_file)
    files = [setup.source] + [ref.path for ref in refs if ref is not None]
    if setup.tasks.source is not None and setup.tasks.source.is_file():
        files.append(setup.tasks.source)
    base = Path(os.path.commonpath([str(f.parent) for f in files]))
    for f in files:
        target = into / f.relative_to(base)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(f, target)
    return into / setup.source.relative_to(base)


def variant(setup_path: Path, suffix: str, **values: str) -> Path:
    """A copy of the setup beside it (``<stem>_<suffix>.xml``) with the tool's elements ``values`` set."""
    tree = ET.parse(setup_path)
    tool = tree.getroot().find("InverseKinematicsTool")
    for tag, text in values.items():
        element = tool.find(tag)
        if element is None:
            element = ET.SubElement(tool, tag)
        element.text = text
    out = setup_path.with_name(f"{setup_path.stem}_{suffix}.xml")
    tree.write(out, encoding="UTF-8", xml_declaration=True)
    return out


def opensim_run(setup_path: Path) -> tuple[float, float]:
    """(wall, CPU) time (s) of ``tool.run()`` on the setup (OpenSim reads the model path relative to the working
    directory, unlike the setup's other paths: it is made absolute)."""
    import opensim

    from pinleg.osim import read_setup

    tool = opensim.InverseKinematicsTool(str(setup_path))
    tool.set_model_file(str(read_setup(setup_path).model_file.path))
    with quiet_stdout():
        start, cpu = time.perf_counter(), time.process_time()
        tool.run()
        return time.perf_counter() - start, time.process_time() - cpu


def timed(fn, *args) -> tuple[float, float]:
    """(wall, CPU) time (s) of ``fn(*args)``."""
    start, cpu = time.perf_counter(), time.process_time()
    fn(*args)
    return time.perf_counter() - start, time.process_time() - cpu


def alternated(runs: dict, repeats: int, ours: int) -> dict[str, np.ndarray]:
    """The callables of ``runs`` (pairs ``name``, ``name_one`` in order) in rounds: each pair's runs alternated,
    whole then one frame (OpenSim's once a round, pinleg's ``ours`` times), ``repeats`` rounds; their (wall, CPU)
    times (s), (runs, 2), the i-th run of ``name`` paired with the i-th of ``name_one``."""
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in runs}
    pairs = [name for name in runs if not name.endswith("_one")]
    for _ in range(repeats):
        for name in pairs:
            for _ in range(1 if name.startswith("tool") else ours):
                times[name].append(runs[name]())
                times[name + "_one"].append(runs[name + "_one"]())
    return {name: np.array(t) for name, t in times.items()}


def deviation(setup_path: Path, model, values: np.ndarray) -> dict:
    """The largest RMS and deviation over the coordinates of ``values`` from OpenSim's tool at accuracy 1e-9."""
    from pinleg.osim.tool import read_coordinate_file

    out = setup_path.parent / "opensim_converged.mot"
    converged = variant(setup_path, "converged", accuracy="1e-9", output_motion_file=str(out))
    opensim_run(converged)
    _, _, reference = read_coordinate_file(out, model, "OpenSim")
    rot = np.array([c.motion == "rotational" for c in model.coordinates])
    diff = values - reference
    deg, mm = np.degrees(diff[:, rot]), 1000 * diff[:, ~rot]
    return {"rms_deg": float(np.sqrt(np.mean(deg**2, axis=0)).max()), "max_deg": float(np.abs(deg).max()),
            "rms_mm": float(np.sqrt(np.mean(mm**2, axis=0)).max()) if mm.size else 0.0,
            "max_mm": float(np.abs(mm).max()) if mm.size else 0.0}


def measure(setup_path: Path, repeats: int) -> dict:
    """Every number of one pipeline (see the module doc)."""
    from pinleg.osim import read_setup, run_setup, solve_ik
    from pinleg.osim.tool import load_inputs

    setup = read_setup(setup_path)
    first = run_setup(setup_path)  # compiles or loads the kernel
    frames, start = len(first.result.time), float(first.result.time[0])
    one = variant(setup_path, "one_frame", time_range=f" {start!r} {start!r}")
    model, markers, coordinates = load_inputs(setup)
    span = None if setup.time_range == (-np.inf, np.inf) else setup.time_range
    runs = {"tool": lambda: opensim_run(setup_path), "tool_one": lambda: opensim_run(one),
            "ours": lambda: timed(run_setup, setup_path), "ours_one": lambda: timed(run_setup, one),
            "solve": lambda: timed(solve_ik, model, markers, setup.tasks, span, coordinates),
            "solve_one": lambda: timed(solve_ik, model, markers, setup.tasks, (start, start), coordinates)}
    t = alternated(runs, repeats, OURS)
    med = {k: float(np.median(v[:, 0])) for k, v in t.items()}
    low = {k: float(v[:, 0].min()) for k, v in t.items()}

    def per_frame(name: str, column: int = 0) -> float:
        """The median over the paired runs of (whole - one frame) / (frames - 1)."""
        return float(np.median(t[name][:, column] - t[name + "_one"][:, column])) / (frames - 1)

    row = {"name": f"{model.name} ({setup_path.name})", "frames": frames, "coordinates": len(model.coordinates),
           "markers": len(first.result.marker_names), "accuracy": setup.accuracy, "repeats": repeats,
           "iterations": float(first.result.iterations.mean()), "converged": bool(first.result.success.all())}
    for key in ("tool", "ours", "solve"):
        row[f"{key}_frame"] = (per_frame(key), (low[key] - low[key + "_one"]) / (frames - 1))
        row[f"{key}_run"] = (med[key], low[key])
        row[f"{key}_frame_cpu"] = per_frame(key, 1)
    return row | deviation(setup_path, model, first.result.values)


def _pair(x: tuple[float, float]) -> str:
    from .report import fmt_time

    return f"{fmt_time(x[0])} ({fmt_time(x[1])})"


def _ratio(a: tuple[float, float], b: tuple[float, float]) -> str:
    from .report import fmt_ratio

    return f"{fmt_ratio(a[0] / b[0])} ({fmt_ratio(a[1] / b[1])})"


HEADERS = ["pipeline", "frames", "setup accuracy", "OpenSim per frame", "pinleg per frame (run_setup)",
           "per frame ratio", "per frame ratio, CPU time", "pinleg per frame (solve_ik)", "OpenSim run()",
           "pinleg run_setup", "whole ratio", "vs OpenSim at 1e-9: RMS / max (deg)", "RMS / max (mm)"]


def _row(r: dict) -> list[str]:
    from .report import fmt_ratio

    return [r["name"], str(r["frames"]), f"{r['accuracy']:g}", _pair(r["tool_frame"]), _pair(r["ours_frame"]),
            _ratio(r["tool_frame"], r["ours_frame"]), fmt_ratio(r["tool_frame_cpu"] / r["ours_frame_cpu"]),
            _pair(r["solve_frame"]), _pair(r["tool_run"]),
            _pair(r["ours_run"]), _ratio(r["tool_run"], r["ours_run"]), f"{r['rms_deg']:.4f} / {r['max_deg']:.4f}",
            f"{r['rms_mm']:.4f} / {r['max_mm']:.4f}"]


def osim_ik(ctx: Context) -> Section:
    import opensim

    opensim.Logger.removeFileSink()
    opensim.Logger.setLevelString("error")
    repeats = ctx.sizes.repeats
    rows = []
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)  # neither tool runs from its setup's folder
        try:
            for k, path in enumerate(pipelines()):
                rows.append(measure(copy_pipeline(Path(path).resolve(), Path(tmp) / f"pipeline{k}"), repeats))
                ctx.log(f"  {rows[-1]['name']}: done")
        finally:
            os.chdir(here)
    text = (f"OpenSim {opensim.__version__}'s `InverseKinematicsTool.run()` and pinleg's `run_setup` on the same "
            "setup files (a copy of each pipeline, a working directory that is not the setup's, one warm process, "
            f"{repeats} rounds, each OpenSim's whole and one-frame run, then {OURS} such pairs of each of pinleg's). "
            "Per frame: (whole run - one-frame run) / (frames - 1), the one-frame run being the setup with its time "
            "range cut to its first frame, the median over the pairs (the difference of the best runs in "
            "brackets); OpenSim at the setup's own accuracy, pinleg converged (its default tolerance). Whole runs: "
            "medians, the best run in brackets. The solve_ik column is the same difference for the solve alone, on "
            "the inputs in memory. The CPU-time ratio is that of the same medians of the processes' CPU times "
            "(steadier than wall times on a loaded machine). "
            "Deviation: every "
            "coordinate of pinleg's answer against OpenSim's tool run at accuracy 1e-9, the largest RMS and the "
            "largest value over the coordinates.")
    frame = min(r["tool_frame"][0] / r["ours_frame"][0] for r in rows)
    whole = min(r["tool_run"][0] / r["ours_run"][0] for r in rows)
    worst = max(r["rms_deg"] for r in rows), max(r["max_deg"] for r in rows)
    goals = [Goal("OpenSim setups: pinleg's frame loop >= 300x OpenSim's tool (medians)", f"{frame:.0f}x at the least",
                  frame >= 300),
             Goal("OpenSim setups: run_setup >= 5x tool.run() (medians)", f"{whole:.1f}x at the least", whole >= 5),
             Goal("OpenSim setups: every coordinate within 0.1 deg RMS and 0.5 deg of OpenSim at 1e-9",
                  f"{worst[0]:.4f} deg RMS, {worst[1]:.4f} deg", worst[0] < 0.1 and worst[1] < 0.5)]
    return Section("OpenSim IK setups: pinleg against OpenSim's tool", text, [Table(HEADERS, [_row(r) for r in rows])],
                   goals, {"pipelines": rows})


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m benchmarks.osim_ik", description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="3 runs of each instead of 7")
    p.add_argument("--docs", action="store_true", help="write the table into its region of docs/benchmarks.md")
    args = p.parse_args(argv)
    from pinleg.io.atomic import rewrite_regions

    from .report import section
    from .runner import load_average, machine

    ctx = Context(QUICK if args.quick else FULL, log=lambda s: print(s, file=sys.stderr))
    result = osim_ik(ctx)
    info = machine()
    info["load average at end"] = load_average()
    lines = [section(result), "Machine: " + "; ".join(f"{k} {v}" for k, v in info.items()) + ".", "",
             "| goal | measured | met |", "|---|---|---|"]
    lines += [f"| {g.goal} | {g.measured} | {'yes' if g.met else '**no**'} |" for g in result.goals]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.docs:
        print(f"wrote {rewrite_regions(DOCS, {REGION: text})}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
