"""Joint-angle files: CSV (radians, any spreadsheet) and OpenSim motion files ``.mot`` (degrees).

CSV: a header ``t,<joint>,<joint>,...`` then one row per sample, time in s and angles in rad, written with 17
significant digits so that a read gives back the same floats.

OpenSim ``.mot`` (the Storage text format, version 1)::

    <name>
    version=1
    nRows=<N>
    nColumns=<nq + 1>          (the time column counts)
    inDegrees=yes
    endheader
    time<TAB><coordinate><TAB>...
    <t><TAB><deg><TAB>...

Columns carry the chain's joint names in pinleg's convention (for the reference leg: hip flexion theta1, knee
flexion theta2, ankle theta3 with 90 deg neutral). OpenSim's gait models name and sign these differently;
:func:`to_opensim` maps the reference leg to ``hip_flexion_r``, ``knee_angle_r`` and ``ankle_angle_r`` (0 at
neutral, positive in dorsiflexion) of gait2392 (knee negative in flexion) or Rajagopal 2016 (knee positive in
flexion), each with its own ranges (:data:`OPENSIM_MODELS`), for a file that drives that model directly.

File names: :func:`safe_name` keeps letters, digits, ``.``, ``_``, ``-`` and ``+`` (legal on Linux, macOS and
Windows, so ``nn+lmdls.csv`` stays as it is) and replaces anything else by ``_``.
Every file is written whole or not at all (:func:`pinleg.io.atomic.write_atomic`).
"""

from __future__ import annotations

import io
import re
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import ConfigurationError
from .atomic import write_atomic

_SAFE = re.compile(r"[^A-Za-z0-9._+\-]")
_FMT = "%.17g"


def safe_name(name: str) -> str:
    """A file-name stem for a method or label: unsafe characters become ``_``; never empty, never hidden."""
    stem = _SAFE.sub("_", str(name)).lstrip(".")
    if not stem:
        raise ConfigurationError(f"{name!r} cannot make a file name")
    return stem


