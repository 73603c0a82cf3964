"""Check pinleg's coordinate mapping against an OpenSim gait model file: signs right means constant segment offsets.

For random postures q of the reference leg inside its limits, the mapped coordinates
(pinleg.io.jointfiles.to_opensim) are set on the OpenSim model (every other coordinate at 0) and the sagittal angle
of each segment is compared with pinleg's: thigh (hip -> knee), shank (knee -> ankle) and foot (ankle -> toe),
measured from "down" toward "forward". With the right signs the difference is a constant per segment (the two
models' different anatomy at zero angles) up to the few degrees the OpenSim knee's coupled translations make;
a wrong sign makes it swing by tens of degrees. Needs OpenSim and the model file (gait2392 or Rajagopal 2016, as
distributed with OpenSim):

    python scripts/check_opensim_mapping.py --model PATH/gait2392_thelen2003muscle.osim --kind gait2392
    python scripts/check_opensim_mapping.py --model PATH/Rajagopal2016.osim --kind rajagopal2016
"""

from __future__ import annotations

import argparse
import sys

import numpy as np
import pinocchio as pin

import pinleg
from pinleg.io.jointfiles import OPENSIM_MODELS, to_opensim

#: the bodies whose origins are the hip, knee, ankle and toe joint centres in both models
BODIES = ("femur_r", "tibia_r", "talus_r", "toes_r")


def pinleg_angles(leg, q) -> np.ndarray:
    pin.framesForwardKinematics(leg.model, leg.data, q)
    p = [leg.data.oMf[leg.model.getFrameId(n)].translation for n in ("hip", "knee", "ankle", "toe")]
    return np.degrees([np.arctan2(b[1] - a[1], b[0] - a[0]) for a, b in zip(p, p[1:])])  # R0: x down, y forward


def opensim_angles(model, state, values: dict) -> np.ndarray:
    coords = model.getCoordinateSet()
    for i in range(coords.getSize()):
        coords.get(i).setValue(state, 0.0, False)
    for name, value in values.items():
        coords.get(name).setValue(state, float(value), False)
    model.realizePosition(state)
    p = [model.getBodySet().get(b).getPositionInGround(state).to_numpy() for b in BODIES]
    return np.degrees([np.arctan2(b[0] - a[0], -(b[1] - a[1])) for a, b in zip(p, p[1:])])  # ground: Y up, X fwd


def main(argv=None) -> int:
    import opensim

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True, help="the OpenSim model file (.osim)")
    ap.add_argument("--kind", required=True, choices=list(OPENSIM_MODELS))
    ap.add_argument("--samples", type=int, default=50)
    args = ap.parse_args(argv)
    opensim.Logger.setLevelString("error")
    opensim.Logger.removeFileSink()
    model = opensim.Model(args.model)
    state = model.initSystem()
    leg = pinleg.Leg.from_urdf()
    q = leg.random_configurations(args.samples, seed=1, margin=0.05)
    mapped = to_opensim(q, leg.joint_names, args.kind)
    diff = np.array([opensim_angles(model, state, dict(zip(mapped.names, v))) - pinleg_angles(leg, qi)
                     for qi, v in zip(q, mapped.values)])
    diff = (diff + 180.0) % 360.0 - 180.0  # angles differ modulo a turn
    print(f"{args.kind}: segment angle, model minus pinleg, over {args.samples} postures (deg)")
    for i, seg in enumerate(("thigh", "shank", "foot")):
        print(f"  {seg:6s} mean {diff[:, i].mean():7.2f}   spread (max - min) {np.ptp(diff[:, i]):5.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
