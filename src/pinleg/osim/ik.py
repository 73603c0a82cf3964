"""Marker IK on an OpenSim model, as OpenSim's ``InverseKinematicsTool`` defines it, converged.

Per frame, :func:`solve_ik` minimises OpenSim's assembly goal

    1/(2 W) sum_i w_i |x_i(q) - m_i|^2 + 1/2 sum_j c_j (q_j - t_j)^2,   W = sum_i w_i (markers observed in the frame)

over the free coordinates (the model's coordinates that are neither locked nor dependent): marker tasks i
(``IKMarkerTask`` weights; with no marker task at all every marker of the file, weight 1), coordinate tasks j
(``IKCoordinateTask``: the model's default value, a manual value or the coordinate file's value at the frame's
time). A clamped coordinate stays inside its range (a bound of the solver), a locked one is held at its default
value, a dependent one follows its coupler exactly (the model computes it from the others). A marker missing in a
frame (NaN) drops out of that frame, its weight out of W. The normalisation by W is OpenSim's: it sets how much
a coordinate task counts against the markers.

The frame loop is compiled (:mod:`pinleg.kernels.osim_ik`): a bounded Newton / Levenberg-Marquardt from the
previous frame's answer moved by its first-order response to the new measurements, the first frame from the
default pose (directly and after placing the root joint alone, the lower cost kept). A frame stops when its
distance to the optimum is estimated below ``tolerance`` (1e-6 rad or m by default: the optimum, not OpenSim's
early stop at its ``accuracy``).

The result (:class:`OsimIKResult`) reports per frame what OpenSim's tool reports: the total squared error, the
RMS and largest marker error over the tracked markers (a missing one counts 0 and stays in the count, as in the
tool) and the worst marker's name.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..errors import DataError, OptionError
from ..kernels import osim_ik as kernel
from .setup import CoordinateTask, IKTasks

if TYPE_CHECKING:
    from ..io.readers import MarkerData

#: Reason of a frame, by kernel status.
REASONS = {kernel.CONVERGED: "converged", kernel.MAX_ITERATIONS: "not converged within max_iterations",
           kernel.NO_MARKERS: "no tracked marker observed in this frame", kernel.FAILED: "non-finite cost"}


@dataclass(frozen=True)
class IKOptions:
    """``tolerance``: a frame stops when its distance to the optimum is estimated below this (rad or m: a step
    shorter than it, or a Newton step dq with 10 |dq|^2 below it, taken last); ``max_iterations`` per frame;
    ``predict``: start a frame from the previous answer moved by its first-order response to the new
    measurements; ``extrapolate``: else from the linear extrapolation of the two answers before (else from the
    previous answer)."""

    tolerance: float = 1e-6
    max_iterations: int = 100
    extrapolate: bool = True
    predict: bool = True

    def __post_init__(self) -> None:
        if not (isinstance(self.tolerance, (int, float)) and 0.0 < self.tolerance < 1.0):
            raise OptionError(f"tolerance must be a number in (0, 1) (rad or m), got {self.tolerance!r}")
        if not (isinstance(self.max_iterations, int) and self.max_iterations >= 1):
            raise OptionError(f"max_iterations must be an integer >= 1, got {self.max_iterations!r}")


@dataclass(frozen=True)
class OsimIKResult:
    """IK of a trial. ``time`` (N,) s; ``coordinate_names`` in model order; ``values`` (N, n) rad or m (every
    coordinate, locked and dependent ones included); ``marker_names`` the tracked markers (K); per frame:
    ``total_squared_error`` m^2, ``marker_rms`` and ``marker_max`` m, ``worst_marker``, ``cost`` (the goal
    minimised, see the module doc), ``iterations``, ``success`` and ``reason``; ``marker_positions`` (N, K, 3)
    m: the model's tracked markers at the answer; ``time_s``: the solve's wall time."""

    time: np.ndarray
    coordinate_names: tuple[str, ...]
    values: np.ndarray
    marker_names: tuple[str, ...]
    total_squared_error: np.ndarray
    marker_rms: np.ndarray
    marker_max: np.ndarray
    worst_marker: tuple[str, ...]
    cost: np.ndarray
    iterations: np.ndarray
    success: np.ndarray
    reason: tuple[str, ...]
    marker_positions: np.ndarray = field(repr=False)
    time_s: float = 0.0


# ---------------------------------------------------------------------------------------------------- frames
def frame_rows(times: np.ndarray, time_range: tuple[float, float] | None, source: str) -> np.ndarray:
    """The marker rows the tool solves: from the row nearest the start of ``time_range`` to the row nearest
    its end, the range first cut to the trial (a range shorter than a frame gives one frame); a range that
    misses the trial is a DataError naming ``source``."""
    if time_range is None:
        return np.arange(len(times))
    start, end = max(time_range[0], times[0]), min(time_range[1], times[-1])
    if not end >= start:
        raise DataError(f"{source}: the time range {time_range[0]:g}-{time_range[1]:g} s lies outside the "
                        f"trial ({times[0]:g}-{times[-1]:g} s)")
    return np.arange(_nearest(times, start), _nearest(times, end) + 1)


def _nearest(times: np.ndarray, t: float) -> int:
    """OpenSim's nearest row: the later of two rows equally near."""
    i = int(np.searchsorted(times, t, side="left"))
    if i >= len(times):
        return len(times) - 1
    if i == 0:
        return 0
    return i if times[i] - t <= t - times[i - 1] else i - 1


