"""example-robot-data's human model: its left leg as a pinleg chain, a swing of the toe, solved two ways.

``Leg.human(side="left")`` finds the model's URDF in the installed example-robot-data package, keeps the
sagittal joints left_hip_Z, left_knee_Z and left_ankle_Z (the others locked), and puts the tip ``left_toe`` at the
front of the foot's sole (the model's own ``left_foot`` frame sits on the ankle's axis, where the ankle could not
move it). Targets are in the model's world frame (x forward, y up, metres), not in the reference leg's R0. The
swing here runs between the toe positions of two postures (minimum jerk, 0.5 s); the leg is redundant, so how a
method chooses among the postures that reach the path shows: lmdls's default comfort motion drifts towards the
middle of this model's wide joint ranges, null_gain=0 (the paper's iteration) stays near the start.

Run: python human_urdf.py
"""

import numpy as np

import pinleg

leg = pinleg.Leg.human(side="left")
print(leg)
print(f"frames {leg.frames}; sagittal plane: world axes {leg.plane}")
for name, lo, hi in zip(leg.joint_names, np.degrees(leg.lower), np.degrees(leg.upper)):
    print(f"  {name:<13} range {lo:6.1f} .. {hi:6.1f} deg")

q_start, q_end = np.radians([-15.0, 10.0, -20.0]), np.radians([30.0, 15.0, 10.0])  # push-off, heel strike
swing = pinleg.min_jerk(leg.fk(q_start), leg.fk(q_end), duration=0.5, samples=251)
print(f"swing of the toe from {swing.position[0].round(3)} to {swing.position[-1].round(3)} m (x forward, y up)")
for label, options in (("lmdls", {}), ("lmdls, null_gain=0", {"null_gain": 0.0})):
    r = pinleg.solve_trajectory(leg, swing.position, method="lmdls", q0=q_start, **options)
    mid, end = np.degrees(r.q[len(r.q) // 2]).round(1), np.degrees(r.q[-1]).round(1)
    print(f"{label:<19} {r.success.sum()}/{len(r.q)} solved, RMSE {r.rmse:.1e} m; posture mid-swing {mid}, "
          f"at the end {end} deg; within limits: {bool(leg.within_limits(r.q).all())}")
