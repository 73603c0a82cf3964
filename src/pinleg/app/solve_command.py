"""What ``pinleg solve`` does once its arguments are parsed: build the leg, read the targets, solve, answer.

Kept apart from :mod:`pinleg.app.cli` so that parsing a command line imports nothing heavy; this module imports
numpy and Pinocchio (through :class:`pinleg.Leg`) and only the solver module of the method asked for.
Degrees are converted to radians here, once (``--theta0``, ``--q0``). Exit status: 0 every target solved,
1 some target not solved, 2 bad input (raised as a :class:`pinleg.errors.PinlegError`, handled by the CLI).
"""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np

from ..errors import DataError, OptionError

#: A target farther than this many times the leg's reach is refused as a unit mistake (mm read as m).
UNIT_FACTOR = 10.0


def run_solve(args) -> int:
    """Run ``pinleg solve`` for parsed ``args``; returns the exit status (0 all solved, 1 some not)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            leg = None if getattr(args, "scale", False) else build_leg(args)  # --scale: from the markers
            if args.target:
                return _one_target(args, leg)
            if args.markers:
                return _marker_file(args, leg)
            return _path_file(args, leg)
        finally:
            for w in caught:
                print(f"pinleg solve: warning: {w.message}", file=sys.stderr)


# ------------------------------------------------------------------------------------------------ the leg
def build_leg(args):
    """The reference leg, a subject built by pinleg (``--height``/``--mass``/``--side``), or any chain of a
    URDF (``--urdf``/``--tip``/``--joints``)."""
    from ..model.leg import Leg

    subject = args.height is not None or args.mass is not None
    if subject and (args.urdf is not None or args.joints is not None or args.tip is not None
                    or args.tip_offset is not None):
        raise OptionError("give either --height/--mass (a subject built by pinleg) or --urdf/--tip/--joints")
    if subject:
        return _subject_leg(args)
    joints = None
    if args.joints is not None:
        joints = [j.strip() for j in args.joints.split(",")]
        if not all(joints):
            raise OptionError(f"--joints {args.joints!r} has an empty item")
    return Leg.from_urdf(args.urdf, tip=args.tip or "toe", joints=joints, tip_offset=_tip_offset(args.tip_offset))


def check_scale_options(args) -> None:
    """``--scale`` (or ``--scale-from FILE``, which implies it) builds pinleg's leg from the markers of a
    ``--markers`` trial: an :class:`OptionError` for a chain of a URDF."""
    if getattr(args, "scale_from", None) is not None:
        args.scale = True
    if not getattr(args, "scale", False):
        return
    if not args.markers:
        raise OptionError("--scale and --scale-from scale the leg to the markers of a --markers trial (marker IK)")
    for flag, value in (("--urdf", args.urdf), ("--tip", args.tip), ("--joints", args.joints),
                        ("--tip-offset", args.tip_offset)):
        if value is not None:
            raise OptionError(f"--scale builds pinleg's leg from the markers; {flag} does not apply")


def scaled_leg(args, markers: dict, source: str):
    """The leg scaled to the markers in R0 of the trial ``source`` (:func:`pinleg.scale_leg`; ``--mass``,
    ``--height`` for the segments without markers and the hip offset, ``--side``), its lengths said on stdout."""
    from ..model.anthropometry import REFERENCE_MASS_KG
    from ..model.scaling import scale_leg

    scaling = scale_leg(markers, mass_kg=REFERENCE_MASS_KG if args.mass is None else args.mass,
                        height_m=args.height, side=args.side)
    print(f"{source}: {scaling.summary()}")
    return scaling.leg


def _subject_leg(args):
    from ..model.anthropometry import REFERENCE_HEIGHT_M, REFERENCE_MASS_KG, build_leg_urdf
    from ..model.leg import Leg

    height = REFERENCE_HEIGHT_M if args.height is None else args.height
    mass = REFERENCE_MASS_KG if args.mass is None else args.mass
    return Leg.from_urdf(build_leg_urdf(height, mass, side=args.side))


def _tip_offset(text: str | None):
    if text is None:
        return None
    try:
        offset = [float(v) for v in text.split(",")]
    except ValueError:
        offset = []
    if len(offset) != 3 or not all(math.isfinite(v) for v in offset):
        raise OptionError(f"--tip-offset takes three numbers X,Y,Z in m, got {text!r}")
    return offset


def check_scale(targets: np.ndarray, leg, what: str) -> None:
    """A :class:`DataError` when a target is more than :data:`UNIT_FACTOR` times the leg's reach from the hip
    (:func:`pinleg.model.reach.chain_reach`): almost always millimetres (or centimetres) read as metres. The targets
    are checked first (finite, not absurd: :func:`pinleg.solvers.base.check_targets`)."""
    from ..model.reach import chain_reach
    from ..solvers.base import check_targets

    targets = check_targets(np.atleast_2d(targets))
    if targets.shape[1] == 2 and leg.plane is None:
        return  # a 2-D target for a chain that is not planar: the solver says so
    reach = chain_reach(leg, targets.shape[1])
    dist = np.linalg.norm(targets - np.asarray(reach.origin), axis=1)
    k = int(np.argmax(dist))
    if dist[k] > UNIT_FACTOR * reach.max_m:
        raise DataError(f"{what}{'' if len(dist) == 1 else f' (row {k + 1})'} is {dist[k]:.4g} m from the hip, "
                        f"{dist[k] / reach.max_m:.0f} times the leg's reach ({reach.max_m:.3f} m): is it in "
                        f"millimetres? pinleg's targets are in metres")


# ------------------------------------------------------------------------------------------------ options
def solver_options(args, method: str) -> dict:
    """The method's options from the command line, ``--theta0`` converted from degrees."""
    from ..solvers import solver_class

    cls = solver_class(method)
    options = {}
    for key, value in (("theta0", args.theta0), ("tol", args.tol), ("max_iterations", args.max_iterations),
                       ("seed", args.seed)):
        if value is None:
            continue
        if key not in cls.defaults:
            flag = "--" + key.replace("_", "-")
            raise OptionError(f"{flag} does not apply to method {method!r} "
                              f"(its options: {', '.join(sorted(cls.defaults))})")
        options[key] = math.radians(value) if key == "theta0" else value
    return options


