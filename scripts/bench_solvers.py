"""Benchmark pinleg's IK methods against robotics-toolbox-python's ``ik_LM`` and ikpy, in one run, on the same URDF
(models/leg.urdf, tip "toe") and the same targets; print the tables and write docs/benchmarks.md.

    python scripts/bench_solvers.py            # the full run (about 10 minutes on 2 cores)
    python scripts/bench_solvers.py --quick    # a smoke run (about 1 minute): fewer sizes and repeats

Measured: time per target on the paper's 501-sample trajectory (``pinleg.solve_trajectory``, warm-started,
median of several repeats run round-robin so that every method sees the same machine state), its error (RMSE,
max) and the share of samples inside the joint limits; time against the number N of independent targets
(``pinleg.solve_many``, the FK of seeded random in-limit configurations, each from the default start) for the
batch methods and the peers; the 127,282-sample workspace; the 501-sample network inference; peak memory for a
million targets (a child process, so that nothing else counts); cProfile of lmdls. Ratios are of medians taken
side by side in this one run. Needs the ``bench`` extra: ``pip install -e ".[bench]"``.
"""

from __future__ import annotations

import argparse
import cProfile
import datetime as dt
import gc
import json
import os
import platform
import pstats
import statistics
import subprocess
import sys
import time
import traceback
from collections import defaultdict
from importlib import metadata
from pathlib import Path

import numpy as np

import pinleg
from pinleg._io import write_atomic
from pinleg.workspace import PAPER_WORKSPACE_SAMPLES

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
import _peers  # noqa: E402

#: Methods that step N targets at once (``solve_many`` is vectorised); the others are timed on the trajectory.
BATCH = ("analytical", "lmdls", "mppi", "ccd", "nn", "nn+lmdls")
RTB, IKPY = "rtb ik_LM", "ikpy"
SEED = 20240501
GIB = 2**30


# ---------------------------------------------------------------------------------------------- helpers
def available_methods() -> tuple[list[str], dict[str, str]]:
    """The registered methods in pinleg.METHODS order, and {method: why missing} for the others. A method whose
    module does not import is reported, not fatal."""
    from pinleg import solvers

    registered, missing = set(), {}
    for m in pinleg.METHODS:  # each method's module is imported when it is asked for
        try:
            solvers.solver_class(m)
            registered.add(m)
        except Exception as exc:
            missing[m] = f"{type(exc).__name__}: {exc}".splitlines()[0]
    return [m for m in pinleg.METHODS if m in registered], missing


def fmt_time(s: float | None) -> str:
    if s is None or not np.isfinite(s):
        return "-"
    if s < 1e-6:
        return f"{s * 1e9:.0f} ns"
    if s < 1e-3:
        return f"{s * 1e6:.3g} µs"
    if s < 1:
        return f"{s * 1e3:.3g} ms"
    return f"{s:.3g} s"


def fmt_m(x: float | None) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x:.2e}"


def fmt_ratio(x: float | None) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x:.3g}x"


def fmt_it(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g}"


def table(headers, rows) -> str:
    out = ["| " + " | ".join(headers) + " |", "|" + "|".join("---" for _ in headers) + "|"]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def median(xs):
    return statistics.median(xs) if xs else float("nan")


def quality(leg, q, targets, tol=None, success=None) -> dict:
    err = np.linalg.norm(leg.fk(q) - targets, axis=1)
    inside = leg.within_limits(q)
    ok = success if success is not None else (err <= tol) & inside
    return {"rmse": float(np.sqrt(np.mean(err**2))), "max": float(err.max()), "within": float(inside.mean()),
            "success": float(np.mean(ok))}


def machine() -> dict:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass

    def version(dist):
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return "not installed"

    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                                timeout=10).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        commit = "unknown"
    return {"date": dt.datetime.now().astimezone().isoformat(timespec="seconds"),
            "nproc": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
            "cpu": cpu, "python": platform.python_version(), "numpy": np.__version__,
            "pinocchio": version("pin"), "roboticstoolbox-python": version("roboticstoolbox-python"),
            "ikpy": version("ikpy"), "scipy": version("scipy"), "pinleg": pinleg.__version__,
            "git": commit, "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE", "not set"),
            "loadavg": os.getloadavg() if hasattr(os, "getloadavg") else None,
            "threads": {k: os.environ[k] for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
                        if k in os.environ}}


