"""Time the front door: ``pinleg.solve(leg, target, method)`` called in a loop (the solver reused from the leg's
cache), the same call on a solver in hand, the verdict's share of it (``Solver.finish``), and ``pinleg solve X Y``
from a cold process. Prints a Markdown table; numbers are the medians of ``--repeats`` runs of ``--calls`` calls.

    python scripts/front_door.py [--calls 2000] [--repeats 5] [--methods lmdls,analytical,ccd,mppi]
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import subprocess
import sys
import time
import timeit

import numpy as np

import pinleg


def per_call_us(fn, calls: int, repeats: int) -> float:
    """Median over ``repeats`` of the mean time of one call (us) in a loop of ``calls``."""
    return statistics.median(timeit.repeat(fn, number=calls, repeat=repeats)) / calls * 1e6


def cold_start_s(repeats: int) -> float:
    """Median wall time (s) of ``pinleg solve 0.8 0.2`` in a new Python process."""
    code = "import sys; from pinleg.app.cli import main; sys.argv = ['pinleg', 'solve', '0.8', '0.2']; main()"
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], capture_output=True, check=False)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def method_row(leg, method: str, targets: np.ndarray, calls: int, repeats: int) -> str:
    """One table row: the front door, a solver in hand, and the verdict alone (us a call)."""
    cycle = itertools.cycle(targets)
    pinleg.solve(leg, targets[0], method)                           # set-up and compilation: not timed
    front = per_call_us(lambda: pinleg.solve(leg, next(cycle), method), calls, repeats)
    solver = pinleg.make_solver(leg, method)
    direct = per_call_us(lambda: solver.solve(next(cycle)), calls, repeats)
    task = solver.task(2)
    raw = solver._solve(task, targets[0], solver.check_start(None))
    verdict = per_call_us(lambda: solver.finish(task, targets[0], raw), calls, repeats)
    return f"| {method} | {front:.1f} | {direct:.1f} | {verdict:.1f} |"


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--calls", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--methods", default="lmdls,analytical,ccd,mppi")
    args = p.parse_args(argv)
    leg = pinleg.Leg.from_urdf()
    targets = leg.fk(leg.random_configurations(64, seed=3))
    print("| method | pinleg.solve (us/call) | solver.solve (us/call) | verdict, Solver.finish (us/call) |")
    print("|---|---|---|---|")
    for method in args.methods.split(","):
        print(method_row(leg, method, targets, args.calls, args.repeats))
    print(f"\n`pinleg solve 0.8 0.2` from a cold process: {cold_start_s(args.repeats):.2f} s (median of "
          f"{args.repeats})")


if __name__ == "__main__":
    main()
