"""The paper's comparison, end to end: every IK method on the Table 3 trajectory, Table 5 beside ours, the
figures, joint files and animations (``pinleg reproduce --out DIR``, ``scripts/reproduce_paper.py``).

For each method a solver is made once (the network trains or loads here; that is ``training_time_s``), the
trajectory is solved once with :func:`pinleg.solve_trajectory` (warm start: each sample starts from the previous
answer) — that run gives the joint angles and errors and warms the caches — then solved ``repeats`` more times and
``time_s`` is the median wall time of those timed runs (the solve loop only, set-up excluded). With
``repeats=None`` a method gets 5 timed runs if its warm-up run took under 2 s, otherwise as many as fit in about
10 s (at least 1): see :func:`auto_repeats`.

Metrics per method: RMSE and maximum of the tip error |FK(q_k) - p_k| (m, the solvers' honest verdict), the
comfort index of eq. 55 (:func:`pinleg.comfort_index`) and its three terms, the share of samples inside the joint
limits, and the range of each joint reached (deg). JSON has no Infinity or NaN: an infinite value is written as the
string ``"inf"`` (the comfort index of a trajectory that touches a limit, as the paper's CCD row), an undefined one
as ``null``.

Output (``DIR``): ``results.json``, ``table5.md`` (with the realism table of :mod:`pinleg.analysis.realism`, also in
``realism.md``), ``figures/`` (PNG, with ``figures/README.md`` naming the paper's
figure for each file), ``joints/NAME.csv`` (rad) and ``joints/NAME.mot`` (OpenSim, deg), ``animations/NAME.html``
(meshcat). The run is built in a temporary sibling folder and swapped in by renames at the end, so ``DIR`` holds
either the previous complete run or the new complete run, never a mixture; an interrupted run leaves ``DIR``
untouched and removes its temporary folder.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import platform
import shutil
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from .. import _interrupt as interrupt
from .._checks import is_count
from .._progress import Ticker as _ticker
from .._progress import tqdm_bar as _tqdm
from ..analysis import realism
from ..analysis.comfort import comfort_index
from ..analysis.workspace import PAPER_WORKSPACE_SAMPLES, sample_workspace
from ..errors import OptionError
from ..io import jointfiles
from ..io.atomic import umask, write_atomic
from ..model.leg import Leg
from ..motion.trajectory import PAPER_SAMPLES, paper_trajectory
from ..solvers import make_solver, solve_trajectory, solver_class
from ..solvers.precompile import precompile, start_helper
from ..viz import plots
from .reproduce_docs import num, share

#: Table 5 of the paper: computational time (s), RMSE (units not stated, docs/paper-errata.md) and I_c ("-" = infinite).
PAPER_TABLE5: dict[str, dict[str, Any]] = {
    "ccd": {"time_s": 0.006101, "rmse": 0.0982, "comfort_index": "inf"},
    "mppi": {"time_s": 2.777852, "rmse": 0.0603, "comfort_index": 1.1530},
    "lmdls": {"time_s": 2.051712, "rmse": 0.0299, "comfort_index": 1.1551},
    "optimization": {"time_s": 0.0363921, "rmse": 9.0951e-6, "comfort_index": 1.1514},
    "moga": {"time_s": 0.5939144, "rmse": 1.3407e-4, "comfort_index": 1.1577},
    "nn": {"time_s": 0.0082538, "rmse": 9.7244e-7, "comfort_index": 1.0256},
}
#: The paper's name for each method (Table 5).
PAPER_NAMES = {
    "ccd": "CCD",
    "mppi": "MPPI",
    "lmdls": "LMDLS",
    "optimization": "Optimization",
    "moga": "MOOGA",
    "nn": "NN",
}
#: Joint ranges reached (deg; hip, knee, ankle) quoted in the captions of the paper's joint figures. These are
#: ranges reached by each method, not joint limits (docs/paper-errata.md).
PAPER_RANGES_DEG = {
    "ccd": ((0, 120), (0, 117), (51, 126)),
    "mppi": ((42, 63), (79, 102), (61, 109)),
    "lmdls": ((18, 43), (61, 79), (87, 118)),
    "optimization": ((18, 61), (52, 101), (103, 120)),
    "moga": ((16, 68), (20, 105), (84, 120)),
    "nn": ((15, 59), (48, 95), (89, 104)),
}
#: The paper's figure labels: (joint angles, position error) per method; fig. 11 is the workspace/trajectory.
PAPER_FIGURES = {
    "ccd": (52, 53),
    "mppi": (303, 28),
    "lmdls": (18, 41),
    "optimization": (20, 19),
    "moga": (21, 22),
    "nn": (26, 25),
}
#: Extra rows of Table 5: a method run again under another name with other options. ``lmdls`` runs with its
#: default null-space comfort motion; ``lmdls-plain`` is the paper's iteration without it (null_gain 0).
VARIANTS = {"lmdls": {"lmdls-plain": {"null_gain": 0.0}}}
#: Timed runs per method when ``repeats`` is None (see :func:`auto_repeats`).
MAX_REPEATS, FAST_S, TIME_BUDGET_S = 5, 2.0, 10.0
#: Stem of the animation holding every method (``animations/all_methods.html``).
ALL_METHODS_ANIMATION = "all_methods"


def auto_repeats(warmup_s: float) -> int:
    """Timed runs for a method whose warm-up run took ``warmup_s``: 5 under 2 s, else as many as fit in ~10 s
    (at least 1, at most 5)."""
    if warmup_s < FAST_S:
        return MAX_REPEATS
    return int(max(1, min(MAX_REPEATS, TIME_BUDGET_S // max(warmup_s, 1e-9))))


def json_number(v):
    """A float for JSON: ``"inf"``/``"-inf"`` for infinities, None for NaN or None."""
    if v is None:
        return None
    v = float(v)
    if math.isnan(v):
        return None
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


def _check_methods(names) -> list[str]:
    from .. import METHODS

    if names is None:
        return list(METHODS)
    if isinstance(names, str):
        names = [n.strip() for n in names.split(",")] if names.strip() else []
        if "" in names:
            raise OptionError(f"--methods {','.join(names)!r} has an empty item (two commas, or one at an end)")
    names = list(dict.fromkeys(names))
    if not names:
        raise OptionError("no method given")
    for n in names:
        solver_class(n)  # OptionError naming the methods when unknown
    return names


def _check_out(out) -> Path:
    out = Path(out).expanduser()
    if out.exists() and not out.is_dir():
        raise OptionError(f"--out {out} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / "results.json").is_file():
        raise OptionError(
            f"--out {out} is a non-empty folder without results.json (not an earlier pinleg run): "
            "refusing to replace it"
        )
    parent = out.absolute().parent
    if parent.exists() and not parent.is_dir():
        raise OptionError(f"--out {out}: {parent} is not a folder")
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OptionError(f"--out {out}: cannot create {parent}: {exc.strerror or exc}") from None
    if not os.access(parent, os.W_OK):
        raise OptionError(f"--out {out}: {parent} is not writable")
    return out.absolute()


def _options_for(method: str, seed: int) -> dict:
    """The run's seed for the methods that draw at random."""
    return {"seed": seed} if "seed" in solver_class(method).defaults else {}