def start(args, leg) -> np.ndarray | None:
    """``--q0`` in radians (given in degrees), or None."""
    if args.q0 is None:
        return None
    if len(args.q0) != leg.nq:
        raise OptionError(f"--q0 needs {leg.nq} angles in degrees ({', '.join(leg.joint_names)}), "
                          f"got {len(args.q0)}")
    return np.radians(np.asarray(args.q0, dtype=float))


def _make_solver(leg, method, options, quiet):
    from ..solvers import make_solver

    if method.startswith("nn") and sys.stderr.isatty() and not quiet:
        from .._progress import (
            Ticker as _ticker,  # the network trains on its first use (minutes): show the elapsed time
        )

        with _ticker(f"{method}: set-up", True):
            return make_solver(leg, method, **options)
    return make_solver(leg, method, **options)


# ------------------------------------------------------------------------------------------------ one target
def _one_target(args, leg) -> int:
    import json

    target = np.asarray(args.target, dtype=float)
    options = solver_options(args, args.method)
    q0 = start(args, leg)
    check_scale(target, leg, f"the target {list(args.target)}")
    result = _make_solver(leg, args.method, options, args.quiet).solve(target, q0)
    answer = {"method": args.method, "target_m": [float(v) for v in target], "joint_names": leg.joint_names,
              "q_rad": [float(v) for v in result.q], "q_deg": [float(v) for v in np.degrees(result.q)],
              "error_m": float(result.error), "success": bool(result.success), "iterations": int(result.iterations),
              "reason": str(result.reason), "message": str(result.message),
              "within_limits": bool(leg.within_limits(result.q))}
    print(json.dumps(answer, indent=1, allow_nan=False))
    if not result.success:
        detail = f": {result.message}" if result.message else ""
        print(f"pinleg solve: the target was not solved: {result.reason}{detail}; error {result.error:.3g} m",
              file=sys.stderr)
        return 1
    return 0


