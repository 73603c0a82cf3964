"""pinleg.motion.gait: sagittal angles from 3-D landmarks, heel strikes, the shipped excerpt."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pinleg.errors import PinlegError
from pinleg.io.readers import read_c3d
from pinleg.motion.gait import (
    COMFORTABLE_SPEED,
    HARRINGTON,
    SPEED_MODEL,
    SpeedChange,
    change_speed,
    clinical_to_q,
    cycle_position,
    harrington_hip_centres,
    heel_strikes,
    landmark_angles,
    load_recordings,
    marker_landmarks,
    resample_cycle,
    sagittal_angles,
    speed_change,
    speed_ratios,
    swing_weight,
)

SLOW = Path(__file__).resolve().parents[1] / "examples" / "data" / "fukuchi2018_slow.c3d"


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
    assert {r.frame for r in recs} == {"pelvis", "laboratory"} and len(recs) == 12
    slow = [r for r in recs if r.who == "fukuchi2018_slow"]
    assert len(slow) == 2 and all(r.speed == 0.47 for r in slow) and all(r.speed is None for r in recs[:8])
    shida = [r for r in recs if r.who == "shida2023_parkinson"]
    assert len(shida) == 2 and all(r.speed == 0.55 for r in shida)
    assert all(int(np.sum(np.diff(r.cycle) < 0)) + 1 == 3 for r in shida)        # its first three cycles a leg
    assert {r.who for r in recs if r.frame == "pelvis"} == {"group"}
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


def _rotation(seed):
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


@pytest.mark.parametrize("seed", [0, 1])
def test_harrington_hip_centres_in_the_pelvis_frame(seed):
    """A pelvis of known width (0.25 m) and depth (0.15 m) turned and moved anywhere: each hip centre sits where
    the regressions put it in the pelvis frame (x anterior, y superior, z to the right of mid-ASIS), in m."""
    rot, shift = _rotation(seed), np.array([1.0, -2.0, 0.9])
    local = {"r_asis": [0.0, 0.0, 0.125], "l_asis": [0.0, 0.0, -0.125], "r_psis": [-0.15, 0.02, 0.04],
             "l_psis": [-0.15, 0.02, -0.04]}
    world = {k: (np.array(v) @ rot.T + shift)[None, :] for k, v in local.items()}
    hips = harrington_hip_centres(world["r_asis"], world["l_asis"], world["r_psis"], world["l_psis"])
    pd = np.hypot(0.15, 0.02)                                   # mid-ASIS to mid-PSIS
    assert np.isclose(hips.width[0], 0.25) and np.isclose(hips.depth[0], pd)
    (ka, ca), (ks, cs), (kl, cl) = HARRINGTON["anterior"], HARRINGTON["superior"], HARRINGTON["lateral"]
    x = np.array([0.15, -0.02, 0.0]) / pd                       # anterior: mid-PSIS -> mid-ASIS
    y = np.cross([0.0, 0.0, 1.0], x)
    for got, lateral in ((hips.right[0], 1.0), (hips.left[0], -1.0)):
        want = (ka * pd + ca) * x + (ks * 0.25 + cs) * y + lateral * (kl * 0.25 + cl) * np.array([0.0, 0.0, 1.0])
        np.testing.assert_allclose((got - shift) @ rot, want, atol=1e-12)
    assert np.isclose(HARRINGTON["lateral"][1], 0.0073) and np.isclose(HARRINGTON["anterior"][0], -0.24)
    with pytest.raises(PinlegError, match="pelvis markers"):
        harrington_hip_centres(world["r_asis"] * np.nan, world["l_asis"], world["r_psis"], world["l_psis"])


def test_landmark_angles_on_a_treadmill():
    """The synthetic walk with the hips held in place (a treadmill): the walking direction comes from the
    pelvis's forward direction, not from travel, and the angles are recovered."""
    frames, q = synthetic_walk()
    pts = {n: np.array([f["landmark_positions"][f"right_{n}"] for f in frames]) / 1000.0
           for n in ("hip", "knee", "ankle", "heel", "toe")}
    travel = pts["hip"] - pts["hip"][:1]
    pts = {n: v - travel for n, v in pts.items()}                # the belt carries the feet back
    pts["pelvis"] = pts["hip"]
    pts["pelvis_forward"] = np.tile([-1.0, 0.0, 0.0], (len(q), 1))
    sag = landmark_angles(pts, fps=100.0)
    np.testing.assert_allclose(sag.q, q, atol=1e-9)
    assert len(sag.heel_strikes) >= 2


def test_the_slow_treadmill_excerpt():
    """The shipped excerpt of the treadmill trial at 0.47 m/s (anatomical markers, hip centres by Harrington):
    a stride per leg of about 2 s, the thigh swinging about the vertical, a knee that flexes in swing."""
    data = read_c3d(SLOW)
    for side in ("right", "left"):
        sag = landmark_angles(marker_landmarks(data.positions, side), data.rate)
        stride = np.diff(sag.heel_strikes) / data.rate
        assert len(stride) >= 1 and np.all((1.5 < stride) & (stride < 2.5)), stride
        hip, knee = np.degrees(sag.q[:, 0]), np.degrees(sag.q[:, 1])
        assert -25 < hip.min() < -5 and 15 < hip.max() < 35 and 50 < knee.max() < 75 and knee.min() < 15
    with pytest.raises(PinlegError, match="R.MT1"):
        marker_landmarks({k: v for k, v in data.positions.items() if k != "R.MT1"}, "right")


def test_speed_change_is_relative_to_the_recordings_own_speed():
    assert speed_ratios(COMFORTABLE_SPEED) == SpeedChange(1.0, 1.0, 1.0, 1.0)
    assert speed_ratios(0.5) == SPEED_MODEL[0.5] and speed_ratios(0.2) == SPEED_MODEL[0.5]   # held at the ends
    assert speed_change(None, 2.0) == SPEED_MODEL[2.0]
    np.testing.assert_allclose(speed_change(0.47, 0.47), 1.0)
    up = speed_change(0.5, COMFORTABLE_SPEED)                   # a slow walker made comfortable
    np.testing.assert_allclose(up, [1 / r for r in SPEED_MODEL[0.5]])
