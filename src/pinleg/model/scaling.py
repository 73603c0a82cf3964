"""Scaling the leg to a subject from markers, the first step of OpenSim's workflow (its ``ScaleTool``), before IK.

A segment's length is the distance between the markers on its two ends, a robust value over the frames of a trial
(the median: skin markers slide a few per cent as the joints move, and a static trial gives the same answer):

    thigh = median_k |knee_k - hip_k|,   shank = median_k |ankle_k - knee_k|,   foot = median_k |toe_k - ankle_k|

with the markers in R0 (:func:`pinleg.io.lab.markers_to_r0`), so the distances are those of the sagittal plane the
planar leg lives in. The hip marker is R0's origin where none is given (R0's markers are relative to the hip). A
heel marker fixes where the ``heel`` frame sits in the foot frame: the median over frames of its offset from the
ankle marker, along the ankle-toe line (x, negative behind the ankle) and across it (y, negative below the line),
so the model's heel is where the calcaneus marker is rather than on the foot axis.

The leg is :func:`pinleg.build_leg_urdf` with those lengths: Table 2's limits and comfort zones, Winter's masses
(fractions of ``mass_kg``), centres of mass and radii of gyration (fractions of the measured lengths). A segment
without its markers takes Winter's length for ``height_m``; the height, when not given, is the one whose thigh
plus shank in Winter's table equal the measured ones (it also sets the hip's lateral offset b).

Bad input is a :class:`~pinleg.errors.TargetError` that names the segment and its markers: a marker missing
for a segment (without ``height_m``), a length that varies more than ``max_spread`` between frames (the 10th to
90th percentile, as a share of the median; the heel's distance from the ankle as a share of the foot: mislabelled
or swapped markers, or some in millimetres), a length
outside :data:`PLAUSIBLE_M` (markers on the wrong frames, or millimetres read as metres), a heel too far from the
ankle.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import TargetError
from .anthropometry import REFERENCE_MASS_KG, WINTER_2009, build_leg_urdf, segments
from .leg import Leg

#: Each segment and the marker frames at its two ends.
SEGMENT_MARKERS = {"thigh": ("hip", "knee"), "shank": ("knee", "ankle"), "foot": ("ankle", "toe")}
#: The frames that can carry a marker for scaling.
FRAMES = ("hip", "knee", "ankle", "heel", "toe")
#: Lengths (m) a human segment can have: thigh and shank from a small child's to beyond the tallest adult's
#: (Winter's 0.245 H and 0.246 H for H from 0.6 to 2.4 m); the foot's ankle-to-toe marker distance.
PLAUSIBLE_M = {"thigh": (0.15, 0.6), "shank": (0.15, 0.6), "foot": (0.05, 0.35)}
#: Farthest the heel marker can sit from the ankle marker (m).
MAX_HEEL_M = 0.2
#: Default largest spread of a length between frames: (90th - 10th percentile) / median. Skin markers in walking
#: vary by 1-6 % (the three recorded trials of examples/data).
MAX_SPREAD = 0.15


@dataclass(frozen=True)
class Scaling:
    """A leg scaled to a subject's markers (:func:`scale_leg`).

    ``leg``: the scaled :class:`~pinleg.Leg`; ``urdf``: its URDF text (write it to a file, or pass it to
    ``Leg.from_urdf``); ``lengths``: segment (``thigh``, ``shank``, ``foot``) -> m; ``source``: segment -> where
    its length comes from; ``spread``: measured segment -> (90th - 10th percentile) / median of its length over
    the frames, and ``heel`` -> that of the heel's distance from the ankle / the foot's length; ``factors``:
    segment -> length / the reference leg's (OpenSim's scale factors); ``heel``: (x, y) m of the heel frame in the
    foot frame, or None (on the foot axis, Winter's share); ``height_m``, ``mass_kg``: the subject the masses and
    the hip offset come from; ``frames``: how many frames were measured."""

    leg: Leg
    urdf: str
    lengths: dict[str, float]
    source: dict[str, str]
    spread: dict[str, float]
    factors: dict[str, float]
    heel: tuple[float, float] | None
    height_m: float
    mass_kg: float
    frames: int

    def summary(self) -> str:
        """One line: each segment's length and scale factor, the heel, the subject."""
        parts = [f"{name} {1e3 * value:.1f} mm (x{self.factors[name]:.3f})" for name, value in self.lengths.items()]
        if self.heel is not None:
            parts.append(f"heel at ({1e3 * self.heel[0]:.1f}, {1e3 * self.heel[1]:.1f}) mm in the foot frame")
        return (f"scaled leg from {self.frames} frames: " + ", ".join(parts)
                + f"; height {self.height_m:.3f} m, mass {self.mass_kg:g} kg")


def scale_leg(markers: Mapping[str, np.ndarray], mass_kg: float = REFERENCE_MASS_KG, height_m: float | None = None,
              side: str = "right", comfort: Mapping[str, tuple[float, float]] | None = None,
              max_spread: float = MAX_SPREAD) -> Scaling:
    """The leg of the subject whose markers these are (module docstring for the rules).

    markers: frame name (``hip``, ``knee``, ``ankle``, ``heel``, ``toe``) -> (N, 2) positions in R0 [m], as
    :func:`pinleg.solve_markers` takes them (a static trial, or every frame of a motion trial); mass_kg: the
    subject's mass [kg] (segment masses and inertias; marker IK does not depend on it); height_m: stature [m] for
    the segments without markers and the hip's lateral offset (default: from the measured thigh and shank);
    side: ``right`` or ``left``; comfort: joint -> (lower, upper) rad in place of Table 2's zones; max_spread:
    the largest (90th - 10th percentile) / median of a length over the frames.
    """
    data = _check_markers(markers)
    spread_limit = _check_spread_limit(max_spread)
    lengths, source, spread = {}, {}, {}
    for segment, (a, b) in SEGMENT_MARKERS.items():
        if a in data and b in data:
            dist = np.linalg.norm(data[b] - data[a], axis=1)
            lengths[segment], spread[segment] = _robust_length(segment, f"{a}-{b} markers", dist, spread_limit)
            source[segment] = f"markers {a}-{b}"
    height = _height(lengths, height_m, data)
    for seg in segments(height, mass_kg):
        if seg.name not in lengths:
            lengths[seg.name] = seg.length
            source[seg.name] = f"Winter's table, height {height:.3f} m"
    heel = None
    if "heel" in data:
        heel, spread["heel"] = _heel(data, lengths["foot"], spread_limit)
    text = build_leg_urdf(height, mass_kg, side=side, comfort=comfort, lengths=lengths, heel=heel)
    reference = {seg.name: seg.length for seg in segments()}
    frames = len(next(iter(data.values())))
    return Scaling(leg=Leg.from_urdf(text), urdf=text, lengths=lengths, source=source, spread=spread,
                   factors={k: v / reference[k] for k, v in lengths.items()}, heel=heel, height_m=height,
                   mass_kg=float(mass_kg), frames=frames)


def _check_markers(markers) -> dict[str, np.ndarray]:
    """{frame: (N, 2) array} from ``markers``, or a :class:`TargetError` naming the problem."""
    if not isinstance(markers, Mapping) or not markers:
        raise TargetError("markers must be a non-empty dict from frame names (hip, knee, ankle, heel, toe) to (N, 2) "
                          "arrays in R0 (m)")
    unknown = [n for n in markers if n not in FRAMES]
    if unknown:
        raise TargetError(f"marker frame(s) {unknown} do not scale a segment; frames are: {', '.join(FRAMES)}")
    out = {}
    for name, value in markers.items():
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise TargetError(f"marker {name!r} must be an array of numbers of shape (N, 2), m") from None
        if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 1:
            hint = "; it looks transposed: pass its .T" if arr.ndim == 2 and arr.shape[0] == 2 else ""
            raise TargetError(f"marker {name!r} must have shape (N, 2) in R0 (m), got {arr.shape}{hint}")
        bad = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))
        if bad.size:
            raise TargetError(f"marker {name!r} has NaN or infinite values at frames {bad[:10].tolist()}: fill the "
                              f"gaps first (pinleg.io.readers.fill_gaps) or cut them")
        out[name] = arr
    if len({a.shape for a in out.values()}) != 1:
        raise TargetError("every marker must have the same shape (N, 2); got "
                          + ", ".join(f"{n} {a.shape}" for n, a in out.items()))
    if "hip" not in out:  # R0's markers are relative to the hip: the hip is the origin
        out["hip"] = np.zeros_like(next(iter(out.values())))
    return out