# ------------------------------------------------------------------------------------------------ files
def _path_file(args, leg) -> int:
    t, targets, what = path_targets(args)
    check_scale(targets, leg, f"{Path(args.path).name}: a target")
    options = solver_options(args, args.method)
    q0 = start(args, leg)
    solver = _make_solver(leg, args.method, options, args.quiet)
    result = solve_with_progress(leg, solver, targets, q0, quiet=args.quiet)
    return _finish(args, leg, t, result, what)


def path_targets(args) -> tuple[np.ndarray, np.ndarray, str]:
    """(t (N,) s, targets (N, d) m in R0, a description) of ``--path``: a CSV in R0, or one marker of a TRC/C3D
    file brought into R0 (:func:`pinleg.io.lab.markers_to_r0`)."""
    path = Path(args.path)
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return _csv_targets(args, path)
    if suffix not in (".trc", ".c3d"):
        raise DataError(f"{path.name}: a path is a .csv, .trc or .c3d file")
    return _marker_targets(args, path)


def _csv_targets(args, path: Path) -> tuple[np.ndarray, np.ndarray, str]:
    from ..io.readers import read_path_csv

    if args.marker is not None:
        raise OptionError("--marker is for a .trc/.c3d --path; a CSV path is one target path already")
    data = read_path_csv(path)
    n = len(data.position)
    if data.t is not None:
        return data.t, data.position, f"{n} targets of {path.name}"
    if args.rate is None:
        print(f"pinleg solve: note: {path.name} has no t column and no --rate was given: time is the sample "
              f"number", file=sys.stderr)
    return np.arange(n) / (args.rate or 1.0), data.position, f"{n} targets of {path.name}"


def _marker_targets(args, path: Path) -> tuple[np.ndarray, np.ndarray, str]:
    from ..io.lab import markers_to_r0
    from ..io.readers import read_markers

    if args.marker is None:
        raise OptionError(f"give --marker NAME: the marker of {path.name} that the tip follows")
    data = read_markers(path)
    data.marker(args.marker)  # a missing name lists the markers
    hip = args.hip or guess_marker(data.names, args.marker, ("hip", "hjc", "gtro", "troch"), "hip")
    heel, toe = _foot(args, data.names)
    r0 = markers_to_r0(data, hip=hip, names=[args.marker], vertical=args.vertical, forward=args.forward,
                       heel=heel, toe=toe)
    return data.t, r0.positions[args.marker], (f"{len(data.t)} frames of marker {args.marker!r} of {path.name} "
                                               f"(R0: hip {hip!r}, forward from {r0.frame.forward_from})")


def guess_marker(names, like: str, keys: tuple[str, ...], what: str) -> str:
    """The one marker whose name contains one of ``keys`` on the side of marker ``like`` (its first letter R/L),
    or an :class:`OptionError` that lists the markers."""
    found = _named_like(names, like, keys)
    if len(found) == 1:
        return found[0]
    flag = "--hip NAME" if what == "hip" else "--foot HEEL,TOE"
    raise OptionError(f"cannot tell which marker is the {what} ({'none' if not found else ', '.join(found)} "
                      f"found by name): give {flag}; markers are: {', '.join(names)}")


def _named_like(names, like: str, keys: tuple[str, ...]) -> list[str]:
    side = like[0].lower() if like[:1].lower() in ("r", "l") else None
    return [n for n in names if any(k in n.lower() for k in keys) and (side is None or n[:1].lower() == side)]


