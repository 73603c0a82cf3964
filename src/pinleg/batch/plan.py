"""The plan of a batch: each job's input and output files resolved (inputs from the jobs file's folder,
outputs from the batch's output folder), and the checks that come before anything runs: no two jobs write one
file, no job reads a file another job writes, none writes the summary."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import NamedTuple

from ..errors import JobsError, PinlegError
from .jobs import Job, JobsFile, parse_job

#: The summary of a batch, in its output folder.
SUMMARY = "summary.csv"


class JobFiles(NamedTuple):
    """A job's files: {argument name: absolute path} of the files it reads and of those it writes, and the
    files it writes that no argument names (``derived``: those an IK setup names, written where the command
    writes them)."""

    inputs: dict[str, Path]
    outputs: dict[str, Path]
    derived: tuple[Path, ...] | None = ()  # None: the input that names them could not be read

    @property
    def written(self) -> tuple[Path, ...]:
        return (*self.outputs.values(), *(self.derived or ()))


class PlannedJob(NamedTuple):
    """A job and the absolute paths of the files it reads and writes."""

    job: Job
    command: str
    files: JobFiles


class Plan(NamedTuple):
    """The jobs of a batch in file order, with ``base`` (relative inputs) and ``out`` (relative outputs,
    the summary)."""

    base: Path
    out: Path
    jobs: tuple[PlannedJob, ...]

    @property
    def summary(self) -> Path:
        return self.out / SUMMARY


def _absolute(value: str, root: Path) -> Path:
    path = Path(value).expanduser()
    return Path(os.path.abspath(path if path.is_absolute() else root / path))


def job_files(args: argparse.Namespace, base: Path, out: Path) -> JobFiles:
    """The files of a parsed job, from the arguments its command declares (``args.files``, a
    :class:`pinleg.app.cli.CommandFiles`): inputs relative to ``base``, outputs relative to ``out``; arguments
    not given are left out."""
    declared = args.files
    inputs = {name: _absolute(getattr(args, name), base) for name in declared.inputs
              if getattr(args, name, None) is not None}
    outputs = {name: _absolute(getattr(args, name), out) for name in declared.outputs
               if getattr(args, name, None) is not None}
    return JobFiles(inputs, outputs, _derived(args, inputs))


def _derived(args: argparse.Namespace, inputs: dict[str, Path]) -> tuple[Path, ...] | None:
    """The files the command derives from its inputs (its setup file), or None when it cannot tell (a setup
    missing or unreadable: the job fails with that reason when it runs)."""
    if args.files.derived is None:
        return ()
    resolved = argparse.Namespace(**{**vars(args), **{k: str(v) for k, v in inputs.items()}})
    try:
        return tuple(Path(os.path.abspath(p)) for p in args.files.derived(resolved))
    except (PinlegError, OSError):
        return None


def make_plan(jobs: JobsFile, out: str | os.PathLike) -> Plan:
    """The plan of ``jobs`` writing into the folder ``out``; a :class:`~pinleg.errors.JobsError` for a job
    that writes no file, two jobs that write one file, a job that reads what another writes, or a job that
    writes the summary."""
    folder = Path(os.path.abspath(Path(out).expanduser()))
    if folder.exists() and not folder.is_dir():
        raise JobsError(f"--out {out} is a file; give the batch's output folder")
    planned = []
    for job in jobs.jobs:
        args = parse_job(job, jobs.name)
        files = job_files(args, jobs.base, folder)
        if not files.written and files.derived is not None:
            flags = ", ".join("--" + name.replace("_", "-") for name in args.files.outputs)
            raise JobsError(f"{jobs.name}, line {job.number}: the job writes no file; a batch job writes its "
                            f"answer to a file ({flags})")
        planned.append(PlannedJob(job, args.command, files))
    plan = Plan(jobs.base, folder, tuple(planned))
    _check_collisions(plan, jobs.name)
    return plan


def _key(path: Path) -> str:
    return os.path.normcase(str(path.resolve()))


def _shown(path: Path) -> str:
    """``path`` relative to the current folder when it is inside it (shorter messages), else absolute."""
    here = Path.cwd()
    return str(path.relative_to(here)) if path.is_relative_to(here) else str(path)


def _check_collisions(plan: Plan, where: str) -> None:
    writers: dict[str, int] = {_key(plan.summary): 0}
    for item in plan.jobs:
        for path in item.files.written:
            first = writers.setdefault(_key(path), item.job.number)
            if first == 0:
                raise JobsError(f"{where}, line {item.job.number} writes {_shown(path)}, the batch's summary: "
                                f"give the job another file name")
            if first != item.job.number:
                raise JobsError(f"{where}, lines {first} and {item.job.number} both write {_shown(path)}: give each "
                                f"job its own output file")
    for item in plan.jobs:
        for path in item.files.inputs.values():
            writer = writers.get(_key(path))
            if writer:
                raise JobsError(f"{where}, line {item.job.number} reads {_shown(path)}, which line {writer} writes: "
                                f"jobs run in any order; make it an input of its own")
