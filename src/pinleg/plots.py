"""Figures of the paper's comparison (matplotlib, Agg, no pyplot state): the workspace with the trajectory
(paper fig. 11), joint angles against time with limits and comfort zones (figs. 52, 303, 18, 20, 21, 26),
position error against time (figs. 53, 28, 41, 19, 22, 25) and a comparison of all methods.

Each function draws on a fresh :class:`matplotlib.figure.Figure` (rendered by the Agg canvas, so it needs no
display and never touches ``pyplot``'s global figures) and writes a PNG whole or not at all. Angles are shown in
degrees; everything passed in is SI (m, s, rad).
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from ._io import write_atomic
from .leg import Leg

#: Floor for errors on a log axis (m): exact answers (error 0) are drawn there.
ERROR_FLOOR = 1e-16
_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:gray",
            "tab:olive", "tab:cyan")


def _figure(*size) -> Figure:
    fig = Figure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_png(fig: Figure, path, dpi: int = 120) -> Path:
    """Render ``fig`` with Agg and write it atomically as PNG."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return write_atomic(path, buf.getvalue())


def workspace_figure(points: np.ndarray, targets: np.ndarray, path, title: str | None = None) -> Path:
    """Monte Carlo workspace (eq. 2; ``points`` (M, 2) tip positions, m) with the foot path ``targets`` (N, 2).

    Drawn in the sagittal plane as a person sees it: forward (y) to the right, down (x) downward."""
    fig = _figure(6.5, 6)
    ax = fig.add_subplot()
    ax.scatter(points[:, 1], points[:, 0], s=0.3, c="0.5", alpha=0.5, linewidths=0, rasterized=True,
               label=f"workspace ({len(points):,} samples)")
    ax.plot(targets[:, 1], targets[:, 0], "-", c="tab:red", lw=2.5, label="trajectory (Table 3)")
    ax.plot(targets[0, 1], targets[0, 0], "o", c="tab:green", ms=7, label="start (push-off)")
    ax.plot(targets[-1, 1], targets[-1, 0], "s", c="tab:blue", ms=7, label="end (heel strike)")
    ax.plot(0, 0, "k+", ms=12, mew=2, label="hip (origin of R0)")
    ax.set_xlabel("y, forward (m)")
    ax.set_ylabel("x, down (m)")
    ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8, markerscale=1.5)
    ax.set_title(title or "Workspace of the leg and the foot trajectory (paper fig. 11)")
    return save_png(fig, path)


def joints_figure(leg: Leg, t: np.ndarray, q: np.ndarray, path, title: str = "",
                  reached_paper_deg=None) -> Path:
    """Joint angles (deg) against time, one panel per joint: the joint range (outside it shaded red), the
    comfort zone (shaded green), our range reached, and the paper's reached range (dashed) where given."""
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
        ax.axhspan(ymin, lo[i], color="tab:red", alpha=0.12, lw=0)
        ax.axhspan(hi[i], ymax, color="tab:red", alpha=0.12, lw=0, label="outside the joint range")
        ax.axhspan(clo[i], chi[i], color="tab:green", alpha=0.15, lw=0, label="comfort zone")
        ax.plot(t, qd[:, i], c=_COLOURS[i % len(_COLOURS)], lw=1.8, label="pinleg")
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
    return save_png(fig, path)


