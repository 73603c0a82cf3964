"""Check pinleg against OpenSim 4.6 on OpenSim IK pipelines: every InverseKinematicsTool setup under the folders
given, its model read, ``pinleg ik SETUP.xml`` run and its answer compared with OpenSim's tool.

For each setup (an XML file whose root holds an ``InverseKinematicsTool``):

- model: the setup's model read by pinleg and by OpenSim, each marker's and body origin's position in ground
  compared at random in-range coordinates (``scripts/check_osim_models.py``, seeded);
- ``pinleg ik SETUP.xml`` run as a user runs it (a subprocess, same interpreter): its exit status and whether it
  wrote the setup's ``output_motion_file``;
- OpenSim's tool run on the same setup twice, its output sent to a temporary folder: at accuracy 1e-9 (its
  converged answer) and at the setup's own accuracy;
- every coordinate of pinleg's .mot against OpenSim's converged one: the worst coordinate's RMS and largest
  difference, angles in degrees, translations in mm (a coupled coordinate by the axes it moves);
- clamped coordinates inside their range and locked ones at their default value in pinleg's answer;
- per frame, the goal both tools minimise (``1/(2W) sum w_i |x_i - m_i|^2 + 1/2 sum c_j (q_j - t_j)^2``,
  docs/opensim-ik.md), evaluated on the same model for pinleg's answer and OpenSim's answer at the setup's
  accuracy: the share of frames where pinleg's is no higher (``<= OpenSim's x (1 + 1e-9)``).

One table row a setup (Markdown); ``--doc FILE --region NAME`` also writes the table between
``<!-- BEGIN NAME -->`` and ``<!-- END NAME -->`` in FILE. Needs OpenSim (``pip install "pinleg[opensim]"``):

    python scripts/check_osim_pipelines.py examples/data/opensim_gait2392
    python scripts/check_osim_pipelines.py PATH/TO/pipelines --doc docs/opensim-ik.md --region external-pipelines

``pinleg ik`` writes the setup's own output files (as the tool would), so run it on copies of the data.
Exit status 1 when a setup fails a check (pinleg's exit status not 0, no .mot, a model difference over 1e-9 m,
a coordinate over 0.1 deg / 1 mm RMS or 0.5 deg / 3 mm largest, a bound not held, the goal higher than
OpenSim's on more than 1 % of the frames).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(1, str(Path(__file__).resolve().parents[1]))
from benchmarks.osim_ik import quiet_stdout  # noqa: E402  (OpenSim's C++ output silenced, as the benchmark does)
from check_osim_models import compare  # noqa: E402  (the model check, next to this script)

from pinleg.errors import PinlegError  # noqa: E402
from pinleg.osim import read_setup  # noqa: E402
from pinleg.osim.ik import coordinate_targets, frame_rows, tracked_markers  # noqa: E402
from pinleg.osim.setup import TOOL_TAGS  # noqa: E402
from pinleg.osim.tool import load_inputs, read_coordinate_file  # noqa: E402

#: Limits of the agreement (deg, mm; RMS and largest), of the model (m) and of the goal (share of frames).
LIMITS = {"deg": (0.1, 0.5), "mm": (1.0, 3.0), "model": 1e-9, "goal": 0.99}
RUN = "import sys; from pinleg.app.cli import main; sys.exit(main())"


@dataclass
class Check:
    """One setup's results; ``failures`` names the checks it failed."""

    name: str
    frames: int = 0
    model_error: float = np.nan
    exit_status: int | None = None
    wrote: bool = False
    pinleg_s: float = np.nan
    opensim_s: float = np.nan
    opensim_accuracy_s: float = np.nan
    accuracy: float = np.nan
    deg: tuple[float, float, str] = (np.nan, np.nan, "")
    mm: tuple[float, float, str] = (np.nan, np.nan, "")
    early: tuple[float, float, str] = (np.nan, np.nan, "")
    bounds: str = ""
    goal_share: float = np.nan
    goal_ratio: float = np.nan
    failures: list[str] = field(default_factory=list)
    note: str = ""


