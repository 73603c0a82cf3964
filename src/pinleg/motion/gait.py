"""Recorded human gait as pinleg postures: sagittal angles from 3-D landmarks, cycles, and the shipped excerpt.

Conventions (radians inside, degrees only in files):

- pinleg's posture q = (hip, knee, ankle): the hip angle is the thigh's angle from the leg frame's down axis,
  positive forward (flexion); the knee angle is flexion (0 straight); the ankle angle is 90 deg + dorsiflexion
  (the foot at 90 deg to the shank in neutral, as pinleg's toe lies on a line through the ankle at 90 deg to the
  shank). A clinical curve (hip flexion, knee flexion, ankle dorsiflexion) maps with :func:`clinical_to_q`.
- The frame of the hip angle: a normative group curve measures hip flexion from the pelvis, a marker walk's
  thigh angle is measured from the laboratory vertical. pinleg keeps each recording in its own frame (the leg
  frame R0 is the pelvis for one, the laboratory for the other); the two toe paths differ by a rotation about
  the hip of the pelvis tilt (about 10 deg forward in walking). The ``human`` method is trained on both.
- From landmarks (:func:`sagittal_angles`): the vertical is the axis along which the hips sit highest above the
  ankles, the direction of walking the horizontal axis along which the hips travel furthest (its sign, the
  direction of travel); each
  segment is projected onto that sagittal plane. Thigh = hip -> knee, shank = knee -> ankle, foot = heel -> toe
  (the foot's long axis, near horizontal when standing: dorsiflexion = foot angle - shank angle - 90 deg).
- Cycles (:func:`heel_strikes`): initial contacts where the heel is furthest ahead of the hips (the kinematic
  event of Zeni et al. 2008, Gait & Posture 27(4):710-714), at least 0.6 of the median stride apart.
"""

from __future__ import annotations

import json
from importlib import resources
from typing import NamedTuple

import numpy as np

from ..errors import PinlegError

#: The shipped excerpt of recorded gait (sagittal angles per recording), with its attribution beside it.
CYCLES_FILE = "gait_cycles.json"


class SagittalAngles(NamedTuple):
    """One leg of one trial, frame by frame: ``q`` (N, 3) rad (hip from the laboratory vertical, knee flexion,
    ankle 90 deg + dorsiflexion), ``heel_strikes`` frame indices, ``fps`` (Hz)."""

    q: np.ndarray
    heel_strikes: np.ndarray
    fps: float


class Recording(NamedTuple):
    """A recorded gait cycle sequence in pinleg's convention: ``name``, ``q`` (N, 3) rad over whole cycles
    (first to last initial contact), ``cycle`` (N,) position in the gait cycle in [0, 1) per sample (0 at initial
    contact), ``frame`` ("pelvis" or "laboratory": what the hip angle is measured from), ``source``, ``speed``
    (m/s, the walking speed where the recording states it; None: taken as :data:`COMFORTABLE_SPEED`) and
    ``walker`` (who walked: both legs of a trial share it, both group curves are "group"; "" : the name)."""

    name: str
    q: np.ndarray
    cycle: np.ndarray
    frame: str
    source: str
    speed: float | None = None
    walker: str = ""

    @property
    def who(self) -> str:
        """The walker, or the recording's name where none is given."""
        return self.walker or self.name


def clinical_to_q(hip_flexion, knee_flexion, ankle_dorsiflexion) -> np.ndarray:
    """pinleg postures (N, 3) rad from clinical angles (N,) rad: (hip, knee, pi/2 + dorsiflexion)."""
    return np.stack([np.asarray(hip_flexion, float), np.asarray(knee_flexion, float),
                     np.pi / 2 + np.asarray(ankle_dorsiflexion, float)], axis=-1)


def _axes(hips: np.ndarray, ankles: np.ndarray) -> tuple[int, int, float]:
    """(vertical axis, walking axis, sign of travel) from the hips' and ankles' positions (N, 3): the vertical is
    the axis along which the hips sit highest above the ankles, the walking axis the other axis of largest travel
    of the hips."""
    vertical = int(np.argmax(np.mean(hips - ankles, axis=0)))
    horizontal = [a for a in range(3) if a != vertical]
    travel = hips[-1] - hips[0]
    walk = horizontal[int(np.argmax(np.abs(travel[horizontal])))]
    return vertical, walk, float(np.sign(travel[walk]) or 1.0)


def _angle_from_down(v: np.ndarray) -> np.ndarray:
    """Angle (rad) of sagittal vectors v (N, 2) = (forward, up) from straight down, positive forward."""
    return np.arctan2(v[:, 0], -v[:, 1])