def error_figure(t: np.ndarray, error: np.ndarray, path, title: str = "", tol: float | None = None) -> Path:
    """Tip position error |FK(q(t)) - target(t)| (m) against time, on a log axis (zeros drawn at
    ``ERROR_FLOOR``), with the RMSE and maximum in the legend."""
    fig = _figure(7, 3.2)
    ax = fig.add_subplot()
    e = np.maximum(np.asarray(error, dtype=float), ERROR_FLOOR)
    rmse = float(np.sqrt(np.mean(np.square(error))))
    ax.semilogy(t, e, c="tab:blue", lw=1.5, label=f"error (RMSE {rmse:.3g} m, max {np.max(error):.3g} m)")
    if tol is not None:
        ax.axhline(tol, ls=":", c="k", lw=1, label=f"method tolerance {tol:.0e} m")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("position error (m)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title or "Position error")
    return save_png(fig, path)


def comparison_figure(names, time_s, rmse_m, comfort, path, paper=None) -> Path:
    """Bars per method: trajectory time (s), RMSE (m) and comfort index, ours beside the paper's (hatched)
    where ``paper`` maps a name to ``{"time_s", "rmse", "comfort_index"}``; infinite comfort is marked."""
    names = list(names)
    fig = _figure(11, 4.2)
    axes = fig.subplots(1, 3)
    x = np.arange(len(names))
    w = 0.4
    series = (("time_s", time_s, "time for the trajectory (s)", True),
              ("rmse", rmse_m, "RMSE (m)", True), ("comfort_index", comfort, "comfort index $I_c$ (log)", True))
    for ax, (key, ours, label, log) in zip(axes, series):
        ours = np.array([np.nan if v is None else float(v) for v in ours])
        finite = np.where(np.isfinite(ours), ours, np.nan)
        if log:
            finite = np.maximum(finite, ERROR_FLOOR)
        ax.bar(x - w / 2, finite, w, label="pinleg", color="tab:blue")
        top = np.nanmax(finite) if np.any(np.isfinite(finite)) else 1.0
        for i, v in enumerate(ours):
            if math.isinf(v):
                ax.text(x[i] - w / 2, top, "inf", ha="center", va="bottom", fontsize=8, color="tab:blue")
        if paper:
            pv = []
            for n in names:
                p = (paper.get(n) or {}).get(key)
                pv.append(np.nan if p is None or isinstance(p, str) else float(p))
            pv = np.array(pv)
            ax.bar(x + w / 2, pv, w, label="paper", color="none", edgecolor="tab:orange", hatch="//")
            for i, n in enumerate(names):
                p = (paper.get(n) or {}).get(key)
                if isinstance(p, str):
                    ax.text(x[i] + w / 2, top, p, ha="center", va="bottom", fontsize=8, color="tab:orange")
        if log:
            ax.set_yscale("log")
        ax.set_xticks(x, names, rotation=40, ha="right", fontsize=8)
        ax.set_title(label, fontsize=10)
        ax.grid(alpha=0.3, axis="y", which="both")
    axes[0].legend(fontsize=8)
    fig.suptitle("IK methods on the paper trajectory: pinleg and the paper's Table 5")
    return save_png(fig, path)


def joints_overlay_figure(leg: Leg, t: np.ndarray, q_by_name: dict, path) -> Path:
    """All methods' joint angles (deg) overlaid, one panel per joint, with the limits and comfort zones."""
    nq = leg.nq
    fig = _figure(8, 2.2 * nq + 0.8)
    axes = fig.subplots(nq, 1, sharex=True, squeeze=False)[:, 0]
    lo, hi = np.degrees(leg.lower), np.degrees(leg.upper)
    clo, chi = np.degrees(leg.comfort_lower), np.degrees(leg.comfort_upper)
    for i, ax in enumerate(axes):
        ax.axhspan(clo[i], chi[i], color="tab:green", alpha=0.12, lw=0, label="comfort zone")
        ax.axhline(lo[i], c="tab:red", lw=0.8, ls="-")
        ax.axhline(hi[i], c="tab:red", lw=0.8, ls="-", label="joint limits")
        for k, (name, q) in enumerate(q_by_name.items()):
            ax.plot(t, np.degrees(q[:, i]), lw=1.3, c=_COLOURS[k % len(_COLOURS)], label=name)
        ax.set_ylabel(f"{leg.joint_names[i]} (deg)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=4, loc="upper left")
    axes[-1].set_xlabel("t (s)")
    fig.suptitle("Joint angles of every method on the paper trajectory")
    return save_png(fig, path)
