"""OpenSim's ``InverseKinematicsTool`` run by pinleg: :func:`run_setup` reads a setup file, solves it with
:func:`pinleg.osim.ik.solve_ik` and writes the files the tool writes, where it writes them:

- ``output_motion_file`` (relative to the setup's folder): OpenSim's motion file, every coordinate in model
  order, rotational ones in degrees, the others as they are (m; a coupled coordinate in its own unit, as the
  tool writes it), ``inDegrees=yes``;
- with ``report_errors`` (the default): ``<results_directory>/<name>_ik_marker_errors.sto``, per frame the
  total squared error (m^2), the RMS and the largest marker error (m);
- with ``report_marker_locations``: ``<results_directory>/<name>_ik_model_marker_locations.sto``, the model's
  tracked markers at the answer (``<marker>_tx``, ``_ty``, ``_tz``, m).

Every input is read and checked before anything is written; each file is written whole or not at all.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataError, ModelError, PinlegError
from .ik import IKOptions, OsimIKResult, solve_ik
from .setup import FileRef, IKSetup, IKTasks, read_setup, read_tasks

#: Column labels of the marker-error file, as the tool writes them.
ERROR_COLUMNS = ("total_squared_error", "marker_error_RMS", "marker_error_max")


@dataclass(frozen=True)
class ToolRun:
    """What :func:`run_setup` did: the setup read, the IK result, and the files written."""

    setup: IKSetup
    result: OsimIKResult
    written: tuple[Path, ...]


def _existing(ref: FileRef | None, what: str, setup: Path) -> Path:
    """The path of a file the setup must name and that must exist (a DataError naming it as written)."""
    if ref is None:
        raise DataError(f"{setup}: the setup names no {what}")
    if not ref.path.is_file():
        raise DataError(f"{ref.written}: {what} not found (named by {setup.name}, looked for at {ref.path})")
    return ref.path


def read_coordinate_file(path: Path, model, shown: str) -> tuple[np.ndarray, list[str], np.ndarray]:
    """(t, names, values SI) of a coordinate file (.mot/.sto): rotational coordinates from degrees when the
    header says ``inDegrees=yes``, every other column as it is."""
    from ..io.jointfiles import read_mot

    try:
        t, values, names = read_mot(path)
    except PinlegError as exc:
        raise DataError(f"{shown}: {exc}") from None
    in_degrees = "indegrees=yes" in Path(path).read_text().split("endheader")[0].replace(" ", "").lower()
    if in_degrees:  # read_mot converted every column; undo it where the coordinate is not an angle
        motion = {c.name: c.motion for c in model.coordinates}
        for k, name in enumerate(names):
            if motion.get(name) != "rotational":
                values[:, k] = np.degrees(values[:, k])
    return t, names, values


def _as_written(message: str, path: Path, ref: FileRef | None) -> str:
    """``message`` with the resolved ``path`` replaced by the file's name as the setup writes it."""
    return message.replace(str(path), ref.written) if ref is not None else message


def load_inputs(setup: IKSetup):
    """(model, markers, coordinate file or None) of a setup, each checked (DataError/ModelError naming it)."""
    from ..io.readers import read_markers
    from .model import read_model

    model_path = _existing(setup.model_file, "model file", setup.source)
    marker_path = _existing(setup.marker_file, "marker file", setup.source)
    try:
        model = read_model(model_path)
    except ModelError as exc:
        raise ModelError(_as_written(str(exc), model_path, setup.model_file)) from None
    try:
        markers = read_markers(marker_path)
    except DataError as exc:
        raise DataError(f"{setup.marker_file.written if setup.marker_file else marker_path}: {exc}") from None
    coordinates = None
    if setup.coordinate_file is not None:
        path = _existing(setup.coordinate_file, "coordinate file", setup.source)
        coordinates = read_coordinate_file(path, model, setup.coordinate_file.written)
    return model, markers, coordinates


