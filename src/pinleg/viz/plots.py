"""Figures of a solved path and of a comparison of methods (matplotlib, Agg, no pyplot state): the workspace with
the foot path (paper fig. 11), joint angles against time with limits and comfort zones (figs. 52, 303, 18, 20,
21, 26), position error against time (figs. 53, 28, 41, 19, 22, 25) and a comparison of all methods.

Each ``plot_*`` function draws a fresh :class:`matplotlib.figure.Figure` (rendered by the Agg canvas, so it needs
no display and never touches ``pyplot``'s global figures) and returns it; the matching ``*_figure`` function writes
it as a PNG whole or not at all (:func:`save_png`) and returns the path. Titles and labels come from the caller;
the defaults name no particular trajectory. Angles are shown in degrees; everything passed in is SI (m, s, rad).
Joint limits are drawn in :data:`LIMIT_COLOUR`, comfort zones in :data:`COMFORT_COLOUR`; methods take the
colours of :data:`METHOD_COLOURS` in turn, which contains neither.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ..io.atomic import write_atomic
from ..model.leg import Leg

#: Floor for errors on a log axis (m): exact answers (error 0) are drawn there.
ERROR_FLOOR = 1e-16
#: Colour of joint limits (lines and the shading outside the range).
LIMIT_COLOUR = "tab:red"
#: Colour of comfort zones.
COMFORT_COLOUR = "tab:green"
#: Colours of methods, in turn (none is the limits' red or the comfort zones' green).
METHOD_COLOURS = ("tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:gray", "tab:olive",
                  "tab:cyan", "black")
#: Colour of the paper's bars in :func:`plot_comparison`.
PAPER_COLOUR = "tab:orange"
#: Mark of an infinite value (a comfort index with a joint at its limit) above its bar.
INFINITE_MARK = "\u221e"


def _figure(*size) -> Figure:
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def method_colour(k: int) -> str:
    """Colour of the ``k``-th method (0-based) in every figure: :data:`METHOD_COLOURS` in turn."""
    return METHOD_COLOURS[k % len(METHOD_COLOURS)]


def save_png(fig: Figure, path, dpi: int = 120) -> Path:
    """Render ``fig`` with Agg at ``dpi`` dots per inch and write it atomically as a PNG at ``path``; returns
    the path."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return write_atomic(path, buf.getvalue())


def plot_workspace(points: np.ndarray, targets: np.ndarray, title: str = "",
                   path_label: str = "foot path") -> Figure:
    """The leg's workspace and a foot path in the sagittal plane, as a person sees it: forward (y, m) to the
    right, down (x, m) downward, the hip (origin of R0) marked.

    points: (M, 2) tip positions in R0 [m], e.g. :func:`pinleg.sample_workspace`'s (eq. 2), drawn as a grey
    cloud. targets: (N, 2) foot path in R0 [m], drawn as a line with its start and end marked, labelled
    ``path_label``. title: the figure's title (default "Workspace of the leg and the foot path")."""
    fig = _figure(6.5, 6)
    ax = fig.add_subplot()
    ax.scatter(points[:, 1], points[:, 0], s=0.3, c="0.5", alpha=0.5, linewidths=0, rasterized=True,
               label=f"workspace ({len(points):,} samples)")
    ax.plot(targets[:, 1], targets[:, 0], "-", c="tab:red", lw=2.5, label=path_label)
    ax.plot(targets[0, 1], targets[0, 0], "o", c="tab:green", ms=7, label="start")
    ax.plot(targets[-1, 1], targets[-1, 0], "s", c="tab:blue", ms=7, label="end")
    ax.plot(0, 0, "k+", ms=12, mew=2, label="hip (origin of R0)")
    ax.set_xlabel("y, forward (m)")
    ax.set_ylabel("x, down (m)")
    ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8, markerscale=1.5)
    ax.set_title(title or "Workspace of the leg and the foot path")
    return fig


def workspace_figure(points: np.ndarray, targets: np.ndarray, path, title: str = "",
                     path_label: str = "foot path") -> Path:
    """:func:`plot_workspace` (``points`` (M, 2) and ``targets`` (N, 2) in R0 [m], ``title``, ``path_label``)
    written as a PNG at ``path``; returns the path."""
    return save_png(plot_workspace(points, targets, title, path_label), path)


