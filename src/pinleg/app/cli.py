"""The ``pinleg`` command line: ``reproduce``, ``solve``, ``animate``, ``ik``, ``batch``.

Errors are one line on stderr and a non-zero exit status, never a traceback. Degrees at this edge only.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

from .. import _interrupt as interrupt
from ..errors import OptionError, PinlegError

#: Methods whose one-target ``pinleg solve X Y`` runs its kernels as plain Python (``NUMBA_DISABLE_JIT``, set
#: before any kernel is imported, read by :mod:`pinleg.kernels.jit`): the same code and answer, without importing
#: numba, starting its compiler and loading the kernels from its cache in a fresh process.
INTERPRETED = ("analytical",)


class CommandFiles(NamedTuple):
    """The arguments of a sub-command that name the files it reads and writes (their ``dest`` names): what
    lets ``pinleg batch`` run it as a job (inputs relative to the jobs file, outputs to the batch's folder).
    ``derived(args)``: the files a run writes that no argument names (absolute paths, e.g. those an IK setup
    file names), or None."""

    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    derived: Callable[[argparse.Namespace], tuple[Path, ...]] | None = None


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument as one line on stderr (exit 2); ``commands``: the sub-commands'
    parsers by name."""

    commands: dict[str, argparse.ArgumentParser] = {}

    def error(self, message):
        self.exit(
            2,
            f"pinleg {self.prog.split()[-1]}: error: {message}\n"
            if " " in self.prog
            else f"pinleg: error: {message}\n",
        )


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pinleg", description="Human lower-limb inverse kinematics on Pinocchio and URDF.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    _add_reproduce(sub)
    _add_solve(sub)
    _add_animate(sub)
    _add_ik(sub)
    _add_batch(sub)
    parser.commands = dict(sub.choices)
    return parser


# ---- reproduce ------------------------------------------------------------
def _add_reproduce(sub):
    p = sub.add_parser(
        "reproduce",
        help="run every method on the paper trajectory: table, figures, joint files",
        description="Run every IK method on the paper trajectory (Table 3) and write DIR/results.json, "
        "DIR/table5.md, DIR/figures/, DIR/joints/ (CSV in rad, OpenSim .mot in deg) and "
        "DIR/animations/. An earlier run in DIR is replaced whole at the end.",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created; an earlier run is replaced)")
    p.add_argument(
        "--samples",
        type=_int_at_least(10),
        default=501,
        metavar="N",
        help="trajectory samples over 0.5 s (default 501: 1 ms steps)",
    )
    p.add_argument("--seed", type=_int_at_least(0), default=0, help="seed of every random step (default 0)")
    p.add_argument(
        "--methods", default=None, metavar="A,B,...", help="comma-separated methods (default: all of pinleg.METHODS)"
    )
    p.add_argument(
        "--repeats",
        type=_int_at_least(1),
        default=None,
        metavar="N",
        help="timed runs per method after one warm-up (default: 5 if the warm-up takes < 2 s, else as "
        "many as fit in ~10 s)",
    )
    p.add_argument(
        "--workspace-samples",
        type=_int_at_least(1),
        default=127_282,
        metavar="N",
        help="Monte Carlo samples of the workspace figure (default 127282, the paper's)",
    )
    p.add_argument("--no-animations", action="store_true", help="skip the meshcat HTML animations")
    p.add_argument("--quiet", action="store_true", help="no progress bars on stderr")
    p.add_argument(
        "--docs",
        metavar="DOCS",
        default=None,
        help="also rewrite the measured regions of DOCS/results.md, methods.md and methods-learned.md "
        "from this run (the repository's docs/ folder; a full run: every method, 501 samples)",
    )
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


def _reproduce_command(args) -> str:
    """The command line of this run, as the docs quote it."""
    parts = ["pinleg reproduce", "--out", str(args.out)]
    if args.seed:
        parts += ["--seed", str(args.seed)]
    if args.repeats is not None:
        parts += ["--repeats", str(args.repeats)]
    if args.no_animations:
        parts.append("--no-animations")
    return " ".join(parts + ["--docs", str(args.docs)])


def _reproduce(args):
    from pathlib import Path

    from .reproduce import run
    from .reproduce_docs import check_docs, write_docs

    if args.docs is not None:
        if args.methods is not None or args.samples != 501:
            raise OptionError("--docs publishes a full run: drop --methods and --samples")
        check_docs(args.docs)
    doc = run(
        args.out,
        samples=args.samples,
        seed=args.seed,
        methods=args.methods,
        repeats=args.repeats,
        progress=not args.quiet,
        workspace_samples=args.workspace_samples,
        animations=not args.no_animations,
    )
    if args.docs is not None:
        for path in write_docs(doc, args.docs, _reproduce_command(args), figures=Path(args.out) / "figures"):
            print(f"wrote {path}")
    width = max(len(n) for n in doc["methods"])
    print(f"{'method':<{width}}  {'time (ms)':>10}  {'RMSE (m)':>10}  {'max err (m)':>11}  {'I_c':>8}")
    for name, r in doc["methods"].items():
        ci = r["comfort_index"]
        ci = "-" if ci is None else ci if isinstance(ci, str) else f"{ci:.4f}"
        print(f"{name:<{width}}  {1e3 * r['time_s']:>10.3f}  {r['rmse_m']:>10.3e}  {r['max_error_m']:>11.3e}  {ci:>8}")
    print(
        f"wrote {args.out} (results.json, table5.md, figures/, joints/{'' if args.no_animations else ', animations/'})"
    )
    return 0


# ---- solve ----------------------------------------------------------------
_SOLVE_DESCRIPTION = """\
Solve the IK of one target, or of a whole path or marker file.

  pinleg solve X Y [Z]                       one target in R0 (x down, y forward, m): JSON on stdout
  pinleg solve --path FILE --out angles.mot  a path: CSV t,x,y in R0 (m), or one marker of a TRC/C3D file
  pinleg solve --markers FILE.trc --map RGTRO=hip,RLEK=knee,... --out angles.mot   marker IK
  pinleg solve --markers FILE.trc --map ... --scale --out angles.mot   the leg scaled to the markers, then IK

The leg: the reference leg, --height/--mass (a subject built by pinleg), or --urdf/--tip/--joints (any chain;
3-D targets for chains that are not planar). Angles given on the command line are in degrees; .mot files are
written in degrees, .csv files in radians.
Exit status: 0 every target solved; 1 some target not solved (the answer or file is still written); 2 bad
input or an error (nothing written); 130 interrupted."""


def _add_solve(sub):
    p = sub.add_parser(
        "solve",
        help="solve one target (JSON), or a path or marker file (to .mot/.csv)",
        description=_SOLVE_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "target",
        type=_finite_float,
        nargs="*",
        metavar="X Y [Z]",
        help="one target (m, R0: x down from the hip, y forward[, z lateral])",
    )
    src = p.add_argument_group("files")
    src.add_argument(
        "--path",
        default=None,
        metavar="FILE",
        help="target path: .csv (columns t,x,y[,z] in m in R0; t optional) or .trc/.c3d with --marker",
    )
    src.add_argument(
        "--marker", default=None, metavar="NAME", help="the marker of a .trc/.c3d --path that the tip follows"
    )
    src.add_argument(
        "--hip",
        default=None,
        metavar="NAME",
        help="the hip marker, origin of R0 (default: the one named like 'hip' on the marker's side)",
    )
    src.add_argument(
        "--foot",
        default=None,
        metavar="HEEL,TOE",
        help="heel and toe markers, for the walking direction on a treadmill (default: guessed)",
    )
    src.add_argument(
        "--vertical",
        default=None,
        metavar="AXIS",
        help="the lab's up axis: x, y, z, -z, ... or three numbers (default: found from the data)",
    )
    src.add_argument(
        "--forward",
        default=None,
        metavar="AXIS",
        help="the walking direction in the lab's axes (default: the hip's travel, or the foot's)",
    )
    src.add_argument("--markers", default=None, metavar="FILE", help="marker IK: a .trc/.c3d file (with --map)")
    src.add_argument(
        "--map",
        default=None,
        metavar="A=frame,...",
        help="marker IK: file markers to leg frames, e.g. RGTRO=hip,RLEK=knee,RLMAL=ankle,RTOE=toe",
    )
    src.add_argument(
        "--weights",
        default=None,
        metavar="A=w,...",
        help="marker IK: weights of file markers (default 1 each), e.g. RTOE=2,RGTRO=0.5",
    )
    src.add_argument(
        "--rate",
        type=_animate_positive,
        default=None,
        metavar="HZ",
        help="sample rate of a CSV path without a t column (default: t is the sample number)",
    )
    src.add_argument(
        "--out", default=None, metavar="FILE", help="joint angles of a path: .mot (OpenSim, degrees) or .csv (radians)"
    )
    src.add_argument(
        "--opensim",
        choices=("pinleg", "gait2392", "rajagopal2016"),
        default="pinleg",
        help="--out columns: pinleg's joints (default; drive the --osim model) or the coordinates of "
        "OpenSim's gait2392 or Rajagopal 2016 model, with their signs",
    )
    src.add_argument(
        "--osim",
        default=None,
        metavar="FILE",
        help="also write the leg as an OpenSim model (.osim) whose coordinates are pinleg's joints",
    )
    src.add_argument("--quiet", action="store_true", help="no progress on stderr")
    leg = p.add_argument_group("leg")
    leg.add_argument("--height", type=_finite_float, default=None, metavar="M", help="subject height (m)")
    leg.add_argument("--mass", type=_finite_float, default=None, metavar="KG", help="subject mass (kg)")
    leg.add_argument("--side", choices=("right", "left"), default="right", help="subject leg side (default right)")
    leg.add_argument("--urdf", default=None, metavar="PATH", help="URDF of the chain (default: the reference leg)")
    leg.add_argument("--tip", default=None, help="tip frame of --urdf (default toe)")
    leg.add_argument(
        "--tip-offset",
        default=None,
        metavar="X,Y,Z",
        help="the end effector at this point of the tip frame (m, in its own axes), e.g. a toe",
    )
    leg.add_argument("--joints", default=None, metavar="A,B,...", help="joints of --urdf that move (default: all)")
    leg.add_argument(
        "--scale",
        action="store_true",
        help="marker IK: first scale the leg's segments to the trial's markers (median distances between "
        "them, as OpenSim's ScaleTool; --mass for the masses); --osim then writes the scaled leg",
    )
    leg.add_argument(
        "--scale-from",
        default=None,
        metavar="FILE",
        help="marker IK: scale the leg to the markers of this trial instead (a static trial, .trc/.c3d, "
        "with the same --map); implies --scale",
    )
    m = p.add_argument_group("method")
    m.add_argument("--method", default=None, help="IK method (default lmdls); see pinleg.METHODS")
    m.add_argument(
        "--theta0",
        type=_finite_float,
        default=None,
        metavar="DEG",
        help="foot orientation theta0 (deg, eq. 15) for the methods that take it (analytical)",
    )
    m.add_argument(
        "--q0",
        type=_finite_float,
        nargs="+",
        default=None,
        metavar="DEG",
        help="start configuration, one angle per joint (deg); default: the method's own start",
    )
    m.add_argument("--tol", type=_finite_float, default=None, metavar="M", help="success tolerance (m)")
    m.add_argument("--max-iterations", type=_int_at_least(1), default=None, metavar="N", help="iteration cap")
    m.add_argument("--seed", type=_int_at_least(0), default=None, help="seed, for the methods that draw at random")
    p.set_defaults(
        func=_solve, files=CommandFiles(inputs=("path", "markers", "scale_from", "urdf"), outputs=("out", "osim"))
    )


def _solve(args):
    given = [
        name for name, v in (("a target X Y", args.target), ("--path", args.path), ("--markers", args.markers)) if v
    ]
    if len(given) != 1:
        raise OptionError(
            "give one of: a target X Y, --path FILE, --markers FILE"
            if not given
            else f"give only one of {' and '.join(given)}"
        )
    if args.target and len(args.target) not in (2, 3):
        raise OptionError(f"a target needs 2 or 3 numbers (X Y [Z], m), got {len(args.target)}")
    if args.target and args.out is not None:
        raise OptionError("--out is for a --path or --markers file; one target answers as JSON on stdout")
    if args.target and (args.osim or args.opensim != "pinleg"):
        raise OptionError("--opensim and --osim are for a --path or --markers file written with --out")
    if args.osim is not None and not str(args.osim).lower().endswith(".osim"):
        raise OptionError(f"--osim {args.osim}: the file must end in .osim")
    if not args.target:
        _check_out(args.out)
    if not args.markers and args.method is None:
        args.method = "lmdls"
    if args.target and args.method in INTERPRETED and "numba" not in sys.modules:
        # one target: running the kernels as Python takes milliseconds, loading them compiled about a second
        os.environ.setdefault("NUMBA_DISABLE_JIT", "1")
    from .solve_command import check_scale_options, run_solve

    check_scale_options(args)

    return run_solve(args)


def _check_out(out):
    if out is None:
        raise OptionError("give --out FILE.mot (OpenSim, degrees) or --out FILE.csv (radians)")
    from pathlib import Path

    path = Path(out).expanduser()
    if path.suffix.lower() not in (".mot", ".csv"):
        raise OptionError(f"--out {out}: the file must end in .mot (OpenSim, degrees) or .csv (radians)")
    if path.is_dir():
        raise OptionError(f"--out {out} is a folder; give a file name such as {path / 'angles.mot'}")
    parent = path.absolute().parent
    if parent.exists() and not parent.is_dir():
        raise OptionError(f"--out {out}: {parent} is not a folder")


# ---- animate -----------------------------------------------------------------
def _add_animate(sub):
    p = sub.add_parser(
        "animate",
        help="replay a solved trajectory in meshcat (HTML file or live server)",
        description="Solve the paper trajectory (Table 3) with one or several IK methods and replay "
        "it in meshcat: save ONE self-contained HTML file (--out, plays offline in any "
        "browser) and/or stream it to a meshcat server (--serve: one is started "
        "headless, or --zmq-url reaches a running one).",
    )
    which = p.add_mutually_exclusive_group()
    which.add_argument("--method", default=None, metavar="NAME", help="IK method (default lmdls)")
    which.add_argument(
        "--methods",
        default=None,
        metavar="A,B,...",
        help="several methods at once, as coloured ghost legs (or side by side: --layout side)",
    )
    p.add_argument("--out", default=None, metavar="FILE.html", help="save the replay as one self-contained HTML file")
    p.add_argument("--serve", action="store_true", help="stream to a live meshcat server; prints the viewer URL")
    p.add_argument(
        "--zmq-url",
        default=None,
        metavar="URL",
        help="stream to the running meshcat server at URL (e.g. tcp://127.0.0.1:6000); implies --serve",
    )
    p.add_argument(
        "--samples",
        type=_int_at_least(2),
        default=501,
        metavar="N",
        help="trajectory samples over 0.5 s (default 501: 1 ms steps)",
    )
    p.add_argument(
        "--layout",
        choices=("ghost", "side"),
        default="ghost",
        help="several methods: transparent copies in one place (ghost, default) or side by side",
    )
    p.add_argument(
        "--speed",
        type=_animate_positive,
        default=1.0,
        metavar="X",
        help="replay speed (default 1: real time; 0.25: four times slower)",
    )
    p.add_argument("--no-loop", action="store_true", help="HTML replay plays once instead of looping")
    p.add_argument(
        "--delay",
        type=_animate_seconds,
        default=0.0,
        metavar="S",
        help="--serve: seconds between printing the URL and streaming (time to open a browser)",
    )
    p.add_argument(
        "--hold",
        type=_animate_seconds,
        default=0.0,
        metavar="S",
        help="--serve: seconds to keep a server started here alive after the stream ends",
    )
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

    from ..errors import OptionError
    from ..solvers import solver_class

    serve = args.serve or args.zmq_url is not None
    if args.out is None and not serve:
        raise OptionError("give --out FILE.html to save a replay, or --serve to stream it live")
    names = _animate_methods(args.methods, args.method)
    for name in names:  # an unknown method fails before any solving
        solver_class(name)
    if args.out is not None:
        _check_animation_file(args.out)
    from ..viz import Viewer, save_animation_html

    with contextlib.ExitStack() as stack:
        viewer = None
        if serve:  # reach (or start) the server first: a wrong --zmq-url fails before any solving
            viewer = stack.enter_context(Viewer(zmq_url=args.zmq_url))
            print(f"viewer: {viewer.web_url}", flush=True)
        leg, traj, q_by_name = _solve_for_animation(names, args.samples)
        if args.out is not None:
            path = save_animation_html(
                leg,
                traj.t,
                q_by_name,
                args.out,
                targets=traj.position,
                layout=args.layout,
                speed=args.speed,
                loop=not args.no_loop,
            )
            print(f"wrote {path}", flush=True)
        if viewer is not None:
            _stream_animation(viewer, leg, traj, q_by_name, args)
    return 0


def _animate_methods(methods: str | None, method: str | None) -> list[str]:
    """The methods to animate: the comma-separated ``--methods`` (no empty or repeated item), else ``--method``
    (default lmdls)."""
    from ..errors import OptionError

    if methods is None:
        return [method or "lmdls"]
    names = [m.strip() for m in methods.split(",")]
    if not any(names):
        raise OptionError("--methods is empty")
    if "" in names:
        raise OptionError(f"--methods {methods!r} has an empty item (two commas, or one at an end)")
    if len(set(names)) != len(names):
        raise OptionError(f"--methods names a method twice: {methods}")
    return names


def _check_animation_file(text: str) -> None:
    """An OptionError when ``--out`` names a folder, or a file whose parent is not a folder."""
    from pathlib import Path

    from ..errors import OptionError

    out = Path(text).expanduser()
    if out.is_dir():
        raise OptionError(f"--out {text} is a folder; give a file name such as {out / 'replay.html'}")
    parent = out.absolute().parent
    if parent.exists() and not parent.is_dir():
        raise OptionError(f"--out {text}: {parent} is not a folder")


def _solve_for_animation(names: list[str], samples: int):
    """(reference leg, paper trajectory of ``samples`` samples, {method: q (N, nq) rad}), printing each method's
    errors."""
    import numpy as np

    from .. import Leg, paper_trajectory, solve_trajectory

    leg = Leg.from_urdf()
    traj = paper_trajectory(samples)
    q_by_name = {}
    for name in names:
        result = solve_trajectory(leg, traj.position, method=name)
        q_by_name[name] = result.q
        print(
            f"{name}: RMSE {result.rmse:.3e} m, max error {float(np.max(result.error)):.3e} m, "
            f"{int(np.sum(result.success))}/{len(result.success)} targets reached",
            flush=True,
        )
    return leg, traj, q_by_name


def _stream_animation(viewer, leg, traj, q_by_name: dict, args) -> None:
    """Show the scene, wait ``--delay`` s, stream it in real time, and hold a server started here ``--hold`` s."""
    import time

    viewer.show(leg, traj.t, q_by_name, targets=traj.position, layout=args.layout)
    time.sleep(args.delay)
    stats = viewer.stream(speed=args.speed)
    print(
        f"streamed {stats.frames_sent} frames in {stats.wall_s:.2f} s ({stats.frames_skipped} skipped to keep time)",
        flush=True,
    )
    if viewer.server is not None:
        time.sleep(args.hold)


# ---- ik ----------------------------------------------------------------------
_IK_DESCRIPTION = """\
Marker IK on an OpenSim model, as OpenSim's InverseKinematicsTool does it, converged:

  pinleg ik SETUP.xml                    run an InverseKinematicsTool setup as it is: its model, marker file,
                                         time range, tasks; writes its output_motion_file and, as the tool,
                                         <results_directory>/<name>_ik_marker_errors.sto (report_errors) and
                                         _ik_model_marker_locations.sto (report_marker_locations)
  pinleg ik --model M.osim --markers T.trc|T.c3d [--tasks TASKS.xml] [--time 0.5 2.5] --out X.mot

--html FILE.html (with either form) also writes the replay (pinleg.osim.save_replay_html) and prints one line
saying what it drew: the meshes, or the bodies drawn as capsules and the meshes not found.

Paths in a setup are relative to its folder. Exit 0: every frame converged; 1: some did not; 2: bad input
(one line on stderr, nothing written)."""


def _add_ik(sub):
    p = sub.add_parser(
        "ik",
        help="run an OpenSim IK setup (or a model and a marker file): OpenSim's .mot and .sto",
        description=_IK_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("setup", nargs="?", default=None, metavar="SETUP.xml", help="an InverseKinematicsTool setup")
    p.add_argument("--model", default=None, metavar="M.osim", help="the OpenSim model (without a setup)")
    p.add_argument(
        "--markers", default=None, metavar="FILE", help="the marker trial, .trc or .c3d (units from its header)"
    )
    p.add_argument(
        "--tasks",
        default=None,
        metavar="TASKS.xml",
        help="an IKTaskSet file (marker and coordinate tasks; default: every marker, weight 1)",
    )
    p.add_argument(
        "--time",
        type=_finite_float,
        nargs=2,
        default=None,
        metavar=("START", "END"),
        help="the time range (s; default: the whole trial)",
    )
    p.add_argument("--out", default=None, metavar="X.mot", help="the motion file to write (OpenSim's, degrees)")
    p.add_argument("--errors", default=None, metavar="E.sto", help="also write the marker errors per frame")
    p.add_argument(
        "--html",
        default=None,
        metavar="FILE.html",
        help="also write a self-contained HTML replay of the model moving: its bones' meshes when its "
        "Geometry folder is found (else capsules), its markers and the measured ones",
    )
    p.add_argument(
        "--tolerance",
        type=_ik_tolerance,
        default=None,
        metavar="T",
        help="stop a frame when the distance to its optimum is estimated below T (rad or m; default 1e-6)",
    )
    p.add_argument("--quiet", action="store_true", help="no summary line on stdout")
    p.set_defaults(
        func=_ik,
        files=CommandFiles(
            inputs=("setup", "model", "markers", "tasks"), outputs=("out", "errors", "html"), derived=_ik_setup_outputs
        ),
    )


def _ik_setup_outputs(args) -> tuple[Path, ...]:
    """The files an IK setup's run writes (its output_motion_file, and the error and marker-location files it
    asks for), where the setup puts them; () without a setup."""
    if args.setup is None:
        return ()
    from ..osim.setup import read_setup

    setup = read_setup(args.setup)
    files = [setup.output_motion_file.path] if setup.output_motion_file is not None else []
    if setup.report_errors:
        files.append(setup.errors_file())
    if setup.report_marker_locations:
        files.append(setup.locations_file())
    return tuple(Path(f) for f in files)


def _ik_tolerance(text):
    value = _finite_float(text)
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"must be in (0, 1), got {text!r}")
    return value


def _ik(args):
    from .ik_command import run_ik

    return run_ik(args)


# ---- batch -----------------------------------------------------------------
_BATCH_DESCRIPTION = """\
Run many pinleg commands on Dask: JOBS holds one command a line without the word pinleg (e.g. 'solve --markers
s01.c3d --map RHip=hip,RKnee=knee,RAnkle=ankle,RHeel=heel,RToe=toe --out s01.mot'); blank lines and # comments
are skipped. Input paths are relative to the jobs file, output paths to DIR. Each job writes the files it
writes alone, byte for byte, each whole; DIR/summary.csv has one row a job (status, outputs, frames, seconds,
error, RMS marker errors, checksums).
Without --scheduler a local cluster runs the jobs (one single-threaded worker process a core, or --workers N).
Exit status: 0 every job ok; 1 some job failed (the summary says which and why); 2 a bad jobs file (nothing
runs); 130 interrupted (the finished rows are in the summary)."""


def _add_batch(sub):
    p = sub.add_parser(
        "batch",
        help="run many jobs (one pinleg command a line) on Dask: a summary CSV",
        description=_BATCH_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("jobs", metavar="JOBS", help="the jobs file: one pinleg command a line")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder: the jobs' outputs, summary.csv")
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="a running Dask scheduler: its address (tcp://10.0.0.5:8786) or its scheduler file "
        "(FILE.json, from dask scheduler --scheduler-file); default: a local cluster",
    )
    p.add_argument(
        "--workers",
        type=_int_at_least(1),
        default=None,
        metavar="N",
        help="worker processes of the local cluster (default: one a core)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="skip the jobs whose outputs DIR/summary.csv shows complete (checksums), run the rest",
    )
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=_batch)


def _batch(args):
    from ..batch.command import run_batch

    return run_batch(args)


def main(argv=None) -> int:
    """Run the command line; returns the exit status: 0 done, 1 ``solve``: some target not solved, 2 bad
    input or an error (argparse's or pinleg's, an OSError), 130 interrupted (docs/errors.md)."""
    parser = build_parser()
    return run(parser.parse_args(argv))


def run(args: argparse.Namespace) -> int:
    """Run a parsed command line (:func:`build_parser`); the exit status as :func:`main` returns it."""
    try:
        with interrupt.keeping_interrupts():
            status = int(args.func(args) or 0)
            interrupt.check()
        return status
    except PinlegError as exc:
        print(f"pinleg {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, SystemError) as exc:  # Ctrl-C inside C code (numba's cache loader): SystemError
        if not interrupt.is_interrupt(exc):
            raise
        with interrupt.ignoring():
            print(f"pinleg {args.command}: interrupted", file=sys.stderr)
            interrupt.handled()  # else python -m may end by SIGINT after returning 130 (pinleg._interrupt)
        return 130
    except OSError as exc:
        print(f"pinleg {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