def run_setup(path, options: IKOptions | None = None, write: bool = True) -> ToolRun:
    """Run an ``InverseKinematicsTool`` setup file as the tool does (see the module doc); ``write=False``
    solves without writing. Relative paths are the setup's, whatever the working directory."""
    setup = read_setup(path)
    model, markers, coordinates = load_inputs(setup)
    time_range = None if setup.time_range == (-np.inf, np.inf) else setup.time_range
    shown = setup.marker_file.written if setup.marker_file else str(path)
    try:
        result = solve_ik(model, markers, setup.tasks, time_range, coordinates, options)
    except DataError as exc:
        raise DataError(str(exc).replace(str(markers.source), shown)) from None
    written = write_results(setup, model, result) if write else ()
    return ToolRun(setup, result, written)


def solve_files(model_path, marker_path, tasks_path=None, time_range=None,
                options: IKOptions | None = None) -> tuple[object, OsimIKResult]:
    """(model, result) of IK on a model file and a marker file (TRC or C3D), with an IKTaskSet file or every
    marker at weight 1: ``pinleg ik --model ... --markers ...``."""
    from ..io.readers import read_markers
    from .model import read_model

    for p, what in ((model_path, "model file"), (marker_path, "marker file")):
        if not Path(p).is_file():
            raise DataError(f"{p}: {what} not found")
    tasks = read_tasks(tasks_path) if tasks_path is not None else IKTasks()
    model = read_model(model_path)
    markers = read_markers(marker_path)
    return model, solve_ik(model, markers, tasks, time_range, None, options)


# ---------------------------------------------------------------------------------------------------- files
def _write_table(path, title: str, t: np.ndarray, values: np.ndarray, labels: list[str], in_degrees: bool) -> Path:
    """An OpenSim storage file (the header :func:`pinleg.io.jointfiles.write_mot` writes), its rows compiled
    (:mod:`pinleg.osim.numbers`: Python's formatting would cost more than the IK's frames); whole or not at all."""
    from ..io.atomic import write_atomic
    from .numbers import table_rows

    header = (f"{title}\nversion=1\nnRows={len(t)}\nnColumns={len(labels) + 1}\n"
              f"inDegrees={'yes' if in_degrees else 'no'}\nendheader\n")
    return write_atomic(path, header + "\t".join(["time", *labels]) + "\n" + table_rows(t, values))


def write_motion(path, model, result: OsimIKResult) -> Path:
    """OpenSim's motion file of ``result``: rotational coordinates in degrees, ``inDegrees=yes``."""
    rotational = np.array([c.motion == "rotational" for c in model.coordinates], dtype=bool)
    values = np.where(rotational, np.degrees(result.values), result.values)
    return _write_table(path, "Coordinates", result.time, values, list(result.coordinate_names), True)


def write_errors(path, result: OsimIKResult) -> Path:
    """The tool's marker-error file: total squared error, RMS and largest marker error per frame."""
    table = np.column_stack([result.total_squared_error, result.marker_rms, result.marker_max])
    return _write_table(path, "Model Marker Errors from IK", result.time, table, list(ERROR_COLUMNS), False)


def write_locations(path, result: OsimIKResult) -> Path:
    """The tool's model-marker-location file: ``<marker>_tx, _ty, _tz`` per tracked marker (m)."""
    labels = [f"{name}_{axis}" for name in result.marker_names for axis in ("tx", "ty", "tz")]
    table = result.marker_positions.reshape(len(result.time), -1)
    return _write_table(path, "Model Marker Locations from IK", result.time, table, labels, False)


def write_results(setup: IKSetup, model, result: OsimIKResult) -> tuple[Path, ...]:
    """The files the tool writes for ``setup`` (see the module doc)."""
    written = []
    if setup.output_motion_file is not None:
        written.append(write_motion(setup.output_motion_file.path, model, result))
    if setup.report_errors:
        written.append(write_errors(setup.errors_file(), result))
    if setup.report_marker_locations:
        written.append(write_locations(setup.locations_file(), result))
    return tuple(written)
