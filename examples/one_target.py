"""One target, several IK methods: the fields of a result, and what an unreachable target gives back.

A target is the toe's position in the hip frame R0 of the leg (x down, y forward, metres). Every method returns
an IKResult: ``q`` (rad), ``success``, ``error`` (m, the distance from the toe at ``q`` to the target),
``iterations`` and ``reason`` (why it stopped). The leg has three joints for a 2-D target, so each method may
pick a different posture; all of them put the toe on the target. A target out of reach is not an exception:
``success`` is False, ``q`` is the closest posture the leg has, and ``reason`` says why.

Run: python one_target.py
"""

import numpy as np

import pinleg

leg = pinleg.Leg.from_urdf()  # the reference leg: a 1.75 m, 75 kg subject (Winter's anthropometry)
target = [0.80, 0.20]  # m: 0.80 below the hip and 0.20 in front of it
print(f"target {target} m in R0, joints {leg.joint_names}")
print(f"{'method':<13}{'q (deg)':>22}{'error (m)':>11}{'iter':>6}  success  reason")
for method in ("analytical", "ccd", "lmdls", "optimization"):
    r = pinleg.solve(leg, target, method=method)
    q_deg = " ".join(f"{a:6.1f}" for a in np.degrees(r.q))
    print(f"{method:<13}{q_deg:>22}{r.error:11.1e}{r.iterations:6d}  {r.success!s:<7}  {r.reason}")
    assert r.success and np.allclose(leg.fk(r.q), target, atol=1e-8)

far = [1.20, 0.30]  # m: 1.24 m from the hip, longer than the whole leg
r = pinleg.solve(leg, far, method="lmdls")
reach = np.linalg.norm(leg.fk(r.q))
print(f"\nunreachable target {far} m: success={r.success}, error {r.error:.3f} m")
print(f"  closest posture {np.degrees(r.q).round(1)} deg puts the toe {reach:.3f} m from the hip")
print(f"  reason: {r.reason}")
