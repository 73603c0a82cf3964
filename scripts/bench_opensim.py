"""Marker IK: pinleg.solve_markers against OpenSim's InverseKinematicsTool, in one run, on the same model and markers.

The model is the .osim pinleg writes from its reference leg (pinleg.opensim_model.write_osim); the markers are
the right hip, knee, ankle and toe of the three recorded trials shipped in examples/data (TRC, lab axes to R0 by
pinleg.lab.markers_to_r0), and a synthetic trial (FK of a known smooth motion plus 5 mm noise, seed 0). Per
trial: the largest joint-angle difference (deg), pinleg's RMS marker error, and the time per frame of
pinleg (its solve loop, after a warm-up call that compiles it), of OpenSim's InverseKinematicsTool.run()
(model, TRC read and .mot write included, as a user runs it) and of OpenSim's InverseKinematicsSolver
solves alone (assemble + track per frame). Each time is the best of ``--repeats`` runs.

    python scripts/bench_opensim.py                       # print the table
    python scripts/bench_opensim.py --write docs/benchmarks.md   # also replace its OpenSim section
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

import pinleg
from pinleg.lab import markers_to_r0
from pinleg.opensim_model import run_opensim_ik
from pinleg.readers import read_trc

ROOT = Path(__file__).resolve().parents[1]
TRIALS = ("fukuchi2018_healthy", "physionet_parkinson", "vancriekinge2023_stroke")
MAP = {"RKnee": "knee", "RAnkle": "ankle", "RHeel": "heel", "RToe": "toe"}
HEADING = "## Marker IK against OpenSim"


def recorded(trial: str) -> tuple[dict, float]:
    data = read_trc(ROOT / "examples" / "data" / f"{trial}.trc")
    r0 = markers_to_r0(data, "RHip", list(MAP), heel="RHeel", toe="RToe")
    return {"hip": np.zeros((len(data.t), 2)), **{MAP[k]: v for k, v in r0.positions.items()}}, data.rate


def synthetic(leg, n: int = 1000, seed: int = 0) -> tuple[dict, float]:
    t = np.linspace(0.0, 2.0, n)
    lo, hi = leg.lower + 0.1, leg.upper - 0.1
    q = (lo + hi) / 2 + 0.4 * (hi - lo) * np.sin(2 * np.pi * np.outer(t, [1.0, 1.3, 0.7]) + [0.0, 1.0, 2.0])
    rng = np.random.default_rng(seed)
    out = {n: [] for n in ("hip", "knee", "ankle", "toe")}
    for qi in q:
        pin.framesForwardKinematics(leg.model, leg.data, qi)
        for name in out:
            out[name].append(leg.data.oMf[leg.model.getFrameId(name)].translation[list(leg.plane)].copy())
    return {k: np.array(v) + rng.normal(0.0, 0.005, (n, 2)) for k, v in out.items()}, n / 2.0


def measure(leg, markers: dict, rate: float, repeats: int) -> dict:
    n = len(next(iter(markers.values())))
    pinleg.solve_markers(leg, markers)  # compile / warm up
    # pinleg's solve is short (about a millisecond a trial): best of 10x more runs, so that one time slice
    # taken by another process does not decide its time
    ours = min((pinleg.solve_markers(leg, markers) for _ in range(10 * repeats)), key=lambda r: r.time_s)
    runs = [run_opensim_ik(leg, markers, rate=rate) for _ in range(repeats)]
    theirs = runs[0]
    return {"frames": n, "diff_deg": float(np.degrees(np.abs(ours.q - theirs.q)).max()),
            "rms_mm": 1000 * float(np.sqrt(np.mean(ours.error**2))), "pinleg_us": 1e6 * ours.time_s / n,
            "tool_us": 1e6 * min(r.time_s for r in runs) / n, "solver_us": 1e6 * min(r.solve_time_s for r in runs) / n,
            "converged": bool(ours.success.all())}


def section(rows: dict, repeats: int, load_before, load_after) -> str:
    import opensim

    lines = [HEADING, "",
             "`python scripts/bench_opensim.py`: pinleg's `solve_markers` and OpenSim's `InverseKinematicsTool` on",
             "the same planar model (the `.osim` that `pinleg.opensim_model.write_osim` builds from the reference",
             "leg) and the same markers (the recorded trials' right hip, knee, ankle, heel and toe on the frames of",
             "the same names, weight 1 each; OpenSim's default accuracy 1e-5). Times per frame: OpenSim's best of",
             f"{repeats} runs, pinleg's best of {10 * repeats} (after a warm-up call that compiles it). The tool's",
             "time includes reading the model and the TRC file and writing the .mot, as a user runs it; the solver's",
             "is its per-frame `assemble`/`track` alone. max |dq|: the largest joint-angle difference between the",
             "two answers over all frames and joints.", "",
             f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, OpenSim "
             f"{opensim.__version__}; load average {load_before:.2f} before and {load_after:.2f} after the run.", "",
             "| trial | frames | max \\|dq\\| (deg) | pinleg RMS marker error (mm) | pinleg (us/frame) | "
             "OpenSim tool (us/frame) | OpenSim solver (us/frame) | solver / pinleg |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    for name, r in rows.items():
        lines.append(f"| {name} | {r['frames']} | {r['diff_deg']:.3f} | {r['rms_mm']:.1f} | {r['pinleg_us']:.1f} | "
                     f"{r['tool_us']:.0f} | {r['solver_us']:.0f} | {r['solver_us'] / r['pinleg_us']:.0f}x |")
    lines += ["", "pinleg converged on every frame of every trial: "
              + ("yes." if all(r["converged"] for r in rows.values()) else "NO (see the run).")]
    return "\n".join(lines) + "\n"


def replace_section(path: Path, text: str) -> None:
    from pinleg._io import write_atomic

    doc = path.read_text() if path.exists() else ""
    if HEADING in doc:
        start = doc.index(HEADING)
        nxt = doc.find("\n## ", start + len(HEADING))
        doc = doc[:start] + text + (doc[nxt + 1:] if nxt >= 0 else "")
    else:
        doc = doc.rstrip("\n") + "\n\n" + text
    write_atomic(path, doc)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--write", type=Path, help="replace the OpenSim section of this Markdown file")
    args = ap.parse_args(argv)
    leg = pinleg.Leg.from_urdf()
    load_before = os.getloadavg()[0]
    rows = {}
    for trial in TRIALS:
        rows[trial] = measure(leg, *recorded(trial), args.repeats)
    rows["synthetic (5 mm noise)"] = measure(leg, *synthetic(leg), args.repeats)
    text = section(rows, args.repeats, load_before, os.getloadavg()[0])
    print(text)
    if args.write:
        replace_section(args.write, text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