def run_method(
    leg: Leg,
    method: str,
    traj,
    seed: int = 0,
    repeats: int | None = None,
    progress: bool = False,
    options: dict | None = None,
) -> dict:
    """Solve ``traj`` with one method and measure it; returns the metrics of results.json plus ``"_q"`` and
    ``"_error"`` (arrays) for the files."""
    opts = {**_options_for(method, seed), **(options or {})}
    t0 = time.perf_counter()
    with _ticker(
        f"{method}: set-up (the network trains on its first run, then loads from its cache)"
        if method.startswith("nn")
        else f"{method}: set-up",
        progress,
    ):
        solver = make_solver(leg, method, **opts)
    setup_wall = time.perf_counter() - t0
    # the network reports its fitting time apart from loading; other methods have no training
    training = float(getattr(solver, "training_time_s", 0.0) or 0.0)
    res = _warmup(leg, solver, traj, method, progress)  # the answer, and the warm-up run
    n = auto_repeats(res.time_s) if repeats is None else int(repeats)
    times = [
        solve_trajectory(leg, traj.position, solver=solver).time_s
        for _ in _tqdm(range(n), desc=f"{method}: timed runs", unit="run", leave=False, disable=not progress)
    ]
    q, err = np.asarray(res.q, dtype=float), np.asarray(res.error, dtype=float)
    ci = comfort_index(leg, q, traj.t)
    time_s = float(np.median(times)) if times else float(res.time_s)
    ranges = np.degrees(np.column_stack([q.min(axis=0), q.max(axis=0)]))
    paper = None
    if method in PAPER_TABLE5:
        paper = {
            **PAPER_TABLE5[method],
            "name": PAPER_NAMES[method],
            "joint_range_deg": [list(r) for r in PAPER_RANGES_DEG[method]],
            "figures": {"joints": PAPER_FIGURES[method][0], "error": PAPER_FIGURES[method][1]},
        }
    return {
        "time_s": time_s,
        "time_per_sample_s": time_s / len(traj),
        "time_runs_s": [float(v) for v in times],
        "warmup_time_s": float(res.time_s),
        "repeats": n,
        "training_time_s": training,
        "trained": bool(getattr(solver, "trained", False)),
        "setup_time_s": float(res.setup_time_s),
        "setup_wall_s": setup_wall,
        "rmse_m": json_number(np.sqrt(np.mean(err**2))),
        "max_error_m": json_number(np.max(err)),
        "success_fraction": float(np.mean(res.success)),
        "tol_m": float(solver.tol),
        "mean_iterations": float(np.mean(res.iterations)),
        "comfort_index": json_number(ci.value),
        "comfort_terms": {
            "energy": json_number(ci.energy),
            "com": json_number(ci.com),
            "barrier": json_number(ci.barrier),
        },
        "within_limits_fraction": float(np.mean(leg.within_limits(q))),
        "in_comfort_fraction": float(np.mean(np.all((q >= leg.comfort_lower) & (q <= leg.comfort_upper), axis=1))),
        "joint_range_deg": ranges.tolist(),
        "reasons": _count(res.reasons),
        "options": {
            k: (v if isinstance(v, (int, float, str, bool)) or v is None else repr(v))
            for k, v in solver.options.as_dict().items()
        },
        "network_report": _jsonable(getattr(solver, "report", None)),
        "paper": paper,
        "_q": q,
        "_error": err,
    }


