"""What ``pinleg ik`` does once its arguments are parsed: run an OpenSim ``InverseKinematicsTool`` setup
(:func:`pinleg.osim.run_setup`), or IK on a model and a marker file, and write OpenSim's files.

Kept apart from :mod:`pinleg.app.cli` so that parsing imports nothing heavy. Exit status: 0 every frame
converged, 1 some frame did not (its reason in the summary), 2 bad input (a :class:`pinleg.errors.PinlegError`,
one line, handled by the CLI; nothing written).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import OptionError


def _options(args):
    from ..osim.ik import IKOptions

    return IKOptions(tolerance=args.tolerance) if args.tolerance is not None else IKOptions()


def _summary(label: str, result, written) -> str:
    """One line: frames, converged share, RMS and largest marker error (mm), the files written."""
    worst = int(np.argmax(result.marker_max))
    bad = int((~result.success).sum())
    note = "" if bad == 0 else f", {bad} not converged ({result.reason[int(np.flatnonzero(~result.success)[0])]})"
    return (f"{label}: {len(result.time)} frames{note}; marker error RMS {1000 * np.mean(result.marker_rms):.1f} mm "
            f"(mean), max {1000 * result.marker_max[worst]:.1f} mm ({result.worst_marker[worst]} at "
            f"t = {result.time[worst]:g} s); wrote {', '.join(map(str, written))}")


def run_ik(args) -> int:
    """Run ``pinleg ik`` for parsed ``args``; returns the exit status."""
    html = getattr(args, "html", None)
    if html is not None and not str(html).lower().endswith((".html", ".htm")):
        raise OptionError(f"--html {html}: the file must end in .html")
    if args.setup is not None:
        if any(v is not None for v in (args.model, args.markers, args.tasks, args.time, args.out)):
            raise OptionError("give a SETUP.xml or --model/--markers/--out, not both")
        from ..osim.tool import run_setup

        run = run_setup(args.setup, _options(args))
        result, written, label = run.result, list(run.written), run.setup.name or Path(args.setup).name
        setup = run.setup
    else:
        result, written, label = _run_files(args)
        setup = None
    replay = _save_replay(args, setup, result) if html is not None else None
    if replay is not None:
        written.append(replay.path)
    if not args.quiet:
        print(_summary(label, result, written), flush=True)
        if replay is not None:
            print(_replay_line(replay), flush=True)
    _report(args, result)
    return 0 if bool(result.success.all()) else 1


def _save_replay(args, setup, result):
    """``--html``: the replay of the result on the setup's (or ``--model``'s) model with the trial's markers
    (read again: both were read and checked by the IK)."""
    from ..osim.replay import save_replay_html

    if setup is not None:
        from ..osim.tool import load_inputs

        model, markers = load_inputs(setup)[:2]
    else:
        from ..io.readers import read_markers
        from ..osim.model import read_model

        model, markers = read_model(args.model), read_markers(args.markers)
    return save_replay_html(model, result, args.html, measured=markers)


def _replay_line(replay) -> str:
    """One line: the replay's size and frames, the meshes drawn, the bodies drawn as capsules, and the meshes
    not drawn grouped by why (each named once)."""
    line = (f"{replay.path}: replay of {replay.frames} frames, {replay.size / 1e6:.2f} MB, {len(replay.meshes)} "
            "meshes drawn")
    if replay.capsules:
        line += f", capsules for {len(replay.capsules)} bodies ({', '.join(replay.capsules)})"
    why: dict[str, list[str]] = {}
    for entry in replay.missing:  # "FILE (FRAME): [FILE: ]REASON"
        file, reason = entry.split(" (", 1)[0], entry.split("): ", 1)[-1]
        why.setdefault(reason.removeprefix(f"{Path(file).name}: "), []).append(file)
    for reason, files in why.items():
        line += f"; {len(files)} meshes {reason}: {', '.join(files)}"
    return line


def _report(args, result) -> None:
    """What a batch's summary shows of this run (``args.report``, a dict set by ``pinleg batch``): the frames,
    the RMS marker error over the trial (mm, column ``rms_mm_markers``), and why frames did not converge."""
    report = getattr(args, "report", None)
    if report is None:
        return
    report["frames"] = len(result.time)
    report["marker_rms_mm"] = {"markers": 1000 * float(np.sqrt(np.mean(np.asarray(result.marker_rms) ** 2)))}
    bad = np.flatnonzero(~np.asarray(result.success, dtype=bool))
    if len(bad):
        report["reason"] = f"ik: {len(bad)} of {len(result.time)} frames not converged ({result.reason[int(bad[0])]})"


def _run_files(args):
    missing = [flag for flag, v in (("--model", args.model), ("--markers", args.markers), ("--out", args.out))
               if v is None]
    if missing:
        raise OptionError(f"give a SETUP.xml, or {', '.join(missing)} (with --model M.osim --markers T.trc "
                          f"--out X.mot)")
    if not str(args.out).lower().endswith((".mot", ".sto")):
        raise OptionError(f"--out {args.out}: the file must end in .mot")
    if args.time is not None and not args.time[1] >= args.time[0]:
        raise OptionError(f"--time {args.time[0]:g} {args.time[1]:g}: the end must not come before the start")
    from ..osim.tool import solve_files, write_errors, write_motion

    model, result = solve_files(args.model, args.markers, args.tasks, tuple(args.time) if args.time else None,
                                _options(args))
    written = [write_motion(args.out, model, result)]
    if args.errors is not None:
        written.append(write_errors(args.errors, result))
    return result, written, Path(args.markers).name
