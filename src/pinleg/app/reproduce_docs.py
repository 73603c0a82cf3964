"""The measured parts of docs/results.md, docs/methods.md and docs/methods-learned.md, written from one reproduce run
(``pinleg reproduce --out DIR --docs docs``), so that the numbers in the docs are the numbers of a run.

Each part is a marked region of its file, ``<!-- BEGIN name ... -->`` to ``<!-- END name -->``; only the regions
are rewritten (:func:`pinleg.io.atomic.rewrite_regions`), the prose around them is written by hand. ``doc`` is the
content of a run's ``results.json`` (:func:`pinleg.app.reproduce.run`).

- docs/results.md: ``reproduce-run`` (command, machine, load), ``reproduce-steps`` (wall time per step),
  ``reproduce-table5`` (Table 5 beside the paper's), ``reproduce-comfort`` (the terms of eq. 55),
  ``reproduce-ranges`` (joint ranges beside the paper's captions), ``reproduce-network`` (the network on its
  two training sets), ``reproduce-realism`` (each method's RMS deviation from recorded gait, over the cycles);
- docs/methods.md: ``reproduce-methods`` (every method on the paper path);
- docs/methods-learned.md: ``reproduce-nn`` (the networks' training reports);
- docs/figures/: the run's figures that the docs show (``comparison.png``, ``realism.png``), copied from the run.

Shares are printed with one decimal unless they are exactly 0 or 100 % (499 of 501 is 99.6 %, not 100 %).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..errors import OptionError
from ..io.atomic import replace_regions, rewrite_regions

#: The regions of each file, by file name inside the docs folder.
REGIONS = {"results.md": ("reproduce-run", "reproduce-steps", "reproduce-table5", "reproduce-comfort",
                          "reproduce-ranges", "reproduce-network", "reproduce-realism"),
           "methods.md": ("reproduce-methods",), "methods-learned.md": ("reproduce-nn",)}
#: Labels of the run's steps that are not methods (``step_times_s`` keys starting with "_").
STEP_LABELS = {"_compile": "compiling the kernels (numba; loads from its disk cache after the first run)",
               "_networks": "waiting for the networks trained in a second process meanwhile",
               "_realism": "realism: every method on recorded gait",
               "_files": "network on both training sets, joint files, results.json, table5.md",
               "_figures": "figures", "_animations": "animations"}


def share(x: float | None) -> str:
    """A fraction as a percentage: "100 %" and "0 %" only when exact, else one decimal."""
    if x is None:
        return "—"
    return f"{100 * x:.0f} %" if x in (0.0, 1.0) else f"{100 * x:.1f} %"


def num(v, spec: str = ".3g", scale: float = 1.0) -> str:
    """A number of results.json ("inf" and infinities as ∞, None as —)."""
    if v is None:
        return "—"
    if isinstance(v, str):
        return "∞" if v == "inf" else v
    v = float(v) * scale
    return "∞" if math.isinf(v) else format(v, spec)


def _table(headers: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|---|" + "---:|" * (len(headers) - 1)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


def _label(name: str, r: dict) -> str:
    paper = (r.get("paper") or {}).get("name")
    return f"{name} ({paper})" if paper and paper.lower() != name else name


# ------------------------------------------------------------------------------------------------ results.md
def run_region(doc: dict, command: str) -> str:
    m, s = doc["machine"], doc["settings"]
    trained = [n for n, r in doc["methods"].items() if r.get("trained")]
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "not known"
    return "\n".join([
        "```", command, "```", "",
        f"- Machine: {m['processor']}, {m['cpus']} CPUs, {m['platform']}, Python {m['python']}, "
        f"Pinocchio {m['pinocchio']}, numpy {m['numpy']}; run stamped {m['date']}.",
        f"- Load average just after the run (1, 5, 15 min): {load}.",
        f"- {s['samples']} samples, seed {s['seed']}; networks trained in this run: "
        f"{', '.join(trained) if trained else 'none (loaded from the cache)'}."])


def steps_region(doc: dict) -> str:
    steps = doc.get("step_times_s", {})
    rows = []
    for key, seconds in steps.items():
        r = doc["methods"].get(key)
        if r is None:
            label = STEP_LABELS.get(key, key.lstrip("_"))
        else:
            train = f", training {r['training_time_s']:.1f} s" if r.get("trained") else ""
            runs = "1 timed run" if r["repeats"] == 1 else f"{r['repeats']} timed runs"
            label = f"{key} (set-up, warm-up and {runs}{train})"
        rows.append([label, f"{seconds:.2f}"])
    rows.append(["**sum of the steps**", f"**{sum(steps.values()):.1f}**"])
    return _table(["step", "wall time (s)"], rows)


def table5_region(doc: dict) -> str:
    rows, missed = [], []
    n = doc["trajectory"]["samples"]
    for name, r in doc["methods"].items():
        p = r.get("paper") or {}
        rows.append([_label(name, r), num(r["time_s"], ".4g", 1e3), str(r["repeats"]),
                     num(p.get("time_s"), ".4g", 1e3), num(r["rmse_m"], ".1e"), num(p.get("rmse"), ".5g"),
                     num(r["max_error_m"], ".1e"), share(r["success_fraction"]), num(r["comfort_index"], ".4g"),
                     num(p.get("comfort_index"), ".4f"), share(r["within_limits_fraction"])])
        if r["success_fraction"] < 1.0:
            missed.append(f"{name} {round((1 - r['success_fraction']) * n)} of {n}")
    headers = ["Method", "time (ms)", "runs", "paper (ms)", "RMSE (m)", "paper RMSE", "max error (m)", "success",
               "I_c", "paper I_c", "within limits"]
    tail = ("Samples outside the method's own tolerance: " + "; ".join(missed) + ".") if missed else \
        "Every sample of every method is within its own tolerance."
    return _table(headers, rows) + "\n\n" + tail


def comfort_region(doc: dict) -> str:
    rows = [[name, num(r["comfort_index"], ".4g"), num(r["comfort_terms"]["energy"], ".4g"),
             num(r["comfort_terms"]["com"], ".4g"), num(r["comfort_terms"]["barrier"], ".4g"),
             share(r["in_comfort_fraction"])] for name, r in doc["methods"].items()]
    return _table(["Method", "I_c", "energy (xi mean sum abs jerk)", "mu D_CoM", "beta barrier",
                   "samples in the comfort zones"], rows)


def ranges_region(doc: dict) -> str:
    joints = doc["settings"]["joint_names"]
    rows = []
    for name, r in doc["methods"].items():
        paper = (r.get("paper") or {}).get("joint_range_deg")
        cells = [name]
        for i, (lo, hi) in enumerate(r["joint_range_deg"]):
            cells += [f"{lo:.0f} to {hi:.0f}", f"{paper[i][0]:g} to {paper[i][1]:g}" if paper else "—"]
        rows.append(cells)
    return _table(["Method"] + [f"{j} {who}" for j in joints for who in ("ours", "paper")], rows)


def network_region(doc: dict) -> str:
    variants = doc.get("network_variants") or {}
    rows = []
    for training, v in variants.items():
        rep = v.get("report") or {}
        angle = rep.get("test_angle_rmse_rad")
        rows.append([training, num(rep.get("test_tip_rmse_m"), ".3g", 1e3),
                     "—" if angle is None else f"{angle:.3g} rad ({np.degrees(angle):.3g}°)",
                     num(v["paper_rmse_m"], ".3g", 1e3), num(v["paper_max_error_m"], ".3g", 1e3),
                     share(v["paper_success_fraction"])])
    if not rows:
        return "(nn was not run.)"
    return _table(["training set", "test tip RMSE (mm)", "test angle RMSE", "paper path RMSE (mm)",
                   "paper path max error (mm)", "path success"], rows)


def realism_region(doc: dict) -> str:
    """Per method, the RMS angle deviation (deg) from the recorded cycles, mean and worst over the cycles: held out
    (``human`` with each walker left out of its fit; the methods that need no fit, their plain figure), and
    beside it ``human``'s in-sample figure (the shipped prior, fitted on every cycle), named so."""
    by_method: dict[str, list[float]] = {}
    for key, v in (doc.get("realism") or {}).items():
        by_method.setdefault(key.rsplit("/", 1)[1], []).append(float(v["rms_all_deg"]))
    if not by_method:
        return "(the realism step was not run.)"
    from ..analysis.realism import IN_SAMPLE

    inside = by_method.pop(IN_SAMPLE, None)
    rows = []
    for m, d in by_method.items():
        fitted = inside if m == "human" and inside else None
        rows.append([m, f"{np.mean(d):.1f}", f"{np.max(d):.1f}", str(len(d)),
                     f"{np.mean(fitted):.1f}" if fitted else "— (no fit)",
                     f"{np.max(fitted):.1f}" if fitted else "—"])
    return _table(["Method", "held out: mean RMS deviation (deg)", "held out: worst cycle (deg)", "cycles",
                   "in-sample: mean (deg)", "in-sample: worst (deg)"], rows)


