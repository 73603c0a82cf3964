"""Marker and path files in: OpenSim TRC, C3D (through ezc3d) and CSV paths.

Three readers, one result each:

- :func:`read_trc` and :func:`read_c3d` give :class:`MarkerData`: 3-D marker positions in the laboratory's
  own axes, converted to metres from the unit the file's header states (TRC ``Units``, C3D ``POINT:UNITS``:
  ``mm``, ``cm`` or ``m``). :func:`read_markers` picks the reader by the file's suffix. The laboratory axes
  become pinleg's frame R0 in :mod:`pinleg.io.lab`.
- :func:`read_path_csv` gives :class:`PathData`: a target path already in R0 (x down, y forward, metres,
  relative to the hip), columns ``t,x,y`` (``t`` optional; ``z`` for 3-D targets).

Gaps: a marker missing in some frames (empty TRC fields, NaN or an invalid residual in C3D) is filled by linear
interpolation when the gap is at most ``max_gap`` frames (:data:`MAX_GAP`, 10 by default) and has a valid frame
on both sides; a longer gap, or one at the start or end of the trial, is refused with the frames named.
Only the markers asked for (``names=``) are filled and checked; the others are kept as read (NaN in gaps).

Every problem with a file is a :class:`pinleg.errors.DataError` with one line that names the file and what is
wrong: empty, truncated, not numbers, an unknown unit, a missing marker (the available ones listed), a gap too
long.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataError

#: The longest gap (frames) filled by linear interpolation; longer gaps are refused.
MAX_GAP = 10

#: Metres per unit, for the units a header may state.
UNITS = {"m": 1.0, "meters": 1.0, "metres": 1.0, "cm": 0.01, "mm": 0.001, "millimeters": 0.001,
         "millimetres": 0.001}


@dataclass(frozen=True)
class MarkerData:
    """Markers of one trial, in the laboratory's axes.

    t: (N,) time [s]; names: marker names in file order; positions: name -> (N, 3) position [m] in the lab's
    axes (NaN where missing and not filled); rate: frame rate [Hz]; unit: the unit the file stated (``"mm"``);
    up: the file format's vertical axis by convention (``"y"`` for TRC, as in OpenSim) or None (C3D: found from
    the data); source: the file read."""

    t: np.ndarray
    names: tuple[str, ...]
    positions: dict[str, np.ndarray]
    rate: float
    unit: str
    up: str | None
    source: Path

    def marker(self, name: str) -> np.ndarray:
        """(N, 3) positions [m] of marker ``name``; a :class:`DataError` lists the available names."""
        if name not in self.positions:
            raise DataError(f"{self.source.name}: no marker {name!r}; markers are: {', '.join(self.names)}")
        return self.positions[name]


@dataclass(frozen=True)
class PathData:
    """A target path in R0: t (N,) time [s] or None when the file has no ``t`` column; position (N, 2) or
    (N, 3) [m] (x down, y forward of the hip[, z lateral]); source: the file read."""

    t: np.ndarray | None
    position: np.ndarray
    source: Path


# ---------------------------------------------------------------------------------------------------- gaps
def fill_gaps(x: np.ndarray, what: str, max_gap: int = MAX_GAP) -> np.ndarray:
    """Linear interpolation over gaps (rows with a NaN) of at most ``max_gap`` frames inside ``x`` (N, d).

    Frame numbers in messages count from 1, as TRC's ``Frame#``. A gap longer than ``max_gap``, one that
    touches the first or last frame, or a marker missing in every frame is a :class:`DataError`."""
    x = np.array(x, dtype=float)
    bad = ~np.all(np.isfinite(x), axis=1)
    if not bad.any():
        return x
    if bad.all():
        raise DataError(f"{what} is missing in every frame")
    runs = _runs(bad)
    for start, stop in runs:  # [start, stop) of missing frames
        if start == 0 or stop == len(x):
            raise DataError(f"{what} is missing in frames {start + 1}-{stop} at the "
                            f"{'start' if start == 0 else 'end'} of the trial: pinleg fills only gaps with a "
                            f"valid frame on both sides (trim the trial)")
        if stop - start > max_gap:
            raise DataError(f"{what} is missing in frames {start + 1}-{stop} ({stop - start} frames): pinleg "
                            f"fills gaps of at most {max_gap} frames (max_gap); fill it in your software or trim")
    good = np.flatnonzero(~bad)
    frames = np.arange(len(x))
    for k in range(x.shape[1]):
        x[bad, k] = np.interp(frames[bad], good, x[good, k])
    return x


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """The [start, stop) runs of True in a 1-D boolean mask."""
    edges = np.diff(np.concatenate([[0], mask.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()))


def _select(data: MarkerData, names, max_gap: int) -> MarkerData:
    """Check that ``names`` exist and fill their gaps; the other markers stay as read."""
    if names is None:
        return data
    if isinstance(names, str):
        names = [names]
    positions = dict(data.positions)
    for name in names:
        positions[name] = fill_gaps(data.marker(name), f"{data.source.name}: marker {name!r}", max_gap)
    return MarkerData(data.t, data.names, positions, data.rate, data.unit, data.up, data.source)


def _scale(unit: str, path: Path) -> float:
    key = unit.strip().lower()
    if key not in UNITS:
        raise DataError(f"{path.name}: unknown unit {unit!r} in the header; expected one of mm, cm, m")
    return UNITS[key]


def _nonempty(path) -> Path:
    path = Path(path)
    if not path.is_file():
        raise DataError(f"file not found: {path}")
    if path.stat().st_size == 0:
        raise DataError(f"{path.name} is empty")
    return path


# ---------------------------------------------------------------------------------------------------- TRC
def read_trc(path, names=None, max_gap: int = MAX_GAP) -> MarkerData:
    """Read an OpenSim TRC marker file (``PathFileType 4``, tab-separated).

    Header line 3 gives ``DataRate``, ``NumFrames``, ``NumMarkers`` and ``Units``; line 4 the marker names,
    line 5 the X/Y/Z sub-headers; then rows ``Frame#, Time, x1, y1, z1, ...`` (empty fields: missing).
    Positions are converted to metres. ``names``: the markers to check and gap-fill (see the module doc)."""
    path = _nonempty(path)
    lines = _read_text(path, "TRC").splitlines()
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise DataError(f"{path.name} is not a TRC file (its first line must start with PathFileType) "
                        f"or its header is truncated")
    rate, n_frames, n_markers, unit = _trc_header(path, lines[1], lines[2])
    scale = _scale(unit, path)
    labels = [m.strip() for m in lines[3].split("\t")[2:] if m.strip()]
    if len(labels) != n_markers:
        raise DataError(f"{path.name}: the header says {n_markers} markers, the names line has {len(labels)}")
    rows = [ln for ln in lines[5:] if ln.strip()]
    if not rows:
        raise DataError(f"{path.name} has a header but no data rows (truncated?)")
    table = _trc_table(path, rows, 2 + 3 * n_markers)
    if len(rows) != n_frames:
        raise DataError(f"{path.name} is truncated: the header says {n_frames} frames, the file has {len(rows)}")
    if not np.all(np.isfinite(table[:, 1])):
        raise DataError(f"{path.name}: the Time column has empty or non-numeric values")
    positions = {name: table[:, 2 + 3 * k: 5 + 3 * k] * scale for k, name in enumerate(labels)}
    data = MarkerData(table[:, 1].copy(), tuple(labels), positions, rate, unit, "y", path)
    return _select(data, names, max_gap)


def _read_text(path: Path, kind: str) -> str:
    """The file's text; a DataError naming ``kind`` (TRC, CSV) when it is binary."""
    try:
        return path.read_text()
    except UnicodeDecodeError:
        raise DataError(f"{path.name} is not a {kind} text file (it is binary)") from None