def plot_joints(leg: Leg, t: np.ndarray, q: np.ndarray, title: str = "",
                reached_paper_deg: Sequence[tuple[float, float]] | None = None, label: str = "pinleg") -> Figure:
    """Joint angles [deg] against time [s], one panel per joint: outside the joint range shaded red, the comfort
    zone shaded green, the range reached printed in the corner, and the paper's reached range (dashed) where given.

    leg: the chain (its ``joint_names``, limits and comfort zones, rad). t: (N,) times [s]. q: (N, nq) joint
    angles [rad]. title: the figure's title (default "Joint angles"). reached_paper_deg: one (low, high) pair
    per joint [deg], the range a reference reached, or None. label: the legend's name of the curve."""
    nq = leg.nq
    fig = _figure(7, 2.1 * nq + 0.6)
    axes = fig.subplots(nq, 1, sharex=True, squeeze=False)[:, 0]
    qd = np.degrees(q)
    lo, hi = np.degrees(leg.lower), np.degrees(leg.upper)
    clo, chi = np.degrees(leg.comfort_lower), np.degrees(leg.comfort_upper)
    for i, ax in enumerate(axes):
        span = hi[i] - lo[i]
        ymin = min(lo[i], qd[:, i].min()) - 0.08 * span
        ymax = max(hi[i], qd[:, i].max()) + 0.08 * span
        ax.axhspan(ymin, lo[i], color=LIMIT_COLOUR, alpha=0.12, lw=0)
        ax.axhspan(hi[i], ymax, color=LIMIT_COLOUR, alpha=0.12, lw=0, label="outside the joint range")
        ax.axhspan(clo[i], chi[i], color=COMFORT_COLOUR, alpha=0.15, lw=0, label="comfort zone")
        ax.plot(t, qd[:, i], c=method_colour(0), lw=1.8, label=label)
        if reached_paper_deg is not None:
            a, b = reached_paper_deg[i]
            ax.axhline(a, ls="--", c="k", lw=0.9, label="paper: range reached")
            ax.axhline(b, ls="--", c="k", lw=0.9)
        ax.set_ylim(ymin, ymax)
        ax.set_ylabel(f"{leg.joint_names[i]} (deg)")
        ax.grid(alpha=0.3)
        ax.text(0.99, 0.04, f"reached {qd[:, i].min():.0f} to {qd[:, i].max():.0f} deg", transform=ax.transAxes,
                ha="right", va="bottom", fontsize=8)
    handles, labels = axes[0].get_legend_handles_labels()
    axes[0].legend(handles, labels, fontsize=7, loc="upper left", ncol=2)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(title or "Joint angles")
    return fig


def joints_figure(leg: Leg, t: np.ndarray, q: np.ndarray, path, title: str = "",
                  reached_paper_deg: Sequence[tuple[float, float]] | None = None, label: str = "pinleg") -> Path:
    """:func:`plot_joints` (``leg``, ``t`` (N,) [s], ``q`` (N, nq) [rad], ``title``, ``reached_paper_deg``
    [deg], ``label``) written as a PNG at ``path``; returns the path."""
    return save_png(plot_joints(leg, t, q, title, reached_paper_deg, label), path)


def plot_error(t: np.ndarray, error: np.ndarray, title: str = "", tol: float | None = None) -> Figure:
    """Tip position error |FK(q(t)) - target(t)| [m] against time [s] on a log axis (exact answers drawn at
    :data:`ERROR_FLOOR`), with the RMSE and the maximum in the legend.

    t: (N,) times [s]. error: (N,) distances [m]. title: the figure's title (default "Position error").
    tol: a tolerance [m] drawn as a dotted line, or None."""
    fig = _figure(7, 3.2)
    ax = fig.add_subplot()
    e = np.maximum(np.asarray(error, dtype=float), ERROR_FLOOR)
    rmse = float(np.sqrt(np.mean(np.square(error))))
    ax.semilogy(t, e, c=method_colour(0), lw=1.5, label=f"error (RMSE {rmse:.3g} m, max {np.max(error):.3g} m)")
    if tol is not None:
        ax.axhline(tol, ls=":", c="k", lw=1, label=f"method tolerance {tol:.0e} m")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("position error (m)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title or "Position error")
    return fig


def error_figure(t: np.ndarray, error: np.ndarray, path, title: str = "", tol: float | None = None) -> Path:
    """:func:`plot_error` (``t`` (N,) [s], ``error`` (N,) [m], ``title``, ``tol`` [m]) written as a PNG at
    ``path``; returns the path."""
    return save_png(plot_error(t, error, title, tol), path)


def _values(vs) -> np.ndarray:
    """Floats of ``vs``: None (missing) is NaN; "inf" or math.inf is infinite."""
    return np.array([np.nan if v is None else float(v) for v in vs], dtype=float)


def _bars(ax, x: np.ndarray, values: np.ndarray, width: float, top: float, label: str, **style) -> None:
    """Bars of the finite ``values`` at ``x`` (floored at ERROR_FLOOR for the log axis); an infinite value is a
    faded bar up to ``top`` with one :data:`INFINITE_MARK` centred over it; a missing value (NaN) draws nothing."""
    finite = np.where(np.isfinite(values), np.maximum(values, ERROR_FLOOR), np.nan)
    ax.bar(x, finite, width, label=label, **style)
    inf = np.isinf(values)
    if not inf.any():
        return
    ax.bar(x[inf], np.full(int(inf.sum()), top), width, alpha=0.35, **style)
    colour = style.get("edgecolor") if style.get("color") == "none" else style.get("color")
    for xi in x[inf]:
        ax.text(xi, top, INFINITE_MARK, ha="center", va="bottom", fontsize=12, color=colour)


def _paper_values(paper: Mapping | None, names: list[str], key: str) -> np.ndarray:
    return _values([(paper.get(n) or {}).get(key) if paper else None for n in names])


def plot_comparison(names: Sequence[str], time_s: Sequence[float | None], rmse_m: Sequence[float | None],
                    comfort: Sequence[float | None], paper: Mapping[str, Mapping] | None = None,
                    title: str = "") -> Figure:
    """Three bar panels, one bar per method on log axes: time [s], RMSE [m] and comfort index I_c
    (dimensionless, eq. 55), pinleg's (solid) beside the paper's (hatched) where ``paper`` gives them. An
    infinite value (a joint at its limit, where the log barrier of I_c is infinite) is drawn as one
    :data:`INFINITE_MARK` over its bar; a missing one (None) draws nothing. The paper does not state the unit
    of its RMSE, and the RMSE panel says so.

    names: method names (the x axis). time_s, rmse_m, comfort: one value per name [s, m, -] or None.
    paper: name -> {"time_s", "rmse", "comfort_index"} (numbers, None, or "inf"), or None for no paper bars.
    title: the figure's title (default "IK methods compared")."""
    names = list(names)
    fig = _figure(11, 4.4)
    axes = fig.subplots(1, 3)
    x = np.arange(len(names), dtype=float)
    w = 0.4
    panels = (("time_s", time_s, "time for the path (s)"),
              ("rmse", rmse_m, "RMSE (pinleg: m; paper: unit not stated)"),
              ("comfort_index", comfort, f"comfort index $I_c$ ({INFINITE_MARK}: a joint at its limit)"))
    for ax, (key, ours, label) in zip(axes, panels):
        mine, theirs = _values(ours), _paper_values(paper, names, key)
        finite = np.concatenate([mine[np.isfinite(mine)], theirs[np.isfinite(theirs)]])
        finite = np.maximum(finite, ERROR_FLOOR)
        low, high = (finite.min(), finite.max()) if finite.size else (0.1, 1.0)
        ax.set_yscale("log")
        room = 30 if np.isinf(mine).any() or np.isinf(theirs).any() else 3  # for the infinite marks
        ax.set_ylim(low / 2, high * room)
        _bars(ax, x - w / 2, mine, w, high * 3, "pinleg", color=method_colour(0))
        if paper:
            _bars(ax, x + w / 2, theirs, w, high * 3, "paper", color="none", edgecolor=PAPER_COLOUR, hatch="//")
        ax.set_xticks(x, names, rotation=40, ha="right", fontsize=8)
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3, axis="y", which="both")
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside upper right", ncol=2, fontsize=8)
    fig.suptitle(title or "IK methods compared")
    return fig


