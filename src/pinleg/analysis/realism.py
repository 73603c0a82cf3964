"""How human the IK methods' postures are: recorded gait -> toe path -> each method -> angle deviation.

The protocol: a recording's postures q_rec (N, 3) (:mod:`pinleg.motion.gait`, clipped 1e-3 rad inside the leg's limits:
the leg cannot be outside them) give the toe path E = FK(q_rec) on a leg; each method solves the path alone
(``solve_trajectory`` from its default start, no angles, no time stamps); the deviation of each joint j is the RMS
over the samples of q_j - q_rec,j (deg), and a case's deviation is the RMS over the three joints and all samples.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..model.leg import Leg
from ..motion.gait import Recording, load_recordings
from ..solvers import make_solver, solve_trajectory

#: Options of the cross-validation for the slow methods (documented in docs/human.md): moga with 60 generations.
FAST_OPTIONS = {"moga": {"max_iterations": 60}}
#: Samples per gait cycle in ``pinleg reproduce``'s realism table (the first cycle of each recording, resampled).
REPRODUCE_SAMPLES = 50


class Case(NamedTuple):
    """One method on one recording and leg: RMS deviation per joint ``rms_deg`` (3,), ``rms_all_deg`` (over the
    joints), the tip error ``rmse_m`` (m) and the recovered postures ``q`` (N, 3) rad."""

    recording: str
    leg: str
    method: str
    rms_deg: np.ndarray
    rms_all_deg: float
    rmse_m: float
    q: np.ndarray


def recorded_path(recording: Recording, leg: Leg) -> tuple[np.ndarray, np.ndarray]:
    """(q_rec (N, 3) rad clipped 1e-3 rad inside the limits, toe path FK(q_rec) (N, 2) m) of a recording."""
    q = np.clip(recording.q, leg.lower + 1e-3, leg.upper - 1e-3)
    return q, leg.fk(q)


def deviation(q: np.ndarray, q_rec: np.ndarray) -> tuple[np.ndarray, float]:
    """RMS deviation per joint (3,) and over all joints (deg) of postures q from q_rec (N, 3) rad."""
    d = np.degrees(np.asarray(q) - np.asarray(q_rec))
    return np.sqrt(np.mean(d**2, axis=0)), float(np.sqrt(np.mean(d**2)))


def run_case(recording: Recording, leg: Leg, leg_name: str, method: str, solver=None, **options) -> Case:
    """One method on one recording (the protocol above)."""
    q_rec, path = recorded_path(recording, leg)
    if solver is None:
        solver = make_solver(leg, method, **options)
    res = solve_trajectory(leg, path, solver=solver)
    per, total = deviation(res.q, q_rec)
    return Case(recording.name, leg_name, method, per, total, res.rmse, res.q)


def realism_table(legs: dict, methods, recordings=None, options=None) -> list[Case]:
    """Every method on every recording (default: the shipped excerpt) and leg (name -> Leg)."""
    recordings = load_recordings() if recordings is None else recordings
    options = FAST_OPTIONS if options is None else options
    out = []
    for leg_name, leg in legs.items():
        for method in methods:
            solver = make_solver(leg, method, **options.get(method, {}))
            out += [run_case(r, leg, leg_name, method, solver=solver) for r in recordings]
    return out


def table_markdown(cases: list[Case], per_joint: bool = False) -> str:
    """A markdown table: one row per recording and leg, one column per method (RMS deviation over the joints,
    deg; with ``per_joint`` also hip/knee/ankle), then a row of the mean and of the worst case per method."""
    methods = list(dict.fromkeys(c.method for c in cases))
    rows = list(dict.fromkeys((c.recording, c.leg) for c in cases))
    get = {(c.recording, c.leg, c.method): c for c in cases}

    def cell(c):
        return f"{c.rms_all_deg:.1f}" + (" ({:.1f}/{:.1f}/{:.1f})".format(*c.rms_deg) if per_joint else "")

    lines = ["| recording | leg | " + " | ".join(methods) + " |", "|---|---|" + "---:|" * len(methods)]
    for rec, leg in rows:
        lines.append(f"| {rec} | {leg} | " + " | ".join(cell(get[(rec, leg, m)]) if (rec, leg, m) in get else "—"
                                                         for m in methods) + " |")
    for label, fn in (("mean", np.mean), ("worst", np.max)):
        vals = [fn([get[(r, lg, m)].rms_all_deg for r, lg in rows if (r, lg, m) in get]) for m in methods]
        lines.append(f"| **{label}** | | " + " | ".join(f"**{v:.1f}**" for v in vals) + " |")
    return "\n".join(lines) + "\n"


def first_cycle(recording: Recording, samples: int) -> Recording:
    """The recording's first gait cycle resampled to ``samples`` (periodic linear interpolation)."""
    from ..motion.gait import resample_cycle

    end = int(np.flatnonzero(np.r_[np.diff(recording.cycle) < 0, True])[0]) + 1
    return recording._replace(q=resample_cycle(recording.q[:end], samples), cycle=np.arange(samples) / samples)


