"""Marker and path readers: TRC, C3D and CSV, units from the header, markers by name, gaps, bad files."""

from __future__ import annotations

import multiprocessing
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from pinleg.errors import DataError
from pinleg.io.readers import MAX_GAP, fill_gaps, read_c3d, read_markers, read_path_csv, read_trc

DATA = Path(__file__).resolve().parents[1] / "examples" / "data"
TRIALS = ["fukuchi2018_healthy", "physionet_parkinson", "vancriekinge2023_stroke"]
NAMES = ("RHip", "RKnee", "RAnkle", "RHeel", "RToe", "LHip", "LKnee", "LAnkle", "LHeel", "LToe")


def _write_trc(path: Path, pos_mm: np.ndarray, names=("A", "B"), unit="mm", rate=100.0, frames=None) -> Path:
    """A TRC file of pos (N, markers, 3); empty fields where NaN."""
    n = len(pos_mm)
    lines = [
        "PathFileType\t4\t(X/Y/Z)\tx.trc",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
        f"{rate}\t{rate}\t{n if frames is None else frames}\t{len(names)}\t{unit}\t{rate}\t1\t{n}",
        "Frame#\tTime\t" + "\t".join(f"{m}\t\t" for m in names),
        "\t\t" + "\t".join(f"X{k}\tY{k}\tZ{k}" for k in range(1, len(names) + 1)),
        "",
    ]
    for i in range(n):
        vals = "\t".join("" if np.isnan(v) else f"{v:.4f}" for v in pos_mm[i].ravel())
        lines.append(f"{i + 1}\t{i / rate:.6f}\t{vals}")
    path.write_text("\n".join(lines) + "\n")
    return path


def _ramp(n=30) -> np.ndarray:
    """(n, 2, 3) positions in mm: marker A moves along x, B stays 800 mm below it."""
    a = np.column_stack([np.arange(n) * 10.0, np.full(n, 900.0), np.zeros(n)])
    return np.stack([a, a - [0.0, 800.0, 0.0]], axis=1)


@pytest.mark.parametrize("stem", TRIALS)
def test_trc_and_c3d_excerpts_agree(stem):
    trc, c3d = read_trc(DATA / f"{stem}.trc"), read_c3d(DATA / f"{stem}.c3d")
    assert trc.names == c3d.names == NAMES
    assert trc.unit == c3d.unit == "mm" and trc.rate == c3d.rate and trc.up == "y" and c3d.up is None
    np.testing.assert_allclose(trc.t, c3d.t, atol=1e-6)
    hip_trc, hip_c3d = trc.marker("RHip"), c3d.marker("RHip")
    assert hip_trc.shape == (len(trc.t), 3)
    if stem == "vancriekinge2023_stroke":  # TRC turned to Y up: (x, y, z) -> (x, z, -y)
        hip_c3d = hip_c3d[:, [0, 2, 1]] * [1, 1, -1]
    np.testing.assert_allclose(hip_trc, hip_c3d, atol=1e-6)
    assert 0.7 < float(np.median(np.abs(hip_trc[:, 1]))) < 1.1  # metres: the hip is ~0.9 m above the floor


def test_units_from_the_header(tmp_path):
    pos = _ramp()
    mm = read_trc(_write_trc(tmp_path / "mm.trc", pos))
    m = read_trc(_write_trc(tmp_path / "m.trc", pos / 1000, unit="m"))
    np.testing.assert_allclose(mm.marker("B"), m.marker("B"), atol=1e-7)
    assert mm.unit == "mm" and m.unit == "m"
    with pytest.raises(DataError, match="unknown unit 'inch'"):
        read_trc(_write_trc(tmp_path / "in.trc", pos, unit="inch"))


def write_one_marker_c3d(path: str, unit: str, scale: float) -> None:
    """A C3D of one marker A at (0.1, 0.2, 0.3) m over 5 frames at 50 Hz, in ``unit`` (``scale`` per metre)."""
    import ezc3d

    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = np.array([50.0])
    c["parameters"]["POINT"]["LABELS"]["value"] = ("A",)
    c.add_parameter("POINT", "UNITS", [unit])
    pts = np.ones((4, 1, 5))
    pts[:3, 0, :] = np.array([[0.1, 0.2, 0.3]]).T * scale
    c["data"]["points"] = pts
    c.write(path)