def _foot(args, names) -> tuple[str | None, str | None]:
    """``--foot HEEL,TOE``, or the markers named like a heel and a toe on ``--marker``'s side (None if not one)."""
    if args.foot is not None:
        parts = [p.strip() for p in args.foot.split(",")]
        if len(parts) != 2 or not all(parts):
            raise OptionError(f"--foot takes two marker names HEEL,TOE, got {args.foot!r}")
        return parts[0], parts[1]
    heels, toes = (_named_like(names, args.marker or "", keys) for keys in (("heel", "hee"), ("toe",)))
    return (heels[0] if len(heels) == 1 else None), (toes[0] if len(toes) == 1 else None)


def _marker_file(args, leg) -> int:
    """Marker IK (:func:`pinleg.solve_markers`) on the markers of ``--markers`` named by ``--map``, on ``leg``, or
    (``leg`` None: ``--scale``) on the leg scaled to those markers first (or to those of ``--scale-from``)."""
    from ..solvers.markers import solve_markers

    for flag, value in (("--marker", args.marker), ("--method", args.method), ("--theta0", args.theta0),
                        ("--tol", args.tol), ("--max-iterations", args.max_iterations), ("--seed", args.seed),
                        ("--rate", args.rate)):
        if value is not None:
            raise OptionError(f"{flag} does not apply to --markers (marker IK)")
    mapping = marker_map(args.map)
    path = Path(args.markers)
    data, markers = r0_markers(args, path, mapping)
    if leg is None:
        scale_from = Path(getattr(args, "scale_from", None) or path)
        leg = scaled_leg(args, markers if scale_from == path else r0_markers(args, scale_from, mapping)[1],
                         scale_from.name)
    by_frame = {frame: name for name, frame in mapping.items()}
    from .._progress import Progress

    with Progress(not args.quiet, len(data.t), "markers: solving") as bar:
        result = solve_markers(leg, markers, weights=marker_weights(args.weights, mapping), q0=start(args, leg),
                               progress=lambda done, total: bar.update(done))
        bar.update(len(data.t))
    errors = ", ".join(f"{by_frame[f]}->{f} {1e3 * float(np.sqrt(np.mean(e ** 2))):.1f} mm"
                       for f, e in result.marker_errors.items())
    return _finish(args, leg, data.t, result, f"{len(data.t)} frames of {path.name} (RMS marker error: {errors})",
                   solved="converged")


def r0_markers(args, path: Path, mapping: dict[str, str]):
    """(the file's :class:`~pinleg.io.readers.MarkerData`, {leg frame: (N, 2) m in R0}) of the markers ``mapping``
    names (file marker -> leg frame), the hip marker mapped to ``hip`` (or ``--hip``) as R0's origin."""
    from ..io.lab import markers_to_r0
    from ..io.readers import read_markers

    data = read_markers(path)
    for name in mapping:
        data.marker(name)  # a missing name lists the markers
    by_frame = {frame: name for name, frame in mapping.items()}
    hip = args.hip or by_frame.get("hip")
    if hip is None:
        raise OptionError("no marker is mapped to the frame 'hip' (the origin of R0): map one "
                          "(e.g. --map RGTRO=hip,...) or give --hip NAME")
    heel, toe = _foot(args, data.names) if args.foot is not None else (by_frame.get("heel"), by_frame.get("toe"))
    r0 = markers_to_r0(data, hip=hip, names=list(mapping), vertical=args.vertical, forward=args.forward,
                       heel=heel, toe=toe)
    return data, {frame: r0.positions[name] for name, frame in mapping.items()}


def marker_weights(text: str | None, mapping: dict[str, str]) -> dict[str, float] | None:
    """``--weights A=w,...`` (file marker names) as {leg frame: weight}, or None (every weight 1)."""
    if text is None:
        return None
    weights: dict[str, float] = {}
    for item in text.split(","):
        name, sep, value = (s.strip() for s in item.partition("="))
        if name not in mapping:
            raise OptionError(f"--weights names {name!r}, which --map does not map; mapped: {', '.join(mapping)}")
        try:
            w = float(value) if sep else math.nan
        except ValueError:
            w = math.nan
        if not (math.isfinite(w) and w >= 0):
            raise OptionError(f"--weights item {item!r} is not MARKER=w with a finite w >= 0")
        weights[mapping[name]] = w
    return weights