def _trc_header(path: Path, key_line: str, value_line: str) -> tuple[float, int, int, str]:
    """(DataRate [Hz], NumFrames, NumMarkers, Units) from the TRC header's key and value lines, each split at
    runs of white space as OpenSim's TRCFileAdapter splits them (a value line with doubled tabs reads the same)."""
    header = dict(zip(key_line.split(), value_line.split()))
    try:
        return float(header["DataRate"]), int(header["NumFrames"]), int(header["NumMarkers"]), header["Units"]
    except (KeyError, ValueError):
        raise DataError(f"{path.name}: the header needs DataRate, NumFrames, NumMarkers and Units; "
                        f"got {header}") from None


def _trc_table(path: Path, rows: list[str], ncol: int) -> np.ndarray:
    """The data rows as a (rows, ncol) table, empty fields NaN; a row short of fields (a writer may drop the
    trailing empty fields of missing markers) is padded, except the last (a truncated file)."""
    table = np.full((len(rows), ncol), np.nan)
    for i, row in enumerate(rows):
        fields = row.split("\t")
        if len(fields) < ncol and i == len(rows) - 1:
            raise DataError(f"{path.name} is truncated: its last row has {len(fields)} of {ncol} values")
        if len(fields) < ncol:
            fields += [""] * (ncol - len(fields))
        try:
            table[i] = [float(v) if v.strip() else np.nan for v in fields[:ncol]]
        except ValueError:
            raise DataError(f"{path.name}: row {i + 1} of the data has a value that is not a number") from None
    return table