def sagittal_angles(frames: list, side: str, fps: float) -> SagittalAngles:
    """pinleg postures of one leg (``side`` "left"/"right") from landmark frames (dicts of 3-D points in mm)."""
    names = ("hip", "knee", "ankle", "heel", "toe")
    pts = {n: np.array([f["landmark_positions"][f"{side}_{n}"] for f in frames], dtype=float) for n in names}
    pelvis = np.array([(np.array(f["landmark_positions"]["left_hip"]) + f["landmark_positions"]["right_hip"]) / 2
                       for f in frames])
    if not np.all(np.isfinite(pelvis)):
        raise PinlegError(f"{side}: landmark positions have non-finite values")
    vertical, walk, sign = _axes(pelvis, pts["ankle"])
    return _angles({**pts, "pelvis": pelvis}, vertical, walk, sign, fps)


#: Harrington et al. (2007), J Biomech 40(3):595-602, the regressions on pelvic width PW (ASIS to ASIS) and depth
#: PD (mid-ASIS to mid-PSIS) alone: the hip centre from mid-ASIS in the pelvis frame (x anterior, y superior,
#: z lateral), x = -0.24 PD - 9.9 mm, y = -0.30 PW - 10.9 mm, z = 0.33 PW + 7.3 mm. Here (slope, offset in m).
HARRINGTON = {"anterior": (-0.24, -0.0099), "superior": (-0.30, -0.0109), "lateral": (0.33, 0.0073)}


class HipCentres(NamedTuple):
    """Both hip centres (N, 3) m in the markers' axes, and the pelvis width and depth (N,) m they come from."""

    right: np.ndarray
    left: np.ndarray
    width: np.ndarray
    depth: np.ndarray


def harrington_hip_centres(r_asis, l_asis, r_psis, l_psis) -> HipCentres:
    """The hip centres from the four pelvis markers (N, 3) m by :data:`HARRINGTON`, frame by frame: the pelvis
    frame's z from the left to the right ASIS, x (anterior) the mid-PSIS -> mid-ASIS direction made normal to z,
    y = z x x (superior)."""
    ra, la, rp, lp = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (r_asis, l_asis, r_psis, l_psis))
    if not all(np.all(np.isfinite(v)) for v in (ra, la, rp, lp)):
        raise PinlegError("pelvis markers (ASIS, PSIS) have missing or non-finite values: fill the gaps first")
    mid_asis, mid_psis = (ra + la) / 2, (rp + lp) / 2
    width = np.linalg.norm(ra - la, axis=1)
    depth = np.linalg.norm(mid_asis - mid_psis, axis=1)
    z = (ra - la) / width[:, None]
    fwd = mid_asis - mid_psis
    x = fwd - np.sum(fwd * z, axis=1)[:, None] * z
    x /= np.linalg.norm(x, axis=1)[:, None]
    y = np.cross(z, x)
    (ka, ca), (ks, cs), (kl, cl) = (HARRINGTON[k] for k in ("anterior", "superior", "lateral"))
    base = mid_asis + (ka * depth + ca)[:, None] * x + (ks * width + cs)[:, None] * y
    side = (kl * width + cl)[:, None] * z
    return HipCentres(base + side, base - side, width, depth)


def marker_landmarks(positions: dict, side: str) -> dict[str, np.ndarray]:
    """One leg's landmarks (N, 3) m from anatomical skin markers named as in the Fukuchi et al. (2018) and Shida
    et al. (2023) sets (``R.ASIS``, ``R.PSIS``, ``R.Knee``, ``R.Ankle``, ``R.Heel``, ``R.MT1``, ``R.MT5`` and
    ``L.``): hip = the Harrington hip centre, knee = the lateral knee marker, ankle = the lateral malleolus, heel,
    toe = the middle of the first and fifth metatarsal heads (the lateral offsets drop out in the sagittal
    projection), and ``pelvis_forward``, the mid-PSIS -> mid-ASIS direction (the walking direction on a
    treadmill, where the hips do not travel)."""
    s = {"right": "R", "left": "L"}[side]
    try:
        hips = harrington_hip_centres(*(positions[k] for k in ("R.ASIS", "L.ASIS", "R.PSIS", "L.PSIS")))
        out = {"hip": hips.right if s == "R" else hips.left, "knee": positions[f"{s}.Knee"],
               "ankle": positions[f"{s}.Ankle"], "heel": positions[f"{s}.Heel"],
               "toe": (positions[f"{s}.MT1"] + positions[f"{s}.MT5"]) / 2}
    except KeyError as exc:
        raise PinlegError(f"marker {exc.args[0]} is missing: the trial needs R/L.ASIS, R/L.PSIS and the {s}. "
                          "Knee, Ankle, Heel, MT1, MT5 markers") from None
    mid = lambda a, b: (positions[a] + positions[b]) / 2  # noqa: E731
    out["pelvis_forward"] = mid("R.ASIS", "L.ASIS") - mid("R.PSIS", "L.PSIS")
    out["pelvis"] = (hips.right + hips.left) / 2
    return out