def _warmup(leg, solver, traj, method, progress):
    """The first solve of the trajectory; with ``progress``, its progress (a bar, or plain lines off a terminal)."""
    return solve_trajectory(leg, traj.position, solver=solver, progress=progress)


def _jsonable(obj):
    """``obj`` if it is strict JSON (no NaN/Infinity), else None."""
    if obj is None:
        return None
    try:
        return json.loads(json.dumps(obj, allow_nan=False))
    except (TypeError, ValueError):
        return None


def _count(reasons) -> dict:
    return dict(Counter(map(str, reasons)))


def _machine() -> dict:
    import pinocchio

    return {
        "date": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
        "platform": platform.platform(),
        "processor": cpu_name(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "pinocchio": pinocchio.__version__,
        "numpy": np.__version__,
    }


def cpu_name() -> str:
    """The processor's model name (/proc/cpuinfo on Linux, else the platform's word for it)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def _check_settings(samples, seed, repeats, workspace_samples) -> None:
    """An :class:`OptionError` for a run setting out of range."""
    if not is_count(samples, 10):
        raise OptionError(f"samples must be an integer >= 10 (the comfort index needs jerk), got {samples!r}")
    if not is_count(seed, 0):
        raise OptionError(f"seed must be a non-negative integer, got {seed!r}")
    if repeats is not None and not is_count(repeats, 1):
        raise OptionError(f"repeats must be an integer >= 1, got {repeats!r}")
    if not is_count(workspace_samples, 1):
        raise OptionError(f"workspace_samples must be a positive integer, got {workspace_samples!r}")


def _run_methods(leg, names, traj, seed, repeats, progress, options, steps) -> dict:
    """:func:`run_method` for each method and its :data:`VARIANTS`, in order; each one's wall time into
    ``steps``."""
    results = {}
    bar = _tqdm(names, desc="pinleg reproduce", unit="method", disable=not progress)
    for name in bar:
        bar.set_postfix_str(name)
        runs = {name: options.get(name)}
        runs.update({label: {**(options.get(name) or {}), **extra} for label, extra in VARIANTS.get(name, {}).items()})
        for label, opts in runs.items():
            t0 = time.perf_counter()
            results[label] = run_method(leg, name, traj, seed=seed, repeats=repeats, progress=progress, options=opts)
            steps[label] = time.perf_counter() - t0
    bar.close()
    return results


def run(
    out,
    samples: int = PAPER_SAMPLES,
    seed: int = 0,
    methods=None,
    repeats: int | None = None,
    progress: bool = True,
    workspace_samples: int = PAPER_WORKSPACE_SAMPLES,
    animations: bool = True,
    leg: Leg | None = None,
    options: dict | None = None,
) -> dict:
    """Run the comparison into ``out`` (replacing an earlier run there) and return the results.json content.

    ``methods``: names or a comma-separated string (None: every method of :data:`pinleg.METHODS`);
    ``repeats``: timed runs per method (None: :func:`auto_repeats`); ``options``: per-method solver options,
    ``{method: {option: value}}``; ``progress``: tqdm bars on stderr."""
    _check_settings(samples, seed, repeats, workspace_samples)
    names = _check_methods(methods)
    options = options or {}
    unknown = set(options) - set(names)
    if unknown:
        raise OptionError(f"options given for methods not run: {sorted(unknown)}")
    out = _check_out(out)
    traj = paper_trajectory(int(samples))

    helper = None
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    try:
        steps: dict[str, float] = {}
        # the helper starts first: it compiles its share while this process builds the leg (its kinematics)
        jobs = {n: {**_options_for(n, seed), **(options.get(n) or {})} for n in names}  # each method's options
        helper = start_helper(names, jobs) if leg is None and (os.cpu_count() or 1) > 1 else None
        leg = leg or Leg.from_urdf()
        with _ticker("compiling kernels (numba, first use on this machine)", progress):
            steps["_compile"] = precompile(names, helper)
        background = _wait_for_networks(helper, steps, progress)
        results = _run_methods(leg, names, traj, seed, repeats, progress, options, steps)
        for name, fit_s in background.items():  # networks trained by the child: their fitting time is theirs
            if fit_s > 0 and name in results:
                results[name].update(training_time_s=fit_s, trained=True)
        t0 = time.perf_counter()
        doc = _document(leg, traj, results, seed, repeats, samples)
        if "nn" in names:
            doc["network_variants"] = network_variants(leg, traj, seed, options.get("nn"))
        _write_numbers(tmp, doc)
        _write_joints(tmp, leg, traj, results)
        steps["_files"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        _write_figures(tmp, leg, traj, results, seed, workspace_samples, progress)
        steps["_figures"] = time.perf_counter() - t0
        t0 = time.perf_counter()  # realism: each method on recorded gait, beside Table 5 (pinleg.analysis.realism)
        real = realism.write_outputs(tmp, leg, names, jobs)
        doc["realism"] = real.numbers
        write_atomic(tmp / "table5.md", table_markdown(doc) + "\n" + real.markdown)
        steps["_realism"] = time.perf_counter() - t0
        if animations:
            t0 = time.perf_counter()
            _write_animations(tmp, leg, traj, results, progress)
            steps["_animations"] = time.perf_counter() - t0
        doc["step_times_s"] = steps
        write_atomic(tmp / "results.json", json.dumps(doc, indent=1, allow_nan=False) + "\n")
        _swap(tmp, out)
    except BaseException:
        with interrupt.ignoring():  # a second Ctrl-C does not leave the temporary folder behind
            if helper is not None:
                helper.kill()
            shutil.rmtree(tmp, ignore_errors=True)
        raise
    return doc


def _wait_for_networks(helper, steps: dict, progress: bool) -> dict[str, float]:
    """Wait for the helper process to end; with networks to train there, that wait (the training not hidden
    behind compiling) is the step ``_networks``. The networks' fitting times by method."""
    if helper is None:
        return {}
    if not helper.train:
        return helper.training_times()
    t0 = time.perf_counter()
    with _ticker("training the networks (second process)", progress):
        times = helper.training_times()
    steps["_networks"] = time.perf_counter() - t0
    return times


def network_variants(leg: Leg, traj, seed: int = 0, options: dict | None = None) -> dict:
    """The paper's network trained on each training set (``uniform``: the paper's; ``analytical``: one answer per
    target), with what each reaches: the held-out test errors of its training report and the tip error on the
    paper trajectory. The networks load from the cache when ``nn`` and ``nn+lmdls`` have trained them."""
    from ..solvers.nn import TRAININGS

    out = {}
    for training in TRAININGS:
        solver = make_solver(leg, "nn", **{"seed": seed, **(options or {}), "training": training})
        res = solver.solve_many(traj.position)
        err = np.asarray(res.error, dtype=float)
        out[training] = {
            "paper_rmse_m": json_number(np.sqrt(np.mean(err**2))),
            "paper_max_error_m": json_number(np.max(err)),
            "paper_success_fraction": float(np.mean(res.success)),
            "training_time_s": float(getattr(solver, "training_time_s", 0.0)),
            "report": _jsonable(getattr(solver, "report", None)),
        }
    return out


def _document(leg, traj, results, seed, repeats, samples) -> dict:
    return {
        "pinleg": "reproduce",
        "machine": _machine(),
        "settings": {
            "samples": int(samples),
            "seed": int(seed),
            "repeats": repeats if repeats is None else int(repeats),
            "repeats_rule": "median of timed runs after one warm-up run; repeats=null: 5 runs if the "
            "warm-up took < 2 s, else as many as fit in ~10 s (>= 1)",
            "leg": str(leg.urdf_path) if leg.urdf_path else None,
            "joint_names": leg.joint_names,
            "lower_deg": np.degrees(leg.lower).tolist(),
            "upper_deg": np.degrees(leg.upper).tolist(),
            "comfort_lower_deg": np.degrees(leg.comfort_lower).tolist(),
            "comfort_upper_deg": np.degrees(leg.comfort_upper).tolist(),
        },
        "trajectory": {
            "samples": len(traj),
            "duration_s": traj.duration,
            "t": traj.t.tolist(),
            "target": traj.position.tolist(),
        },
        "methods": {n: {k: v for k, v in r.items() if not k.startswith("_")} for n, r in results.items()},
    }


def _write_numbers(tmp: Path, doc: dict):
    write_atomic(tmp / "results.json", json.dumps(doc, indent=1, allow_nan=False) + "\n")
    write_atomic(tmp / "table5.md", table_markdown(doc))


def _write_joints(tmp: Path, leg, traj, results):
    for name, r in results.items():
        stem = jointfiles.safe_name(name)
        jointfiles.write_csv(tmp / "joints" / f"{stem}.csv", traj.t, r["_q"], leg.joint_names)
        jointfiles.write_mot(tmp / "joints" / f"{stem}.mot", traj.t, r["_q"], leg.joint_names, name=f"pinleg_{stem}")


def figure_names(method: str) -> tuple[str, str]:
    """File names of a method's joint-angle and position-error figures."""
    stem = jointfiles.safe_name(method)
    return f"{stem}_joints.png", f"{stem}_error.png"


def _write_figures(tmp: Path, leg, traj, results, seed, workspace_samples, progress):
    fig_dir = tmp / "figures"
    todo = [("workspace", None)] + [(n, r) for n, r in results.items()] + [("comparison", None)]
    bar = _tqdm(todo, desc="figures", unit="fig", disable=not progress, leave=False)
    for name, r in bar:
        if name == "workspace" and r is None:
            ws = sample_workspace(leg, int(workspace_samples), seed=seed)
            plots.workspace_figure(
                ws.points,
                traj.position,
                fig_dir / "workspace_trajectory.png",
                title="Workspace of the leg and the foot trajectory (paper fig. 11)",
                path_label="trajectory (Table 3)",
            )
        elif name == "comparison" and r is None:
            ns = list(results)
            plots.comparison_figure(
                ns,
                [results[n]["time_s"] for n in ns],
                [_as_float(results[n]["rmse_m"]) for n in ns],
                [_as_float(results[n]["comfort_index"]) for n in ns],
                fig_dir / "comparison.png",
                paper=PAPER_TABLE5,
                title="IK methods on the paper trajectory: pinleg and the paper's Table 5",
            )
            plots.joints_overlay_figure(
                leg,
                traj.t,
                {n: results[n]["_q"] for n in ns},
                fig_dir / "joints_all_methods.png",
                title="Joint angles of every method on the paper trajectory",
            )
        else:
            jf, ef = figure_names(name)
            label = PAPER_NAMES.get(name, name)
            figs = PAPER_FIGURES.get(name)
            jt = f"{label}: joint angles" + (f" (paper fig. {figs[0]})" if figs else "")
            et = f"{label}: position error" + (f" (paper fig. {figs[1]})" if figs else "")
            plots.joints_figure(
                leg, traj.t, r["_q"], fig_dir / jf, title=jt, reached_paper_deg=PAPER_RANGES_DEG.get(name)
            )
            plots.error_figure(traj.t, r["_error"], fig_dir / ef, title=et, tol=r["tol_m"])
    write_atomic(fig_dir / "README.md", figures_readme(list(results)))


def _write_animations(tmp: Path, leg, traj, results, progress):
    from .. import viz

    todo = list(results.items()) + ([(ALL_METHODS_ANIMATION, None)] if len(results) > 1 else [])
    bar = _tqdm(todo, desc="animations", unit="html", disable=not progress, leave=False)
    for name, r in bar:
        if r is None:  # every method at once, as coloured ghosts of one leg
            q_by_name = {n: v["_q"] for n, v in results.items()}
            title = "All IK methods on the paper trajectory"
        else:
            q_by_name = {name: r["_q"]}
            title = f"{PAPER_NAMES.get(name, name)} on the paper trajectory (Table 3)"
        viz.save_animation_html(
            leg,
            traj.t,
            q_by_name,
            tmp / "animations" / f"{jointfiles.safe_name(name)}.html",
            targets=traj.position,
            title=title,
        )


def _publish_modes(tmp: Path):
    """mkdtemp creates a private (0700) folder: give the run the usual mode under the umask. Its files already
    have theirs (:func:`pinleg.io.atomic.write_atomic`), as do the subfolders (``Path.mkdir``)."""
    os.chmod(tmp, 0o777 & ~umask())


def _swap(tmp: Path, out: Path):
    """Put the finished folder ``tmp`` at ``out`` by renames; an earlier run at ``out`` is removed after."""
    _publish_modes(tmp)
    interrupt.check()
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        old.rmdir()
        os.replace(out, old)
    try:
        os.replace(tmp, out)
    except BaseException:
        if old is not None and not out.exists():
            os.replace(old, out)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _as_float(v):
    return None if v is None else float(v)  # float("inf") for the JSON-safe "inf"


# ------------------------------------------------------------------------------------------------- text
def table_markdown(doc: dict) -> str:
    """``table5.md``: the paper's Table 5 beside ours, the joint ranges beside the captions', comfort terms."""
    m = doc["methods"]
    s = doc["settings"]
    mach = doc["machine"]
    lines = [
        "# Table 5, reproduced",
        "",
        f"pinleg on the paper trajectory (Table 3), {doc['trajectory']['samples']} samples over "
        f"{doc['trajectory']['duration_s']:g} s, warm-started; seed {s['seed']}.  ",
        f"Machine: {mach['processor']}, {mach['cpus']} CPUs, {mach['platform']}, Python {mach['python']}, "
        f"Pinocchio {mach['pinocchio']}; {mach['date']}.",
        "",
        "Time: median wall time of the whole trajectory over the timed runs (after one warm-up run), set-up and "
        "training excluded. The paper's RMSE has no stated unit (docs/paper-errata.md); ours is in m and mm. "
        "∞: the comfort index is infinite (a joint touches a limit); —: not in the paper.",
        "",
        "| Method | time (ms) | paper time (ms) | runs | training (s) | RMSE (m) | RMSE (mm) | paper RMSE | "
        "max error (mm) | success | I_c | paper I_c | within limits |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for n, r in m.items():
        p = r.get("paper") or {}
        label = n + (f" ({p['name']})" if p.get("name") and p["name"].lower() != n else "")
        lines.append(
            f"| {label} | {num(r['time_s'], '.3f', 1e3)} | {num(p.get('time_s'), '.3f', 1e3)} | {r['repeats']} | "
            f"{num(r['training_time_s'], '.2f')} | {num(r['rmse_m'], '.3e')} | {num(r['rmse_m'], '.3g', 1e3)} | "
            f"{num(p.get('rmse'), '.5g')} | {num(r['max_error_m'], '.3g', 1e3)} | "
            f"{share(r['success_fraction'])} | {num(r['comfort_index'], '.4f')} | "
            f"{num(p.get('comfort_index'), '.4f')} | {share(r['within_limits_fraction'])} |"
        )
    names = s["joint_names"]
    lines += [
        "",
        "## Comfort index terms (eq. 55)",
        "",
        "| Method | I_c | energy (xi sum abs jerk) | mu D_CoM | beta barrier | samples in comfort zones |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for n, r in m.items():
        c = r["comfort_terms"]
        lines.append(
            f"| {n} | {num(r['comfort_index'], '.4f')} | {num(c['energy'], '.4f')} | "
            f"{num(c['com'], '.4f')} | {num(c['barrier'], '.4f')} | "
            f"{share(r['in_comfort_fraction'])} |"
        )
    lines += [
        "",
        "## Joint ranges reached (deg)",
        "",
        "Ours beside the ranges quoted in the captions of the paper's joint figures (ranges reached, not "
        "limits). Limits: "
        + ", ".join(f"{j} {lo:g} to {hi:g}" for j, lo, hi in zip(names, s["lower_deg"], s["upper_deg"]))
        + ".",
        "",
        "| Method | " + " | ".join(f"{j} ours | {j} paper" for j in names) + " | figures (paper) |",
        "|---|" + "---:|---:|" * len(names) + "---|",
    ]
    for n, r in m.items():
        p = r.get("paper") or {}
        pr = p.get("joint_range_deg")
        cells = []
        for i in range(len(names)):
            lo, hi = r["joint_range_deg"][i]
            cells.append(f"{lo:.0f} to {hi:.0f}")
            cells.append(f"{pr[i][0]:g} to {pr[i][1]:g}" if pr else "—")
        jf, ef = figure_names(n)
        figs = p.get("figures")
        ref = f"figs. {figs['joints']}, {figs['error']}" if figs else "—"
        lines.append(f"| {n} | " + " | ".join(cells) + f" | `{jf}`, `{ef}` ({ref}) |")
    variants = doc.get("network_variants")
    if variants:
        lines += [
            "",
            "## The network on two training sets",
            "",
            "`uniform`: the paper's (uniformly drawn angles; the redundant leg reaches each target with many "
            "postures, which the network averages). `analytical`: each target's comfort-resolved analytical "
            "answer (one answer per target). Test: the held-out 15 % of the workspace samples.",
            "",
            "| training set | test tip RMSE (mm) | test angle RMSE (deg) | paper path RMSE (mm) | "
            "paper path max error (mm) |",
            "|---|---:|---:|---:|---:|",
        ]
        for training, v in variants.items():
            rep = v.get("report") or {}
            angle = rep.get("test_angle_rmse_rad")
            lines.append(
                f"| {training} | {num(rep.get('test_tip_rmse_m'), '.3g', 1e3)} | "
                f"{num(None if angle is None else np.degrees(angle), '.3g')} | "
                f"{num(v['paper_rmse_m'], '.3g', 1e3)} | {num(v['paper_max_error_m'], '.3g', 1e3)} |"
            )
    lines += [
        "",
        'Files: `results.json` (all numbers; `"inf"` for an infinite value, `null` for an undefined one), '
        "`figures/` (see its README.md), `joints/NAME.csv` (rad), `joints/NAME.mot` (OpenSim, deg), "
        "`animations/NAME.html` (and `animations/all_methods.html`: every method as coloured ghosts).",
        "",
    ]
    return "\n".join(lines)


def figures_readme(names) -> str:
    lines = [
        "# Figures",
        "",
        "| File | What | Paper figure |",
        "|---|---|---|",
        "| `workspace_trajectory.png` | Monte Carlo workspace (eq. 2) with the Table 3 trajectory | fig. 11 |",
    ]
    for n in names:
        jf, ef = figure_names(n)
        figs = PAPER_FIGURES.get(n)
        label = PAPER_NAMES.get(n, n)
        lines.append(
            f"| `{jf}` | {label}: joint angles against time, limits and comfort zones shaded, the paper's "
            f"reached range dashed | {'fig. ' + str(figs[0]) if figs else '— (not in the paper)'} |"
        )
        lines.append(
            f"| `{ef}` | {label}: tip position error against time (log scale) | "
            f"{'fig. ' + str(figs[1]) if figs else '— (not in the paper)'} |"
        )
    lines += [
        "| `comparison.png` | time, RMSE and comfort index of every method beside Table 5 | Table 5 |",
        "| `joints_all_methods.png` | every method's joint angles overlaid | — |",
        "| `realism.png` | every method's hip, knee and ankle over a recorded gait cycle against the recording | — |",
        "",
    ]
    return "\n".join(lines)


__all__ = ["run", "run_method", "table_markdown", "PAPER_TABLE5", "PAPER_RANGES_DEG", "PAPER_FIGURES", "auto_repeats"]
