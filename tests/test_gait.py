"""pinleg.motion.gait: sagittal angles from 3-D landmarks, heel strikes, the shipped excerpt."""

from __future__ import annotations

import numpy as np

from pinleg.motion.gait import (
    SPEED_MODEL,
    SpeedChange,
    change_speed,
    clinical_to_q,
    cycle_position,
    heel_strikes,
    load_recordings,
    resample_cycle,
    sagittal_angles,
    swing_weight,
)


def synthetic_walk(n=300, cycles=3):
    """A walker along -x with z up (mm): known thigh, knee and foot angles per frame, both legs."""
    t = np.arange(n) / n * cycles
    thigh = np.radians(15 * np.cos(2 * np.pi * t))            # from the vertical, + forward
    knee = np.radians(30 + 30 * np.sin(2 * np.pi * t))         # flexion
    dorsi = np.radians(10 * np.sin(4 * np.pi * t))
    hip_x = -1000.0 * t                                          # travelling along -x
    frames = []
    for i in range(n):
        lm = {}
        for side, lat in (("left", -100.0), ("right", 100.0)):
            fwd = lambda a: np.array([-np.sin(a), 0.0, -np.cos(a)])  # noqa: E731 (forward is -x)
            hip = np.array([hip_x[i], lat, 900.0])
            knee_p = hip + 430 * fwd(thigh[i])
            shank = thigh[i] - knee[i]
            ankle = knee_p + 430 * fwd(shank)
            foot = shank + np.pi / 2 + dorsi[i]                  # the heel -> toe axis
            heel = ankle - 60 * fwd(foot) + np.array([0, 0, -50.0])
            toe = heel + 200 * fwd(foot)
            for name, p in (("hip", hip), ("knee", knee_p), ("ankle", ankle), ("heel", heel), ("toe", toe)):
                lm[f"{side}_{name}"] = p.tolist()
        frames.append({"landmark_positions": lm})
    return frames, np.stack([thigh, knee, np.pi / 2 + dorsi], axis=1)


def test_sagittal_angles_recover_a_known_walk():
    frames, q = synthetic_walk()
    sag = sagittal_angles(frames, "right", fps=100.0)
    np.testing.assert_allclose(sag.q, q, atol=1e-9)
    assert sag.fps == 100.0 and len(sag.heel_strikes) >= 2


def test_heel_strikes_are_the_leads_maxima():
    x = np.cos(2 * np.pi * np.arange(400) / 100)
    x[201] += 0.001                                              # a jitter near a peak is not a second strike
    np.testing.assert_array_equal(heel_strikes(x), [100, 200, 300])
    pos = cycle_position(400, np.array([100, 200, 300]))
    assert pos[0] == 0 and np.isclose(pos[50], 0.5) and len(pos) == 200


def test_clinical_curves_and_resampling():
    q = clinical_to_q(np.radians([30.0]), np.radians([5.0]), np.radians([-10.0]))
    np.testing.assert_allclose(np.degrees(q), [[30.0, 5.0, 80.0]])
    cyc = np.stack([np.sin(2 * np.pi * np.arange(50) / 50)] * 3, axis=1)
    np.testing.assert_allclose(resample_cycle(cyc, 100)[::2], cyc, atol=1e-12)


def test_shipped_excerpt():
    recs = load_recordings()
    assert {r.frame for r in recs} == {"pelvis", "laboratory"} and len(recs) == 8
    for r in recs:
        assert r.q.shape == (len(r.cycle), 3) and np.all((r.cycle >= 0) & (r.cycle < 1))
        assert 20 < np.degrees(np.ptp(r.q[:, 1])) < 80                 # a knee that flexes as in walking


def test_change_speed_scales_each_phase():
    """Ratios of 1 leave a cycle as it is; otherwise the hip and ankle ranges and the knee's stance and swing
    flexion above its minimum scale by their own ratios."""
    rec = load_recordings()[1]
    q, c = rec.q, rec.cycle
    assert np.allclose(change_speed(q, c, SpeedChange(1.0, 1.0, 1.0, 1.0)), q)
    slow = change_speed(q, c, SPEED_MODEL[0.5])
    for j, r in ((0, SPEED_MODEL[0.5].hip), (2, SPEED_MODEL[0.5].ankle)):
        assert np.isclose(np.ptp(slow[:, j]), r * np.ptp(q[:, j]))
    k0 = q[:, 1].min()
    stance, swing = swing_weight(c) == 0, swing_weight(c) == 1
    assert np.isclose(slow[stance, 1].max() - k0, SPEED_MODEL[0.5].knee_stance * (q[stance, 1].max() - k0))
    assert np.isclose(slow[swing, 1].max() - k0, SPEED_MODEL[0.5].knee_swing * (q[swing, 1].max() - k0))
    assert swing_weight(np.array([0.1, 0.5, 0.75, 0.99])).tolist()[::2] == [0.0, 1.0]
