"""One job in a Dask worker: the command line's own ``run`` on the job's arguments, its outputs first written
into a scratch folder beside each output, then moved into place whole (a rename), their checksums taken. The
files that no argument names (those an IK setup names) are written in place, each whole by the command itself
(a temporary file and a rename; the batch removes what a killed worker leaves of them).

A worker killed while a job runs leaves only its scratch folder, which the batch removes at its end; Dask runs
the job again elsewhere, into a scratch folder of its own, and the rename of identical bytes makes the second
run's files the same as a first. Jobs of one worker process run one at a time (the capture of their messages and
the thread limits are per process)."""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import shutil
import socket
import threading
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

from .jobs import Job, parse_job
from .plan import job_files

_LOCK = threading.Lock()
_LIMITED: list[bool] = []


class JobSpec(NamedTuple):
    """What a worker needs to run a job: its position in the plan, the job, where relative inputs and outputs
    start, and the name of the batch's scratch folders (one beside each output folder)."""

    position: int
    job: Job
    base: str
    out: str
    scratch: str


class JobResult(NamedTuple):
    """A job's outcome: ``status`` ok or failed, the command's exit code, the files it wrote (absolute) and
    their SHA-256, the frames it solved and the RMS error of each marker (mm, by leg frame) when it reports
    them, its time (s), the reason it failed (the command's error line), and the worker that ran it."""

    position: int
    status: str
    exit_code: int
    outputs: tuple[str, ...]
    sha256: tuple[str, ...]
    frames: int | None
    marker_rms_mm: dict[str, float]
    seconds: float
    error: str
    worker: str


class _Run(NamedTuple):
    code: int
    error: str
    report: dict


def run_job(spec: JobSpec) -> JobResult:
    """Run one job (in a worker): the result as a :class:`JobResult`, whatever the job does (a failing job is
    a result, not an exception)."""
    with _LOCK:
        _one_thread()
        start = time.perf_counter()
        args = parse_job(spec.job)
        files = job_files(args, Path(spec.base), Path(spec.out))
        for name, path in files.inputs.items():
            setattr(args, name, str(path))
        attempt = Path(spec.scratch) / f"{spec.position}-{uuid.uuid4().hex}"
        staged = {}  # scratch folder -> the output folder its files go to
        for name, path in files.outputs.items():
            staged[path.parent / attempt] = path.parent
            setattr(args, name, str(path.parent / attempt / path.name))
        try:
            run = _execute(args)
            written = _commit(staged) if run.code in (0, 1) else []
            if run.code in (0, 1):  # the files an input names (an IK setup's) are written in place
                written += [path for path in files.derived or () if path.is_file()]
        finally:
            for folder in staged:
                shutil.rmtree(folder, ignore_errors=True)
        return _result(spec, run, written, time.perf_counter() - start)


def _one_thread() -> None:
    """Numerical libraries on one thread in this process (once): outputs do not depend on the threads. numba is
    imported here, before the first job: its configuration (``NUMBA_*`` variables, read at its import) is the
    worker's, not that of whichever job would import it first."""
    if _LIMITED:
        return
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1)
    with contextlib.suppress(Exception):  # numba's thread count exists once its threading layer loads
        import numba

        numba.set_num_threads(1)
    _LIMITED.append(True)


def _execute(args) -> _Run:
    """The command on ``args`` (its messages caught): exit code, the line that says why it failed, its report."""
    from ..app.cli import run

    said = io.StringIO()
    args.report = {}
    try:
        with _own_environment(), contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(said):
            code = run(args)
    except Exception as exc:  # a fault of the command itself: the job fails, the worker goes on
        return _Run(2, f"{type(exc).__name__}: {exc}", args.report)
    reason = _reason(said.getvalue(), code)
    if code != 0 and reason == f"exit status {code}" and args.report.get("reason"):
        reason = str(args.report["reason"])
    return _Run(code, reason, args.report)


@contextlib.contextmanager
def _own_environment() -> Iterator[None]:
    """The process environment as it was before the job, once it ends: a variable a command sets for itself
    (numba's ``NUMBA_DISABLE_JIT``, say) does not reach the next jobs of this worker."""
    saved = dict(os.environ)
    try:
        yield
    finally:
        if dict(os.environ) != saved:
            os.environ.clear()
            os.environ.update(saved)


def _reason(text: str, code: int) -> str:
    """The command's error line (``pinleg solve: error: ...``), else its last message; empty when it succeeded."""
    if code == 0:
        return ""
    lines = [line.strip() for line in text.splitlines() if line.strip().startswith("pinleg ")]
    errors = [line for line in lines if ": error: " in line]
    others = [line for line in lines if ": warning: " not in line]
    chosen = errors or others or [f"exit status {code}"]
    return chosen[-1].removeprefix("pinleg ")


def _commit(staged: dict[Path, Path]) -> list[Path]:
    """Move every file the job wrote (not a hidden or temporary one) from its scratch folder into place."""
    written = []
    for scratch, folder in staged.items():
        if not scratch.is_dir():
            continue
        for path in sorted(scratch.rglob("*")):
            if path.is_dir() or path.name.startswith(".") or path.suffix in (".tmp", ".part"):
                continue
            final = folder / path.relative_to(scratch)
            final.parent.mkdir(parents=True, exist_ok=True)
            os.replace(path, final)
            written.append(final)
    return written


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _result(spec: JobSpec, run: _Run, written: list[Path], seconds: float) -> JobResult:
    error = run.error
    if run.code == 0 and not written:
        error = "the command wrote no file"
    ok = run.code == 0 and not error
    frames = run.report.get("frames")
    return JobResult(spec.position, "ok" if ok else "failed", run.code, tuple(str(p) for p in written),
                     tuple(sha256(p) for p in written), None if frames is None else int(frames),
                     dict(run.report.get("marker_rms_mm", {})), seconds, error,
                     f"{socket.gethostname()}:{os.getpid()}")