def ik_setups(folders: list[str]) -> list[Path]:
    """The setup files given, and the InverseKinematicsTool setups under the folders given, sorted."""
    found = []
    for p in map(Path, folders):
        if not p.is_dir():
            found.append(p)
            continue
        for f in sorted(p.rglob("*.xml")):
            with contextlib.suppress(ET.ParseError, OSError):
                root = ET.parse(f).getroot()
                if any(e.tag in TOOL_TAGS for e in (root, *root)):
                    found.append(f)
    return found


def run_pinleg(setup, check: Check) -> None:
    """``pinleg ik SETUP.xml`` in a subprocess: exit status, wall time, whether the .mot was (re)written."""
    out = setup.output_motion_file.path if setup.output_motion_file else None
    before = out.stat().st_mtime_ns if out is not None and out.exists() else -1
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", RUN, "ik", str(setup.source)], capture_output=True, text=True)
    check.pinleg_s = time.perf_counter() - start
    check.exit_status = proc.returncode
    check.wrote = out is not None and out.exists() and out.stat().st_mtime_ns > before
    if proc.returncode != 0:
        lines = (proc.stderr or proc.stdout).strip().splitlines()
        check.note = lines[-1][:160] if lines else ""


def run_opensim(opensim, setup, accuracy: float, folder: Path) -> tuple[Path, float]:
    """OpenSim's tool on the setup at ``accuracy``, its .mot written into ``folder``: (path, wall time s)."""
    tool = opensim.InverseKinematicsTool(str(setup.source))
    tool.set_accuracy(accuracy)
    tool.set_model_file(str(setup.model_file.path))
    out = folder / f"opensim_{accuracy:g}.mot"
    tool.set_output_motion_file(str(out))
    tool.set_report_errors(False)
    tool.set_report_marker_locations(False)
    tool.setResultsDir(str(folder))
    here = os.getcwd()
    start = time.perf_counter()
    try:
        os.chdir(setup.source.parent)
        with quiet_stdout():
            tool.run()
    finally:
        os.chdir(here)
    return out, time.perf_counter() - start


def opensim_markers(opensim, path: Path, q: np.ndarray, names: list[str]) -> np.ndarray:
    """(N, K, 3) the markers ``names`` in ground as OpenSim's own model places them at each row of ``q``
    (every coordinate, model order, SI; coupled ones as the answer gives them)."""
    with quiet_stdout():
        model = opensim.Model(str(path))
        state = model.initSystem()
    coords, marker_set = model.getCoordinateSet(), model.getMarkerSet()
    markers = [marker_set.get(n) for n in names]
    out = np.empty((len(q), len(names), 3))
    for i in range(coords.getSize()):
        coords.get(i).setLocked(state, False)
    for f, row in enumerate(q):
        for i in range(coords.getSize()):
            coords.get(i).setValue(state, float(row[i]), False)
        model.realizePosition(state)
        out[f] = [m.getLocationInGround(state).to_numpy() for m in markers]
    return out


def goals(opensim, model, setup, markers, coordinate_file, q: np.ndarray) -> np.ndarray:
    """Per frame the goal both tools minimise, at configurations ``q`` (N, n) of the setup's frames, the
    markers placed by OpenSim's model."""
    rows = frame_rows(np.asarray(markers.t, dtype=float), _range(setup), str(setup.source))
    names, weights = tracked_markers(model, markers, setup.tasks, str(setup.source))
    index, c, targets = coordinate_targets(model, setup.tasks, np.asarray(markers.t)[rows], coordinate_file)
    measured = np.stack([np.asarray(markers.positions[n], dtype=float)[rows] for n in names], axis=1)
    placed = opensim_markers(opensim, setup.model_file.path, q, names)
    out = np.empty(len(rows))
    for f in range(len(rows)):
        seen = np.all(np.isfinite(measured[f]), axis=1)
        sq = np.sum((placed[f][seen] - measured[f][seen]) ** 2, axis=1)
        marker_goal = 0.5 * np.dot(weights[seen], sq) / weights[seen].sum()
        out[f] = marker_goal + 0.5 * np.dot(c, (q[f][index] - targets[f]) ** 2)
    return out


def _range(setup):
    return None if setup.time_range == (-np.inf, np.inf) else setup.time_range


def _worst(diff: np.ndarray, names: list[str]) -> tuple[float, float, str]:
    """(RMS, largest |diff|, name) of the coordinate with the largest RMS; NaNs when there is none."""
    if diff.shape[1] == 0:
        return (np.nan, np.nan, "")
    rms = np.sqrt(np.mean(diff**2, axis=0))
    k = int(np.argmax(rms))
    return float(rms[k]), float(np.abs(diff).max()), names[k]


