"""``summary.csv``: one row a finished job, in jobs-file order: ``job`` (the line as written), ``status`` ok or
failed, ``outputs`` (the files written, ``;``-separated, relative to the output folder when inside it),
``frames``, ``seconds``, ``error``, one ``rms_mm_<frame>`` column a leg frame (the RMS marker error of the jobs
that report them), and ``sha256`` (the outputs' checksums, in the order of ``outputs``), which ``--resume``
checks."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable
from pathlib import Path
from typing import NamedTuple

from ..errors import JobsError
from .plan import Plan
from .worker import JobResult, sha256

FIRST = ("job", "status", "outputs", "frames", "seconds", "error")
LAST = ("sha256",)
MARKER_PREFIX = "rms_mm_"


class Row(NamedTuple):
    """One row of the summary, as written (every value a string)."""

    job: str
    status: str
    outputs: str
    frames: str
    seconds: str
    error: str
    markers: dict[str, str]
    sha256: str


def _relative(path: str, out: Path) -> str:
    p = Path(path)
    return p.relative_to(out).as_posix() if p.is_relative_to(out) else str(p)


def row_of(result: JobResult, line: str, out: Path) -> Row:
    """The summary row of a job's result."""
    return Row(line, result.status, ";".join(_relative(p, out) for p in result.outputs),
               "" if result.frames is None else str(result.frames), f"{result.seconds:.3f}",
               " ".join(result.error.split()),
               {frame: f"{value:.2f}" for frame, value in result.marker_rms_mm.items()},
               ";".join(result.sha256))


def failed_row(line: str, reason: str) -> Row:
    """The row of a job that returned no result (its worker died too often, or Dask failed it)."""
    return Row(line, "failed", "", "", "", " ".join(reason.split()), {}, "")


def render(rows: Iterable[Row]) -> str:
    """The CSV text of ``rows`` (marker columns in the order the frames first appear)."""
    rows = list(rows)
    frames: list[str] = []
    for row in rows:
        frames += [f for f in row.markers if f not in frames]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([*FIRST, *(MARKER_PREFIX + f for f in frames), *LAST])
    for row in rows:
        writer.writerow([row.job, row.status, row.outputs, row.frames, row.seconds, row.error,
                         *(row.markers.get(f, "") for f in frames), row.sha256])
    return buffer.getvalue()


def write_summary(path: Path, rows: Iterable[Row]) -> Path:
    """Write the summary whole (a temporary file beside it, then a rename)."""
    from ..io.atomic import write_atomic

    return write_atomic(path, render(rows))


def read_summary(path: Path) -> dict[str, Row]:
    """The rows of an earlier summary by job line ({} when there is none); a
    :class:`~pinleg.errors.JobsError` for a file that is not a batch summary."""
    if not path.exists():
        return {}
    try:
        with open(path, newline="", encoding="utf-8") as f:
            table = list(csv.DictReader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise JobsError(f"{path}: cannot read the earlier summary for --resume ({exc})") from None
    rows = {}
    for record in table:
        if not set(FIRST + LAST) <= set(record):
            raise JobsError(f"{path} is not a pinleg batch summary (columns {', '.join(FIRST + LAST)}): "
                            f"drop --resume or give another --out")
        markers = {k.removeprefix(MARKER_PREFIX): v for k, v in record.items()
                   if k and k.startswith(MARKER_PREFIX) and v}
        job, status, outputs, frames, seconds, error = (record[k] or "" for k in FIRST)
        rows[job] = Row(job, status, outputs, frames, seconds, error, markers, record["sha256"] or "")
    return rows


def is_complete(row: Row, out: Path) -> bool:
    """Whether an earlier row says the job succeeded and every output it lists is there with its checksum."""
    if row.status != "ok" or not row.outputs:
        return False
    outputs, sums = row.outputs.split(";"), row.sha256.split(";")
    if len(outputs) != len(sums):
        return False
    for name, digest in zip(outputs, sums, strict=True):
        path = out / name
        if not path.is_file() or sha256(path) != digest:
            return False
    return True


def resumable(plan: Plan) -> dict[int, Row]:
    """{plan index: earlier row} of the jobs whose outputs are complete (an ok row of the same line in the
    summary, every output present with its recorded checksum)."""
    earlier = read_summary(plan.summary)
    done = {}
    for index, item in enumerate(plan.jobs):
        row = earlier.get(item.job.line)
        if row is not None and is_complete(row, plan.out):
            done[index] = row
    return done


def counts(rows: Iterable[Row]) -> tuple[int, int]:
    """(ok, failed) among ``rows``."""
    statuses = [row.status for row in rows]
    return statuses.count("ok"), len(statuses) - statuses.count("ok")

