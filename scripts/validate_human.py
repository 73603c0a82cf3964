"""Leave-one-recording-out cross-validation of the ``human`` method, and every other method on the same cases.

    python scripts/validate_human.py --data DIR [--methods human,lmdls,...] [--out results/human_cv.md]

For each recording (each leg of each trial, and each group curve; scripts/fit_human_prior.py's conversion of
DIR): the prior is fitted on all the other recordings (same seed, same recipe as the shipped prior), then each
method solves that recording's toe path alone on the reference leg and on build_leg_urdf legs of 1.60 m / 55 kg
and 1.90 m / 90 kg (as in pinleg.analysis.realism). Also (``human`` only): the held-out cycle resampled to 100, 500
samples, its stance time-warped, the path in the other frame of the hip angle (rotated by 10 deg about the hip),
and the speed stress test: its excursions changed as pinleg.motion.gait.SPEED_MODEL says walking at 0.5, 0.8, 1.7 and
2.0 m/s changes them (modelling assumptions, docs/human.md). ``--group walker`` holds out every recording of a
walker at once (both legs of a trial, both group curves). Slow methods run with pinleg.analysis.realism.FAST_OPTIONS.
Prints markdown tables (RMS deviation over the joints, deg, per case and method) and writes them to --out;
``--figure PNG`` draws one held-out cycle (the worst ``human`` case on the reference leg), every method.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from fit_human_prior import convert  # noqa: E402

import pinleg  # noqa: E402
from pinleg.analysis.realism import FAST_OPTIONS, Case, first_cycle, plot_realism, run_case, table_markdown  # noqa: E402
from pinleg.motion.gait import SPEED_MODEL, Recording, change_speed, resample_cycle, speed_change  # noqa: E402
from pinleg.solvers.human import fit_prior, save_prior  # noqa: E402


def legs(tmp: Path) -> dict:
    """The reference leg and build_leg_urdf subjects of 1.60 m / 55 kg and 1.90 m / 90 kg (URDFs in tmp)."""
    out = {"reference": pinleg.Leg.from_urdf()}
    for h, m in ((1.60, 55.0), (1.90, 90.0)):
        p = tmp / f"leg_{h:.2f}_{m:.0f}.urdf"
        p.write_text(pinleg.build_leg_urdf(h, m))
        out[f"{h:.2f} m/{m:.0f} kg"] = pinleg.Leg.from_urdf(p)
    return out


def walker(rec: Recording) -> str:
    """Who walked: the trial (both legs of it), or "group" for the normative curves (Recording.who)."""
    return rec.who


def variants(rec: Recording) -> dict:
    """The held-out recording's speed and frame variants: its first cycle at 100 and 500 samples, stance
    (the first 60 %) time-warped to 50 % of the samples, and the whole recording with the hip angle shifted by
    +-10 deg (the other frame: pelvis <-> laboratory vertical)."""
    first = rec.q[: int(np.flatnonzero(np.r_[np.diff(rec.cycle) < 0, True])[0]) + 1]
    out = {"": rec}
    for n in (100, 500):
        out[f" @{n}"] = rec._replace(q=resample_cycle(first, n), cycle=np.arange(n) / n)
    m = len(first)
    src = np.arange(m) / m
    warp = np.where(np.arange(200) / 200 < 0.5, np.arange(200) / 200 * 1.2, 0.6 + (np.arange(200) / 200 - 0.5) * 0.8)
    warped = np.stack([np.interp(warp, src, first[:, j], period=1.0) for j in range(3)], axis=1)
    out[" warp"] = rec._replace(q=warped, cycle=warp)
    shift = -10.0 if rec.frame == "pelvis" else 10.0
    out[f" hip{shift:+.0f}"] = rec._replace(q=rec.q + np.radians([shift, 0.0, 0.0]))
    for speed in SPEED_MODEL:  # from the recording's own speed (comfortable where it states none)
        out[f" {speed:.1f} m/s"] = rec._replace(q=change_speed(rec.q, rec.cycle, speed_change(rec.speed, speed)))
    return out


def summary(cases: list[Case], extra: list[Case]) -> str:
    """Mean and worst of ``human`` over the held-out recordings, over the speed variants, and over all cases."""
    human = [c for c in cases if c.method == "human"]
    speed = [c for c in extra if c.recording.endswith(" m/s")]
    lines = ["\n| human cases | n | mean | worst |", "|---|---:|---:|---:|"]
    for label, group in (("held-out recordings", human), ("speed variants", speed),
                         ("all (recordings and every variant)", human + extra)):
        if group:
            v = [c.rms_all_deg for c in group]
            lines.append(f"| {label} | {len(v)} | {np.mean(v):.2f} | {np.max(v):.2f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--trials", type=Path, default=None,
                    help="folder of the anatomical-marker C3D trials (fit_human_prior.py's MARKER_TRIALS)")
    ap.add_argument("--methods", default="human")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--only", default=None, help="comma-separated recording names to hold out (default: all)")
    ap.add_argument("--legs", choices=("all", "reference"), default="all")
    ap.add_argument("--priors", type=Path, default=None,
                    help="keep the fold priors in this folder and reuse those already there (default: a temporary "
                         "folder); a folder is only valid for one recipe and seed. With --group walker, the shipped "
                         "src/pinleg/models/human_folds (fit_human_prior.py --folds) are these priors")
    ap.add_argument("--figure", type=Path, default=None,
                    help="also draw one held-out cycle (the worst human case on the reference leg, or --figure-of), "
                         "every method against the recording, to this PNG")
    ap.add_argument("--figure-of", default=None, help="the recording drawn by --figure")
    ap.add_argument("--group", choices=("recording", "walker"), default="recording",
                    help="hold out one recording, or every recording of its walker (both legs of a trial; "
                         "both group curves)")
    args = ap.parse_args(argv)
    methods = args.methods.split(",")
    recs = convert(args.data, args.trials)
    with tempfile.TemporaryDirectory(prefix="pinleg-cv-") as tmp:
        if args.priors:
            args.priors.mkdir(parents=True, exist_ok=True)
        text, cases = evaluate(args, methods, recs, Path(tmp), args.priors or Path(tmp))
        if args.figure:
            draw(args, methods, recs, cases, args.priors or Path(tmp))
    print(text)
    if args.out:
        from pinleg.io.atomic import write_atomic

        write_atomic(args.out, text.encode())
    return 0


def prior_file(args, priors: Path, held: Recording) -> Path:
    """Where the prior fitted without ``held`` (its recording or, with ``--group walker``, its walker) is kept."""
    return priors / f"prior-{walker(held) if args.group == 'walker' else held.name}.npz"


def draw(args, methods, recs, cases: list[Case], priors: Path) -> None:
    """``--figure``: the first cycle (100 samples) of one held-out recording on the reference leg, each method
    (``human`` with that fold's prior) against the recording (pinleg.analysis.realism.plot_realism)."""
    human = [c for c in cases if c.method == "human" and c.leg == "reference"]
    name = args.figure_of or max(human or cases, key=lambda c: c.rms_all_deg).recording
    held = next((r for r in recs if r.name == name), None)
    if held is None:
        raise SystemExit(f"validate_human: --figure-of {name!r} is not a recording ({[r.name for r in recs]})")
    cycle, leg = first_cycle(held, 100), pinleg.Leg.from_urdf()
    drawn = [run_case(cycle, leg, "reference", m, **({"prior": str(prior_file(args, priors, held))}
                                                     if m == "human" else FAST_OPTIONS.get(m, {})))
             for m in methods]
    plot_realism(drawn, cycle, leg, args.figure)
    print(f"figure of {name}'s first cycle held out: {args.figure}")


def evaluate(args, methods, recs, tmp: Path, priors: Path) -> tuple[str, list[Case]]:
    """The folds (leg files in tmp, fold priors in priors): the markdown tables, and the held-out cases."""
    all_legs = {k: v for k, v in legs(tmp).items() if args.legs == "all" or k == "reference"}
    cases: list[Case] = []
    extra: list[Case] = []
    t0 = time.perf_counter()
    for held in recs:
        if args.only and held.name not in args.only.split(","):
            continue
        prior_path = prior_file(args, priors, held)
        if "human" in methods and not prior_path.exists():
            save_prior(fit_prior([r for r in recs if walker(r) != walker(held)] if args.group == "walker"
                                 else [r for r in recs if r is not held], seed=args.seed), prior_path)
        for leg_name, leg in all_legs.items():
            for method in methods:
                opts = {"prior": str(prior_path)} if method == "human" else FAST_OPTIONS.get(method, {})
                solver = pinleg.make_solver(leg, method, **opts)
                for tag, rec in (variants(held) if method == "human" else {"": held}).items():
                    c = run_case(rec, leg, leg_name, method, solver=solver)
                    c = c._replace(recording=rec.name + tag)
                    (cases if tag == "" else extra).append(c)
                    print(f"{c.recording:40s} {leg_name:14s} {method:8s} {c.rms_all_deg:5.1f} deg "
                          f"(hip {c.rms_deg[0]:.1f}, knee {c.rms_deg[1]:.1f}, ankle {c.rms_deg[2]:.1f}; "
                          f"rmse {c.rmse_m:.1e} m)", flush=True)
    held_out = "walker" if args.group == "walker" else "recording"
    text = (f"## Leave-one-{held_out}-out: RMS deviation over the joints (hip/knee/ankle), deg\n\n"
            + table_markdown(cases, per_joint=True))
    if extra:
        text += ("\n## Sample rate (100 / 500 samples, time-warped stance), frame (hip +-10 deg) and walking speed "
                 "(0.5-2.0 m/s) variants\n\n" + table_markdown(extra))
        text += summary(cases, extra)
    print(f"{time.perf_counter() - t0:.0f} s")
    return text, cases


if __name__ == "__main__":
    sys.exit(main())
