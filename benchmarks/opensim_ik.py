"""Marker IK: ``pinleg.solve_markers`` against OpenSim's ``InverseKinematicsTool``, on the same model and markers.

The model is the .osim pinleg writes from its reference leg (:func:`pinleg.io.opensim_model.write_osim`); the
markers are the right hip, knee, ankle, heel and toe of the three recorded trials shipped in examples/data (TRC,
lab axes to R0 by :func:`pinleg.io.lab.markers_to_r0`), and a synthetic trial (FK of a known smooth motion plus 5 mm
noise, seed 0). Per trial: the largest joint-angle difference (deg), pinleg's RMS marker error, and the time per
frame of pinleg (its solve loop, after a warm-up call that compiles it), of OpenSim's
``InverseKinematicsTool.run()`` (model, TRC read and .mot write included, as a user runs it) and of OpenSim's
``InverseKinematicsSolver`` solves alone (assemble + track per frame). Each time is the best of the runs: the
fastest run is the one least disturbed by other processes.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

import pinleg
from pinleg.io.lab import markers_to_r0
from pinleg.io.opensim_model import run_opensim_ik
from pinleg.io.readers import read_trc

from .registry import Context, Goal, Section, Table, case
from .runner import ROOT

TRIALS = ("fukuchi2018_healthy", "physionet_parkinson", "vancriekinge2023_stroke")
#: TRC marker -> pinleg frame (the hip is R0's origin).
MAP = {"RKnee": "knee", "RAnkle": "ankle", "RHeel": "heel", "RToe": "toe"}


def recorded(trial: str) -> tuple[dict[str, np.ndarray], float]:
    """(frame -> (N, 2) markers in R0 [m], frame rate Hz) of a trial of examples/data."""
    data = read_trc(ROOT / "examples" / "data" / f"{trial}.trc")
    r0 = markers_to_r0(data, "RHip", list(MAP), heel="RHeel", toe="RToe")
    return {"hip": np.zeros((len(data.t), 2)), **{MAP[k]: v for k, v in r0.positions.items()}}, data.rate


def synthetic(leg: pinleg.Leg, n: int = 1000, seed: int = 0) -> tuple[dict[str, np.ndarray], float]:
    """FK of a smooth in-limit motion over 2 s at the hip, knee, ankle and toe, plus 5 mm Gaussian noise."""
    t = np.linspace(0.0, 2.0, n)
    lo, hi = leg.lower + 0.1, leg.upper - 0.1
    q = (lo + hi) / 2 + 0.4 * (hi - lo) * np.sin(2 * np.pi * np.outer(t, [1.0, 1.3, 0.7]) + [0.0, 1.0, 2.0])
    rng = np.random.default_rng(seed)
    out: dict[str, list] = {name: [] for name in ("hip", "knee", "ankle", "toe")}
    for qi in q:
        pin.framesForwardKinematics(leg.model, leg.data, qi)
        for name in out:
            out[name].append(leg.data.oMf[leg.model.getFrameId(name)].translation[list(leg.plane)].copy())
    return {k: np.array(v) + rng.normal(0.0, 0.005, (n, 2)) for k, v in out.items()}, n / 2.0


def measure(leg: pinleg.Leg, markers: dict[str, np.ndarray], rate: float, repeats: int) -> dict:
    """Both solvers on one trial; pinleg's solve is short (about a millisecond a trial), so it gets 10x the runs."""
    n = len(next(iter(markers.values())))
    pinleg.solve_markers(leg, markers)  # compile / warm up
    ours = min((pinleg.solve_markers(leg, markers) for _ in range(10 * repeats)), key=lambda r: r.time_s)
    runs = [run_opensim_ik(leg, markers, rate=rate) for _ in range(repeats)]
    return {"frames": n, "diff_deg": float(np.degrees(np.abs(ours.q - runs[0].q)).max()),
            "rms_mm": 1000 * float(np.sqrt(np.mean(ours.error**2))), "pinleg_us": 1e6 * ours.time_s / n,
            "tool_us": 1e6 * min(r.time_s for r in runs) / n, "solver_us": 1e6 * min(r.solve_time_s for r in runs) / n,
            "converged": bool(ours.success.all())}


@case("opensim-ik")
def opensim_ik(ctx: Context) -> Section:
    import opensim

    repeats = max(1, ctx.sizes.repeats // 2)
    trials = {t: recorded(t) for t in TRIALS}
    trials["synthetic (5 mm noise)"] = synthetic(ctx.leg)
    rows = {}
    for name, (markers, rate) in trials.items():
        rows[name] = r = measure(ctx.leg, markers, rate, repeats)
        ctx.log(f"  {name}: pinleg {r['pinleg_us']:.1f} us/frame, OpenSim solver {r['solver_us']:.0f} us/frame")
    table = Table(["trial", "frames", "max \\|dq\\| (deg)", "pinleg RMS marker error (mm)", "pinleg (µs/frame)",
                   "OpenSim tool (µs/frame)", "OpenSim solver (µs/frame)", "solver / pinleg"],
                  [[name, str(r["frames"]), f"{r['diff_deg']:.3f}", f"{r['rms_mm']:.1f}", f"{r['pinleg_us']:.1f}",
                    f"{r['tool_us']:.0f}", f"{r['solver_us']:.0f}", f"{r['solver_us'] / r['pinleg_us']:.0f}x"]
                   for name, r in rows.items()])
    text = ("pinleg's `solve_markers` and OpenSim's `InverseKinematicsTool` on the same planar model (the `.osim` "
            "that `pinleg.io.opensim_model.write_osim` builds from the reference leg) and the same markers (the "
            "recorded trials' right hip, knee, ankle, heel and toe on the frames of the same names, weight 1 each; "
            f"OpenSim {opensim.__version__}, its default accuracy 1e-5). Times per frame: OpenSim's best of "
            f"{repeats} runs, pinleg's best of {10 * repeats} (after a warm-up call that compiles it). The tool's "
            "time includes reading the model and the TRC file and writing the .mot, as a user runs it; the "
            "solver's is its per-frame `assemble`/`track` alone. max |dq|: the largest joint-angle difference "
            "between the two answers over all frames and joints.")
    converged = all(r["converged"] for r in rows.values())
    worst = max(r["diff_deg"] for r in rows.values())
    slowest = min(r["solver_us"] / r["pinleg_us"] for r in rows.values())
    goals = [Goal("marker IK: pinleg converges on every frame of every trial", "yes" if converged else "no",
                  converged),
             Goal("marker IK: pinleg's angles within 0.5 deg of OpenSim's", f"{worst:.3f} deg", worst < 0.5),
             Goal("marker IK: pinleg faster per frame than OpenSim's solver on every trial",
                  f"{slowest:.0f}x at the least", slowest > 1.0)]
    return Section("Marker IK against OpenSim", text, [table], goals, {"trials": rows})
