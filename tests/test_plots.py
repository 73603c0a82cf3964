"""Figures: each function writes a whole PNG, handles exact answers and infinite comfort, leaves pyplot alone;
titles come from the caller, methods never take the limits' red, every function documents its arguments."""

import sys

import numpy as np
import pytest

from pinleg.viz import plots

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


def _texts(fig):
    return [t.get_text() for ax in fig.axes for t in ax.texts]


def test_infinite_comfort_is_one_mark_per_bar_and_the_paper_rmse_has_no_unit(leg):
    names = ["analytical", "ccd", "lmdls"]
    paper = {"ccd": {"time_s": 0.006, "rmse": 0.098, "comfort_index": "inf"},
             "lmdls": {"time_s": 2.0, "rmse": 0.03, "comfort_index": 1.155}}
    fig = plots.plot_comparison(names, [0.01, 0.02, 0.003], [0.0, 1e-7, 1e-3], [1.2, float("inf"), float("inf")],
                                paper=paper)
    comfort_ax = fig.axes[2]
    marks = [t for t in comfort_ax.texts if plots.INFINITE_MARK in t.get_text()]
    assert [t.get_text() for t in marks] == [plots.INFINITE_MARK] * 3  # ours for ccd and lmdls, the paper's ccd
    xs = sorted(round(t.get_position()[0], 6) for t in marks)
    assert xs == [0.8, 1.2, 1.8]  # each over its own bar (width 0.4 either side of the tick)
    assert not any("inf" in s for s in _texts(fig))
    assert "unit not stated" in fig.axes[1].get_title()
    assert "unit not stated" not in fig.axes[0].get_title()


def test_no_method_shares_the_colour_of_joint_limits_or_comfort_zones(leg, motion):
    from matplotlib.colors import to_rgba

    t, q = motion
    methods = {f"m{k}": q + 0.01 * k for k in range(12)}
    fig = plots.plot_joints_overlay(leg, t, methods)
    ax = fig.axes[0]
    limit = to_rgba(plots.LIMIT_COLOUR)
    limit_lines = [ln for ln in ax.lines if to_rgba(ln.get_color()) == limit]
    assert len(limit_lines) == 2  # the lower and upper limit, and nothing else in their red
    method_lines = [ln for ln in ax.lines if ln.get_label() in methods]
    assert len(method_lines) == len(methods)
    assert all(to_rgba(ln.get_color()) not in (limit, to_rgba(plots.COMFORT_COLOUR)) for ln in method_lines)
    joints = plots.plot_joints(leg, t, q, label="lmdls")
    assert all(to_rgba(ln.get_color()) != limit for a in joints.axes for ln in a.lines)
    assert [ln.get_label() for ln in joints.axes[0].lines] == ["lmdls"]


def test_titles_come_from_the_caller(leg, motion):
    t, q = motion
    pts = leg.fk(leg.random_configurations(200, seed=2))
    figs = {
        "workspace": (plots.plot_workspace(pts, pts[:10]), plots.plot_workspace(pts, pts[:10], title="T")),
        "joints": (plots.plot_joints(leg, t, q), plots.plot_joints(leg, t, q, title="T")),
        "error": (plots.plot_error(t, np.ones_like(t)), plots.plot_error(t, np.ones_like(t), title="T")),
        "comparison": (plots.plot_comparison(["a"], [1.0], [1.0], [1.0]),
                       plots.plot_comparison(["a"], [1.0], [1.0], [1.0], title="T")),
        "overlay": (plots.plot_joints_overlay(leg, t, {"a": q}),
                    plots.plot_joints_overlay(leg, t, {"a": q}, title="T")),
    }

    def title(fig):
        return fig.get_suptitle() or fig.axes[0].get_title()

    for name, (default, given) in figs.items():
        assert title(given) == "T", name
        assert "paper" not in title(default).lower() and "table" not in title(default).lower(), name
    labels = [ln.get_label() for ln in figs["workspace"][0].axes[0].lines]
    assert not any("Table" in s or "paper" in s for s in labels)


def test_every_plotting_function_documents_its_arguments():
    import inspect

    funcs = [f for n, f in vars(plots).items() if inspect.isfunction(f) and not n.startswith("_")
             and f.__module__ == plots.__name__]
    assert {"plot_comparison", "comparison_figure", "plot_joints", "save_png"} <= {f.__name__ for f in funcs}
    for f in funcs:
        doc = inspect.getdoc(f) or ""
        assert len(doc) > 40, f.__name__
        for p in inspect.signature(f).parameters:
            assert p in doc, f"{f.__name__} does not document {p}"