def translational(model) -> set[str]:
    """The coordinates that move translation axes only (m): translational ones, and coupled ones driving no
    rotation (gait2392's pelvis_tx, ty, tz). Every other coordinate is an angle (rad)."""
    kinds: dict[str, set[str]] = {}
    for joint in model.joints:
        for axis in joint.axes:
            if axis.coordinate is not None:
                kinds.setdefault(axis.coordinate, set()).add(axis.kind)
    return {
        c.name
        for c in model.coordinates
        if c.motion == "translational" or (c.motion == "coupled" and kinds.get(c.name) == {"T"})
    }


def read_answer(model, path: Path, frames: int | None = None) -> np.ndarray:
    """(N, n) the coordinates of a .mot in model order, SI (its frame count checked against ``frames``)."""
    _, names, values = read_coordinate_file(path, model, str(path))
    if frames is not None and len(values) != frames:
        raise ValueError(f"{path} holds {len(values)} frames, the other answer {frames}")
    return values[:, [names.index(c.name) for c in model.coordinates]]


def differences(model, q: np.ndarray, ref: np.ndarray) -> tuple[tuple[float, float, str], tuple[float, float, str]]:
    """(angles in deg, translations in mm) of ``q - ref``: each the worst coordinate's RMS, largest, name."""
    metres = translational(model)
    names = [c.name for c in model.coordinates]
    linear = np.array([n in metres for n in names], dtype=bool)
    diff = q - ref
    deg = _worst(np.degrees(diff[:, ~linear]), [n for n in names if n not in metres])
    return deg, _worst(1000 * diff[:, linear], [n for n in names if n in metres])


def check_bounds(model, q: np.ndarray) -> str:
    """'' when every clamped coordinate is inside its range and every locked one at its default, else which."""
    bad = []
    for j, c in enumerate(model.coordinates):
        if c.clamped and not c.dependent and (q[:, j].min() < c.range[0] - 1e-12 or q[:, j].max() > c.range[1] + 1e-12):
            bad.append(f"{c.name} out of range")
        if c.locked and np.abs(q[:, j] - c.default).max() > 1e-12:
            bad.append(f"{c.name} not held")
    return ", ".join(bad)


def judge(check: Check) -> None:
    """Fill ``check.failures`` from the limits."""
    f = check.failures
    if check.exit_status != 0:
        f.append(f"exit {check.exit_status}")
    if not check.wrote:
        f.append("no .mot")
    if not check.model_error <= LIMITS["model"]:
        f.append("model")
    for unit, (rms, peak, _) in (("deg", check.deg), ("mm", check.mm)):
        if np.isfinite(rms) and (rms > LIMITS[unit][0] or peak > LIMITS[unit][1]):
            f.append(unit)
    if check.bounds:
        f.append("bounds")
    if not check.goal_share >= LIMITS["goal"]:
        f.append("goal")


def check_setup(opensim, path: Path, configurations: int, seed: int) -> Check:
    """Every check of one setup file."""
    check = Check(str(path))
    try:
        setup = read_setup(path)
        check.accuracy = setup.accuracy
        model, markers, coordinate_file = load_inputs(setup)
    except PinlegError as exc:
        check.note = str(exc)[:160]
        judge(check)
        return check
    row = compare(opensim, setup.model_file.path, configurations, seed)
    check.model_error = max(row.marker_error, row.body_error) if row.status == "agrees" else np.inf
    run_pinleg(setup, check)
    if check.exit_status not in (0, 1) or not check.wrote:
        judge(check)
        return check
    with tempfile.TemporaryDirectory() as tmp:
        converged, check.opensim_s = run_opensim(opensim, setup, 1e-9, Path(tmp))
        at_accuracy, check.opensim_accuracy_s = run_opensim(opensim, setup, setup.accuracy, Path(tmp))
        q = read_answer(model, setup.output_motion_file.path)
        reference = read_answer(model, converged, len(q))
        theirs = read_answer(model, at_accuracy, len(q))
    check.deg, check.mm = differences(model, q, reference)
    check.early = differences(model, theirs, reference)[0]
    check.frames = len(q)
    check.bounds = check_bounds(model, q)
    ours_goal = goals(opensim, model, setup, markers, coordinate_file, q)
    theirs_goal = goals(opensim, model, setup, markers, coordinate_file, theirs)
    check.goal_share = float(np.mean(ours_goal <= theirs_goal * (1 + 1e-9)))
    check.goal_ratio = float(np.max(ours_goal / theirs_goal))
    judge(check)
    return check


