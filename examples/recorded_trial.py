"""A recorded walking trial: markers in the lab -> the hip frame R0 -> marker IK -> joint angles -> HTML replay.

The trial is one stride of a healthy adult walking overground (Fukuchi et al. 2018, PeerJ, doi
10.7717/peerj.5960, CC-BY 4.0; the excerpt ships in examples/data, see its README). ``readers.read_trc`` reads
the TRC (its header says millimetres; pinleg works in metres); ``lab.markers_to_r0`` puts the right leg's
markers in R0 (origin the hip marker, the vertical and the walking direction found from the data);
``solve_markers`` fits the leg's frames hip, knee, ankle, heel and toe to them frame by frame (weighted least
squares, as OpenSim's inverse kinematics does); the leg is sized to the subject from its thigh and shank.
``pinleg.viz.save_animation_html`` writes a replay that plays offline in any browser.

Run: python recorded_trial.py [OUTDIR]   (default: $PINLEG_EXAMPLES_OUT or a temporary directory)
"""

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

import pinleg
from pinleg import lab, readers, viz
from pinleg.anthropometry import WINTER_2009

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

# the subject's stature from its thigh and shank (hip-knee and knee-ankle distances; Winter: 0.245 H, 0.246 H)
limb = sum(np.linalg.norm(markers[a] - markers[b], axis=1).mean() for a, b in (("hip", "knee"), ("knee", "ankle")))
height = limb / (WINTER_2009[0].length_per_height + WINTER_2009[1].length_per_height)
leg = pinleg.Leg.from_urdf(pinleg.build_leg_urdf(height, 70.0))  # mass (kg) does not change the angles
result = pinleg.solve_markers(leg, markers)
print(f"leg sized for {height:.2f} m; {result.success.sum()}/{len(result.q)} frames converged; the residual, most"
      " of it at the foot (a model's foot is not the markers' foot), is reported, not judged:")
for frame, err in result.marker_errors.items():
    print(f"  {frame:<6} RMS marker error {1e3 * np.sqrt(np.mean(err**2)):5.1f} mm")
for name, lo, hi in zip(leg.joint_names, *np.degrees([result.q.min(0), result.q.max(0)])):
    print(f"  {name:<6} {lo:6.1f} .. {hi:6.1f} deg")
html = viz.save_animation_html(leg, data.t - data.t[0], {"marker IK": result.q}, out / "recorded_trial.html",
                               targets=markers["toe"], title="Fukuchi et al. 2018, healthy adult: marker IK")
print(f"wrote {html} ({html.stat().st_size / 1e6:.1f} MB): open it in a browser")