class Bench:
    def __init__(self, quick: bool, log=print):
        self.quick = quick
        self.log = log
        self.leg = pinleg.Leg.from_urdf()
        self.path = pinleg.paper_trajectory().position
        self.methods, self.missing = available_methods()
        self.solvers, self.setup, self.failed = {}, {}, {}
        self.repeats = 3 if quick else 7
        self.cell_budget = 4.0 if quick else 30.0  # s: a size/method cell that would take longer is skipped
        self.sizes = [10, 100, 1000, 10_000] if quick else [10, 100, 1000, 10_000, 100_000]
        self.ikpy_max = 100 if quick else 1000
        self.mem_budget = 10.0 if quick else 60.0  # s per child process of the memory step
        self.traj_budget = 6.0 if quick else 40.0  # s per method on the paper path; slower ones run a prefix
        self.results: dict = {"machine": machine(), "quick": quick, "methods": self.methods,
                              "missing": self.missing}

    # ------------------------------------------------------------------ set-up
    def make_solvers(self):
        for m in self.methods:
            t0 = time.perf_counter()
            try:
                s = pinleg.make_solver(self.leg, m)
            except Exception as exc:
                self.failed[m] = f"make_solver: {type(exc).__name__}: {exc}".splitlines()[0]
                self.log(f"  {m}: set-up failed: {self.failed[m]}")
                continue
            self.solvers[m] = s
            self.setup[m] = max(time.perf_counter() - t0, s.setup_time_s)
            self.log(f"  {m}: set-up {fmt_time(self.setup[m])}, tol {s.tol:g} m")
        self.results["setup_s"] = self.setup
        self.results["tol"] = {m: s.tol for m, s in self.solvers.items()}
        self.results["failed"] = self.failed
        lm = self.solvers.get("lmdls")
        self.peer_tol = lm.tol if lm is not None else 1e-9
        self.results["peer_tol"] = self.peer_tol

    def _run(self, m, fn):
        try:
            return fn()
        except Exception as exc:
            self.failed[m] = f"{type(exc).__name__}: {exc}".splitlines()[0]
            self.log(f"  {m}: FAILED {self.failed[m]}")
            if os.environ.get("PINLEG_BENCH_TRACE"):
                traceback.print_exc()
            return None

    # ------------------------------------------------------------------ the paper trajectory
    def trajectory(self):
        leg, path, n = self.leg, self.path, len(self.path)

        def runner(m, p):
            if m == RTB:
                return lambda: _peers.rtb_ik_lm(p, warm=True, tol=self.peer_tol)
            if m == IKPY:
                return lambda: _peers.ikpy_ik(p, warm=True)
            return lambda: pinleg.solve_trajectory(leg, p, solver=self.solvers[m])

        # a warm-up, then 5 samples for a time estimate; a method slower than the budget runs a prefix of the path
        runners, samples, plan = {}, {}, {}
        for m in [*self.solvers, RTB, IKPY]:
            if self._run(m, runner(m, path[:5])) is None:
                continue
            t0 = time.perf_counter()
            self._run(m, runner(m, path[:5]))
            per_sample = (time.perf_counter() - t0) / 5
            k = n if per_sample * n <= self.traj_budget else max(5, int(self.traj_budget / per_sample))
            samples[m], runners[m] = k, runner(m, path[:k])
            plan[m] = max(1, min(self.repeats, int(self.traj_budget / max(per_sample * k, 1e-9))))
        times, last = defaultdict(list), {}
        for r in range(self.repeats):
            for m, run in runners.items():
                if r >= plan[m] or m in self.failed:
                    continue
                gc.collect()
                out = self._run(m, run)
                if out is None:
                    continue
                if isinstance(out, tuple):
                    q, seconds = out
                    last[m] = (q, None, None)
                else:
                    seconds = out.time_s
                    last[m] = (out.q, out.success, float(np.mean(out.iterations)))
                times[m].append(seconds)
        rows = {}
        for m in runners:
            if m not in last:
                continue
            q, success, iters = last[m]
            k = samples[m]
            tol = self.solvers[m].tol if m in self.solvers else (self.peer_tol if m == RTB else 1e-6)
            t = median(times[m])
            rows[m] = {"samples": k, "median_s": t * n / k, "measured_s": t, "repeats": len(times[m]),
                       "per_target_s": t / k, "tol": tol, "iterations": iters,
                       **quality(leg, q, path[:k], tol, success)}
            self.log(f"  {m:>13}: {fmt_time(t)} for {k} samples ({len(times[m])} runs), "
                     f"max error {fmt_m(rows[m]['max'])} m, within limits {rows[m]['within']:.1%}")
        ref = rows.get(RTB, {}).get("per_target_s")
        for row in rows.values():
            row["vs_rtb"] = ref / row["per_target_s"] if ref else None
        self.results["trajectory"] = rows

    # ------------------------------------------------------------------ N independent targets
    def scaling(self):
        leg = self.leg
        batch = [m for m in self.solvers if m in BATCH and m not in self.failed]
        contenders = batch + [RTB, IKPY]
        cells, skipped, quality_at = defaultdict(dict), defaultdict(list), {}
        last_rate = {}  # s per target at the previous size, to skip cells over budget
        for n in self.sizes:
            targets = leg.fk(leg.random_configurations(n, seed=SEED + n))

            def run(m, targets=targets):
                if m == RTB:
                    q, s, info = _peers.rtb_ik_lm(targets, tol=self.peer_tol, details=True)
                    return s, q, None, float(np.mean(info["iterations"]))
                if m == IKPY:
                    q, s = _peers.ikpy_ik(targets)
                    return s, q, None, None
                res = pinleg.solve_many(leg, targets, solver=self.solvers[m])
                return res.time_s, res.q, res.success, float(np.mean(res.iterations))

            plan = {}
            for m in contenders:
                if m in self.failed:
                    continue
                if m == IKPY and n > self.ikpy_max:
                    skipped[m].append((n, "ikpy is slow (several ms per target): small N only"))
                    continue
                est = last_rate.get(m, 0.0) * n
                if est > self.cell_budget:
                    skipped[m].append((n, f"estimated {fmt_time(est)} > {self.cell_budget:.0f} s budget"))
                    continue
                plan[m] = max(1, min(self.repeats if n <= 1000 else 3, int(self.cell_budget / max(est, 1e-9))))
            times, last = defaultdict(list), {}
            for r in range(max(plan.values(), default=0)):
                for m, reps in plan.items():
                    if r >= reps or m in self.failed:
                        continue
                    gc.collect()
                    out = self._run(m, lambda m=m: run(m))
                    if out is None:
                        continue
                    times[m].append(out[0])
                    last[m] = out
            for m in plan:
                if m not in last:
                    continue
                t = median(times[m])
                last_rate[m] = t / n
                _, q, success, iters = last[m]
                tol = self.solvers[m].tol if m in self.solvers else (self.peer_tol if m == RTB else 1e-6)
                qual = {**quality(leg, q, targets, tol, success), "iterations": iters}
                cells[n][m] = {"median_s": t, "repeats": len(times[m]), "per_target_s": t / n,
                               "targets_per_s": n / t, **qual}
                quality_at[m] = (n, qual)
            self.log(f"  N={n:>6}: " + ", ".join(f"{m} {fmt_time(c['median_s'])}" for m, c in cells[n].items()))
        self.results["scaling"] = {str(n): c for n, c in cells.items()}
        self.results["scaling_skipped"] = {m: v for m, v in skipped.items()}
        self.results["scaling_quality"] = {m: {"n": n, **q} for m, (n, q) in quality_at.items()}

    # ------------------------------------------------------------------ workspace, network, memory
    def workspace(self):
        times = []
        for _ in range(self.repeats):
            gc.collect()
            t0 = time.perf_counter()
            pinleg.sample_workspace(self.leg, PAPER_WORKSPACE_SAMPLES, seed=0)
            times.append(time.perf_counter() - t0)
        self.results["workspace_s"] = median(times)
        self.log(f"  workspace of {PAPER_WORKSPACE_SAMPLES}: {fmt_time(median(times))}")

    def network(self):
        s = self.solvers.get("nn")
        if s is None:
            self.results["nn_inference"] = None
            return
        out = {}
        predict = next((getattr(s, a) for a in ("predict", "infer", "forward") if callable(getattr(s, a, None))),
                       None)
        if predict is not None:
            times = []
            self._run("nn", lambda: predict(self.path))  # warm-up
            for _ in range(max(self.repeats, 5) * 3):
                t0 = time.perf_counter()
                predict(self.path)
                times.append(time.perf_counter() - t0)
            out["predict_s"] = median(times)
            out["predict_name"] = predict.__name__
        times = []
        for _ in range(max(self.repeats, 5)):
            res = pinleg.solve_many(self.leg, self.path, solver=s)
            times.append(res.time_s)
        out["solve_many_s"] = median(times)
        self.results["nn_inference"] = out
        self.log("  nn on 501 samples: "
                 + ", ".join(f"{k} {fmt_time(v)}" for k, v in out.items() if k.endswith("_s")))

    def memory(self):
        """Peak memory of ``solve_many`` on a million targets, in a child process per method (analytical, the
        goal's method, and lmdls). A method whose rate (from the scaling runs) would take it past the budget runs
        the largest power of ten that fits, and its figures say so."""
        out = {}
        sc = self.results.get("scaling", {})
        for m in ("analytical", "lmdls"):
            if m not in self.solvers or m in self.failed:
                continue
            rates = [c[m]["per_target_s"] for n, c in sc.items() if m in c and int(n) >= 1000]
            rate = rates[-1] if rates else 1e-5
            n = 1_000_000
            while n > 10_000 and 2.5 * rate * n > self.mem_budget:  # two solves and target set-up
                n //= 10
            res = self._memory_child(m, n)
            if res is not None and n < 1_000_000:  # a second, smaller size: the growth per target
                small = self._memory_child(m, n // 10)
                if small is not None:
                    res["smaller"] = small
            if res is not None:
                out[m] = res
                self.log(f"  {m} on {n:,} targets: {fmt_time(res['seconds'])}, peak RSS "
                         f"{res['peak_rss'] / GIB:.2f} GiB, traced peak {res['traced_peak'] / GIB:.2f} GiB")
        self.results["memory"] = out or None

    def _memory_child(self, m, n):
        code = f"""
import importlib, json, resource, time, tracemalloc, gc
import numpy as np, pinleg
from pinleg import solvers
for mod in sorted(set(solvers.METHOD_MODULES.values())):  # load what imports
    try:
        importlib.import_module("pinleg.solvers." + mod)
    except Exception:
        pass
leg = pinleg.Leg.from_urdf()
s = pinleg.make_solver(leg, {m!r})
pinleg.solve_many(leg, leg.fk(leg.random_configurations(100, seed=1)), solver=s)
targets = leg.fk(leg.random_configurations({n}, seed={SEED}))
gc.collect()

def hwm():  # peak RSS of this process (bytes); ru_maxrss would carry the parent's peak over fork and exec
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024

try:  # reset the peak to the current RSS (Linux >= 4.0), so that the peak is the solve's
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")
except OSError:
    pass
rss0 = int(open("/proc/self/statm").read().split()[1]) * resource.getpagesize()
t0 = time.perf_counter(); res = pinleg.solve_many(leg, targets, solver=s); t = time.perf_counter() - t0
peak = hwm()
ok = float(np.mean(res.success)); err = float(res.error.max())
del res; gc.collect()
tracemalloc.start(); pinleg.solve_many(leg, targets, solver=s); traced = tracemalloc.get_traced_memory()[1]
print(json.dumps(dict(method={m!r}, n={n}, seconds=t, rss_before=rss0, peak_rss=peak, traced_peak=traced,
                      success=ok, max_error=err)))
"""
        proc = None
        try:
            proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                  timeout=max(120, 5 * self.mem_budget))
            return json.loads(proc.stdout.strip().splitlines()[-1])
        except Exception as exc:  # report, don't crash the whole run
            msg = proc.stderr.strip().splitlines()[-1] if proc is not None and proc.stderr.strip() else str(exc)
            self.failed[f"memory ({m})"] = msg
            self.log(f"  memory run of {m} failed: {msg}")
            return None

    # ------------------------------------------------------------------ profile
    def profile(self, top: int = 14):
        s = self.solvers.get("lmdls")
        if s is None:
            self.results["profile"] = None
            return
        leg, out = self.leg, {}
        targets = leg.fk(leg.random_configurations(10_000, seed=SEED + 10_000))
        cases = {"trajectory": lambda: pinleg.solve_trajectory(leg, self.path, solver=s),
                 "solve_many_10000": lambda: pinleg.solve_many(leg, targets, solver=s)}
        for name, fn in cases.items():
            if self._run("lmdls", fn) is None:
                continue
            plains = []
            for _ in range(3):
                t0 = time.perf_counter()
                fn()
                plains.append(time.perf_counter() - t0)
            plain = median(plains)
            prof = cProfile.Profile()
            prof.enable()
            fn()
            prof.disable()
            st = pstats.Stats(prof)
            total = st.total_tt
            rows = []
            for (file, line, func), (_cc, nc, tt, ct, _callers) in st.stats.items():
                rows.append({"function": _where(file, line, func), "calls": nc, "tottime": tt, "cumtime": ct})
            by_tot = sorted(rows, key=lambda r: -r["tottime"])[:top]
            by_cum = sorted(rows, key=lambda r: -r["cumtime"])[:top]
            groups = defaultdict(float)
            for r, (file, _l, func) in zip(rows, st.stats):
                groups[_group(file, func)] += r["tottime"]
            out[name] = {"plain_s": plain, "profiled_s": total, "tottime": by_tot, "cumtime": by_cum,
                         "groups": dict(sorted(groups.items(), key=lambda kv: -kv[1]))}
            self.log(f"  profile lmdls {name}: {fmt_time(plain)} plain, {fmt_time(total)} profiled; top: "
                     + ", ".join(f"{r['function']} {r['tottime'] / total:.0%}" for r in by_tot[:3]))
        self.results["profile"] = out

    # ------------------------------------------------------------------ goals
    def goals(self):
        traj, sc = self.results.get("trajectory", {}), self.results.get("scaling", {})
        g = []

        def ratio_goal(label, m, want):
            r = traj.get(m, {}).get("vs_rtb")
            g.append((label, f"{fmt_ratio(r)} ({fmt_time(traj[m]['per_target_s'])} vs "
                             f"{fmt_time(traj[RTB]['per_target_s'])} per target)" if r else "not measured",
                      r is not None and r >= want))

        ratio_goal("lmdls >= 2x faster per target than rtb ik_LM (paper trajectory)", "lmdls", 2)
        ratio_goal("nn+lmdls >= 2x faster per target than rtb ik_LM (paper trajectory)", "nn+lmdls", 2)
        big = max((int(n) for n in sc if "lmdls" in sc[n] and RTB in sc[n]), default=None)
        if big is not None:
            c = sc[str(big)]
            r = c[RTB]["median_s"] / c["lmdls"]["median_s"]
            note = "" if big == 100_000 else f" (at N={big:,}, not 100,000)"
            g.append(("lmdls solve_many >= 20x faster per target than ik_LM (100,000 targets)",
                      f"{fmt_ratio(r)}{note}", r >= 20 and big == 100_000))
        else:
            g.append(("lmdls solve_many >= 20x faster per target than ik_LM (100,000 targets)", "not measured", False))
        mem = self.results.get("memory") or {}
        rates = []
        if "analytical" in mem:
            rates.append((mem["analytical"]["n"] / mem["analytical"]["seconds"], mem["analytical"]["n"], "memory run"))
        big_a = max((int(n) for n in sc if "analytical" in sc[n]), default=None)
        if big_a is not None:
            rates.append((sc[str(big_a)]["analytical"]["targets_per_s"], big_a, "scaling run"))
        if rates:
            g.append(("analytical batch >= 1e6 targets/s",
                      "; ".join(f"{r:.3g}/s at N={n:,} ({how})" for r, n, how in rates), rates[0][0] >= 1e6))
        else:
            g.append(("analytical batch >= 1e6 targets/s", "not measured", False))
        w = self.results.get("workspace_s")
        g.append(("workspace (127,282 samples) < 0.1 s", fmt_time(w), w is not None and w < 0.1))
        nn = self.results.get("nn_inference")
        if nn:
            t = nn.get("predict_s", nn["solve_many_s"])
            how = f"{nn['predict_name']}()" if "predict_s" in nn else "solve_many"
            extra = f"; solve_many incl. verdict {fmt_time(nn['solve_many_s'])}" if "predict_s" in nn else ""
            g.append(("501-sample nn inference < 1 ms", f"{fmt_time(t)} ({how}){extra}", t < 1e-3))
        else:
            g.append(("501-sample nn inference < 1 ms", "not measured (no nn)", False))
        parts, met = [], None
        for m, r in mem.items():
            inc = r["peak_rss"] - r["rss_before"]
            if r["n"] == 1_000_000:
                parts.append(f"{m}: peak RSS {r['peak_rss'] / GIB:.2f} GiB (process total; +{inc / GIB:.2f} GiB over "
                             f"the {r['rss_before'] / GIB:.2f} GiB before the solve), traced peak "
                             f"{r['traced_peak'] / GIB:.2f} GiB")
                if m == "analytical":
                    met = r["peak_rss"] < GIB
            else:
                sm = r.get("smaller")
                if sm:
                    grow = (r["peak_rss"] - r["rss_before"]) - (sm["peak_rss"] - sm["rss_before"])
                    slope = grow / (r["n"] - sm["n"])
                    guess = r["peak_rss"] + slope * (1_000_000 - r["n"])
                    est = (f"; growth {slope:.3g} B per target between N={sm['n']:,} and N={r['n']:,} "
                           f"extrapolates to a peak of about {guess / GIB:.2f} GiB at 1e6")
                else:
                    est = ""
                parts.append(f"{m}: 1e6 would exceed the time budget; at N={r['n']:,} peak RSS "
                             f"{r['peak_rss'] / GIB:.2f} GiB (+{inc / GIB:.3f} GiB over the start), traced "
                             f"{r['traced_peak'] / GIB:.3f} GiB{est}")
        # the goal is the analytical batch's; another method's 1e6 run is reported beside it
        if "analytical" in mem and mem["analytical"]["n"] < 1_000_000:
            met = False
        g.append(("memory for 1e6 targets < 1 GiB (analytical batch)", "; ".join(parts) or "not measured",
                  bool(met)))
        self.results["goals"] = [{"goal": a, "measured": b, "met": bool(c)} for a, b, c in g]