def test_c3d_units_from_point_units(tmp_path):
    # the files are written in a process of their own. ezc3d and opensim are SWIG modules sharing SWIG's type
    # table, and both wrap std::vector<int> (ezc3d.VecInt, opensim.StdVectorInt): once opensim has taken one of its
    # StdVectorInt as an argument (test_osim_functions: Function.calcDerivative), ezc3d's own functions refuse its
    # VecInt, which c3d.write builds for each integer parameter ("Wrong number or type of arguments for overloaded
    # function 'Parameter_set'"; after ezc3d has written, opensim refuses its StdVectorInt the same way). Reading is
    # not affected either way; plain lists pass (Parameter.set([1, 2], [2]) still works).
    spawn = multiprocessing.get_context("spawn")
    for unit, scale in (("mm", 1000.0), ("m", 1.0)):
        path = tmp_path / f"{unit}.c3d"
        with ProcessPoolExecutor(max_workers=1, mp_context=spawn) as pool:
            pool.submit(write_one_marker_c3d, str(path), unit, scale).result(timeout=120)
        data = read_c3d(path)
        np.testing.assert_allclose(data.marker("A"), np.tile([0.1, 0.2, 0.3], (5, 1)), atol=1e-6)
        np.testing.assert_allclose(data.t, np.arange(5) / 50.0)


def test_missing_marker_lists_the_names():
    with pytest.raises(DataError, match=r"no marker 'RGTRO'; markers are: RHip, RKnee, RAnkle"):
        read_markers(DATA / "fukuchi2018_healthy.trc", names=["RHip", "RGTRO"])
    with pytest.raises(DataError, match="no marker 'X'"):
        read_c3d(DATA / "physionet_parkinson.c3d").marker("X")


def test_gaps_filled_up_to_max_gap(tmp_path):
    pos = _ramp()
    pos[10 : 10 + MAX_GAP, 0] = np.nan
    data = read_trc(_write_trc(tmp_path / "gap.trc", pos), names=["A"])
    np.testing.assert_allclose(data.marker("A"), _ramp()[:, 0] / 1000, atol=1e-9)  # linear: exact on a ramp
    raw = read_trc(tmp_path / "gap.trc")  # not asked for: kept as read
    assert np.isnan(raw.marker("A")[10 : 10 + MAX_GAP]).all()


def test_long_gap_refused_with_frames(tmp_path):
    pos = _ramp()
    pos[5 : 5 + MAX_GAP + 1, 1] = np.nan
    with pytest.raises(DataError, match=rf"marker 'B' is missing in frames 6-{6 + MAX_GAP} \({MAX_GAP + 1} frames"):
        read_trc(_write_trc(tmp_path / "long.trc", pos), names=["A", "B"])
    pos = _ramp()
    pos[:2, 0] = np.nan
    with pytest.raises(DataError, match="missing in frames 1-2 at the start"):
        read_trc(_write_trc(tmp_path / "edge.trc", pos), names=["A"])
    with pytest.raises(DataError, match="missing in every frame"):
        fill_gaps(np.full((4, 3), np.nan), "X")


def test_header_values_split_at_white_space_as_opensim_does(tmp_path):
    """A header value line with doubled tabs and padding (opensim-models' Rajagopal walking trial): read as
    OpenSim's TRCFileAdapter reads it, each value the next token."""
    import opensim

    lines = _write_trc(tmp_path / "good.trc", _ramp()).read_text().splitlines()
    lines[2] = "  100.0\t\t  100.0\t\t    30\t\t     2\t\t mm\t  100.0\t      1\t    30"
    padded = tmp_path / "padded.trc"
    padded.write_text("\n".join(lines) + "\n")
    data = read_trc(padded)
    assert data.rate == 100.0 and data.unit == "mm" and len(data.t) == 30 and data.names == ("A", "B")
    np.testing.assert_allclose(data.marker("B"), _ramp()[:, 1] / 1000, atol=1e-9)
    table = opensim.TimeSeriesTableVec3(str(padded))
    assert table.getNumRows() == 30 and table.getTableMetaDataAsString("NumFrames") == "30"


@pytest.mark.parametrize("kind", ["empty", "header only", "rows missing", "last row cut", "text"])
def test_bad_trc(tmp_path, kind):
    good = _write_trc(tmp_path / "good.trc", _ramp()).read_text()
    text = {
        "empty": "",
        "header only": "\n".join(good.splitlines()[:5]) + "\n",
        "rows missing": "\n".join(good.splitlines()[:20]) + "\n",
        "last row cut": good[: good.rindex("\t") - 3],
        "text": good.replace("\t900.0000", "\tabc", 1),
    }[kind]
    bad = tmp_path / "bad.trc"
    bad.write_text(text)
    match = {
        "empty": "bad.trc is empty",
        "header only": "no data rows",
        "rows missing": "truncated: the header says 30 frames, the file has 14",
        "last row cut": "truncated: its last row has",
        "text": "not a number",
    }[kind]
    with pytest.raises(DataError, match=match):
        read_trc(bad)


