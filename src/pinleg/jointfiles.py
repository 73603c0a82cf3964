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
:func:`to_gait2392` maps the reference leg to ``hip_flexion_r``, ``knee_angle_r`` (negative in flexion) and
``ankle_angle_r`` (0 at neutral, positive in dorsiflexion) for a file that drives gait2392/Rajagopal directly.

File names: :func:`safe_name` keeps letters, digits, ``.``, ``_``, ``-`` and ``+`` (legal on Linux, macOS and
Windows, so ``nn+lmdls.csv`` stays as it is) and replaces anything else by ``_``.
Every file is written whole or not at all (:func:`pinleg._io.write_atomic`).
"""

from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np

from ._io import write_atomic
from .errors import ConfigurationError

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
    names = [str(n) for n in names]
    if t.ndim != 1 or q.ndim != 2 or len(t) != len(q) or q.shape[1] != len(names) or len(t) == 0:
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
def write_mot(path, t, q, names, name: str | None = None, in_degrees: bool = True) -> Path:
    """Write an OpenSim motion file: ``q`` (N, nq) in rad, stored in degrees (``in_degrees=True``, the
    default, converted here) or radians; ``name`` is the first header line (default: the file's stem)."""
    t, q, names = _check(t, q, names)
    values = np.degrees(q) if in_degrees else q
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
#: reference-leg joint -> (OpenSim gait2392/Rajagopal coordinate, sign, offset in rad)
GAIT2392 = {"hip": ("hip_flexion_r", 1.0, 0.0), "knee": ("knee_angle_r", -1.0, 0.0),
            "ankle": ("ankle_angle_r", 1.0, -np.pi / 2)}


def to_gait2392(q, names) -> tuple[np.ndarray, list[str]]:
    """Reference-leg angles (N, 3) rad -> OpenSim gait2392 coordinates (rad): hip_flexion_r = theta1,
    knee_angle_r = -theta2 (OpenSim's knee is negative in flexion), ankle_angle_r = theta3 - pi/2 (0 at the
    paper's 90 deg neutral; raising theta3 lifts the toe, i.e. dorsiflexion, positive in OpenSim)."""
    q = np.asarray(q, dtype=float)
    missing = [n for n in names if n not in GAIT2392]
    if missing:
        raise ConfigurationError(f"no gait2392 coordinate for joint(s) {missing}")
    out = np.column_stack([GAIT2392[n][1] * q[:, i] + GAIT2392[n][2] for i, n in enumerate(names)])
    return out, [GAIT2392[n][0] for n in names]