def _check(t, q, names) -> tuple[np.ndarray, np.ndarray, list[str]]:
    try:
        t = np.asarray(t, dtype=float)
        q = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError("t and q must be arrays of numbers") from None
    if isinstance(names, str):
        raise ConfigurationError(f"names must be a list of column names, one per column of q, got the string {names!r}")
    names = [str(n) for n in names]
    if q.ndim == 2 and q.shape[1] != len(names):
        raise ConfigurationError(f"the names are wrong: {len(names)} names {names} for the {q.shape[1]} columns of q "
                                 f"(one name per joint column)")
    if t.ndim != 1 or q.ndim != 2 or len(t) != len(q) or len(t) == 0:
        raise ConfigurationError(f"need t (N,), q (N, {len(names)}) with N >= 1; got t {t.shape}, q {q.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        raise ConfigurationError("t or q has NaN or infinite values")
    bad = [n for n in names if not n or re.search(r"[\s,]", n)]
    if bad or len(set(names)) != len(names):
        raise ConfigurationError(f"column names must be unique, non-empty, without spaces or commas: {names}")
    return t, q, names


def _table(t, q, sep) -> str:
    buf = io.StringIO()
    np.savetxt(buf, np.column_stack([t, q]), fmt=_FMT, delimiter=sep)
    return buf.getvalue()


# ---------------------------------------------------------------------------------------------------- CSV
def write_csv(path, t, q, names) -> Path:
    """Write ``t`` (N,) s and ``q`` (N, nq) rad under the header ``t,<names>``; returns the path."""
    t, q, names = _check(t, q, names)
    return write_atomic(path, ",".join(["t", *names]) + "\n" + _table(t, q, ","))


def read_csv(path) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Read a file of :func:`write_csv`: ``(t (N,), q (N, nq) rad, names)``."""
    path = Path(path)
    lines = path.read_text().splitlines()
    if not lines or lines[0].split(",")[0].strip() != "t":
        raise ConfigurationError(f"{path}: not a pinleg joint CSV (the header must start with 't')")
    names = [n.strip() for n in lines[0].split(",")[1:]]
    data = _parse(path, lines[1:], ",", len(names) + 1)
    return data[:, 0], data[:, 1:], names


def _parse(path, lines, sep, ncol) -> np.ndarray:
    rows = [ln for ln in lines if ln.strip()]
    try:
        data = np.array([[float(v) for v in ln.split(sep)] for ln in rows], dtype=float)
    except ValueError as exc:
        raise ConfigurationError(f"{path}: a value is not a number ({exc})") from None
    if data.ndim != 2 or data.shape[1] != ncol or len(data) == 0:
        raise ConfigurationError(f"{path}: expected rows of {ncol} values, got shape {data.shape}")
    return data


# ---------------------------------------------------------------------------------------------------- .mot
def write_mot(path, t, q, names, name: str | None = None, in_degrees: bool = True, angles=None) -> Path:
    """Write an OpenSim motion file: ``q`` (N, nq) in rad, stored in degrees (``in_degrees=True``, the
    default, converted here) or radians; ``name`` is the first header line (default: the file's stem).
    ``angles``: (nq,) bools, the columns that are angles (converted to degrees; the others, translations in m,
    written as they are); default: every column."""
    t, q, names = _check(t, q, names)
    values = q
    if in_degrees:
        mask = np.ones(q.shape[1], dtype=bool) if angles is None else np.asarray(angles, dtype=bool)
        if mask.shape != (q.shape[1],):
            raise ConfigurationError(f"angles must hold one flag per column of q ({q.shape[1]}), got {mask.shape}")
        values = np.where(mask, np.degrees(q), q)
    title = name if name is not None else Path(path).stem
    if "\n" in title or not title.strip():
        raise ConfigurationError(f"the .mot name must be one non-empty line, got {title!r}")
    header = (f"{title}\nversion=1\nnRows={len(t)}\nnColumns={len(names) + 1}\n"
              f"inDegrees={'yes' if in_degrees else 'no'}\nendheader\n")
    return write_atomic(path, header + "\t".join(["time", *names]) + "\n" + _table(t, values, "\t"))


def read_mot(path) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Read an OpenSim ``.mot``/``.sto`` text file: ``(t (N,), q (N, ncol - 1) in rad, column names)``.

    Angles are converted to radians when the header says ``inDegrees=yes``; ``nRows``/``nColumns`` are
    checked against the data."""
    path = Path(path)
    lines = path.read_text().splitlines()
    try:
        end = next(i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader")
    except StopIteration:
        raise ConfigurationError(f"{path}: no 'endheader' line: not an OpenSim motion file") from None
    header = {}
    for ln in lines[:end]:
        if "=" in ln:
            k, v = ln.split("=", 1)
            header[k.strip()] = v.strip()
    body = [ln for ln in lines[end + 1:] if ln.strip()]
    if not body:
        raise ConfigurationError(f"{path}: no column labels after 'endheader'")
    labels = body[0].split("\t") if "\t" in body[0] else body[0].split()
    labels = [s.strip() for s in labels]
    if labels[0].lower() != "time":
        raise ConfigurationError(f"{path}: the first column must be 'time', got {labels[0]!r}")
    data = _parse(path, [" ".join(ln.split()) for ln in body[1:]], " ", len(labels))
    for key, want in (("nRows", len(data)), ("nColumns", len(labels))):
        if key in header and header[key] != str(want):
            raise ConfigurationError(f"{path}: header says {key}={header[key]} but the file holds {want}")
    values = data[:, 1:]
    if header.get("inDegrees", "no").lower() == "yes":
        values = np.radians(values)
    return data[:, 0], values, labels[1:]


# ---------------------------------------------------------------------------------------------------- OpenSim
@dataclass(frozen=True)
class Coordinate:
    """One OpenSim coordinate driven by a pinleg joint: value = ``sign`` * q + ``offset`` (rad); ``lower``,
    ``upper``: the coordinate's range in that model (rad, from its .osim)."""

    name: str
    sign: float
    offset: float
    lower: float
    upper: float


#: pinleg's reference-leg joints -> the right-leg coordinates of OpenSim's gait models, with each model's sign,
#: offset and range (radians, as in gait2392_thelen2003muscle.osim and Rajagopal2016.osim of opensim-models).
#: The ankle is 0 at pinleg's 90 deg neutral and positive in dorsiflexion in both; the knee is negative in
#: flexion in gait2392 (range -120..10 deg) and positive in Rajagopal 2016 (0..120 deg).
OPENSIM_MODELS: dict[str, dict[str, Coordinate]] = {
    "gait2392": {
        "hip": Coordinate("hip_flexion_r", 1.0, 0.0, -2.0943951, 2.0943951),
        "knee": Coordinate("knee_angle_r", -1.0, 0.0, -2.0943951, 0.17453293),
        "ankle": Coordinate("ankle_angle_r", 1.0, -np.pi / 2, -1.57079633, 1.57079633),
    },
    "rajagopal2016": {
        "hip": Coordinate("hip_flexion_r", 1.0, 0.0, -0.52359878, 2.0943951),
        "knee": Coordinate("knee_angle_r", 1.0, 0.0, 0.0, 2.0944),
        "ankle": Coordinate("ankle_angle_r", 1.0, -np.pi / 2, -0.6981317, 0.52359878),
    },
}
#: Kept for callers of the first mapping: joint -> (coordinate, sign, offset in rad) of gait2392.
GAIT2392 = {k: (c.name, c.sign, c.offset) for k, c in OPENSIM_MODELS["gait2392"].items()}


class OpenSimCoordinates(NamedTuple):
    """``values`` (N, nq) rad in the model's convention; ``names``: its coordinate names; ``outside``:
    coordinate name -> indices of the frames outside that model's range (empty when all are inside)."""

    values: np.ndarray
    names: list
    outside: dict


def to_opensim(q, names, model: str = "gait2392") -> OpenSimCoordinates:
    """Reference-leg angles q (N, nq) rad -> the coordinates of an OpenSim model (``gait2392`` or
    ``rajagopal2016``, :data:`OPENSIM_MODELS`): value = sign q + offset. Frames outside the model's ranges are
    reported in ``outside``, not clipped (OpenSim clamps or rejects them as the model says)."""
    if model not in OPENSIM_MODELS:
        raise ConfigurationError(f"unknown OpenSim model {model!r}; models are: {', '.join(OPENSIM_MODELS)}")
    mapping = OPENSIM_MODELS[model]
    names = [names] if isinstance(names, str) else list(names)
    missing = [n for n in names if n not in mapping]
    if missing:
        raise ConfigurationError(f"no {model} coordinate for joint(s) {missing}; mapped joints: {list(mapping)}")
    try:
        q = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError("q must be an array of joint angles in rad") from None
    if q.ndim != 2 or q.shape[1] != len(names):
        raise ConfigurationError(f"q must have shape (N, {len(names)}) for joints {names}, got {q.shape}")
    coords = [mapping[n] for n in names]
    values = np.column_stack([c.sign * q[:, i] + c.offset for i, c in enumerate(coords)]) if len(q) else q.copy()
    outside = {c.name: np.flatnonzero((values[:, i] < c.lower - 1e-9) | (values[:, i] > c.upper + 1e-9))
               for i, c in enumerate(coords)}
    return OpenSimCoordinates(values, [c.name for c in coords], {k: v for k, v in outside.items() if len(v)})


def to_gait2392(q, names) -> tuple[np.ndarray, list[str]]:
    """Reference-leg angles (N, 3) rad -> OpenSim gait2392 coordinates (rad): hip_flexion_r = theta1,
    knee_angle_r = -theta2 (OpenSim's knee is negative in flexion), ankle_angle_r = theta3 - pi/2 (0 at the
    paper's 90 deg neutral; raising theta3 lifts the toe, i.e. dorsiflexion, positive in OpenSim).
    :func:`to_opensim` does the same for either model and reports frames outside its ranges."""
    out = to_opensim(q, names, "gait2392")
    return out.values, out.names