def _load(avg) -> str:
    return "-" if not avg else ", ".join(f"{x:.2f}" for x in avg)


def _where(file, line, func):
    if file == "~":
        return func
    p = Path(file)
    parts = p.parts
    if "pinleg" in parts:
        rel = "/".join(parts[parts.index("pinleg"):])
    else:
        rel = p.name
    return f"{rel}:{line}({func})"


def _group(file, func):
    if "pinleg" in file and "solvers" in file:
        return "pinleg.solvers (" + Path(file).stem + ")"
    if "pinleg" in file:
        return "pinleg." + Path(file).stem
    if file == "~":
        if "pinocchio" in func or func.startswith("<built-in method pinocchio") or "pinocchio" in func.lower():
            return "pinocchio (C++)"
        if "numpy" in func:
            return "numpy (C)"
        return "other built-ins"
    if "numpy" in file:
        return "numpy (Python)"
    if "scipy" in file:
        return "scipy"
    return "other Python"


# ---------------------------------------------------------------------------------------------- report
def render(res: dict, argv: list[str]) -> str:
    m = res["machine"]
    lines = ["# Benchmarks", "",
             "pinleg's IK methods against robotics-toolbox-python's C++ `ik_LM` and ikpy, in one run, on the same",
             "URDF (`models/leg.urdf`, tip `toe`) and the same 2-D sagittal targets (x, y) in R0; the peers get the",
             "3-D point (x, y, b), b the hip's lateral offset, position only (rtb: `mask=[1,1,0,0,0,0]`).",
             "Every answer is checked with pinleg's `Leg.fk`; errors are tip distances in metres.", "",
             "## How to run", "", "```", 'pip install -e ".[bench]"      # roboticstoolbox-python and ikpy',
             "python scripts/bench_solvers.py             # full run, about 10 minutes on 2 cores",
             "python scripts/bench_solvers.py --quick     # smoke run, about 1 minute",
             "python scripts/bench_solvers.py --out FILE  # write the report elsewhere (default docs/benchmarks.md)",
             "```", "",
             "The peers' adapters are `scripts/_peers.py` (`rtb_ik_lm`, `ikpy_ik`); `tests/test_bench_peers.py`",
             "checks that their answers hit the targets through pinleg's FK. rtb is called through the cached",
             "`ETS.ik_LM` (the same C++ solver as `Robot.ik_LM`, without rebuilding the ETS per call) with",
             f"`tol` = {res.get('peer_tol', 1e-9):g} m (lmdls's tolerance; rtb's E = ||e||^2/2 < tol^2/2),"
             " `joint_limits=True`",
             "(an answer outside the limits restarts from a random configuration), Chan's damping, its defaults",
             "`ilimit=30`, `slimit=100`. ikpy runs scipy `least_squares` with its default tolerances. Model",
             "loading and target poses are outside the peers' clocks; pinleg's times are its own `time_s`",
             "(the solve loop, set-up such as network training excluded and listed separately).",
             "The machine is shared: the load average below tells how busy it was; the round-robin order",
             "makes the ratios fairer than the absolute times.", "",
             f"## Machine and run ({'--quick' if res['quick'] else 'full run'})", "",
             table(["", ""], [["date", m["date"]], ["command", "`python " + " ".join(argv) + "`"],
                              ["CPU", m["cpu"]], ["nproc", m["nproc"]], ["Python", m["python"]],
                              ["numpy", m["numpy"]], ["scipy", m["scipy"]], ["pinocchio", m["pinocchio"]],
                              ["roboticstoolbox-python", m["roboticstoolbox-python"]], ["ikpy", m["ikpy"]],
                              ["pinleg", f"{m['pinleg']} (git {m['git']})"],
                              ["OPENBLAS_CORETYPE", m["OPENBLAS_CORETYPE"]],
                              ["load average at start / end (1, 5, 15 min)",
                               f"{_load(m.get('loadavg'))} / {_load(res.get('loadavg_end'))}"],
                              ["thread variables", ", ".join(f"{k}={v}" for k, v in m["threads"].items())
                               or "none set"]]), ""]
    if res["missing"]:
        lines += ["Methods not available in this run: "
                  + "; ".join(f"`{k}` ({v})" for k, v in res["missing"].items()), ""]
    if res.get("failed"):
        lines += ["Failures during the run: " + "; ".join(f"`{k}`: {v}" for k, v in res["failed"].items()), ""]
    lines += ["Set-up per method (solver construction; for `nn` the network's training or loading): "
              + ", ".join(f"`{k}` {fmt_time(v)}" for k, v in res.get("setup_s", {}).items()), ""]

    # goals
    lines += ["## Goals", "", table(["goal", "measured", "met"],
                                              [[g["goal"], g["measured"], "yes" if g["met"] else "**no**"]
                                               for g in res.get("goals", [])]), ""]

    # trajectory
    tr = res.get("trajectory", {})
    if tr:
        n = len(pinleg.paper_trajectory().position)
        lines += ["## The paper trajectory", "",
                  f"{n} samples (Table 3, 1 ms steps), each warm-started from the previous answer "
                  "(`pinleg.solve_trajectory`; the peers likewise). Median of the runs, taken round-robin. "
                  "Success: pinleg's own verdict (error <= the method's tol, inside the limits where claimed); "
                  "for the peers error <= tol and inside the limits (ikpy: 1e-6 m).", "",
                  table(["method", "samples", "runs", "time (501)", "per target", "vs rtb ik_LM", "RMSE (m)",
                         "max error (m)", "tol (m)", "within limits", "success", "mean iterations"],
                        [[f"`{k}`", v["samples"], v["repeats"], fmt_time(v["median_s"])
                          + ("" if v["samples"] == n else " (extrapolated)"), fmt_time(v["per_target_s"]),
                          fmt_ratio(v["vs_rtb"]), fmt_m(v["rmse"]), fmt_m(v["max"]), f"{v['tol']:g}",
                          f"{v['within']:.1%}", f"{v['success']:.2%}", fmt_it(v.get("iterations"))]
                         for k, v in tr.items()]),
                  "", "`vs rtb ik_LM` > 1 means faster than rtb's ik_LM (ratio of medians per target). A method "
                  "whose whole path would exceed the time budget ran on the path's first samples only "
                  "(`samples` column); its 501-sample time is extrapolated from them.", ""]

    # scaling
    sc = res.get("scaling", {})
    if sc:
        names = []
        for c in sc.values():
            names += [k for k in c if k not in names]
        lines += ["## Time against the number of independent targets", "",
                  "Targets: FK of seeded random in-limit configurations; every target from the default start "
                  "(the comfort centre); `pinleg.solve_many` for the batch methods, one call per target for the "
                  "peers. Median wall time of the whole batch (per target in brackets).", "",
                  table(["N"] + [f"`{k}`" for k in names],
                        [[f"{int(n):,}"] + [f"{fmt_time(c[k]['median_s'])} ({fmt_time(c[k]['per_target_s'])})"
                                            if k in c else "skipped" for k in names] for n, c in sc.items()]), ""]
        if "lmdls" in names or "analytical" in names:
            rows = []
            for n, c in sc.items():
                if RTB in c:
                    rows.append([f"{int(n):,}"] + [fmt_ratio(c[RTB]["median_s"] / c[k]["median_s"]) if k in c else "-"
                                                   for k in names if k not in (RTB,)])
            lines += ["Speed-up over rtb ik_LM per target (same targets, same run):", "",
                      table(["N"] + [f"`{k}`" for k in names if k != RTB], rows), ""]
        qual = res.get("scaling_quality", {})
        if qual:
            lines += ["Quality at the largest N each method ran:", "",
                      table(["method", "N", "RMSE (m)", "max error (m)", "within limits", "success",
                             "mean iterations"],
                            [[f"`{k}`", f"{v['n']:,}", fmt_m(v["rmse"]), fmt_m(v["max"]), f"{v['within']:.1%}",
                              f"{v['success']:.2%}", fmt_it(v.get("iterations"))] for k, v in qual.items()]), ""]
        sk = res.get("scaling_skipped", {})
        if sk:
            lines += ["Skipped: " + "; ".join(f"`{k}` at N = {', '.join(f'{n:,}' for n, _ in v)} ({v[0][1]})"
                                              for k, v in sk.items()), ""]

    lines += ["## Workspace, network, memory", ""]
    rows = [["127,282-sample workspace (`sample_workspace`, eq. 2 + FK)", fmt_time(res.get("workspace_s"))]]
    nn = res.get("nn_inference")
    if nn:
        if "predict_s" in nn:
            rows.append([f"nn `{nn['predict_name']}` on the 501 samples", fmt_time(nn["predict_s"])])
        rows.append(["nn `solve_many` on the 501 samples (inference + pinleg's verdict)", fmt_time(nn["solve_many_s"])])
    for m, r in (res.get("memory") or {}).items():
        rows += [[f"`{m}` `solve_many` on {r['n']:,} targets (child process)", f"{fmt_time(r['seconds'])} "
                  f"({r['n'] / r['seconds']:.3g} targets/s), success {r['success']:.1%}, "
                  f"max error {fmt_m(r['max_error'])} m"],
                 ["  peak RSS of that process during the solve (VmHWM reset before it; includes Python, "
                  "Pinocchio and the targets)",
                  f"{r['peak_rss'] / GIB:.3f} GiB ({r['rss_before'] / GIB:.3f} GiB before the solve)"],
                 ["  tracemalloc peak during the solve (numpy and Python allocations)",
                  f"{r['traced_peak'] / GIB:.3f} GiB"]]
    lines += [table(["what", "measured"], rows), ""]

    prof = res.get("profile")
    if prof:
        lines += ["## Where the time goes (cProfile of lmdls)", "",
                  "cProfile adds a cost per Python call, so the profiled totals exceed the plain times; the shares",
                  "are what matter.", ""]
        for name, p in prof.items():
            title = ("the paper trajectory (501 samples, `solve_trajectory`)" if name == "trajectory"
                     else "`solve_many` on 10,000 random targets")
            total = p["profiled_s"]
            lines += [f"### {title}", "", f"Plain {fmt_time(p['plain_s'])}, profiled {fmt_time(total)}.", "",
                      "By module (own time): " + ", ".join(f"{k} {v / total:.0%}" for k, v in p["groups"].items()
                                                            if v / total >= 0.01), "",
                      table(["function (by own time)", "calls", "own time", "share", "cumulative"],
                            [[f"`{r['function']}`", f"{r['calls']:,}", fmt_time(r["tottime"]),
                              f"{r['tottime'] / total:.1%}", fmt_time(r["cumtime"])] for r in p["tottime"]]), "",
                      table(["function (by cumulative time)", "calls", "cumulative", "share"],
                            [[f"`{r['function']}`", f"{r['calls']:,}", fmt_time(r["cumtime"]),
                              f"{r['cumtime'] / total:.1%}"] for r in p["cumtime"]]), ""]
    return "\n".join(lines).rstrip() + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke run: fewer sizes and repeats (~1 minute)")
    parser.add_argument("--out", default=str(ROOT / "docs" / "benchmarks.md"), help="the Markdown report to write")
    parser.add_argument("--json", default=None, help="also write the raw results as JSON here")
    args = parser.parse_args(argv)
    t_start = time.perf_counter()
    b = Bench(args.quick)
    print(f"pinleg benchmark ({'quick' if args.quick else 'full'}): methods {', '.join(b.methods) or 'none'}"
          + (f"; missing {', '.join(b.missing)}" if b.missing else ""))
    steps = [("set-up", b.make_solvers), ("paper trajectory", b.trajectory), ("N targets", b.scaling),
             ("workspace", b.workspace), ("network", b.network), ("memory (1e6 targets)", b.memory),
             ("profile", b.profile), ("goals", b.goals)]
    for label, step in steps:
        print(f"{label} ...", flush=True)
        step()
    b.results["total_s"] = time.perf_counter() - t_start
    b.results["loadavg_end"] = os.getloadavg() if hasattr(os, "getloadavg") else None
    argv_shown = ["scripts/bench_solvers.py"] + (list(argv) if argv is not None else sys.argv[1:])
    text = render(b.results, argv_shown)
    text += f"\nWhole run: {fmt_time(b.results['total_s'])}.\n"
    print()
    print(text)
    write_atomic(args.out, text)
    if args.json:
        write_atomic(args.json, json.dumps(b.results, indent=1, default=float))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