# ------------------------------------------------------------------------------------ methods.md, methods-learned.md
def methods_region(doc: dict) -> str:
    rows = [[name, num(r["rmse_m"], ".2g"), num(r["max_error_m"], ".2g"), num(r["time_s"], ".3g"),
             num(r["mean_iterations"], ".3g"), share(r["success_fraction"]), share(r["within_limits_fraction"]),
             num(r["comfort_index"], ".4g")] for name, r in doc["methods"].items()]
    return _table(["method", "paper RMSE (m)", "paper max error (m)", "time (s)", "mean iterations", "success",
                   "samples in limits", "I_c"], rows)


def nn_region(doc: dict) -> str:
    variants = doc.get("network_variants") or {}
    rows = []
    for training, v in variants.items():
        rep = v.get("report") or {}
        joints = rep.get("test_angle_rmse_per_joint_rad") or []
        rows.append([training, num(rep.get("data_time_s"), ".2g"), num(rep.get("fit_time_s"), ".3g"),
                     str(rep.get("iterations", "—")), num(rep.get("test_angle_rmse_rad"), ".3g"),
                     " / ".join(f"{x:.3f}" for x in joints) or "—", num(rep.get("test_tip_rmse_m"), ".3g"),
                     num(v["paper_rmse_m"], ".3g"), num(v["paper_max_error_m"], ".3g"),
                     share(v["paper_success_fraction"])])
    if not rows:
        return "(nn was not run.)"
    return _table(["training", "data (s)", "fit (s)", "L-BFGS iterations", "test angle RMSE (rad)",
                   "per joint (rad)", "test tip RMSE (m)", "paper-path tip RMSE (m)", "max (m)", "path success"],
                  rows)


