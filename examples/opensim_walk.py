"""An OpenSim lab pipeline in memory: OpenSim's gait2392 model scaled to subject01, its walking trial and the IK
setup's marker weights -> pinleg's IK (as OpenSim's InverseKinematicsTool defines it, converged) -> an HTML
replay of the skeleton walking, the bones drawn from the model's .vtp meshes, with the model's markers and the
measured ones.

The data are OpenSim's example subject (CC BY 3.0; credits in examples/data/opensim_gait2392/README.md).
``pinleg.osim.read_setup`` reads the setup (its tasks, time range and files, relative to the setup's folder)
without running it, so nothing is written next to it; ``solve_ik`` solves the frames; ``save_replay_html``
writes the replay (open it in any browser; ``walk.html#t=1`` opens it paused at 1 s).

Run: python opensim_walk.py [OUTDIR]   (default: $PINLEG_EXAMPLES_OUT or a temporary directory)
"""

import os
import sys
import tempfile
from pathlib import Path

import numpy as np

import pinleg.osim
from pinleg.io.readers import read_markers

DATA = Path(__file__).resolve().parent / "data" / "opensim_gait2392"
out = Path(sys.argv[1] if len(sys.argv) > 1 else os.environ.get("PINLEG_EXAMPLES_OUT") or tempfile.mkdtemp())
out.mkdir(parents=True, exist_ok=True)

setup = pinleg.osim.read_setup(DATA / "subject01_Setup_IK.xml")
model = pinleg.osim.read_model(setup.model_file.path)
markers = read_markers(setup.marker_file.path)
print(f"{model}; trial {markers.source.name}: {len(markers.t)} frames at {markers.rate:g} Hz, "
      f"{len(markers.names)} markers")
print("data: OpenSim's gait2392 example, subject01 (CC BY 3.0)")

result = pinleg.osim.solve_ik(model, markers, setup.tasks, setup.time_range)
print(f"IK {setup.time_range[0]:g}-{setup.time_range[1]:g} s: {len(result.time)} frames, "
      f"{int(result.success.sum())} converged, marker RMS {1e3 * np.mean(result.marker_rms):.1f} mm (mean), "
      f"in {1e3 * result.time_s:.0f} ms")
knee = np.degrees(result.values[:, model.coordinate_names.index("knee_angle_r")])
print(f"knee_angle_r {knee.min():.1f} .. {knee.max():.1f} deg")

replay = pinleg.osim.save_replay_html(model, result, out / "walk.html", measured=markers)
print(f"{replay.path}: {replay.frames} frames, {replay.size / 1e6:.2f} MB, {len(replay.meshes)} meshes drawn, "
      f"{len(replay.capsules)} bodies as capsules, {len(replay.missing)} meshes missing")