@pytest.mark.parametrize("cut", [0, 100, 1000, -2000])
def test_bad_c3d(tmp_path, cut):
    data = (DATA / "fukuchi2018_healthy.c3d").read_bytes()
    bad = tmp_path / "bad.c3d"
    bad.write_bytes(data[:cut])
    with pytest.raises(DataError, match="bad.c3d (is empty|is truncated|is not a readable C3D file)"):
        read_c3d(bad)


def test_not_a_marker_file(tmp_path):
    with pytest.raises(DataError, match="unknown marker file type '.txt'"):
        read_markers(tmp_path / "a.txt")
    with pytest.raises(DataError, match="file not found"):
        read_trc(tmp_path / "nope.trc")
    (tmp_path / "b.trc").write_bytes(bytes(range(256)) * 4)
    with pytest.raises(DataError, match="b.trc is not a TRC"):
        read_trc(tmp_path / "b.trc")


def test_path_csv_forms(tmp_path):
    shipped = read_path_csv(DATA / "fukuchi2018_healthy_rtoe.csv")
    assert shipped.position.shape == (164, 2) and shipped.t is not None
    (tmp_path / "xy.csv").write_text("0.8,0.1\n0.81,0.12\n")
    (tmp_path / "txy.csv").write_text("0,0.8,0.1\n0.01,0.81,0.12\n")
    (tmp_path / "named.csv").write_text("y,x,t,z\n0.1,0.8,0,0.05\n0.12,0.81,0.01,0.06\n")
    xy, txy, named = (read_path_csv(tmp_path / f) for f in ("xy.csv", "txy.csv", "named.csv"))
    assert xy.t is None
    np.testing.assert_allclose(xy.position, txy.position)
    np.testing.assert_allclose(named.position, [[0.8, 0.1, 0.05], [0.81, 0.12, 0.06]])
    np.testing.assert_allclose(named.t, [0, 0.01])
    (tmp_path / "gap.csv").write_text("t,x,y\n0,0.8,0.1\n1,,\n2,0.82,0.14\n")
    np.testing.assert_allclose(read_path_csv(tmp_path / "gap.csv").position[1], [0.81, 0.12])


@pytest.mark.parametrize(
    "text,match",
    [
        ("", "is empty"),
        ("t,x,y\n", "no data rows"),
        ("t,x,y\n0,0.8,0.1\n0.01,0.8", "truncated: its last row"),
        ("t,x,y\n0,0.8\n1,0.8,0.1\n", "row 1 has 2 values"),
        ("t,a,b\n0,1,2\n", "no column 'x'"),
        ("t,x,y\n0,0.8,zz\n", "not a number"),
        ("1,2,3,4\n", "without a header"),
        ("t,x,y\n1,0.8,0.1\n0,0.8,0.1\n", "strictly increasing"),
        ("x,y\n" + "".join("nan,nan\n" if 1 <= i <= 12 else "0.8,0.1\n" for i in range(15)), "frames 2-13"),
    ],
)
def test_bad_csv(tmp_path, text, match):
    bad = tmp_path / "bad.csv"
    bad.write_text(text)
    with pytest.raises(DataError, match=match):
        read_path_csv(bad)


def test_opensim_reads_the_excerpts_and_writes_trc_pinleg_reads(tmp_path):
    """OpenSim's own TRC reader and writer (opensim 4.6): the shipped TRC loads there, and a TRC written by
    OpenSim loads in pinleg with the same markers, unit, rate, times and positions."""
    import opensim

    for stem in TRIALS:
        table = opensim.TimeSeriesTableVec3(str(DATA / f"{stem}.trc"))
        assert list(table.getColumnLabels()) == list(NAMES) and table.getTableMetaDataAsString("Units") == "mm"
        opensim.TRCFileAdapter().write(table, str(tmp_path / f"{stem}.trc"))
        ours, theirs = read_trc(DATA / f"{stem}.trc"), read_trc(tmp_path / f"{stem}.trc")
        assert theirs.names == ours.names and theirs.unit == "mm" and theirs.rate == ours.rate
        np.testing.assert_allclose(theirs.t, ours.t, atol=1e-9)
        for name in NAMES:
            np.testing.assert_allclose(theirs.marker(name), ours.marker(name), atol=1e-9)