def marker_map(text: str | None) -> dict[str, str]:
    """``--map A=frame,B=frame`` as {file marker: leg frame}."""
    if not text:
        raise OptionError("--markers needs --map FILE_MARKER=frame,... (e.g. RGTRO=hip,RLEK=knee,RTOE=toe)")
    mapping: dict[str, str] = {}
    for item in text.split(","):
        name, sep, frame = (s.strip() for s in item.partition("="))
        if not sep or not name or not frame:
            raise OptionError(f"--map item {item!r} is not MARKER=frame")
        if name in mapping:
            raise OptionError(f"--map names marker {name!r} twice")
        if frame in mapping.values():
            raise OptionError(f"--map puts two markers on the frame {frame!r}")
        mapping[name] = frame
    return mapping


# ------------------------------------------------------------------------------------------------ solving
def solve_with_progress(leg, solver, targets, q0, quiet: bool = False):
    """:func:`pinleg.solve_trajectory` with its progress on stderr unless ``quiet`` (a bar on a terminal, plain
    lines on a pipe or file: :class:`pinleg._progress.Progress`)."""
    from ..solvers import solve_trajectory

    return solve_trajectory(leg, targets, q0=q0, solver=solver, progress=not quiet)


def _opensim_columns(args, leg, q: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """The --out columns: pinleg's joints, or (--opensim MODEL) that OpenSim model's coordinates; frames outside
    the model's ranges are named on stderr (the file is still written: OpenSim clamps or reports them)."""
    model = getattr(args, "opensim", "pinleg") or "pinleg"
    if model == "pinleg":
        return q, leg.joint_names
    from ..io.jointfiles import to_opensim

    mapped = to_opensim(q, leg.joint_names, model)
    for name, rows in mapped.outside.items():
        print(f"pinleg solve: {name} is outside {model}'s range on {len(rows)} frame(s), the first row "
              f"{int(rows[0]) + 1}", file=sys.stderr)
    return mapped.values, mapped.names


def _finish(args, leg, t, result, what: str, solved: str = "solved") -> int:
    """Write ``--out`` and report; 1 when some target was not solved."""
    from ..io import jointfiles

    out = Path(args.out).expanduser()
    write = jointfiles.write_mot if out.suffix.lower() == ".mot" else jointfiles.write_csv
    q, names = _opensim_columns(args, leg, result.q)
    write(out, t, q, names)
    if getattr(args, "osim", None):
        from ..io.opensim_model import write_osim

        print(f"wrote {write_osim(leg, Path(args.osim).expanduser())}: the leg as an OpenSim model")
    _report(args, t, result)
    ok = np.asarray(result.success, dtype=bool)
    print(f"wrote {out}: {what}, {int(ok.sum())}/{len(ok)} {solved}, RMSE {result.rmse:.3e} m, "
          f"max error {float(np.max(result.error)):.3e} m, {result.time_s:.3f} s")
    if not ok.all():
        k = int(np.flatnonzero(~ok)[0])
        messages = getattr(result, "messages", None) or []
        detail = f": {messages[k]}" if k < len(messages) and messages[k] else ""
        print(f"pinleg solve: {int((~ok).sum())} of {len(ok)} targets not {solved}; the first, row {k + 1}: "
              f"{result.reasons[k]}{detail}; error {float(result.error[k]):.3g} m", file=sys.stderr)
        return 1
    return 0


def _report(args, t, result) -> None:
    """What a batch's summary shows of this run (``args.report``, a dict set by ``pinleg batch``): the frames,
    and the RMS error of each marker (mm, by leg frame) of marker IK."""
    report = getattr(args, "report", None)
    if report is None:
        return
    report["frames"] = len(t)
    errors = getattr(result, "marker_errors", None) or {}
    report["marker_rms_mm"] = {frame: 1e3 * float(np.sqrt(np.mean(np.asarray(e) ** 2))) for frame, e in errors.items()}