# ---------------------------------------------------------------------------------------------------- C3D
def read_c3d(path, names=None, max_gap: int = MAX_GAP) -> MarkerData:
    """Read the 3-D points of a C3D file through ezc3d.

    Labels from ``POINT:LABELS`` (and ``LABELS2``...), the rate from ``POINT:RATE``, the unit from
    ``POINT:UNITS``; a point with a negative residual (invalid) is missing. t = (first frame + i) / rate [s].
    ``names``: the markers to check and gap-fill (see the module doc)."""
    path = _nonempty(path)
    import ezc3d  # imported here: only C3D reading needs it

    try:
        c3d = ezc3d.c3d(str(path))
    except (RuntimeError, OSError, ValueError) as exc:
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise DataError(f"{path.name} is not a readable C3D file (empty, truncated or another format): "
                        f"{msg}") from None
    point = c3d["parameters"]["POINT"]
    _check_c3d_size(path, point)
    labels = [str(s).strip() for s in point["LABELS"]["value"]]
    for extra in ("LABELS2", "LABELS3", "LABELS4"):
        if extra in point:
            labels += [str(s).strip() for s in point[extra]["value"]]
    if "UNITS" not in point or not point["UNITS"]["value"]:
        raise DataError(f"{path.name}: the C3D file has no POINT:UNITS; pinleg needs the unit (mm or m)")
    unit = str(point["UNITS"]["value"][0])
    scale = _scale(unit, path)
    rate = float(np.ravel(point["RATE"]["value"])[0])
    pts = np.asarray(c3d["data"]["points"], dtype=float)  # (4, markers, frames)
    if pts.ndim != 3 or pts.shape[2] == 0:
        raise DataError(f"{path.name} has no frames of 3-D points")
    labels = labels[: pts.shape[1]]
    if len(labels) != pts.shape[1]:
        raise DataError(f"{path.name}: {pts.shape[1]} points but {len(labels)} labels")
    residuals = c3d["data"]["meta_points"]["residuals"] if "meta_points" in c3d["data"] else None
    positions = {}
    for k, name in enumerate(labels):
        xyz = pts[:3, k, :].T * scale
        if residuals is not None:
            xyz[np.asarray(residuals)[0, k, :] < 0] = np.nan
        positions[name] = xyz
    first = int(c3d["header"]["points"]["first_frame"])
    t = (first + np.arange(pts.shape[2])) / rate
    data = MarkerData(t, tuple(labels), positions, rate, unit, None, path)
    return _select(data, names, max_gap)