def _check_spread_limit(max_spread) -> float:
    if isinstance(max_spread, bool) or not isinstance(max_spread, (int, float, np.floating)) \
            or not 0 < max_spread <= 1:
        raise TargetError(f"max_spread must be a number in (0, 1], got {max_spread!r}")
    return float(max_spread)


def _robust_length(segment: str, what: str, dist: np.ndarray, max_spread: float) -> tuple[float, float]:
    """(median, spread) of a segment's marker distances (N,) m, or a :class:`TargetError` when they are implausible
    or vary too much between frames."""
    median = float(np.median(dist))
    lo, hi = PLAUSIBLE_M[segment]
    if not lo <= median <= hi:
        unit = ": are they in millimetres?" if median > 10 * hi else ": are the markers on the right frames?"
        raise TargetError(f"the {segment} ({what}) is {median:.4g} m (median over {len(dist)} frames), outside "
                          f"a human {segment}'s {lo}-{hi} m{unit} markers are in metres, in R0")
    p10, p90 = np.percentile(dist, [10.0, 90.0])
    spread = float((p90 - p10) / median)
    if spread > max_spread:
        k = int(np.argmax(np.abs(dist - median)))
        raise TargetError(f"the {segment} ({what}) varies from {p10:.3f} m to {p90:.3f} m between frames "
                          f"(10th-90th percentile: {spread:.0%} of its median {median:.3f} m, above max_spread "
                          f"{max_spread:.0%}; {dist[k]:.3f} m at frame {k}): are markers mislabelled or swapped in "
                          f"some frames, or some in millimetres?")
    return median, spread


