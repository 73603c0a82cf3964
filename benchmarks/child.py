"""What the benchmark's child processes run (``python -m benchmarks.child ...``); each prints one JSON line.

    many --method M --n N [--one-core]   solve_many on N seeded random reachable targets: time, peak memory
    first-call --method M                the first and second solve_trajectory of the paper path in a fresh
                                         process (NUMBA_CACHE_DIR chosen by the parent: empty, or filled)

A child process measures memory on its own (nothing else of the benchmark counts in its peak RSS) and can be held
to one core (``--one-core``: pinned to one CPU; the parent sets NUMBA_NUM_THREADS=1 and the BLAS threads to 1).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time

import numpy as np

#: Targets are generated in chunks of this many (their FK's temporaries stay small).
CHUNK = 1_000_000
SEED = 20240501


def peak_rss() -> int:
    """Peak resident memory of this process since the last :func:`reset_peak` (bytes, VmHWM)."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def rss() -> int:
    """Resident memory now (bytes)."""
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * resource.getpagesize()


def reset_peak() -> None:
    """Reset VmHWM to the current RSS (Linux >= 4.0), so that the peak measured next is the solve's."""
    with open("/proc/self/clear_refs", "w") as refs:
        refs.write("5")


def _targets(leg, n: int) -> np.ndarray:
    out = np.empty((n, 2))
    for start in range(0, n, CHUNK):
        stop = min(n, start + CHUNK)
        out[start:stop] = leg.fk(leg.random_configurations(stop - start, seed=SEED + start))
    return out


def many(method: str, n: int) -> dict:
    import pinleg

    leg = pinleg.Leg.from_urdf()
    pinleg.solve_many(leg, leg.fk(leg.random_configurations(1000, seed=1)), method=method)  # warm-up
    targets = _targets(leg, n)
    reset_peak()
    before = rss()
    t0 = time.perf_counter()
    res = pinleg.solve_many(leg, targets, method=method)
    seconds = time.perf_counter() - t0
    peak = peak_rss()
    return {"method": method, "n": n, "seconds": seconds, "rss_before": before, "peak_rss": peak,
            "success": float(np.mean(res.success)), "max_error": float(np.max(res.error))}


def first_call(method: str) -> dict:
    t0 = time.perf_counter()
    import pinleg

    leg = pinleg.Leg.from_urdf()
    path = pinleg.paper_trajectory().position
    imported = time.perf_counter() - t0
    times = []
    for _ in range(2):
        t0 = time.perf_counter()
        pinleg.solve_trajectory(leg, path, method=method)
        times.append(time.perf_counter() - t0)
    return {"method": method, "import_s": imported, "first_s": times[0], "second_s": times[1]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.child", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    p = sub.add_parser("many")
    p.add_argument("--method", required=True)
    p.add_argument("--n", type=int, required=True)
    p.add_argument("--one-core", action="store_true")
    p = sub.add_parser("first-call")
    p.add_argument("--method", required=True)
    args = parser.parse_args(argv)
    if getattr(args, "one_core", False):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    out = many(args.method, args.n) if args.what == "many" else first_call(args.method)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