def _check_c3d_size(path: Path, point) -> None:
    """A truncated C3D (ezc3d reads what is there and shortens the trial, or returns zeros): compare the file's
    size with what its own header promises, frames x (points x 4 + analog samples) words from DATA_START."""
    raw = path.read_bytes()
    if len(raw) < 512:
        raise DataError(f"{path.name} is truncated: {len(raw)} bytes, shorter than a C3D header (512)")
    order = ">" if len(raw) >= raw[0] * 512 and raw[0] >= 1 and raw[(raw[0] - 1) * 512 + 3] == 86 else "<"
    n_points, n_analog, first, last = struct.unpack(order + "hhHH", raw[2:10])
    if last == 65535:  # more frames than the header holds (TRIAL:ACTUAL_END_FIELD): not checked here
        return
    word = 4 if float(np.ravel(point["SCALE"]["value"])[0]) < 0 else 2
    start = (int(np.ravel(point["DATA_START"]["value"])[0]) - 1) * 512
    need = start + (last - first + 1) * (4 * n_points + n_analog) * word
    if len(raw) < need:
        raise DataError(f"{path.name} is truncated: its header promises frames {first}-{last} ({need} bytes), "
                        f"the file has {len(raw)} bytes")


def read_markers(path, names=None, max_gap: int = MAX_GAP) -> MarkerData:
    """:func:`read_trc` or :func:`read_c3d`, chosen by the suffix (``.trc``, ``.c3d``)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".trc":
        return read_trc(path, names, max_gap)
    if suffix == ".c3d":
        return read_c3d(path, names, max_gap)
    raise DataError(f"{Path(path).name}: unknown marker file type {suffix!r}; pinleg reads .trc and .c3d")


# ---------------------------------------------------------------------------------------------------- CSV
def read_path_csv(path, max_gap: int = MAX_GAP) -> PathData:
    """Read a target path in R0 [m] from a CSV file.

    With a header: columns named ``t`` (optional), ``x``, ``y`` and optionally ``z`` (any order, any other
    columns ignored). Without a header: 2 columns are ``x,y`` and 3 columns ``t,x,y``. Empty or NaN cells are
    gaps, filled as markers are (see the module doc)."""
    path = _nonempty(path)
    lines = [ln for ln in _read_text(path, "CSV").splitlines() if ln.strip()]
    if not lines:
        raise DataError(f"{path.name} is empty")
    cols, body = _csv_columns(path, lines)
    if not body:
        raise DataError(f"{path.name} has a header but no data rows")
    table = _csv_table(path, body, len(cols))
    axes = ["x", "y"] + (["z"] if "z" in cols else [])
    position = fill_gaps(table[:, [cols.index(a) for a in axes]], f"{path.name}: the path", max_gap)
    t = None
    if "t" in cols:
        t = table[:, cols.index("t")]
        if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise DataError(f"{path.name}: the t column must be finite and strictly increasing")
    return PathData(t, position, path)


def _csv_columns(path: Path, lines: list[str]) -> tuple[list[str], list[str]]:
    """(column names, data lines): from the header line, or x,y / t,x,y by count when the first line is numbers."""
    first = [c.strip().lower() for c in lines[0].split(",")]
    if all(_is_number(c) for c in first):
        cols = {2: ["x", "y"], 3: ["t", "x", "y"]}.get(len(first))
        if cols is None:
            raise DataError(f"{path.name}: without a header a path needs 2 columns (x,y) or 3 (t,x,y), got "
                            f"{len(first)}; name the columns in a first line such as t,x,y,z")
        return cols, lines
    missing = [c for c in ("x", "y") if c not in first]
    if missing:
        raise DataError(f"{path.name}: the header {lines[0]!r} has no column {missing[0]!r}; "
                        f"a path needs columns x,y (and optionally t, z)")
    return first, lines[1:]


def _csv_table(path: Path, body: list[str], ncol: int) -> np.ndarray:
    """The data lines as a (rows, ncol) table, empty cells NaN; every row must have ncol values."""
    table = np.full((len(body), ncol), np.nan)
    for i, row in enumerate(body):
        fields = row.split(",")
        if len(fields) != ncol:
            if i == len(body) - 1:
                raise DataError(f"{path.name} is truncated: its last row has {len(fields)} of {ncol} values")
            raise DataError(f"{path.name}: row {i + 1} has {len(fields)} values, the header {ncol}")
        try:
            table[i] = [float(v) if v.strip() else np.nan for v in fields]
        except ValueError:
            raise DataError(f"{path.name}: row {i + 1} has a value that is not a number: {row!r}") from None
    return table


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