# ------------------------------------------------------------------------------------------------ writing
def regions(doc: dict, command: str) -> dict[str, dict[str, str]]:
    """{file name: {region: Markdown}} for a run's ``doc``."""
    return {"results.md": {"reproduce-run": run_region(doc, command), "reproduce-steps": steps_region(doc),
                           "reproduce-table5": table5_region(doc), "reproduce-comfort": comfort_region(doc),
                           "reproduce-ranges": ranges_region(doc), "reproduce-network": network_region(doc),
                           "reproduce-realism": realism_region(doc)},
            "methods.md": {"reproduce-methods": methods_region(doc)},
            "methods-learned.md": {"reproduce-nn": nn_region(doc)}}


def check_docs(folder) -> Path:
    """The docs folder, if it holds every file of :data:`REGIONS` with each of its regions marked once; else an
    :class:`OptionError` naming what is missing (checked before a run, so that a long run does not fail at its
    end)."""
    folder = Path(folder).expanduser()
    for name, names in REGIONS.items():
        path = folder / name
        if not path.is_file():
            raise OptionError(f"--docs {folder}: no {name} there (give the repository's docs/ folder)")
        replace_regions(path.read_text(), dict.fromkeys(names, ""), where=str(path))
    return folder


#: The regions of the repository's README.md (beside the docs folder), rewritten when it marks them.
README_REGIONS = ("reproduce-run", "reproduce-table5")


def write_docs(doc: dict, folder, command: str, figures=None) -> list[Path]:
    """Rewrite the regions of the files of :data:`REGIONS` in ``folder`` from ``doc``, and those of
    :data:`README_REGIONS` in ``folder``/../README.md when that file marks them; with ``figures`` (the run's
    ``figures/`` folder), also the figures of ``folder``/figures that the run drew (:func:`copy_figures`), so that
    the docs' figures and tables come from the same run. Returns the files written."""
    folder = check_docs(folder)
    parts = regions(doc, command)
    written = [rewrite_regions(folder / name, file_parts) for name, file_parts in parts.items()]
    readme = folder.parent / "README.md"
    if readme.is_file() and all(f"<!-- BEGIN {r} " in readme.read_text() for r in README_REGIONS):
        written.append(rewrite_regions(readme, {r: parts["results.md"][r] for r in README_REGIONS}))
    if figures is not None:
        written += copy_figures(figures, folder / "figures")
    return written


def copy_figures(run_figures, docs_figures) -> list[Path]:
    """Every PNG of ``docs_figures`` that the run also drew (same name in ``run_figures``), replaced by the run's
    (each written whole); the docs folder decides which figures it shows. Returns the files written."""
    from ..io.atomic import write_atomic

    run_figures, docs_figures = Path(run_figures), Path(docs_figures)
    written = []
    for shown in sorted(docs_figures.glob("*.png")):
        drawn = run_figures / shown.name
        if drawn.is_file():
            write_atomic(shown, drawn.read_bytes())
            written.append(shown)
    return written