def landmark_angles(points: dict[str, np.ndarray], fps: float) -> SagittalAngles:
    """pinleg postures of one leg from its landmarks (N, 3) m (:func:`marker_landmarks`: hip, knee, ankle, heel,
    toe, pelvis = the middle of both hips, pelvis_forward): the vertical is the axis along which the hip sits
    highest above the ankle, the walking direction the horizontal axis of the pelvis's forward direction (its
    sign, forward); each segment projected onto that plane, angles as :func:`sagittal_angles`."""
    for name in ("hip", "knee", "ankle", "heel", "toe", "pelvis"):
        if not np.all(np.isfinite(points[name])):
            raise PinlegError(f"landmark {name} has missing or non-finite values: fill the gaps first")
    vertical = int(np.argmax(np.mean(points["hip"] - points["ankle"], axis=0)))
    horizontal = [a for a in range(3) if a != vertical]
    ahead = np.mean(points["pelvis_forward"], axis=0)
    walk = horizontal[int(np.argmax(np.abs(ahead[horizontal])))]
    return _angles(points, vertical, walk, float(np.sign(ahead[walk]) or 1.0), fps)


def _angles(points: dict[str, np.ndarray], vertical: int, walk: int, sign: float, fps: float) -> SagittalAngles:
    """The sagittal angles (:class:`SagittalAngles`) of landmarks (N, 3) in any unit, given the axes."""
    def sag(p):  # (forward, up)
        return np.stack([sign * p[:, walk], p[:, vertical]], axis=1)

    hip, knee, ankle, heel, toe = (sag(points[n]) for n in ("hip", "knee", "ankle", "heel", "toe"))
    thigh = _angle_from_down(knee - hip)
    shank = _angle_from_down(ankle - knee)
    foot = _angle_from_down(toe - heel)                 # about +90 deg when the foot is flat
    q = np.stack([thigh, np.unwrap(thigh - shank), np.pi / 2 + np.unwrap(foot - shank - np.pi / 2)], axis=1)
    return SagittalAngles(q=q, heel_strikes=heel_strikes(heel[:, 0] - sag(points["pelvis"])[:, 0]), fps=float(fps))


def heel_strikes(heel_ahead: np.ndarray) -> np.ndarray:
    """Frames of initial contact: the local maxima of the heel's lead over the hips (m) that rise above the
    series' middle, at least 0.6 of the median spacing apart (Zeni et al. 2008)."""
    x = np.asarray(heel_ahead, dtype=float)
    mid = 0.5 * (x.max() + x.min())
    peaks = [i for i in range(1, len(x) - 1) if x[i] >= x[i - 1] and x[i] > x[i + 1] and x[i] > mid]
    if len(peaks) < 2:
        return np.asarray(peaks, dtype=int)
    gap = np.median(np.diff(peaks))
    keep = [peaks[0]]
    for p in peaks[1:]:
        if p - keep[-1] >= 0.6 * gap:
            keep.append(p)
        elif x[p] > x[keep[-1]]:
            keep[-1] = p
    return np.asarray(keep, dtype=int)


def cycle_position(n: int, strikes: np.ndarray) -> np.ndarray:
    """Position in the gait cycle in [0, 1) of frames strikes[0] .. strikes[-1] - 1, linear between strikes."""
    s = np.asarray(strikes)
    frames = np.arange(s[0], s[-1])
    k = np.searchsorted(s, frames, side="right") - 1
    return (frames - s[k]) / (s[k + 1] - s[k])


def load_recordings() -> list[Recording]:
    """The shipped excerpt (models/gait_cycles.json, attribution in models/gait_data.LICENSE.md): whole cycles
    of each recording in pinleg's convention (angles stored in degrees, returned in rad)."""
    text = resources.files("pinleg").joinpath("models").joinpath(CYCLES_FILE).read_text()
    data = json.loads(text)
    out = []
    for r in data["recordings"]:
        out.append(Recording(name=r["name"], q=np.radians(np.array(r["q_deg"], dtype=float)),
                             cycle=np.array(r["cycle"], dtype=float), frame=r["frame"], source=r["source"],
                             speed=r.get("speed_m_s"), walker=r.get("walker", "")))
    return out


def resample_cycle(q: np.ndarray, n: int) -> np.ndarray:
    """One closed cycle q (M, 3) (sample M would equal sample 0) resampled to n samples, periodic linear."""
    m = len(q)
    x = np.arange(m + 1) / m
    closed = np.vstack([q, q[:1]])
    t = np.arange(n) / n
    return np.stack([np.interp(t, x, closed[:, j]) for j in range(q.shape[1])], axis=1)


