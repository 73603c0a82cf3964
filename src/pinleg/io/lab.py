"""Laboratory coordinates to pinleg's sagittal frame R0 (x down, y forward, origin at the hip).

A marker file holds 3-D positions in the laboratory's axes; pinleg's targets live in R0, the hip frame of the
model (``docs/model.md``): x down, y forward, z lateral, metres. The step, for each frame i (``docs/data.md``):

1. origin: the hip marker h_i (R0 moves with the hip; the pelvis's tilt is not removed: "down" is the
   laboratory's vertical, not the pelvis axis);
2. up u: given, or found from the data: the coordinate axis (with its sign) along which the hip sits highest
   above the other leg markers on average, d = mean_i,m (h_i - p_m,i); labs align one axis with gravity, so the
   estimate is snapped to the nearest signed axis. A TRC file's convention is Y up (as in OpenSim); when the
   data says otherwise pinleg follows the data and warns;
3. forward f: given, or the hip's mean horizontal velocity (h_N - h_1) / (t_N - t_1) projected off u, when the
   hip travels at least :data:`MIN_SPEED` m/s (overground walking); otherwise (a treadmill, where the hip
   stays in place) the foot's mean heel-to-toe direction projected off u;
4. projection onto the sagittal plane spanned by (u, f): x_i = -(p_i - h_i) . u, y_i = (p_i - h_i) . f; the
   lateral part z_i = (p_i - h_i) . (f x u), R0's z, is dropped (it is reported in :class:`R0Markers`).

A marker farther from the hip than :data:`MAX_LEG` m (longer than any human leg) is refused: it is almost
always a file in millimetres whose header says metres.
"""

from __future__ import annotations

import warnings
from typing import NamedTuple

import numpy as np

from ..errors import DataError
from .readers import MAX_GAP, MarkerData, fill_gaps

#: Hip speed [m/s] above which the hip's own travel gives the walking direction (slow pathological walking is
#: about 0.3 m/s; a treadmill trial's hip drifts far less).
MIN_SPEED = 0.15
#: The farthest a leg marker can be from the hip marker [m]: longer than any human leg.
MAX_LEG = 1.5
_AXES = {"x": 0, "y": 1, "z": 2}


class SagittalFrame(NamedTuple):
    """The sagittal plane of one trial in the laboratory's axes.

    up: (3,) unit vertical (up) [-]; forward: (3,) unit walking direction, perpendicular to up [-];
    up_from / forward_from: how each was found ("given", "data", "hip velocity", "heel to toe")."""

    up: np.ndarray
    forward: np.ndarray
    up_from: str
    forward_from: str


class R0Markers(NamedTuple):
    """Markers in R0. t: (N,) s; positions: name -> (N, 2) [m] (x down, y forward of the hip); lateral:
    name -> (N,) [m] out-of-plane offsets dropped by the projection (along forward x up); frame: the plane."""

    t: np.ndarray
    positions: dict[str, np.ndarray]
    lateral: dict[str, np.ndarray]
    frame: SagittalFrame


def parse_axis(axis) -> np.ndarray:
    """A direction in the lab's axes: ``"y"``, ``"-z"``, ``"+x"`` or three numbers (a sequence or
    ``"0,1,0"``); returns the (3,) unit vector."""
    if isinstance(axis, str):
        text = axis.strip().lower()
        sign = -1.0 if text.startswith("-") else 1.0
        name = text.lstrip("+-")
        if name in _AXES:
            v = np.zeros(3)
            v[_AXES[name]] = sign
            return v
        try:
            axis = [float(c) for c in text.split(",")]
        except ValueError:
            raise DataError(f"an axis is x, y, z (with an optional sign, e.g. -z) or three numbers "
                            f"such as 0,1,0; got {axis!r}") from None
    v = np.asarray(axis, dtype=float).ravel()
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) == 0:
        raise DataError(f"an axis needs three finite numbers, not all zero; got {axis!r}")
    return v / np.linalg.norm(v)


def find_up(hip: np.ndarray, others: list[np.ndarray]) -> np.ndarray:
    """The signed lab axis along which ``hip`` (N, 3) sits highest above the ``others`` (each (N, 3)) [m]:
    d = mean(h - p) over frames and markers, snapped to the signed coordinate axis of its largest component;
    a :class:`DataError` when no axis dominates (|d_max| < 2 |d_other|)."""
    if not others:
        raise DataError("the vertical cannot be found from the hip alone: give more leg markers or the vertical")
    d = np.mean([np.nanmean(hip - p, axis=0) for p in others], axis=0)
    k = int(np.argmax(np.abs(d)))
    rest = np.delete(np.abs(d), k)
    if not np.isfinite(d).all() or np.abs(d[k]) < 2 * rest.max():
        raise DataError(f"the vertical is not clear from the data (mean hip-to-marker offset {np.round(d, 3)} m): "
                        f"give it (e.g. vertical='y')")
    up = np.zeros(3)
    up[k] = np.sign(d[k])
    return up


def _horizontal(v: np.ndarray, up: np.ndarray) -> np.ndarray:
    return v - np.dot(v, up) * up