# ---------------------------------------------------------------------------------------------------- tasks
def tracked_markers(model, markers: MarkerData, tasks: IKTasks, source: str) -> tuple[list[str], np.ndarray]:
    """(names, weights) of the markers tracked: in the file's order, those with an applied task (every one,
    weight 1, when no marker task applies) that the model has. None shared is a DataError naming ``source``."""
    weights = tasks.marker_weights()
    model_names = {m.name for m in model.markers}
    names = [n for n in markers.names if (weights is None or n in weights) and n in model_names]
    if not names:
        some = ", ".join(list(markers.names)[:6])
        raise DataError(f"{source}: no marker of the file is a marker of the model (with a task): the file has "
                        f"{some}{'...' if len(markers.names) > 6 else ''}")
    return names, np.array([1.0 if weights is None else weights[n] for n in names])


def coordinate_targets(model, tasks: IKTasks, times: np.ndarray, coordinate_file=None,
                       source: str = "the setup") -> tuple[list[int], np.ndarray, np.ndarray]:
    """(coordinate indices, weights (C,), targets (N, C)) of the applied coordinate tasks with a weight, on
    coordinates that are neither locked (held anyway) nor dependent (set by their coupler). ``coordinate_file``:
    ``(t, names, values)`` in SI of the coordinate file, for ``from_file`` tasks."""
    names = list(model.coordinate_names)
    index, weight, columns = [], [], []
    for task in tasks.coordinates:
        if not task.apply or task.weight == 0.0:
            continue
        if task.name not in names:
            raise DataError(f"{source}: coordinate task {task.name!r} names no coordinate of the model")
        coordinate = model.coordinates[names.index(task.name)]
        if coordinate.locked or coordinate.dependent:
            continue
        index.append(names.index(task.name))
        weight.append(task.weight)
        columns.append(_task_target(task, coordinate, times, coordinate_file, source))
    targets = np.column_stack(columns) if columns else np.zeros((len(times), 0))
    return index, np.array(weight, dtype=float), targets


def _task_target(task: CoordinateTask, coordinate, times: np.ndarray, coordinate_file, source: str) -> np.ndarray:
    if task.value_type == "default_value":
        return np.full(len(times), float(coordinate.default))
    if task.value_type == "manual_value":
        return np.full(len(times), float(task.value))
    if coordinate_file is None:
        raise DataError(f"{source}: coordinate task {task.name!r} takes its value from_file, but the setup names "
                        f"no coordinate_file")
    t, names, values = coordinate_file
    if task.name not in names:
        raise DataError(f"{source}: the coordinate file has no column {task.name!r} (coordinate task from_file)")
    from .gcvspline import natural_spline

    column = np.asarray(values[:, list(names).index(task.name)], dtype=float)
    if np.any(np.diff(t) <= 0.0):
        raise DataError(f"{source}: the times of the coordinate file must increase strictly (from_file task "
                        f"{task.name!r})")
    if len(t) < 6:  # GCVSPL's n >= 2 m: OpenSim's tool refuses such a file too
        raise DataError(f"{source}: the coordinate file holds {len(t)} rows; the quintic spline of a from_file "
                        "task (OpenSim's) needs at least 6")
    spline = natural_spline(np.asarray(t, dtype=float), column, 3)
    return np.array([spline(float(x)) for x in times])


# ---------------------------------------------------------------------------------------------------- problem
def free_mask(model) -> np.ndarray:
    """(n,) bool: the coordinates IK moves (neither locked nor dependent)."""
    return np.array([not (c.locked or c.dependent) for c in model.coordinates], dtype=bool)


def default_pose(model) -> np.ndarray:
    """The default values of every coordinate, dependent ones completed by the model's couplers."""
    q = np.array([float(c.default) for c in model.coordinates])
    return np.asarray(model.complete(q), dtype=float)


def _root(model, free: np.ndarray) -> np.ndarray:
    """(F,) bool: the free coordinates of the first joint (the root: ground to pelvis in OpenSim's models)."""
    joint = model.coordinates[0].joint
    return np.array([model.coordinates[j].joint == joint for j in free], dtype=bool)