class SpeedChange(NamedTuple):
    """How a gait cycle's joint excursions change with walking speed, as ratios to the recording's own:
    ``hip`` (hip range about its mid-range), ``knee_stance`` (knee flexion in stance above the cycle's minimum,
    the knee's extension near initial contact: the loading-response bump), ``knee_swing`` (knee flexion in swing
    above the same minimum), ``ankle`` (ankle
    range about its mid-range)."""

    hip: float
    knee_stance: float
    knee_swing: float
    ankle: float


#: The walking speed (m/s) a recording is taken to be at: comfortable walking (the SPEED_MODEL ratios are to it).
COMFORTABLE_SPEED = 1.3
#: Modelling assumptions (docs/human.md "Speed"): joint excursions at a walking speed (m/s) as ratios to
#: comfortable walking (about 1.3 m/s). The fast end is rounded from the trends reported for healthy adults (hip
#: range about 42 / 52 deg, knee loading-response flexion about 19 / 27 deg, knee swing peak about 61 / 66 deg,
#: ankle range about 28 / 34 deg at 1.3 / 2.0 m/s); the slow end's hip and knee-stance ratios are rounded from the
#: treadmill walker at 0.47 m/s (hip range 0.85-0.89, knee loading-response flexion 0.71-0.77 of comfortable
#: walkers' over 30 cycles), the swing and ankle ratios from the same trends.
SPEED_MODEL = {
    0.5: SpeedChange(hip=0.80, knee_stance=0.70, knee_swing=0.85, ankle=0.70),
    0.8: SpeedChange(hip=0.90, knee_stance=0.85, knee_swing=0.93, ankle=0.85),
    1.7: SpeedChange(hip=1.12, knee_stance=1.25, knee_swing=1.04, ankle=1.12),
    2.0: SpeedChange(hip=1.22, knee_stance=1.40, knee_swing=1.07, ankle=1.22),
}


def speed_ratios(speed: float) -> SpeedChange:
    """The :data:`SPEED_MODEL` ratios at ``speed`` (m/s): interpolated between the model's speeds and
    :data:`COMFORTABLE_SPEED` (all 1), held at the model's ends beyond them."""
    speeds = sorted([*SPEED_MODEL, COMFORTABLE_SPEED])
    table = np.array([SPEED_MODEL.get(v, SpeedChange(1.0, 1.0, 1.0, 1.0)) for v in speeds])
    return SpeedChange(*(float(np.interp(speed, speeds, table[:, j])) for j in range(table.shape[1])))


def speed_change(source: float | None, target: float) -> SpeedChange:
    """How a recording walked at ``source`` m/s (None: :data:`COMFORTABLE_SPEED`) changes when walked at
    ``target`` m/s: the model's ratios at the target over those at the source (:func:`speed_ratios`)."""
    to, at = speed_ratios(target), speed_ratios(COMFORTABLE_SPEED if source is None else source)
    return SpeedChange(*(a / b for a, b in zip(to, at)))


def _smoothstep(x: np.ndarray, a: float, b: float) -> np.ndarray:
    """0 below a, 1 above b, a cubic ramp between."""
    t = np.clip((x - a) / (b - a), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def swing_weight(cycle: np.ndarray) -> np.ndarray:
    """How much of each gait-cycle position (N,) in [0, 1) counts as swing: 0 in stance, rising over 40-60 %
    (pre-swing), 1 in swing, falling back over 90-100 % (before the next initial contact)."""
    c = np.mod(np.asarray(cycle, dtype=float), 1.0)
    return _smoothstep(c, 0.40, 0.60) * (1.0 - _smoothstep(c, 0.90, 1.00))


def change_speed(q: np.ndarray, cycle: np.ndarray, change: SpeedChange) -> np.ndarray:
    """Postures q (N, 3) rad over gait-cycle positions ``cycle`` (N,) with their excursions changed as
    ``change`` says: hip and ankle scaled about their mid-range, the knee's flexion above its minimum over the cycle
    scaled by ``knee_stance`` in stance and ``knee_swing`` in swing (blended by :func:`swing_weight`)."""
    q = np.array(q, dtype=float)
    c = np.mod(np.asarray(cycle, dtype=float), 1.0)
    out = q.copy()
    for j, r in ((0, change.hip), (2, change.ankle)):
        mid = 0.5 * (q[:, j].max() + q[:, j].min())
        out[:, j] = mid + r * (q[:, j] - mid)
    k0 = float(q[:, 1].min())
    w = swing_weight(c)
    out[:, 1] = k0 + (q[:, 1] - k0) * (change.knee_stance + (change.knee_swing - change.knee_stance) * w)
    return out
