"""The ``pinleg`` command line: ``reproduce``, ``solve``, ``animate``.

Errors are one line on stderr and a non-zero exit status, never a traceback. Degrees at this edge only.
"""

from __future__ import annotations

import argparse
import math
import sys

from .errors import PinlegError


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument as one line on stderr (exit 2)."""

    def error(self, message):
        self.exit(2, f"pinleg {self.prog.split()[-1]}: error: {message}\n" if " " in self.prog
                  else f"pinleg: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pinleg", description="Human lower-limb inverse kinematics on Pinocchio and URDF.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    _add_reproduce(sub)
    _add_solve(sub)
    _add_animate(sub)
    return parser


# ---- reproduce ------------------------------------------------------------
def _add_reproduce(sub):
    p = sub.add_parser("reproduce", help="run every method on the paper trajectory: table, figures, joint files",
                       description="Run every IK method on the paper trajectory (Table 3) and write DIR/results.json, "
                                   "DIR/table5.md, DIR/figures/, DIR/joints/ (CSV in rad, OpenSim .mot in deg) and "
                                   "DIR/animations/. An earlier run in DIR is replaced whole at the end.")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created; an earlier run is replaced)")
    p.add_argument("--samples", type=_int_at_least(10), default=501, metavar="N",
                   help="trajectory samples over 0.5 s (default 501: 1 ms steps)")
    p.add_argument("--seed", type=_int_at_least(0), default=0, help="seed of every random step (default 0)")
    p.add_argument("--methods", default=None, metavar="A,B,...",
                   help="comma-separated methods (default: all of pinleg.METHODS)")
    p.add_argument("--repeats", type=_int_at_least(1), default=None, metavar="N",
                   help="timed runs per method after one warm-up (default: 5 if the warm-up takes < 2 s, else as "
                        "many as fit in ~10 s)")
    p.add_argument("--workspace-samples", type=_int_at_least(1), default=127_282, metavar="N",
                   help="Monte Carlo samples of the workspace figure (default 127282, the paper's)")
    p.add_argument("--no-animations", action="store_true", help="skip the meshcat HTML animations")
    p.add_argument("--quiet", action="store_true", help="no progress bars on stderr")
    p.set_defaults(func=_reproduce)


def _int_at_least(minimum):
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value
    parse.__name__ = "integer"
    return parse


def _finite_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


_finite_float.__name__ = "number"


def _reproduce(args):
    from .reproduce import run

    doc = run(args.out, samples=args.samples, seed=args.seed, methods=args.methods, repeats=args.repeats,
              progress=not args.quiet, workspace_samples=args.workspace_samples, animations=not args.no_animations)
    width = max(len(n) for n in doc["methods"])
    print(f"{'method':<{width}}  {'time (ms)':>10}  {'RMSE (m)':>10}  {'max err (m)':>11}  {'I_c':>8}")
    for name, r in doc["methods"].items():
        ci = r["comfort_index"]
        ci = "-" if ci is None else ci if isinstance(ci, str) else f"{ci:.4f}"
        print(f"{name:<{width}}  {1e3 * r['time_s']:>10.3f}  {r['rmse_m']:>10.3e}  {r['max_error_m']:>11.3e}  "
              f"{ci:>8}")
    print(f"wrote {args.out} (results.json, table5.md, figures/, joints/"
          f"{'' if args.no_animations else ', animations/'})")
    return 0


# ---- solve ----------------------------------------------------------------
def _add_solve(sub):
    p = sub.add_parser("solve", help="solve one target; answer as JSON",
                       description="Solve the IK of one sagittal target (x down, y forward, metres, frame R0) and "
                                   "print the answer as JSON on stdout: q in radians and degrees, the joint names, "
                                   "the tip error (m), success, iterations and the reason the method stopped.")
    p.add_argument("x", type=_finite_float, help="target x (m, down from the hip)")
    p.add_argument("y", type=_finite_float, help="target y (m, forward of the hip)")
    p.add_argument("--method", default="lmdls", help="IK method (default lmdls); see pinleg.METHODS")
    p.add_argument("--theta0", type=_finite_float, default=None, metavar="RAD",
                   help="foot orientation theta0 (rad, eq. 15) for the methods that take it (analytical)")
    p.add_argument("--q0", type=_finite_float, nargs="+", default=None, metavar="RAD",
                   help="start configuration, one angle per joint (rad); default: the method's own start")
    p.add_argument("--tol", type=_finite_float, default=None, metavar="M", help="success tolerance (m)")
    p.add_argument("--max-iterations", type=_int_at_least(1), default=None, metavar="N", help="iteration cap")
    p.add_argument("--seed", type=_int_at_least(0), default=None, help="seed, for the methods that draw at random")
    p.add_argument("--urdf", default=None, metavar="PATH", help="URDF of the leg (default: the reference leg)")
    p.add_argument("--tip", default="toe", help="tip frame of --urdf (default toe)")
    p.set_defaults(func=_solve)


def _solve(args):
    import json
    import warnings

    import numpy as np

    from .errors import OptionError
    from .leg import Leg
    from .solvers import make_solver, solver_class

    cls = solver_class(args.method)
    options = {}
    for key, value in (("theta0", args.theta0), ("tol", args.tol), ("max_iterations", args.max_iterations),
                       ("seed", args.seed)):
        if value is None:
            continue
        if key not in cls.defaults:
            flag = "--" + key.replace("_", "-")
            raise OptionError(f"{flag} does not apply to method {args.method!r} "
                              f"(its options: {', '.join(sorted(cls.defaults))})")
        options[key] = value
    leg = Leg.from_urdf(args.urdf, tip=args.tip)
    if args.q0 is not None and len(args.q0) != leg.nq:
        raise OptionError(f"--q0 needs {leg.nq} angles ({', '.join(leg.joint_names)}), got {len(args.q0)}")
    from ._progress import Ticker as _ticker

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # the network trains on its first use (minutes), then loads from its cache: show the elapsed time
        with _ticker(f"{args.method}: set-up", args.method.startswith("nn") and sys.stderr.isatty()):
            solver = make_solver(leg, args.method, **options)
        result = solver.solve([args.x, args.y], args.q0)
    for w in caught:
        print(f"pinleg solve: warning: {w.message}", file=sys.stderr)
    answer = {"method": args.method, "target_m": [args.x, args.y], "joint_names": leg.joint_names,
              "q_rad": [float(v) for v in result.q], "q_deg": [float(v) for v in np.degrees(result.q)],
              "error_m": float(result.error), "success": bool(result.success), "iterations": int(result.iterations),
              "reason": str(result.reason), "within_limits": bool(leg.within_limits(result.q))}
    print(json.dumps(answer, indent=1, allow_nan=False))
    return 0


# ---- animate -----------------------------------------------------------------
def _add_animate(sub):
    p = sub.add_parser("animate", help="replay a solved trajectory in meshcat (HTML file or live server)",
                       description="Solve the paper trajectory (Table 3) with one or several IK methods and replay "
                                   "it in meshcat: save ONE self-contained HTML file (--out, plays offline in any "
                                   "browser) and/or stream it to a meshcat server (--serve: one is started "
                                   "headless, or --zmq-url reaches a running one).")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--method", default=None, metavar="NAME", help="IK method (default lmdls)")
    which.add_argument("--methods", default=None, metavar="A,B,...",
                       help="several methods at once, as coloured ghost legs (or side by side: --layout side)")
    p.add_argument("--out", default=None, metavar="FILE.html", help="save the replay as one self-contained HTML file")
    p.add_argument("--serve", action="store_true", help="stream to a live meshcat server; prints the viewer URL")
    p.add_argument("--zmq-url", default=None, metavar="URL",
                   help="stream to the running meshcat server at URL (e.g. tcp://127.0.0.1:6000); implies --serve")
    p.add_argument("--samples", type=_int_at_least(2), default=501, metavar="N",
                   help="trajectory samples over 0.5 s (default 501: 1 ms steps)")
    p.add_argument("--layout", choices=("ghost", "side"), default="ghost",
                   help="several methods: transparent copies in one place (ghost, default) or side by side")
    p.add_argument("--speed", type=_animate_positive, default=1.0, metavar="X",
                   help="replay speed (default 1: real time; 0.25: four times slower)")
    p.add_argument("--no-loop", action="store_true", help="HTML replay plays once instead of looping")
    p.add_argument("--delay", type=_animate_seconds, default=0.0, metavar="S",
                   help="--serve: seconds between printing the URL and streaming (time to open a browser)")
    p.add_argument("--hold", type=_animate_seconds, default=0.0, metavar="S",
                   help="--serve: seconds to keep a server started here alive after the stream ends")
    p.set_defaults(func=_animate)


def _bounded_float(text, allow_zero):
    kind = "non-negative" if allow_zero else "positive"
    try:
        value = _finite_float(text)
    except argparse.ArgumentTypeError:
        value = math.nan
    if not (value > 0 or (allow_zero and value == 0)):
        raise argparse.ArgumentTypeError(f"expected a {kind} finite number, got {text!r}")
    return value


def _animate_positive(text):
    return _bounded_float(text, allow_zero=False)


def _animate_seconds(text):
    return _bounded_float(text, allow_zero=True)


def _animate(args):
    import contextlib
    import time

    import numpy as np

    from . import Leg, paper_trajectory, solve_trajectory
    from .errors import OptionError

    serve = args.serve or args.zmq_url is not None
    if args.out is None and not serve:
        raise OptionError("give --out FILE.html to save a replay, or --serve to stream it live")
    if args.methods is not None:
        names = [m.strip() for m in args.methods.split(",")]
        if not any(names):
            raise OptionError("--methods is empty")
        if "" in names:
            raise OptionError(f"--methods {args.methods!r} has an empty item (two commas, or one at an end)")
        if len(set(names)) != len(names):
            raise OptionError(f"--methods names a method twice: {args.methods}")
    else:
        names = [args.method or "lmdls"]
    from .solvers import solver_class

    for name in names:  # an unknown method fails before any solving
        solver_class(name)
    if args.out is not None:
        from pathlib import Path

        out = Path(args.out).expanduser()
        if out.is_dir():
            raise OptionError(f"--out {args.out} is a folder; give a file name such as {out / 'replay.html'}")
        parent = out.absolute().parent
        if parent.exists() and not parent.is_dir():
            raise OptionError(f"--out {args.out}: {parent} is not a folder")
    from .viz import Viewer, save_animation_html

    with contextlib.ExitStack() as stack:
        viewer = None
        if serve:  # reach (or start) the server first: a wrong --zmq-url fails before any solving
            viewer = stack.enter_context(Viewer(zmq_url=args.zmq_url))
            print(f"viewer: {viewer.web_url}", flush=True)
        leg = Leg.from_urdf()
        traj = paper_trajectory(args.samples)
        q_by_name = {}
        for name in names:
            result = solve_trajectory(leg, traj.position, method=name)
            q_by_name[name] = result.q
            print(f"{name}: RMSE {result.rmse:.3e} m, max error {float(np.max(result.error)):.3e} m, "
                  f"{int(np.sum(result.success))}/{len(result.success)} targets reached", flush=True)
        if args.out is not None:
            path = save_animation_html(leg, traj.t, q_by_name, args.out, targets=traj.position,
                                       layout=args.layout, speed=args.speed, loop=not args.no_loop)
            print(f"wrote {path}", flush=True)
        if viewer is not None:
            viewer.show(leg, traj.t, q_by_name, targets=traj.position, layout=args.layout)
            time.sleep(args.delay)
            stats = viewer.stream(speed=args.speed)
            print(f"streamed {stats.frames_sent} frames in {stats.wall_s:.2f} s "
                  f"({stats.frames_skipped} skipped to keep time)", flush=True)
            if viewer.server is not None:
                time.sleep(args.hold)
    return 0


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except PinlegError as exc:
        print(f"pinleg {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"pinleg {args.command}: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        print(f"pinleg {args.command}: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
