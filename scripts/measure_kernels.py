"""Measure the figures docs/methods-iterative.md and docs/methods-analytical.md quote for the compiled LMDLS and
analytical kernels, and (with ``--docs``) write them into their marked regions ``lmdls-null-gain`` (the first)
and ``analytical-rates`` (the second).

- LMDLS on the paper trajectory (501 samples, warm-started) for several ``null_gain``: RMSE, comfort index I_c and
  its terms, the largest joint step between samples, and the median time of ``solve_trajectory`` over repeats;
- random reachable targets through ``solve_many`` (LMDLS and the analytical comfort search, and analytical with a
  given theta0): median time per target and targets/s;
- the first-use compile time of the kernels, in a child process with an empty numba cache.

Times are medians from a warm process (compilation excluded): wall clock, and for ``solve_many`` also the process's CPU
time. With ``--docs`` they are written only if the
machine was quiet (1-minute load average below ``QUIET_LOAD`` at the start and the end); otherwise the tables keep
the accuracy and comfort columns and say that the times wait for a quiet run.

    python scripts/measure_kernels.py [--quick] [--docs]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import pinleg
from pinleg.io.atomic import rewrite_regions

DOCS = Path(__file__).resolve().parents[1] / "docs"
#: The page of each marked region this script writes.
PAGES = {"lmdls-null-gain": "methods-iterative.md", "analytical-rates": "methods-analytical.md"}
GAINS = (0.0, 0.001, 0.003, 0.01, 0.03, 0.1)
#: The 1-minute load average below which a run counts as quiet (times published).
QUIET_LOAD = 1.0


def median_time(fn, repeats: int) -> float:
    """Median wall time (s) of ``repeats`` calls of fn()."""
    return median_times(fn, repeats)[1]


def median_times(fn, repeats: int) -> tuple[float, float]:
    """Median CPU time of this process (``time.process_time``) and median wall time (s) of ``repeats`` calls of
    fn(): on a loaded machine the CPU time is the steadier of the two."""
    cpu, wall = [], []
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - t0)
    return statistics.median(cpu), statistics.median(wall)


def null_gain_rows(leg, repeats: int) -> list[list[str]]:
    """The cells of one row per null_gain on the paper trajectory (the time last)."""
    traj = pinleg.paper_trajectory()
    rows = []
    for k in GAINS:
        solver = pinleg.make_solver(leg, "lmdls", null_gain=k)
        res = pinleg.solve_trajectory(leg, traj.position, solver=solver)
        ci = pinleg.comfort_index(leg, res.q, traj.t)
        step = np.degrees(np.abs(np.diff(res.q, axis=0)).max())
        t = median_time(lambda s=solver: pinleg.solve_trajectory(leg, traj.position, solver=s), repeats)
        rows.append([f"{k:g}", f"{res.rmse:.2g}", f"{ci.value:.4g}", f"{ci.energy:.4g}", f"{ci.barrier:.4g}",
                     f"{step:.2f}", f"{100 * res.success.mean():.0f} %", f"{t * 1e3:.3f}"])
    return rows


def rate_rows(leg, n: int, repeats: int) -> list[list[str]]:
    """The cells of one row per method and option: solve_many on n random reachable targets (times last)."""
    targets = leg.fk(leg.random_configurations(n, seed=1))
    rows = []
    for label, method, options in (("lmdls (default, null_gain 0.01)", "lmdls", {}),
                                   ("lmdls, null_gain 0", "lmdls", {"null_gain": 0.0}),
                                   ("analytical, comfort search", "analytical", {}),
                                   ("analytical, theta0 = 0.2 rad given", "analytical", {"theta0": 0.2})):
        solver = pinleg.make_solver(leg, method, **options)
        res = pinleg.solve_many(leg, targets, solver=solver)
        cpu, wall = median_times(lambda s=solver: pinleg.solve_many(leg, targets, solver=s), repeats)
        rows.append([label, f"{n:,}", f"{100 * res.success.mean():.2f} %", f"{res.iterations.mean():.2f}",
                     f"{cpu / n * 1e6:.3g} / {wall / n * 1e6:.3g}", f"{n / cpu:.3g} / {n / wall:.3g}"])
    return rows


def compile_time() -> float:
    """Seconds to make an lmdls and an analytical solver (which compile their kernels) in a fresh process with an
    empty numba cache, minus the same in a process with a warm cache."""
    code = ("import time, pinleg; leg = pinleg.Leg.from_urdf(); t = time.perf_counter(); "
            "pinleg.make_solver(leg, 'lmdls'); pinleg.make_solver(leg, 'analytical'); "
            "print(time.perf_counter() - t)")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        cold = float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                    check=True).stdout)
        warm = float(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                    check=True).stdout)
    return cold - warm


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer targets and repeats (a smoke run)")
    ap.add_argument("--docs", action="store_true", help="write the tables into docs/methods-iterative.md and "
                    "docs/methods-analytical.md")
    args = ap.parse_args(argv)
    leg = pinleg.Leg.from_urdf()
    repeats, n = (3, 10_000) if args.quick else (15, 100_000)
    load = os.getloadavg()[0]
    when = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    gains = null_gain_rows(leg, repeats)
    rates = rate_rows(leg, n, max(3, repeats // 3))
    compile_s = compile_time()
    load = max(load, os.getloadavg()[0])
    quiet = load < QUIET_LOAD or not args.docs
    note = (f"Measured by `python scripts/measure_kernels.py{' --quick' if args.quick else ''}` on {when}, "
            f"{os.cpu_count()} CPUs, load average up to {load:.1f}; times are medians from a warm process"
            + ("." if quiet else f": not published (the machine was not quiet, load >= {QUIET_LOAD:g})."))

    def table(header, rows, timed):
        cols = header if quiet else header[:-timed]
        body = [r if quiet else r[:-timed] for r in rows]
        return ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols), *("| " + " | ".join(r) + " |" for r in body)]

    gain_table = "\n".join([note, "", *table(["null_gain", "RMSE (m)", "I_c", "jerk term", "barrier term",
                                               "largest step between samples (deg)", "success", "time (ms)"],
                                              gains, 1)])
    rate_table = "\n".join([note, "", *table(["solver", "targets", "success", "mean iterations",
                                               "time per target (us, CPU / wall)", "targets/s (CPU / wall)"], rates, 2)]
                           + (["", f"First-use compilation of the LMDLS and analytical kernels (a fresh process, "
                               f"empty numba cache): {compile_s:.1f} s; later processes load them from the cache."]
                              if quiet else []))
    print(gain_table, "", rate_table, sep="\n")
    if args.docs:
        for region, table in (("lmdls-null-gain", gain_table), ("analytical-rates", rate_table)):
            print(f"wrote {rewrite_regions(DOCS / PAGES[region], {region: table})}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
