"""The Figure-6-style picture of a continuity study (paper §3): per episode, the length
over time, and its rates: finite difference, analytic Scholz rate and reference."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .render import _pyplot


def continuity_figure(logs, path, titles=None) -> Path:
    """Write a PNG with one column per episode log; returns its path."""
    plt = _pyplot()
    n = len(logs)
    fig, axes = plt.subplots(2, n, figsize=(4.2 * n, 6.0), squeeze=False, sharex="col")
    for j, log in enumerate(logs):
        s = log.state
        t = s["t"]
        top, bottom = axes[0, j], axes[1, j]
        top.plot(t, s["length"], color="tab:blue", label="mesh length")
        if np.any(np.isfinite(s.get("length_ref", np.array([np.nan])))):
            top.plot(t, s["length_ref"], "--", color="black", label="reference length")
        top.set_ylabel("length (m)")
        top.set_title(titles[j] if titles else Path(log.path).stem, fontsize=9)
        bottom.plot(t[1:] - 0.5 * np.diff(t), s["length_rate_fd"][1:], "o-", ms=3, color="tab:blue",
                    label="finite difference")
        bottom.plot(t, s["length_rate_scholz"], color="tab:orange", label="Scholz rate")
        if np.any(np.isfinite(s.get("length_rate_ref", np.array([np.nan])))):
            bottom.plot(t, s["length_rate_ref"], "--", color="black", label="reference rate")
        bottom.set_xlabel("time (s)")
        bottom.set_ylabel("dL/dt (m/s)")
        if j == 0:
            top.legend(fontsize=8)
            bottom.legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
