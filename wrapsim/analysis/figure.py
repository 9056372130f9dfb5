"""Figures of episode logs (matplotlib, the ``plot`` extra): per episode, the length over time
(mesh and reference) and its rates (finite difference, analytic Scholz rate, reference rate);
the Figure-6-style picture of a continuity study (paper §3) and ``wrapsim plot``."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np



def _pyplot():
    """matplotlib.pyplot on the Agg backend, or an ImportError naming the ``plot`` extra."""
    try:
        import matplotlib  # lazy: matplotlib is the optional [plot] extra

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt  # lazy: as above
    except ImportError as err:  # depends on the installation
        raise ImportError("figures need matplotlib: pip install 'wrapsim[plot]'") from err
    return plt


METHOD_NAMES = {"linear": "paper (linear)", "hermite": "wrapsim (gradient-corrected)"}


def episode_title(log) -> str:
    """Surface, motion and method of a log, from its metadata."""
    meta = log.metadata or {}
    surface = (meta.get("surface") or {}).get("name") or Path(log.path).stem
    motion = meta.get("motion") or {}
    kind = motion.get("kind") or "agent"
    moving = motion.get("moving")
    solver = meta.get("solver") or {}
    if solver.get("kind") == "analytic":
        method = "analytic (Scholz)"
    else:
        method = METHOD_NAMES.get(solver.get("length_interpolation"), solver.get("length_interpolation") or "mesh")
    what = f"{kind} motion" + (f" of the {moving}" if moving and moving != "origin" else "")
    return f"{surface}: {what}, {method}"


def _finite(x) -> bool:
    return x is not None and np.any(np.isfinite(np.asarray(x, float)))


def _min_span(ax, arrays, rel: float = 0.02, floor: float = 1e-6) -> None:
    """Widen the y limits to at least ``rel`` of the largest magnitude: differences far below that
    (round-off, micrometres per second) are drawn as the agreement they are."""
    values = np.concatenate([np.asarray(a, float).ravel() for a in arrays if a is not None])
    values = values[np.isfinite(values)]
    if not len(values):
        return
    lo, hi = float(values.min()), float(values.max())
    need = max(rel * float(np.abs(values).max()), floor)
    if hi - lo < need:
        mid = 0.5 * (lo + hi)
        ax.set_ylim(mid - 0.6 * need, mid + 0.6 * need)


def continuity_figure(logs, path, titles=None) -> Path:
    """Write :func:`episode_figure` as a PNG; returns its path."""
    plt = _pyplot()
    fig = episode_figure(logs, titles)
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def episode_figure(logs, titles=None):
    """A matplotlib figure with one column per episode log (length on top, rates below).

    Titles name the surface, motion and method (:func:`episode_title`)
    unless given, wrapped to the column's width; axes never use an offset,
    and a y range is at least 2 % of the values, so a 5 µm/s difference does
    not look like a disagreement.
    """
    plt = _pyplot()
    n = len(logs)
    width = 4.6
    fig, axes = plt.subplots(2, n, figsize=(width * n, 6.4), squeeze=False, sharex="col", layout="constrained")
    for j, log in enumerate(logs):
        s = log.state
        t = np.asarray(s["t"], float)
        top, bottom = axes[0, j], axes[1, j]
        top.plot(t, s["length"], color="tab:blue", label="mesh length")
        if _finite(s.get("length_ref")):
            top.plot(t, s["length_ref"], "--", color="black", label="reference length")
        top.set_ylabel("length L (m)")
        title = titles[j] if titles else episode_title(log)
        top.set_title("\n".join(textwrap.wrap(title, 38)), fontsize=9)
        if len(t) > 1:
            bottom.plot(t[1:] - 0.5 * np.diff(t), np.asarray(s["length_rate_fd"], float)[1:], "o-", ms=3,
                        color="tab:blue", label="finite difference (mid-step)")
        bottom.plot(t, s["length_rate_scholz"], color="tab:orange", label="Scholz rate")
        if _finite(s.get("length_rate_ref")):
            bottom.plot(t, s["length_rate_ref"], "--", color="black", label="reference rate")
        bottom.set_xlabel("time t (s)")
        bottom.set_ylabel("dL/dt (m/s)")
        _min_span(top, [s["length"], s.get("length_ref")])
        _min_span(bottom, [s["length_rate_fd"], s["length_rate_scholz"], s.get("length_rate_ref")])
        for ax in (top, bottom):
            ax.ticklabel_format(axis="y", useOffset=False, style="plain")
            ax.grid(alpha=0.3)
        if j == 0:
            top.legend(fontsize=8)
            bottom.legend(fontsize=8)
    return fig