def _free_of(free: np.ndarray, n: int) -> np.ndarray:
    """(n,) int: each coordinate's index among the free ones, -1 when not free."""
    out = np.full(n, -1, dtype=np.int64)
    out[free] = np.arange(len(free))
    return out


def _bounds(model, free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lower = np.array([model.coordinates[j].range[0] if model.coordinates[j].clamped else -np.inf for j in free])
    upper = np.array([model.coordinates[j].range[1] if model.coordinates[j].clamped else np.inf for j in free])
    return lower.astype(float), upper.astype(float)


@dataclass(frozen=True)
class _Trial:
    """The arrays of one solve: times (N,), the tracked markers' names, weights and measured positions."""

    time: np.ndarray
    names: list[str]
    weights: np.ndarray
    measured: np.ndarray


def _problem(model, trial: _Trial, tasks: tuple[list[int], np.ndarray, np.ndarray],
             options: IKOptions) -> kernel.IKProblem:
    """The kernel's problem record."""
    free = np.flatnonzero(free_mask(model)).astype(np.int64)
    model_index = {m.name: i for i, m in enumerate(model.markers)}
    rows = np.array([model_index[n] for n in trial.names], dtype=np.int64)
    lower, upper = _bounds(model, free)
    q0 = default_pose(model)
    q0[free] = np.clip(q0[free], lower, upper)
    position = {int(j): u for u, j in enumerate(free)}
    task_index, task_weight, task_target = tasks
    return kernel.IKProblem(
        measured=np.ascontiguousarray(trial.measured, dtype=float), marker_index=rows,
        marker_weight=np.asarray(trial.weights, dtype=float), free=free, free_of=_free_of(free, len(q0)),
        lower=lower, upper=upper,
        root=_root(model, free), task_free=np.array([position[j] for j in task_index], dtype=np.int64),
        task_weight=np.asarray(task_weight, dtype=float), task_target=np.ascontiguousarray(task_target, dtype=float),
        q0=q0,
        tolerance=float(options.tolerance), max_iterations=int(options.max_iterations),
        extrapolate=bool(options.extrapolate), predict=bool(options.predict))


# ---------------------------------------------------------------------------------------------------- solve
def solve_ik(model, markers: MarkerData, tasks: IKTasks | None = None, time_range: tuple[float, float] | None = None,
             coordinate_file=None, options: IKOptions | None = None) -> OsimIKResult:
    """IK of the marker trial ``markers`` (:class:`pinleg.readers.MarkerData`, metres) on ``model``
    (:func:`pinleg.osim.read_model`) with the ``tasks`` of an IKTaskSet (None: every marker, weight 1), over
    the rows of ``time_range`` (see :func:`frame_rows`; None: the whole trial). ``coordinate_file``:
    ``(t, names, values)`` SI, the coordinate values of ``from_file`` tasks."""
    import time as clock

    tasks = tasks or IKTasks()
    options = options or IKOptions()
    source = str(markers.source)
    rows = frame_rows(np.asarray(markers.t, dtype=float), time_range, source)
    names, weights = tracked_markers(model, markers, tasks, source)
    t = np.asarray(markers.t, dtype=float)[rows]
    measured = np.stack([np.asarray(markers.positions[n], dtype=float)[rows] for n in names], axis=1)
    trial = _Trial(t, names, weights, measured)
    prob = _problem(model, trial, coordinate_targets(model, tasks, t, coordinate_file), options)
    out = kernel.make_output(len(t), len(names), len(model.coordinates))
    start = clock.perf_counter()
    kernel.solve_frames(model.kinematics, prob, out)
    elapsed = clock.perf_counter() - start
    return _result(model, trial, out, elapsed)


def _result(model, trial: _Trial, out: kernel.IKOutput, elapsed: float) -> OsimIKResult:
    total = out.sq_error.sum(axis=1)
    worst = out.sq_error.argmax(axis=1)
    peak = out.sq_error.max(axis=1)
    names = np.array([*trial.names, ""], dtype=object)
    return OsimIKResult(
        time=trial.time, coordinate_names=tuple(model.coordinate_names), values=out.q,
        marker_names=tuple(trial.names), total_squared_error=total,
        marker_rms=np.sqrt(total / len(trial.names)), marker_max=np.sqrt(peak),
        worst_marker=tuple(names[np.where(peak > 0, worst, len(trial.names))]),
        cost=out.cost, iterations=out.iterations, success=out.status == kernel.CONVERGED,
        reason=tuple(REASONS[s] for s in out.status.tolist()), marker_positions=out.positions, time_s=elapsed)
