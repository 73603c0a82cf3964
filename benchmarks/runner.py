"""Timing: alternated runs and medians, the first call apart; child processes; the machine's description.

:func:`alternate` calls each contender once untimed-for-the-median (the warm-up: numba compiling or loading its
disk cache, a solver cache filling, a network training; its time is kept as ``first_s`` and reported apart, never
in the median), then runs timed rounds in turn, A B C A B C ..., so that every contender sees the same machine
state, and takes medians. A contender's time is the wall time of the whole call, except for a peer's
:class:`~benchmarks.peers.PeerRun`, whose ``seconds`` cover the solve loop alone (its model and target poses are
built outside the clock, which favours the peer).
"""

from __future__ import annotations

import datetime as dt
import gc
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from pinleg.app.reproduce import cpu_name

from .peers import PeerRun

ROOT = Path(__file__).resolve().parents[1]


@dataclass
class Timing:
    """One contender: the first call's time (s), the timed runs' times (s) and the last timed call's output."""

    first_s: float
    times_s: list[float] = field(default_factory=list)
    last: Any = None

    @property
    def median_s(self) -> float:
        return statistics.median(self.times_s) if self.times_s else float("nan")


def measure(fn: Callable[[], Any]) -> tuple[Any, float]:
    """(output, seconds) of one call after a garbage collection; a PeerRun's own loop time for a peer."""
    gc.collect()
    t0 = time.perf_counter()
    out = fn()
    wall = time.perf_counter() - t0
    return out, (out.seconds if isinstance(out, PeerRun) else wall)


def _planned(seconds: float, repeats: int, budget_s: float) -> int:
    """Timed runs for a contender whose timed call took ``seconds``: at most ``repeats``, within the budget."""
    return int(max(1, min(repeats, budget_s // max(seconds, 1e-9))))


def alternate(calls: dict[str, Callable[[], Any]], repeats: int, budget_s: float,
              log: Callable[[str], None] = print) -> dict[str, Timing]:
    """Warm up each call, then time them in alternation: at most ``repeats`` runs each, fewer for a call whose
    first timed run says that ``repeats`` would exceed ``budget_s``."""
    timings = {}
    for name, fn in calls.items():
        out, seconds = measure(fn)
        timings[name] = Timing(first_s=seconds, last=out)
    plan = dict.fromkeys(calls, repeats)
    for r in range(repeats):
        for name, fn in calls.items():
            if r >= plan[name]:
                continue
            out, seconds = measure(fn)
            timings[name].times_s.append(seconds)
            timings[name].last = out
            if r == 0:
                plan[name] = _planned(seconds, repeats, budget_s)
    for name, t in timings.items():
        log(f"    {name:>14}: first call {t.first_s:.4g} s, median {t.median_s:.4g} s of {len(t.times_s)} runs")
    return timings


def run_child(args: list[str], env: dict[str, str] | None = None, timeout: float = 1800.0) -> dict:
    """Run ``python -m benchmarks.child ARGS`` from the repository root and return the JSON it prints last.
    ``env`` adds to this process's environment. Raises RuntimeError with the child's last stderr line."""
    full_env = {**os.environ, **(env or {})}
    proc = subprocess.run([sys.executable, "-m", "benchmarks.child", *args], cwd=ROOT, env=full_env,
                          capture_output=True, text=True, timeout=timeout)
    lines = proc.stdout.strip().splitlines()
    if proc.returncode != 0 or not lines:
        err = proc.stderr.strip().splitlines()
        raise RuntimeError(f"benchmarks.child {' '.join(args)} failed: {err[-1] if err else proc.returncode}")
    return json.loads(lines[-1])


def _version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "not installed"


def _commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                             timeout=10)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def load_average() -> str:
    return ", ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "-"


def machine() -> dict[str, str]:
    """The machine and the versions of everything timed."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    info = {"date": dt.datetime.now().astimezone().isoformat(timespec="seconds"), "CPU": cpu_name(),
            "cores": str(cores), "Python": platform.python_version(), "numpy": np.__version__,
            "git": _commit()}
    for dist in ("pinleg", "pin", "numba", "roboticstoolbox-python", "pin-pink", "qpsolvers", "daqp", "ikpy"):
        info[dist] = _version(dist)
    threads = {k: os.environ[k] for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")
               if k in os.environ}
    info["thread variables"] = ", ".join(f"{k}={v}" for k, v in threads.items()) or "none set"
    info["load average at start (1, 5, 15 min)"] = load_average()
    return info