class RealismOutput(NamedTuple):
    """What :func:`write_outputs` measured: ``numbers`` (JSON-able, deg and m) and ``markdown`` (the table)."""

    numbers: dict
    markdown: str


#: The label of ``human`` with the shipped prior, fitted on every recording (its in-sample figure).
IN_SAMPLE = "human (in-sample)"


def held_out_cases(leg: Leg, recordings, options: dict | None = None) -> list[Case]:
    """``human`` on each recording with the prior fitted without its walker
    (:func:`pinleg.solvers.human.held_out_prior`); a recording whose walker has no held-out prior is left out."""
    from ..solvers.human import held_out_prior

    out = []
    for rec in recordings:
        prior = held_out_prior(rec.who)
        if prior is not None:
            opts = {**(options or {}), "prior": str(prior)}
            out.append(run_case(rec, leg, "reference", "human", **opts))
    return out


def write_outputs(out, leg: Leg, methods, options: dict | None = None) -> RealismOutput:
    """``pinleg reproduce``'s realism step: every method on the first cycle of each shipped group curve and of
    the right leg of each trial (:data:`REPRODUCE_SAMPLES` samples) with the run's ``options`` ({method:
    {option: value}}): ``human`` held out (each walker with the prior fitted without it, :func:`held_out_cases`)
    and, beside it, in-sample (:data:`IN_SAMPLE`, the shipped prior, fitted on every recording); the other
    methods need no fit. Writes ``realism.md`` and ``figures/realism.png`` (the marker walk of a healthy adult,
    ``human`` held out) in ``out``."""
    from ..io.atomic import write_atomic

    options = options or {}
    recs = [first_cycle(r, REPRODUCE_SAMPLES) for r in load_recordings() if not r.name.endswith("_left")]
    plain = [m for m in methods if m != "human"]
    cases = realism_table({"reference": leg}, plain, recs, options)
    if "human" in methods:
        cases += held_out_cases(leg, recs, options.get("human"))
        cases += [c._replace(method=IN_SAMPLE) for c in realism_table({"reference": leg}, ["human"], recs, options)]
    text = ("## Realism: recorded gait -> toe path -> each method -> RMS angle deviation\n\n"
            f"The first gait cycle of each group curve and of each trial's right leg at {REPRODUCE_SAMPLES} "
            "samples; RMS over the samples and the three joints (deg) of each method's postures from the recorded "
            "ones (pinleg.analysis.realism). `human`: held out, each walker solved with the prior fitted without "
            f"that walker; `{IN_SAMPLE}`: the shipped prior, fitted on every recording here (not an accuracy "
            "on a new walker). The other methods need no fit.\n\n" + table_markdown(cases))
    write_atomic(Path(out) / "realism.md", text)
    shown = next((r for r in recs if r.name.startswith("fukuchi")), recs[0])
    plot_realism([c for c in cases if c.method != IN_SAMPLE], shown, leg, Path(out) / "figures" / "realism.png")
    numbers = {f"{c.recording}/{c.method}": {"rms_deg": c.rms_deg.tolist(), "rms_all_deg": c.rms_all_deg,
                                             "rmse_m": c.rmse_m} for c in cases}
    return RealismOutput(numbers, text)


def plot_realism(cases: list[Case], recording: Recording, leg: Leg, path) -> None:
    """One panel per joint over the gait cycle (%): the recording (black, dashed) and every method's recovered
    curve (deg), for ``recording`` on ``leg``; written to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..io.atomic import write_atomic

    q_rec, _ = recorded_path(recording, leg)
    x = 100.0 * recording.cycle
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), sharex=True)
    mine = [c for c in cases if c.recording == recording.name]
    for j, (ax, title) in enumerate(zip(axes, ("hip", "knee", "ankle"))):
        for c in mine:
            lw = 2.2 if c.method.startswith("human") else 1.0
            ax.plot(x, np.degrees(c.q[:, j]), lw=lw, label=f"{c.method} ({c.rms_deg[j]:.1f})")
        ax.plot(x, np.degrees(q_rec[:, j]), "k--", lw=2.0, label="recorded")
        ax.set_title(f"{title} (deg)")
        ax.set_xlabel("gait cycle (%)")
        ax.legend(fontsize=6)
    fig.suptitle(f"{recording.name}: recorded against recovered postures (RMS deviation in the legend, deg)")
    fig.tight_layout()
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    write_atomic(path, buf.getvalue())
