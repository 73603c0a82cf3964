"""OpenSim ``InverseKinematicsTool`` setup files and ``IKTaskSet`` files, read as OpenSim reads them.

:func:`read_setup` gives an :class:`IKSetup`: every value trimmed of white space; a file value that is empty or
``Unassigned`` means no file; every path (model, markers, coordinates, task set, results folder, output motion)
is relative to the setup file's folder, whatever the working directory; numbers as OpenSim writes them (``Inf``,
``1e-005``). Defaults are the tool's own: accuracy 1e-5, constraint weight Infinity, results in ``./``, errors
reported, marker locations not, the whole trial when ``time_range`` is missing or empty. The task set is
inline (``<IKTaskSet><objects>...``) or in its own file (``<IKTaskSet file="tasks.xml"/>``), read by
:func:`read_tasks`. Task defaults are OpenSim's: ``apply`` true, ``weight`` 0, ``value_type`` default_value,
``value`` 0. Setups of any version from ``Version="30000"`` (OpenSim 3.x) on read the same, and OpenSim 2's,
whose tool element may be spelt ``InverseKinemtaticsTool`` (OpenSim reads it).

Every problem is a :class:`pinleg.errors.DataError` of one line naming the file as the setup writes it.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

from ..errors import DataError

#: The tool's element: OpenSim reads the element under ``<OpenSimDocument>`` whatever its tag, so the misspelt
#: tag of OpenSim 2's setups (``Version="20302"``) runs there too.
TOOL_TAGS = ("InverseKinematicsTool", "InverseKinemtaticsTool")
#: The value types of an ``IKCoordinateTask``.
VALUE_TYPES = ("default_value", "manual_value", "from_file")


class FileRef(NamedTuple):
    """A file the setup names: ``written`` as the setup writes it (for messages), ``path`` resolved against the
    setup file's folder."""

    written: str
    path: Path


@dataclass(frozen=True)
class MarkerTask:
    """An ``IKMarkerTask``: track marker ``name`` with ``weight`` when ``apply``."""

    name: str
    weight: float
    apply: bool = True


@dataclass(frozen=True)
class CoordinateTask:
    """An ``IKCoordinateTask``: pull coordinate ``name`` towards a target with ``weight`` when ``apply``;
    the target is the model's default value, ``value`` (SI: rad or m; ``manual_value``) or the setup's
    coordinate file (``from_file``)."""

    name: str
    weight: float
    apply: bool = True
    value_type: str = "default_value"
    value: float = 0.0


@dataclass(frozen=True)
class IKTasks:
    """An ``IKTaskSet``: marker and coordinate tasks in file order; ``source``: the file they came from."""

    markers: tuple[MarkerTask, ...] = ()
    coordinates: tuple[CoordinateTask, ...] = ()
    source: Path | None = None

    def marker_weights(self) -> dict[str, float] | None:
        """Marker -> weight of the applied marker tasks, or None when no marker task applies (OpenSim then
        tracks every marker of the file, weight 1)."""
        weights = {t.name: t.weight for t in self.markers if t.apply}
        return weights or None


@dataclass(frozen=True)
class IKSetup:
    """An ``InverseKinematicsTool`` setup. Files are :class:`FileRef` (None: not given); ``time_range`` in s
    (``(-inf, inf)``: the whole trial); ``name`` labels the error and marker-location files."""

    source: Path
    name: str
    model_file: FileRef | None
    marker_file: FileRef | None
    coordinate_file: FileRef | None
    results_directory: FileRef
    output_motion_file: FileRef | None
    time_range: tuple[float, float]
    accuracy: float
    constraint_weight: float
    report_errors: bool
    report_marker_locations: bool
    tasks: IKTasks
    version: int | None

    def errors_file(self) -> Path:
        """Where the tool writes the marker errors: ``<results_directory>/<name>_ik_marker_errors.sto``."""
        return self.results_directory.path / f"{self.name}_ik_marker_errors.sto"

    def locations_file(self) -> Path:
        """``<results_directory>/<name>_ik_model_marker_locations.sto``."""
        return self.results_directory.path / f"{self.name}_ik_model_marker_locations.sto"


# ---------------------------------------------------------------------------------------------------- XML
def _parse(path: Path, shown: str) -> ET.Element:
    """The root element of an XML file; a missing, unreadable or malformed file is a DataError naming ``shown``."""
    if not path.is_file():
        raise DataError(f"{shown}: file not found ({path})")
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"{shown}: cannot be read as XML text ({type(exc).__name__})") from None
    try:
        return ET.fromstring(text.lstrip())  # OpenSim's parser accepts white space before the declaration
    except ET.ParseError as exc:
        raise DataError(f"{shown}: malformed XML ({exc})") from None


def _text(parent: ET.Element, tag: str) -> str | None:
    """The trimmed text of ``parent``'s child ``tag`` (None when the child is absent)."""
    child = parent.find(tag)
    if child is None:
        return None
    return (child.text or "").strip()


def _number(text: str, what: str, shown: str) -> float:
    """A number as OpenSim writes it (``Inf``, ``-Infinity``, ``NaN``, ``1e-005``)."""
    word = text.strip().lower().lstrip("+")
    sign = -1.0 if word.startswith("-") else 1.0
    if word.lstrip("-") in ("inf", "infinity"):
        return sign * math.inf
    try:
        return float(text)
    except ValueError:
        raise DataError(f"{shown}: {what} must be a number, got {text!r}") from None


def _flag(text: str | None, default: bool, what: str, shown: str) -> bool:
    if text is None or text == "":
        return default
    word = text.lower()
    if word in ("true", "1"):
        return True
    if word in ("false", "0"):
        return False
    raise DataError(f"{shown}: {what} must be true or false, got {text!r}")


