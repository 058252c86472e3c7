"""Stick figures of the continuous model on matplotlib axes (notebook 07's strips of snapshots).

The live panels and the animation (legs in their identity colours) are in :mod:`bipedlab.widgets.nmpc_panel`.
"""
from __future__ import annotations

import numpy as np

from bipedlab.continuous.numeric import forward_kinematics
from bipedlab.continuous.params import ContinuousParams, continuous_params
from bipedlab.continuous.state import full_state
from bipedlab.viz import LEG_LINESTYLES


def draw(ax, x, params: ContinuousParams | None = None, color: str = "tab:blue", alpha: float = 1.0,
         label: str | None = None):
    """Draw the robot of state ``x`` (length 10 or 12) on matplotlib axes: legs 1 (solid) and 2 (dashed),
    torso, masses."""
    p = continuous_params(params)
    x = full_state(x, p)
    pts = forward_kinematics(x[:5], p, x[10:12])
    for foot, style in zip((pts.foot1, pts.foot2), LEG_LINESTYLES):
        ax.plot([pts.hip[0], foot[0]], [pts.hip[1], foot[1]], style, color=color, alpha=alpha, lw=2)
    ax.plot([pts.hip[0], pts.torso_tip[0]], [pts.hip[1], pts.torso_tip[1]], "-", color=color, alpha=alpha,
            lw=3, label=label)
    masses = np.array([pts.mass1, pts.mass2, pts.mass3])
    ax.plot(masses[:, 0], masses[:, 1], "o", color=color, alpha=alpha, ms=5)


def draw_frames(ax, t, x, params: ContinuousParams | None = None, every: float = 0.1, cmap: str = "viridis"):
    """Snapshots of a run every ``every`` seconds, coloured by time, with the ground line, a colour bar of
    time and a key of the legs' line styles."""
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    from bipedlab.viz import time_colorbar

    p = continuous_params(params)
    t = np.asarray(t)
    idx = np.unique(np.searchsorted(t, np.arange(t[0], t[-1] + 1e-9, every)).clip(0, len(t) - 1))
    colors = plt.get_cmap(cmap)(np.linspace(0, 1, len(idx)))
    for i, col in zip(idx, colors):
        draw(ax, x[i], p, color=col, alpha=0.8)
    ax.axhline(0.0, color="k", lw=1)
    pts = [forward_kinematics(full_state(x[i], p)[:5], p) for i in (idx[0], idx[-1])]
    lo = min(pt.hip[0] for pt in pts) - 0.6
    hi = max(pt.hip[0] for pt in pts) + 0.6
    ax.set_xlim(lo, hi)
    ax.set_ylim(-0.05, 1.0)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    time_colorbar(ax, t[idx[0]], t[idx[-1]], cmap)
    key = [Line2D([], [], color="0.35", ls=style, lw=2, label=f"leg {i + 1}") for i, style in enumerate(LEG_LINESTYLES)]
    ax.legend(handles=key + [Line2D([], [], color="0.35", lw=3, label="torso")], loc="upper right", fontsize=8,
              ncol=3, framealpha=0.9)
