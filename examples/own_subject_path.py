"""Your own subject and foot path: a leg built for a height and mass, joint angles along the path, OpenSim .mot.

``build_leg_urdf(height, mass)`` scales the reference leg with Winter's anthropometry (segment lengths, masses)
and returns URDF text, which ``Leg.from_urdf`` loads as it is. The foot path is a minimum-jerk swing scaled to
the subject (from behind the hip to heel strike in front of it), or your own CSV (``--csv``, columns ``t,x,y`` in
metres in R0: x down, y forward of the hip). ``solve_trajectory`` warm-starts each sample from the previous
answer; ``jointfiles.to_opensim`` maps the angles to the coordinates of OpenSim's gait2392 (knee negative in
flexion) and Rajagopal 2016 (knee positive) models, and ``write_mot`` writes the files (degrees).

Run: python own_subject_path.py [OUTDIR] [--csv PATH.csv]   (OUTDIR default: $PINLEG_EXAMPLES_OUT or a temp dir)
"""

import argparse
import os
import tempfile
from pathlib import Path

import numpy as np

import pinleg
from pinleg.io import jointfiles, readers

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("outdir", nargs="?", default=os.environ.get("PINLEG_EXAMPLES_OUT"))
parser.add_argument("--csv", help="a foot path of your own: t,x,y in m in R0")
args = parser.parse_args()
out = Path(args.outdir or tempfile.mkdtemp(prefix="pinleg_example_"))
out.mkdir(parents=True, exist_ok=True)

height, mass = 1.62, 58.0  # m, kg
leg = pinleg.Leg.from_urdf(pinleg.build_leg_urdf(height, mass))
if args.csv:
    path = readers.read_path_csv(args.csv)  # no t column: 100 Hz assumed
    t, targets, stem = (path.t if path.t is not None else np.arange(len(path.position)) / 100.0), path.position, \
        Path(args.csv).stem
else:  # the paper's swing (1.75 m subject) scaled to this one: 0.5 s, 1 ms steps
    k = height / 1.75
    swing = pinleg.min_jerk(start=[0.825 * k, -0.067 * k], end=[0.772 * k, 0.481 * k], duration=0.5, samples=501)
    t, targets, stem = swing.t, swing.position, "swing"

result = pinleg.solve_trajectory(leg, targets, method="lmdls")
print(f"subject {height} m, {mass} kg; {len(t)} targets over {t[-1] - t[0]:.2f} s")
print(f"lmdls: {result.success.sum()}/{len(t)} solved, RMSE {result.rmse:.1e} m, {result.time_s * 1e3:.0f} ms")
for name, lo, hi in zip(leg.joint_names, *np.degrees([result.q.min(0), result.q.max(0)])):
    print(f"  {name:<6} {lo:6.1f} .. {hi:6.1f} deg")
for model in ("gait2392", "rajagopal2016"):
    coords = jointfiles.to_opensim(result.q, leg.joint_names, model=model)
    mot = jointfiles.write_mot(out / f"{stem}_{model}.mot", t, coords.values, coords.names)
    print(f"wrote {mot}: {', '.join(coords.names)}; frames outside the model's ranges: {coords.outside or 'none'}")
