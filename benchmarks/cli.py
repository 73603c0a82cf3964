"""The command line's answer time: ``pinleg solve 0.8 0.2 --method analytical`` as a user runs it, a fresh
process each time (interpreter start, imports, the leg, the solve, the JSON answer), one warm-up run apart
(it fills the operating system's file cache), then the median of the timed runs."""

from __future__ import annotations

import statistics
import subprocess
import sys
import time

from .registry import Context, Goal, Section, Table, case
from .report import fmt_time
from .runner import ROOT

#: The command timed, after the interpreter (``python -m pinleg.app.cli`` is the ``pinleg`` console script).
COMMAND = ("solve", "0.8", "0.2", "--method", "analytical")
#: Goal: one answer in under this many seconds a process.
CLI_BUDGET_S = 1.0
#: Timed runs (after the warm-up).
RUNS = 5


def one_run() -> float:
    """Wall time (s) of one ``pinleg solve`` process; a failed command is an error, not a time."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pinleg.app.cli", *COMMAND], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)
    seconds = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"pinleg {' '.join(COMMAND)} failed: {proc.stderr.strip()}")
    return seconds


@case("cli")
def cli_answer(ctx: Context) -> Section:
    """``pinleg solve 0.8 0.2 --method analytical``: median wall time of RUNS fresh processes after one warm-up."""
    ctx.log(f"  pinleg {' '.join(COMMAND)}: 1 warm-up + {RUNS} runs")
    warm = one_run()
    times = [one_run() for _ in range(RUNS)]
    median = statistics.median(times)
    rows = [[f"`pinleg {' '.join(COMMAND)}`", fmt_time(warm), fmt_time(median), fmt_time(min(times)),
             fmt_time(max(times)), len(times)]]
    goal = Goal(f"`pinleg {' '.join(COMMAND)}` under {CLI_BUDGET_S:g} s a process (median of {RUNS})",
                fmt_time(median), median < CLI_BUDGET_S)
    text = ("One target from the command line, a fresh Python process per answer (as `pinleg` runs from a "
            "shell): start, imports, the reference leg, the solve and the JSON answer; the first run apart "
            "(the file cache), then the median of the timed runs.")
    return Section("The command line", text,
                   [Table(["command", "first run", "median", "fastest", "slowest", "runs"], rows)], [goal],
                   {"times_s": times, "warm_up_s": warm})