def find_forward(t: np.ndarray, hip: np.ndarray, up: np.ndarray, heel: np.ndarray | None = None,
                 toe: np.ndarray | None = None) -> tuple[np.ndarray, str]:
    """The walking direction (3,) and how it was found: the hip's mean horizontal velocity
    (h_N - h_1) / (t_N - t_1) when its speed is at least :data:`MIN_SPEED` m/s, else the mean horizontal
    heel-to-toe direction of the foot (``heel``, ``toe`` (N, 3) m)."""
    velocity = _horizontal((hip[-1] - hip[0]) / (t[-1] - t[0]), up)
    speed = float(np.linalg.norm(velocity))
    if speed >= MIN_SPEED:
        return velocity / speed, "hip velocity"
    if heel is None or toe is None:
        raise DataError(f"the hip travels at {speed:.3f} m/s only (a treadmill trial?): give the foot's heel and "
                        f"toe markers, or the forward direction")
    foot = np.array([_horizontal(v, up) for v in toe - heel])
    foot = foot / np.linalg.norm(foot, axis=1, keepdims=True)
    mean = foot.mean(axis=0)
    if np.linalg.norm(mean) < 0.5:
        raise DataError("the foot does not point one way on average: give the forward direction")
    return mean / np.linalg.norm(mean), "heel to toe"


def sagittal_frame(data: MarkerData, hip: str, others: list[str], vertical=None, forward=None,
                   heel: str | None = None, toe: str | None = None) -> SagittalFrame:
    """The sagittal plane of ``data``: ``vertical`` and ``forward`` given (see :func:`parse_axis`) or found
    from the markers (``hip``, the leg markers ``others``, the foot's ``heel`` and ``toe``; see the module doc).
    The markers must be gap-free (:func:`markers_to_r0` fills them first)."""
    h = data.positions[hip]
    if vertical is not None:
        up, up_from = parse_axis(vertical), "given"
    else:
        up, up_from = find_up(h, [data.positions[n] for n in others if n != hip]), "data"
        if data.up is not None and not np.allclose(up, parse_axis(data.up)):
            warnings.warn(f"{data.source.name}: the file format's vertical is +{data.up} but the data puts the "
                          f"hip highest along {_axis_name(up)}; pinleg uses {_axis_name(up)} (give the vertical "
                          f"to override)", UserWarning, stacklevel=2)
    if forward is not None:
        f = _horizontal(parse_axis(forward), up)
        if np.linalg.norm(f) < 1e-6:
            raise DataError(f"the forward direction {forward!r} is along the vertical")
        return SagittalFrame(up, f / np.linalg.norm(f), up_from, "given")
    foot = [data.positions[n] if n is not None else None for n in (heel, toe)]
    f, source = find_forward(data.t, h, up, *foot)
    return SagittalFrame(up, f, up_from, source)


def _axis_name(v: np.ndarray) -> str:
    k = int(np.argmax(np.abs(v)))
    return ("+" if v[k] > 0 else "-") + "xyz"[k]


def to_r0(points: np.ndarray, hip: np.ndarray, frame: SagittalFrame) -> np.ndarray:
    """Positions (N, 3) [m, lab] to (N, 2) [m, R0]: x = -(p - h) . up, y = (p - h) . forward."""
    rel = np.asarray(points, dtype=float) - hip
    return np.column_stack([-rel @ frame.up, rel @ frame.forward])


def markers_to_r0(data: MarkerData, hip: str, names=None, vertical=None, forward=None, heel: str | None = None,
                  toe: str | None = None, max_gap: int = MAX_GAP) -> R0Markers:
    """The markers ``names`` (default: all but the hip) of ``data`` in R0, relative to the marker ``hip``.

    ``vertical``/``forward``: given directions in the lab's axes, or None to find them from the data
    (``heel``/``toe``: the foot's markers, used when the hip does not travel). Gaps in the markers used are
    filled up to ``max_gap`` frames (:func:`pinleg.io.readers.fill_gaps`). A marker farther than :data:`MAX_LEG`
    from the hip is a :class:`DataError` that suggests the unit."""
    names = [n for n in data.names if n != hip] if names is None else list(names)
    used = list(dict.fromkeys([hip, *names, *(n for n in (heel, toe) if n is not None)]))
    positions = dict(data.positions)
    for name in used:
        positions[name] = fill_gaps(data.marker(name), f"{data.source.name}: marker {name!r}", max_gap)
    data = MarkerData(data.t, data.names, positions, data.rate, data.unit, data.up, data.source)
    frame = sagittal_frame(data, hip, used, vertical, forward, heel, toe)
    h = positions[hip]
    out, lateral = {}, {}
    side = np.cross(frame.forward, frame.up)
    for name in names:
        p = positions[name]
        far = float(np.max(np.linalg.norm(p - h, axis=1)))
        if far > MAX_LEG:
            raise DataError(f"{data.source.name}: marker {name!r} is up to {far:.4g} m from the hip marker {hip!r}, "
                            f"farther than any human leg ({MAX_LEG} m); the file's unit is {data.unit!r}: "
                            f"are the values in millimetres?")
        out[name] = to_r0(p, h, frame)
        lateral[name] = (p - h) @ side
    return R0Markers(data.t, out, lateral, frame)
