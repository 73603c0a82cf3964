"""Write the small marker excerpts of examples/data/ from the three recorded gait trials.

Reads the gaitkit JSON trials (3-D landmarks in mm) from a folder given on the command line and writes, for each
trial, one stride (or 1.5 s where no stride is annotated) of the hip, knee, ankle, heel and toe of both sides as

- ``<trial>.trc``: OpenSim TRC, millimetres, Y up (the stroke trial, recorded Z up, is turned to Y up by the
  rotation (x, y, z) -> (x, z, -y));
- ``<trial>.c3d``: C3D through ezc3d, millimetres, the laboratory's own axes as recorded (the stroke trial
  Z up);

and ``fukuchi2018_healthy_rtoe.csv``: the right toe of the healthy trial as a path in R0 (``t,x,y``, metres,
relative to the right hip), through :func:`pinleg.io.lab.markers_to_r0`. With ``--slow FILE`` (the treadmill
trial WBDS19walkT01.c3d of Fukuchi et al. 2018), also ``fukuchi2018_slow.c3d``: its first 4 s, all 22
anatomical markers, millimetres, its own axes.

    python scripts/make_excerpts.py [FOLDER_WITH_THE_JSON_TRIALS] [--slow WBDS19walkT01.c3d] [--out examples/data]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

#: trial -> (first frame, last frame) of the excerpt, inclusive: right heel strike to the next one where the
#: trial annotates them, else the first 1.5 s.
WINDOWS = {"fukuchi2018_healthy": (83, 246), "physionet_parkinson": (106, 305), "vancriekinge2023_stroke": (0, 149)}
#: JSON landmark -> marker name in the excerpts
LANDMARKS = {f"{side}_{part}": f"{side[0].upper()}{part.capitalize()}"
             for side in ("right", "left") for part in ("hip", "knee", "ankle", "heel", "toe")}
Z_UP = {"vancriekinge2023_stroke"}
#: Frames of the treadmill trial's excerpt (4 s at 150 Hz: two strides of each leg at 0.47 m/s).
SLOW_FRAMES = 600


def load(path: Path) -> tuple[float, list[str], np.ndarray]:
    """(rate Hz, marker names, positions (frames, markers, 3) mm) of one excerpt."""
    doc = json.loads(path.read_text())
    first, last = WINDOWS[path.stem]
    frames = doc["angle_frames"][first: last + 1]
    pos = np.array([[f["landmark_positions"][k] for k in LANDMARKS] for f in frames], dtype=float)
    return float(doc["fps"]), list(LANDMARKS.values()), pos


def trc_text(name: str, rate: float, names: list[str], pos_mm: np.ndarray) -> str:
    """An OpenSim TRC file (PathFileType 4) in mm."""
    n = len(pos_mm)
    lines = [f"PathFileType\t4\t(X/Y/Z)\t{name}",
             "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
             f"{rate:.2f}\t{rate:.2f}\t{n}\t{len(names)}\tmm\t{rate:.2f}\t1\t{n}",
             "Frame#\tTime\t" + "\t".join(f"{m}\t\t" for m in names),
             "\t\t" + "\t".join(f"X{k}\tY{k}\tZ{k}" for k in range(1, len(names) + 1)),
             ""]
    for i in range(n):
        values = "\t".join(f"{v:.4f}" for v in pos_mm[i].ravel())
        lines.append(f"{i + 1}\t{i / rate:.6f}\t{values}")
    return "\n".join(lines) + "\n"


def write_c3d(path: Path, rate: float, names: list[str], pos_mm: np.ndarray) -> None:
    import ezc3d

    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = np.array([rate])
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(names)
    c3d.add_parameter("POINT", "UNITS", ["mm"])
    points = np.ones((4, len(names), len(pos_mm)))
    points[:3] = pos_mm.transpose(2, 1, 0)
    c3d["data"]["points"] = points
    tmp = path.with_name(f".{path.stem}.tmp.c3d")  # ezc3d wants the .c3d suffix
    c3d.write(str(tmp))
    tmp.replace(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("trials", type=Path, nargs="?", help="folder with the recorded JSON trials")
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[1] / "examples" / "data")
    parser.add_argument("--slow", type=Path, default=None,
                        help="the treadmill trial WBDS19walkT01.c3d: also write fukuchi2018_slow.c3d")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    if args.slow is not None:
        write_slow(args.slow, args.out / "fukuchi2018_slow.c3d")
    if args.trials is not None:
        write_trials(args.trials, args.out)


def write_slow(source: Path, path: Path) -> None:
    """The first :data:`SLOW_FRAMES` frames of the treadmill trial, every marker, unchanged (mm, its own axes)."""
    import ezc3d

    c3d = ezc3d.c3d(str(source))
    names = [str(n) for n in c3d["parameters"]["POINT"]["LABELS"]["value"]]
    pos = np.asarray(c3d["data"]["points"][:3, :, :SLOW_FRAMES], dtype=float).transpose(2, 1, 0)
    rate = float(np.ravel(c3d["parameters"]["POINT"]["RATE"]["value"])[0])
    write_c3d(path, rate, names, pos)
    print(f"wrote {path.name}: {len(pos)} frames at {rate:g} Hz, {len(names)} markers")


def write_trials(trials: Path, out: Path) -> None:
    """The excerpts of the gaitkit JSON trials (module docstring)."""
    from pinleg.io.atomic import write_atomic
    from pinleg.io.lab import markers_to_r0
    from pinleg.io.readers import read_trc

    args = argparse.Namespace(trials=trials, out=out)
    for stem in WINDOWS:
        rate, names, pos = load(args.trials / f"{stem}.json")
        write_c3d(args.out / f"{stem}.c3d", rate, names, pos)
        y_up = pos[..., [0, 2, 1]] * np.array([1.0, 1.0, -1.0]) if stem in Z_UP else pos
        write_atomic(args.out / f"{stem}.trc", trc_text(f"{stem}.trc", rate, names, y_up))
        print(f"wrote {stem}.trc and {stem}.c3d: {len(pos)} frames at {rate:g} Hz, {len(names)} markers")
    data = read_trc(args.out / "fukuchi2018_healthy.trc")
    toe = markers_to_r0(data, hip="RHip", names=["RToe"]).positions["RToe"]
    rows = "\n".join(f"{t:.6f},{x:.6f},{y:.6f}" for t, (x, y) in zip(data.t, toe))
    write_atomic(args.out / "fukuchi2018_healthy_rtoe.csv", "t,x,y\n" + rows + "\n")
    print(f"wrote fukuchi2018_healthy_rtoe.csv: the right toe in R0, {len(toe)} rows")


if __name__ == "__main__":
    main()
