"""The jobs file of ``pinleg batch``: one pinleg command a line (``solve ...``), blank lines and ``#`` comments
skipped, each line parsed by the command line's own parser, so a job takes exactly the arguments the command
takes alone."""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import shlex
from collections.abc import Iterable
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple

from ..errors import JobsError


class Job(NamedTuple):
    """One line of a jobs file: its number (from 1), the line exactly as written, its words (no ``pinleg``)."""

    number: int
    line: str
    argv: tuple[str, ...]


class JobsFile(NamedTuple):
    """The jobs of a file (``path``; None for lines given in Python) and the folder its relative input paths
    start from (``base``: the jobs file's folder)."""

    path: Path | None
    base: Path
    jobs: tuple[Job, ...]

    @property
    def name(self) -> str:
        return str(self.path) if self.path is not None else "the jobs"


def read_jobs(source: str | os.PathLike | Iterable[str], base: str | os.PathLike | None = None) -> JobsFile:
    """The jobs of the file ``source`` (a path), or of ``source``'s lines (any iterable of strings; relative
    paths then start at ``base``, default the current folder). A :class:`~pinleg.errors.JobsError` for a
    missing or unreadable file, a file without jobs, or a line that is not a pinleg command writing files."""
    if isinstance(source, (str, os.PathLike)):
        path: Path | None = Path(source).expanduser()
        assert path is not None
        lines = _read_lines(path)
        root = path.absolute().parent
    else:
        path, lines = None, [str(line) for line in source]
        root = Path(base if base is not None else Path.cwd()).expanduser().absolute()
    where = str(path) if path is not None else "the jobs"
    jobs = tuple(job for job in (_job(number, line, where) for number, line in enumerate(lines, 1))
                 if job is not None)
    if not jobs:
        raise JobsError(f"{where} has no jobs: write one pinleg command a line, e.g. "
                        f"'solve --markers trial.c3d --map RHip=hip,RKnee=knee,RAnkle=ankle --out trial.mot'")
    found = JobsFile(path, root, jobs)
    for job in jobs:
        parse_job(job, found.name)  # every line is checked before anything runs
    return found


def _read_lines(path: Path) -> list[str]:
    try:
        return path.read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        raise JobsError(f"{path}: no such jobs file") from None
    except IsADirectoryError:
        raise JobsError(f"{path} is a folder; give the jobs file (one pinleg command a line)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise JobsError(f"{path}: cannot read the jobs file ({exc})") from None


def _job(number: int, line: str, where: str) -> Job | None:
    """The job of one line, or None for a blank line or a comment."""
    text = line.strip()
    if not text or text.startswith("#"):
        return None
    try:
        words = shlex.split(text, comments=True)
    except ValueError as exc:
        raise JobsError(f"{where}, line {number}: {exc} in {text!r}") from None
    if words and words[0] == "pinleg":
        words = words[1:]
    if not words:
        raise JobsError(f"{where}, line {number}: {text!r} names no command (e.g. 'solve --markers ...')")
    return Job(number, line.rstrip("\r\n"), tuple(words))


@lru_cache(maxsize=1)
def _parser() -> argparse.ArgumentParser:
    from ..app.cli import build_parser

    return build_parser()


def job_commands() -> list[str]:
    """The sub-commands a job may run: those that declare their files (``CommandFiles``) in the parser."""
    commands = getattr(_parser(), "commands", {})
    return [name for name, sub in commands.items() if sub.get_default("files") is not None]


def parse_job(job: Job, where: str = "the jobs") -> argparse.Namespace:
    """The parsed arguments of a job (the command line's own parser, its messages caught), or a
    :class:`~pinleg.errors.JobsError` naming the line and what is wrong with it."""
    command = job.argv[0]
    if command not in job_commands():
        raise JobsError(f"{where}, line {job.number}: {command!r} cannot be a batch job "
                        f"(a job is one of: {', '.join(job_commands())})")
    said = io.StringIO()
    try:
        with contextlib.redirect_stderr(said), contextlib.redirect_stdout(said):
            return _parser().parse_args(list(job.argv))
    except SystemExit as exc:
        message = said.getvalue().strip().splitlines() or ["not a job"]
        if exc.code == 0:  # --help, --version
            message = [f"{' '.join(job.argv)!r} asks for help; a job runs a command"]
        raise JobsError(f"{where}, line {job.number}: {message[-1].removeprefix('pinleg ')}") from None