def _file(text: str | None, folder: Path) -> FileRef | None:
    """A file value: None when empty or ``Unassigned``; else resolved against ``folder``."""
    if text is None or text == "" or text == "Unassigned":
        return None
    return FileRef(text, (folder / text).resolve())


# ---------------------------------------------------------------------------------------------------- tasks
def read_tasks(path, shown: str | None = None) -> IKTasks:
    """Read an ``IKTaskSet`` file (its root is ``<IKTaskSet>``, or an ``<OpenSimDocument>`` holding one)."""
    path = Path(path)
    shown = shown or str(path)
    root = _parse(path, shown)
    node = root if root.tag == "IKTaskSet" else root.find("IKTaskSet")
    if node is None:
        raise DataError(f"{shown}: not an IKTaskSet file (its root element is <{root.tag}>)")
    return _tasks(node, path, shown)


def _tasks(node: ET.Element, source: Path, shown: str) -> IKTasks:
    """The tasks of an ``<IKTaskSet>`` element (inline ``<objects>``)."""
    objects = node.find("objects")
    markers: list[MarkerTask] = []
    coordinates: list[CoordinateTask] = []
    for element in (objects if objects is not None else []):
        if element.tag == "IKMarkerTask":
            markers.append(MarkerTask(*_task_common(element, shown)))
        elif element.tag == "IKCoordinateTask":
            coordinates.append(_coordinate_task(element, shown))
    return IKTasks(tuple(markers), tuple(coordinates), source)


def _task_common(element: ET.Element, shown: str) -> tuple[str, float, bool]:
    name = (element.get("name") or "").strip()
    if not name:
        raise DataError(f"{shown}: an <{element.tag}> has no name")
    weight_text = _text(element, "weight")
    weight = _number(weight_text, f"the weight of task {name!r}", shown) if weight_text else 0.0
    if not (weight >= 0.0 and math.isfinite(weight)):
        raise DataError(f"{shown}: the weight of task {name!r} must be finite and >= 0, got {weight_text!r}")
    return name, weight, _flag(_text(element, "apply"), True, f"<apply> of task {name!r}", shown)


def _coordinate_task(element: ET.Element, shown: str) -> CoordinateTask:
    name, weight, apply = _task_common(element, shown)
    value_type = (_text(element, "value_type") or "default_value").lower()
    if value_type not in VALUE_TYPES:
        raise DataError(f"{shown}: coordinate task {name!r} has value_type {value_type!r}; expected one of "
                        f"{', '.join(VALUE_TYPES)}")
    value_text = _text(element, "value")
    value = _number(value_text, f"the value of task {name!r}", shown) if value_text else 0.0
    return CoordinateTask(name, weight, apply, value_type, value)


# ---------------------------------------------------------------------------------------------------- setup
def read_setup(path) -> IKSetup:
    """Read an ``InverseKinematicsTool`` setup file (see the module doc); nothing is run or checked beyond
    the file itself (the files it names are checked when they are read)."""
    path = Path(path)
    root = _parse(path, str(path))
    tool = next((e for e in (root, *root) if e.tag in TOOL_TAGS), None)
    if tool is None:
        raise DataError(f"{path}: not an InverseKinematicsTool setup (no <InverseKinematicsTool> element under "
                        f"<{root.tag}>)")
    folder = path.resolve().parent
    shown = str(path)
    results = _text(tool, "results_directory")
    return IKSetup(
        source=path.resolve(), name=(tool.get("name") or "").strip(),
        model_file=_file(_text(tool, "model_file"), folder),
        marker_file=_file(_text(tool, "marker_file"), folder),
        coordinate_file=_file(_text(tool, "coordinate_file"), folder),
        results_directory=FileRef(results or "./", (folder / (results or ".")).resolve()),
        output_motion_file=_file(_text(tool, "output_motion_file"), folder),
        time_range=_time_range(_text(tool, "time_range"), shown),
        accuracy=_positive(_text(tool, "accuracy"), 1e-5, "accuracy", shown),
        constraint_weight=_positive(_text(tool, "constraint_weight"), math.inf, "constraint_weight", shown),
        report_errors=_flag(_text(tool, "report_errors"), True, "report_errors", shown),
        report_marker_locations=_flag(_text(tool, "report_marker_locations"), False, "report_marker_locations",
                                      shown),
        tasks=_task_set(tool, folder, shown), version=_version(root))


def _version(root: ET.Element) -> int | None:
    text = (root.get("Version") or "").strip()
    return int(text) if text.isdigit() else None


def _positive(text: str | None, default: float, what: str, shown: str) -> float:
    if text is None or text == "":
        return default
    value = _number(text, what, shown)
    if not value > 0.0:
        raise DataError(f"{shown}: {what} must be > 0, got {text!r}")
    return value


def _time_range(text: str | None, shown: str) -> tuple[float, float]:
    """``time_range``: two numbers (s); missing or empty: the whole trial."""
    if not text:
        return -math.inf, math.inf
    words = text.split()
    if len(words) != 2:
        raise DataError(f"{shown}: time_range must hold two numbers (start and end, s), got {text!r}")
    start, end = (_number(w, "time_range", shown) for w in words)
    if math.isnan(start) or math.isnan(end) or end < start:
        raise DataError(f"{shown}: time_range {text!r} must run from a start to a later end")
    return start, end


def _task_set(tool: ET.Element, folder: Path, shown: str) -> IKTasks:
    """The tool's task set: inline, or the file its ``file`` attribute names (relative to the setup)."""
    node = tool.find("IKTaskSet")
    if node is None:
        return IKTasks()
    written = (node.get("file") or "").strip()
    if written and written != "Unassigned":
        return read_tasks(folder / written, shown=f"{written} (the IKTaskSet file of {shown})")
    return _tasks(node, Path(shown), shown)