def comparison_figure(names: Sequence[str], time_s: Sequence[float | None], rmse_m: Sequence[float | None],
                      comfort: Sequence[float | None], path, paper: Mapping[str, Mapping] | None = None,
                      title: str = "") -> Path:
    """:func:`plot_comparison` (``names``, ``time_s`` [s], ``rmse_m`` [m], ``comfort`` [-], ``paper``,
    ``title``) written as a PNG at ``path``; returns the path."""
    return save_png(plot_comparison(names, time_s, rmse_m, comfort, paper, title), path)


def plot_joints_overlay(leg: Leg, t: np.ndarray, q_by_name: Mapping[str, np.ndarray], title: str = "") -> Figure:
    """Every method's joint angles [deg] against time [s] overlaid, one panel per joint, with the joint limits
    (red lines) and the comfort zone (shaded green); method k has colour :func:`method_colour` (k).

    leg: the chain (its ``joint_names``, limits and comfort zones, rad). t: (N,) times [s].
    q_by_name: method name -> (N, nq) joint angles [rad]. title: the figure's title (default "Joint angles of
    every method")."""
    nq = leg.nq
    fig = _figure(8, 2.2 * nq + 0.8)
    axes = fig.subplots(nq, 1, sharex=True, squeeze=False)[:, 0]
    lo, hi = np.degrees(leg.lower), np.degrees(leg.upper)
    clo, chi = np.degrees(leg.comfort_lower), np.degrees(leg.comfort_upper)
    for i, ax in enumerate(axes):
        ax.axhspan(clo[i], chi[i], color=COMFORT_COLOUR, alpha=0.12, lw=0, label="comfort zone")
        ax.axhline(lo[i], c=LIMIT_COLOUR, lw=0.8, ls="-")
        ax.axhline(hi[i], c=LIMIT_COLOUR, lw=0.8, ls="-", label="joint limits")
        for k, (name, q) in enumerate(q_by_name.items()):
            ax.plot(t, np.degrees(q[:, i]), lw=1.3, c=method_colour(k), label=name)
        ax.set_ylabel(f"{leg.joint_names[i]} (deg)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4, loc="upper left")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(title or "Joint angles of every method")
    return fig


def joints_overlay_figure(leg: Leg, t: np.ndarray, q_by_name: Mapping[str, np.ndarray], path,
                          title: str = "") -> Path:
    """:func:`plot_joints_overlay` (``leg``, ``t`` (N,) [s], ``q_by_name`` name -> (N, nq) [rad], ``title``)
    written as a PNG at ``path``; returns the path."""
    return save_png(plot_joints_overlay(leg, t, q_by_name, title), path)
