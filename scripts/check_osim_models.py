"""Check pinleg's reading of OpenSim models against OpenSim itself, model by model.

For every .osim file given (or found under a folder given), the model is read by ``pinleg.osim.read_model`` and
loaded by OpenSim; at random in-range coordinates (seeded; coupled ones completed by pinleg; every coordinate
unlocked so that OpenSim takes the value) each marker's and body origin's position in ground is compared, with
the coordinate names and motion types and the residual of OpenSim's constraints. One table row a model; a model
pinleg refuses shows its ModelError, one OpenSim cannot load is listed as such. Needs OpenSim
(``pip install "pinleg[opensim]"``):

    python scripts/check_osim_models.py PATH/TO/opensim-models/Models --configurations 10 --seed 0

Exit status 1 when a model that both read disagrees by more than ``--tolerance`` (m, default 1e-9).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np

from pinleg.errors import ModelError
from pinleg.osim import read_model

MOTIONS = {1: "rotational", 2: "translational", 3: "coupled"}


class Row(NamedTuple):
    """One model's comparison: ``status`` (``agrees``, ``DIFFERS``, ``pinleg refuses``, ``OpenSim fails``)."""

    name: str
    status: str
    coordinates: int = 0
    markers: int = 0
    marker_error: float = 0.0
    body_error: float = 0.0
    note: str = ""


def opensim_model(opensim, path: Path):
    """OpenSim's model and initialised state (raises what OpenSim raises)."""
    model = opensim.Model(str(path))
    return model, model.initSystem()


def positions(model, state, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """OpenSim's marker and body positions at q, and its largest constraint residual."""
    coords, markers, bodies = model.getCoordinateSet(), model.getMarkerSet(), model.getBodySet()
    for i in range(coords.getSize()):
        coords.get(i).setLocked(state, False)
        coords.get(i).setValue(state, float(q[i]), False)
    model.realizePosition(state)
    xm = np.array([markers.get(i).getLocationInGround(state).to_numpy() for i in range(markers.getSize())])
    xb = np.array([bodies.get(i).getPositionInGround(state).to_numpy() for i in range(bodies.getSize())])
    qerr = state.getQErr().to_numpy()
    return xm.reshape(-1, 3), xb.reshape(-1, 3), float(np.abs(qerr).max()) if qerr.size else 0.0


def compare(opensim, path: Path, count: int, seed: int) -> Row:
    """The comparison of one file."""
    try:
        ours = read_model(path)
    except ModelError as exc:
        return Row(path.name, "pinleg refuses", note=str(exc).split(": ", 1)[-1][:120])
    try:
        theirs, state = opensim_model(opensim, path)
    except Exception as exc:  # noqa: BLE001 - whatever OpenSim raises, the row says so
        return Row(path.name, "OpenSim fails", note=str(exc).splitlines()[0][:120])
    coords = theirs.getCoordinateSet()
    names = tuple(coords.get(i).getName() for i in range(coords.getSize()))
    motions = tuple(MOTIONS.get(int(coords.get(i).getMotionType()), "?") for i in range(coords.getSize()))
    if names != ours.coordinate_names or motions != tuple(c.motion for c in ours.coordinates):
        return Row(path.name, "DIFFERS", len(names), note="coordinate names or motion types differ")
    bodies = theirs.getBodySet()
    order = [ours.body_names.index(bodies.get(i).getName()) for i in range(bodies.getSize())]
    rng = np.random.default_rng(seed)
    lo = np.array([c.range[0] for c in ours.coordinates])
    hi = np.array([c.range[1] for c in ours.coordinates])
    marker_error = body_error = residual = 0.0
    for _ in range(count):
        q = ours.complete(rng.uniform(lo, hi))
        xm, xb, qerr = positions(theirs, state, q)
        marker_error = max(marker_error, float(np.abs(ours.marker_positions(q) - xm).max(initial=0.0)))
        body_error = max(body_error, float(np.abs(ours.body_origins(q)[order] - xb).max(initial=0.0)))
        residual = max(residual, qerr)
    return Row(path.name, "agrees", len(names), len(ours.markers), marker_error, body_error,
               f"constraint residual {residual:.1e}" if ours.couplers else "")


def model_files(paths: list[str]) -> list[Path]:
    """The .osim files named, and those under the folders named, sorted."""
    files: list[Path] = []
    for p in map(Path, paths):
        files.extend(sorted(p.rglob("*.osim")) if p.is_dir() else [p])
    return files


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("paths", nargs="+", help=".osim files or folders holding them")
    parser.add_argument("--configurations", type=int, default=10, help="random configurations a model (10)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the configurations (0)")
    parser.add_argument("--tolerance", type=float, default=1e-9, help="largest agreed error, m (1e-9)")
    args = parser.parse_args(argv)
    import opensim

    opensim.Logger.setLevelString("error")
    opensim.Logger.removeFileSink()
    print("| model | status | coordinates | markers | marker error (m) | body error (m) | note |")
    print("|---|---|---:|---:|---:|---:|---|")
    worst = 0.0
    for path in model_files(args.paths):
        row = compare(opensim, path, args.configurations, args.seed)
        if row.status == "agrees":
            worst = max(worst, row.marker_error, row.body_error)
        print(f"| {row.name} | {row.status} | {row.coordinates} | {row.markers} | {row.marker_error:.1e} | "
              f"{row.body_error:.1e} | {row.note} |", flush=True)
    return 1 if worst > args.tolerance else 0


if __name__ == "__main__":
    sys.exit(main())
