"""A batch end to end: the jobs file read and planned (every check before anything runs), the jobs an earlier
summary shows complete skipped (``resume``), the others run on Dask, the summary written as jobs finish (whole,
at most once a second, and at the end, also after Ctrl-C), the scratch folders removed."""

from __future__ import annotations

import glob
import os
import shutil
import sys
import time
import uuid
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import NamedTuple

from .cluster import connect, dashboard, threads
from .jobs import JobsFile, read_jobs
from .plan import Plan, make_plan
from .progress import BatchProgress
from .summary import Row, counts, failed_row, resumable, row_of, write_summary
from .worker import JobResult, JobSpec, run_job

#: The summary is rewritten at most this often (s) while jobs finish, and at the end.
WRITE_EVERY_S = 1.0


class BatchResult(NamedTuple):
    """``status`` 0 when every job is ok, 1 when some failed; ``rows`` the summary's rows (jobs-file order);
    ``summary`` its path; ``results`` {line number: :class:`JobResult`} of the jobs run now; ``skipped`` the
    line numbers of the jobs ``resume`` found complete."""

    status: int
    rows: tuple[Row, ...]
    summary: Path
    results: dict[int, JobResult]
    skipped: tuple[int, ...]


def _stderr(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def run(jobs: str | os.PathLike | Iterable[str] | JobsFile, out: str | os.PathLike, client=None, *,
        scheduler: str | None = None, workers: int | None = None, resume: bool = False, progress=True,
        say: Callable[[str], None] | None = _stderr) -> BatchResult:
    """Run the jobs (a jobs file's path, its lines, or a :class:`JobsFile`) on Dask, writing into ``out``:
    on ``client``, else on the scheduler at ``scheduler``, else on a local cluster of ``workers`` worker
    processes (default one a core). ``resume``: skip the jobs ``out/summary.csv`` shows complete (their
    outputs present with their checksums). ``progress``: True (a bar on a terminal, plain lines otherwise),
    False, or a callable ``(done, total)``; ``say`` prints the dashboard's address and notes (None: silent).

    A bad jobs file raises :class:`~pinleg.errors.JobsError` before anything runs; a failing job is a row of
    the summary (status ``failed`` and its reason). Ctrl-C stops the batch, the finished rows written."""
    say = say or (lambda text: None)
    jobs_file = jobs if isinstance(jobs, JobsFile) else read_jobs(jobs)
    plan = make_plan(jobs_file, out)
    rows: dict[int, Row] = resumable(plan) if resume else {}
    skipped = tuple(plan.jobs[i].job.number for i in sorted(rows))
    if skipped:
        say(f"batch: {len(skipped)} of {len(plan.jobs)} jobs complete in {plan.summary}: skipped")
    results: dict[int, JobResult] = {}
    todo = [i for i in range(len(plan.jobs)) if i not in rows]
    scratch = f".pinleg-batch-{uuid.uuid4().hex[:12]}"
    try:
        if todo:
            with connect(client, scheduler, workers) as dask_client:
                plan.out.mkdir(parents=True, exist_ok=True)
                try:
                    _run_jobs(dask_client, plan, todo, _Collected(plan, rows, results), scratch, progress, say)
                finally:
                    write_summary(plan.summary, [rows[i] for i in sorted(rows)])
        else:
            write_summary(plan.summary, [rows[i] for i in sorted(rows)])
    finally:  # after a local cluster's workers have stopped
        _sweep(plan, todo, scratch)
    _, failed = counts(rows.values())
    return BatchResult(0 if failed == 0 else 1, tuple(rows[i] for i in sorted(rows)), plan.summary,
                       {plan.jobs[i].job.number: r for i, r in results.items()}, skipped)


class _Collected:
    """The rows and results as jobs finish, and the summary rewritten at most every :data:`WRITE_EVERY_S`."""

    def __init__(self, plan: Plan, rows: dict[int, Row], results: dict[int, JobResult]):
        self.plan, self.rows, self.results, self.written = plan, rows, results, time.monotonic()

    def add(self, index: int, future) -> Row:
        line = self.plan.jobs[index].job.line
        try:
            result = future.result()
        except Exception as exc:  # the job never returned: its worker died too often, or Dask failed it
            row = failed_row(line, f"the job did not finish on the cluster ({type(exc).__name__}: {exc})")
        else:
            self.results[index] = result
            row = row_of(result, line, self.plan.out)
        self.rows[index] = row
        if time.monotonic() - self.written >= WRITE_EVERY_S:
            write_summary(self.plan.summary, [self.rows[i] for i in sorted(self.rows)])
            self.written = time.monotonic()
        return row


def _run_jobs(client, plan: Plan, todo: list[int], collected: _Collected, scratch: str, progress, say) -> None:
    token = scratch.rsplit("-", 1)[-1]
    link = dashboard(client)
    if link:
        say(f"batch: Dask dashboard at {link}")
    futures = {client.submit(run_job, JobSpec(i, plan.jobs[i].job, str(plan.base), str(plan.out), scratch),
                             key=f"pinleg-job-{plan.jobs[i].job.number}-{token}", pure=False): i for i in todo}
    try:
        _collect(client, futures, collected, progress)
    except BaseException:  # Ctrl-C: keep what finished, cancel the rest
        for future, index in futures.items():
            if future.status == "finished" and index not in collected.rows:
                collected.add(index, future)
        client.cancel(list(futures))
        raise


def _collect(client, futures: dict, collected: _Collected, progress) -> None:
    from distributed import as_completed

    width, checked = threads(client), time.monotonic()
    with BatchProgress(progress, len(futures)) as bar:
        for done, future in enumerate(as_completed(futures), 1):
            row = collected.add(futures[future], future)
            if time.monotonic() - checked > 2.0:
                width, checked = threads(client), time.monotonic()
            bar.finished(row.status == "ok", min(width, len(futures) - done))


def _sweep(plan: Plan, todo: list[int], scratch: str) -> None:
    """Remove the batch's scratch folders (what a killed worker left half-written is there), and the temporary
    files beside the outputs written in place (``.NAME.*.tmp``, :func:`pinleg.io.atomic.write_atomic`'s)."""
    folders = {path.parent for i in todo for path in plan.jobs[i].files.outputs.values()}
    for folder in folders:
        shutil.rmtree(folder / scratch, ignore_errors=True)
    for i in todo:
        for path in plan.jobs[i].files.derived or ():
            for temporary in path.parent.glob(f".{glob.escape(path.name)}.*.tmp"):
                temporary.unlink(missing_ok=True)