def _height(lengths: dict[str, float], height_m, data) -> float:
    """The subject's stature (m): given, or the one whose Winter thigh and shank equal the measured ones; a
    :class:`TargetError` when a segment has no markers and no height is given."""
    missing = [s for s in SEGMENT_MARKERS if s not in lengths]
    if height_m is not None:
        return height_m
    if missing:
        s = missing[0]
        absent = [m for m in SEGMENT_MARKERS[s] if m not in data]
        raise TargetError(f"the {s} needs markers on {' and '.join(SEGMENT_MARKERS[s])} (missing: "
                          f"{', '.join(absent)}): give them, or height_m to take the length of "
                          f"{', '.join(missing)} from Winter's table")
    fractions = {row.name: row.length_per_height for row in WINTER_2009}
    return (lengths["thigh"] + lengths["shank"]) / (fractions["thigh"] + fractions["shank"])


def _heel(data: dict[str, np.ndarray], foot: float, max_spread: float) -> tuple[tuple[float, float], float]:
    """The heel marker's median offset from the ankle in the foot frame, (x along ankle->toe, y across) m, and the
    spread of its distance from the ankle as a share of the foot's length ``foot`` (m; the heel's offset is short,
    so a share of itself would magnify the skin's few millimetres)."""
    if "ankle" not in data or "toe" not in data:
        raise TargetError("a heel marker is placed in the foot frame, which needs the ankle and toe markers too")
    axis = data["toe"] - data["ankle"]
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    across = np.stack([-axis[:, 1], axis[:, 0]], axis=1)  # the foot frame's y: the x axis turned +90 deg about z
    rel = data["heel"] - data["ankle"]
    x, y = np.sum(rel * axis, axis=1), np.sum(rel * across, axis=1)
    dist = np.hypot(x, y)
    p10, median, p90 = np.percentile(dist, [10.0, 50.0, 90.0])
    if median > MAX_HEEL_M:
        raise TargetError(f"the heel marker is {median:.4g} m from the ankle marker (median), farther than a heel "
                          f"can be ({MAX_HEEL_M} m): is it the heel, in metres?")
    spread = float((p90 - p10) / foot)
    if spread > max_spread:
        raise TargetError(f"the heel marker's distance from the ankle varies from {p10:.3f} m to {p90:.3f} m between "
                          f"frames (10th-90th percentile), more than max_spread {max_spread:.0%} of the foot's "
                          f"{foot:.3f} m: is it mislabelled in some frames?")
    return (float(np.median(x)), float(np.median(y))), spread
