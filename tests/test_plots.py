"""Figures: each function writes a whole PNG, handles exact answers and infinite comfort, leaves pyplot alone."""

import sys

import numpy as np
import pytest

from pinleg import plots

PNG = b"\x89PNG\r\n\x1a\n"


def _png(path):
    data = path.read_bytes()
    assert data[:8] == PNG and len(data) > 5000
    return data


@pytest.fixture(scope="module")
def motion(leg):
    t = np.linspace(0, 0.5, 40)
    q = leg.comfort_centre + 0.3 * np.sin(2 * np.pi * t)[:, None] * np.array([1.0, 0.5, -0.4])
    return t, q


def test_workspace_figure(tmp_path, leg):
    q = leg.random_configurations(3000, seed=1)
    targets = np.column_stack([np.linspace(0.8, 0.77, 20), np.linspace(-0.07, 0.48, 20)])
    _png(plots.workspace_figure(leg.fk(q), targets, tmp_path / "w.png"))


def test_joints_and_error_figures(tmp_path, leg, motion):
    t, q = motion
    _png(plots.joints_figure(leg, t, q, tmp_path / "j.png", title="x",
                             reached_paper_deg=((0, 120), (0, 117), (51, 126))))
    _png(plots.joints_figure(leg, t, q, tmp_path / "j2.png"))
    err = np.abs(np.sin(t)) * 1e-6
    err[0] = 0.0  # an exact answer must not break the log axis
    _png(plots.error_figure(t, err, tmp_path / "e.png", tol=1e-9))


def test_comparison_figures_with_infinite_and_missing_values(tmp_path, leg, motion):
    t, q = motion
    names = ["analytical", "ccd", "nn"]
    paper = {"ccd": {"time_s": 0.006, "rmse": 0.098, "comfort_index": "inf"},
             "nn": {"time_s": 0.008, "rmse": 9.7e-7, "comfort_index": 1.0256}}
    _png(plots.comparison_figure(names, [0.01, 0.02, 0.003], [0.0, 1e-7, 1e-3], [1.2, float("inf"), None],
                                 tmp_path / "c.png", paper=paper))
    _png(plots.joints_overlay_figure(leg, t, {n: q + 0.05 * i for i, n in enumerate(names)}, tmp_path / "o.png"))


def test_no_pyplot_figures_left_open(tmp_path, leg, motion):
    t, q = motion
    plots.error_figure(t, np.ones_like(t), tmp_path / "e.png")
    if "matplotlib.pyplot" in sys.modules:
        assert sys.modules["matplotlib.pyplot"].get_fignums() == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e.png"]  # no temporary files left