HEADER = (
    "| setup | frames | model (m) | `pinleg ik` | its process (s) | OpenSim 1e-9 (s) | OpenSim at accuracy (s) "
    "| angles RMS / max (deg) | translations RMS / max (mm) | OpenSim at accuracy vs 1e-9: angles (deg) | bounds "
    "| goal <= OpenSim's | largest goal ratio | verdict |\n"
    "|---|---:|---:|---|---:|---:|---:|---|---|---|---|---:|---:|---|"
)


def _cell(worst: tuple[float, float, str], digits: int = 4) -> str:
    rms, peak, name = worst
    return f"{rms:.{digits}f} / {peak:.{digits}f} ({name})" if np.isfinite(rms) else "-"


def table_row(check: Check, base: Path | None) -> str:
    """A Markdown row of ``check``, the setup named relative to ``base``."""
    name = check.name if base is None else os.path.relpath(check.name, base)
    run = f"exit {check.exit_status}" + (", .mot written" if check.wrote else ", no .mot")
    share = f"{100 * check.goal_share:.1f} %" if np.isfinite(check.goal_share) else "-"
    ratio = f"{check.goal_ratio:.6f}" if np.isfinite(check.goal_ratio) else "-"
    verdict = "agrees" if not check.failures else "FAILS: " + ", ".join(check.failures)
    if check.note:
        verdict += f" ({check.note})"
    return (
        f"| {name} | {check.frames} | {check.model_error:.1e} | {run} | {check.pinleg_s:.1f} | "
        f"{check.opensim_s:.1f} | {check.opensim_accuracy_s:.1f} ({check.accuracy:g}) | {_cell(check.deg)} | "
        f"{_cell(check.mm)} | {_cell(check.early, 2)} | {check.bounds or 'held'} | {share} | {ratio} | {verdict} |"
    )


def write_region(doc: Path, region: str, text: str) -> None:
    """Replace what lies between the line opening with ``<!-- BEGIN region`` and ``<!-- END region -->`` in
    ``doc`` by ``text`` (the markers kept as they are)."""
    content = doc.read_text()
    begin, end = f"<!-- BEGIN {region} ", f"<!-- END {region} -->"
    if content.count(begin) != 1 or content.count(end) != 1:
        raise SystemExit(f"{doc}: no single {begin}... / {end} region")
    head, rest = content.split(begin, 1)
    opening, rest = rest.split("\n", 1)
    _, tail = rest.split(end, 1)
    doc.write_text(f"{head}{begin}{opening}\n{text}\n{end}{tail}")


def common_base(paths: list[str]) -> Path | None:
    """The folder the rows name setups from: the one folder given, or the common folder of the files given."""
    if len(paths) == 1 and Path(paths[0]).is_dir():
        return Path(paths[0])
    folders = [str(Path(p).resolve().parent) for p in paths]
    return Path(os.path.commonpath(folders)) if folders else None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="+", help="folders holding IK setups (searched recursively), or setup files")
    parser.add_argument("--configurations", type=int, default=10, help="random configurations of the model check")
    parser.add_argument("--seed", type=int, default=0, help="seed of the model check's configurations (0)")
    parser.add_argument("--doc", type=Path, help="a Markdown file to write the table into (with --region)")
    parser.add_argument("--region", default="pipelines", help="the marked region of --doc (pipelines)")
    args = parser.parse_args(argv)
    import opensim

    opensim.Logger.setLevelString("error")
    opensim.Logger.removeFileSink()
    base = common_base(args.paths)
    rows = [HEADER]
    print(HEADER, flush=True)
    failed = False
    for path in ik_setups(args.paths):
        check = check_setup(opensim, path, args.configurations, args.seed)
        failed |= bool(check.failures)
        rows.append(table_row(check, base))
        print(rows[-1], flush=True)
    if args.doc is not None:
        write_region(args.doc, args.region, "\n".join(rows))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
