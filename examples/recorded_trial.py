"""A recorded walking trial: markers in the lab -> the hip frame R0 -> marker IK -> joint angles -> HTML replay.

The trial is one stride of a healthy adult walking overground (Fukuchi et al. 2018, PeerJ, doi
10.7717/peerj.5960, CC-BY 4.0; the excerpt ships in examples/data, see its README). ``readers.read_trc`` reads
the TRC (its header says millimetres; pinleg works in metres); ``lab.markers_to_r0`` puts the right leg's
markers in R0 (origin the hip marker, the vertical and the walking direction found from the data);
``solve_markers`` fits the leg's frames hip, knee, ankle, heel and toe to them frame by frame (weighted least
squares, as OpenSim's inverse kinematics does), first on the reference leg, then on the leg scaled to the
subject's markers (``pinleg.scale_leg``: segment lengths and the heel from the markers, OpenSim's scaling step).
``pinleg.viz.save_animation_html`` writes a replay that plays offline in any browser.

Run: python recorded_trial.py [OUTDIR]   (default: $PINLEG_EXAMPLES_OUT or a temporary directory)
"""

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

import pinleg
from pinleg import viz
from pinleg.io import lab, readers

DATA = Path(__file__).resolve().parent / "data"
out = Path(sys.argv[1] if len(sys.argv) > 1 else os.environ.get("PINLEG_EXAMPLES_OUT") or tempfile.mkdtemp())
out.mkdir(parents=True, exist_ok=True)

data = readers.read_trc(DATA / "fukuchi2018_healthy.trc")
print(f"{data.source.name}: {len(data.t)} frames at {data.rate:g} Hz, unit {data.unit}, markers {data.names}")
print("data: Fukuchi et al. 2018, PeerJ, doi 10.7717/peerj.5960 (CC-BY 4.0)")
mapping = {"RHip": "hip", "RKnee": "knee", "RAnkle": "ankle", "RHeel": "heel", "RToe": "toe"}  # file -> leg
r0 = lab.markers_to_r0(data, hip="RHip", names=list(mapping), heel="RHeel", toe="RToe")
markers = {frame: r0.positions[name] for name, frame in mapping.items()}
print(f"R0: up {r0.frame.up.round(3)}, forward {r0.frame.forward.round(3)} in the lab's axes")

reference = pinleg.solve_markers(pinleg.Leg.from_urdf(), markers)  # the 1.75 m reference subject
scaling = pinleg.scale_leg(markers, mass_kg=70.0)  # medians over the frames; mass (kg) does not change the angles
print(scaling.summary())
leg = scaling.leg
result = pinleg.solve_markers(leg, markers)
print(f"{result.success.sum()}/{len(result.q)} frames converged; RMS marker error {1e3 * reference.rmse:.1f} mm on "
      f"the reference leg, {1e3 * result.rmse:.1f} mm on the scaled leg (reported, not judged):")
for frame, err in result.marker_errors.items():
    before = reference.marker_errors[frame]
    print(f"  {frame:<6} {1e3 * np.sqrt(np.mean(before**2)):5.1f} mm -> {1e3 * np.sqrt(np.mean(err**2)):5.1f} mm")
for name, lo, hi in zip(leg.joint_names, *np.degrees([result.q.min(0), result.q.max(0)])):
    print(f"  {name:<6} {lo:6.1f} .. {hi:6.1f} deg")
html = viz.save_animation_html(leg, data.t - data.t[0], {"marker IK": result.q}, out / "recorded_trial.html",
                               targets=markers["toe"], title="Fukuchi et al. 2018, healthy adult: marker IK")
print(f"wrote {html} ({html.stat().st_size / 1e6:.1f} MB): open it in a browser")
