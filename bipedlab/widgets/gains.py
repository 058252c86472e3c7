"""A live panel for the virtual-constraint controller (report eq. 13): gains, torso lean and start speed.

:func:`gain_panel` returns a :class:`GainPanel`: sliders for kP1, kD1, kP2, kD2, alpha and the initial
torso velocity dq3_0 (``continuous_update=False``: one re-simulation per release), wired with
``ipywidgets.interactive`` to :meth:`GainPanel.update`. Each update re-simulates the walk and redraws

* a stick-figure strip of the walk in the world frame (each step shifted by its stance-foot position r0),
* the forward hip velocity against time with each step's mean and the target velocity,
* the metrics of :func:`bipedlab.analyse` and the reward of report eq. 14, and the update's latency.

Everything shown comes from :func:`gain_view`, a pure function (slider values -> figure + text), so tests
drive it, and the ``interactive`` wiring, without a Jupyter kernel. A gait that falls is drawn and
reported, never raised. The picture is rendered on an Agg canvas and shown as a PNG ``Image`` widget: no
interactive matplotlib backend is needed, and nothing is displayed twice.
"""
from __future__ import annotations

import html
import io
import math
import time
from dataclasses import dataclass

import ipywidgets as widgets
import numpy as np

from ..analysis import GaitMetrics, analyse
from ..kinematics import forward_kinematics
from ..optimize import GaitObjective, GaitParameters
from ..simulate import Solution, simulate

SLIDERS = {
    # name: (low, high, step, description); defaults come from the start GaitParameters
    "kp1": (0.0, 1000.0, 1.0, "kP1 (torso)"),
    "kd1": (0.0, 150.0, 0.5, "kD1 (torso)"),
    "kp2": (0.0, 1000.0, 1.0, "kP2 (swing)"),
    "kd2": (0.0, 50.0, 0.25, "kD2 (swing)"),
    "alpha": (-math.pi / 4, math.pi / 4, 0.005, "α [rad]"),
    "dq3_0": (-10.0, 10.0, 0.1, "dq3(0) [rad/s]"),
}
COLORS = {"stance": "#1f5fa8", "swing": "#d1495b", "torso": "#3b3b3b", "ground": "#6b5b45"}


@dataclass
class GainView:
    """What one update shows: the figure, the metrics text and what they came from.

    ``metrics`` is None when the simulation could not run at all (``error`` says why); ``elapsed`` is the
    wall-clock time of the update (simulate + analyse + draw) [s].
    """

    figure: object
    text: str
    gait: GaitParameters
    solution: Solution | None
    metrics: GaitMetrics | None
    reward: float | None
    elapsed: float
    error: str | None = None
    png_bytes: bytes = b""

    def png(self) -> bytes:
        """The figure as PNG (rendered once, during the update)."""
        if not self.png_bytes:
            self.png_bytes = _png(self.figure)
        return self.png_bytes


def _png(figure) -> bytes:
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    return buffer.getvalue()


def _figure(figsize=(9.0, 5.2), dpi=80):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    # fixed margins: a constrained layout would double the drawing time of every update
    grid = fig.add_gridspec(2, 1, height_ratios=(1.15, 1.0), left=0.08, right=0.98, bottom=0.1, top=0.94,
                            hspace=0.35)
    return fig, fig.add_subplot(grid[0]), fig.add_subplot(grid[1])


def _draw_pose(ax, q, r0, alpha, params=None):
    """One stick figure: stance leg, swing leg, torso (the viz module's picture when it is there)."""
    try:
        from ..viz import visualize
    except ImportError:
        visualize = None
    if visualize is not None:
        try:
            visualize(q, r0, ax=ax, params=params, ground=(r0, r0), limits=False, alpha=alpha, linewidth=1.6)
            return
        except TypeError:  # a viz without these keywords: fall back to our own lines
            pass
    pts = forward_kinematics(q, params)
    shift = np.array([r0, 0.0])
    hip = pts.hip + shift
    for a, b, color in ((shift, hip, COLORS["stance"]), (hip, pts.swing_foot + shift, COLORS["swing"]),
                        (hip, pts.torso_tip + shift, COLORS["torso"])):
        ax.plot([a[0], b[0]], [a[1], b[1]], color=color, lw=1.6, alpha=alpha, solid_capstyle="round")


def draw_strip(ax, solution: Solution, max_poses: int = 24) -> None:
    """A stroboscopic strip of the walk: poses spread over the run plus each pre-impact pose, older ones
    fainter, in the world frame (x = r0 + local x)."""
    n = len(solution.t)
    ends = np.cumsum([len(s.t) for s in solution.steps]) - 1
    picks = set(np.linspace(0, n - 1, max(2, max_poses - len(ends))).astype(int).tolist())
    picks.update(int(e) for e in ends[-max_poses // 2:])
    picks = sorted(picks)
    r0 = solution.r0
    for k, i in enumerate(picks):
        _draw_pose(ax, solution.q[i], float(r0[i]), alpha=0.25 + 0.75 * (k + 1) / len(picks), params=solution.params)
    x_max = float(np.max(solution.hip_x)) + 0.6
    x_min = min(0.0, float(np.min(solution.hip_x))) - 0.6
    ax.plot([x_min, x_max], [0, 0], color=COLORS["ground"], lw=1.2)
    ax.plot(np.unique(r0), np.zeros(len(np.unique(r0))), "^", color=COLORS["ground"], ms=5)
    ax.set_xlim(x_min, x_max)
    ax.set_ylim(-0.05, 0.95)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")


def draw_velocity(ax, solution: Solution, metrics: GaitMetrics, target: float | None = None) -> None:
    """Forward hip velocity l1 cos q1 dq1 against time, each step's mean, the target; impacts dotted."""
    for step, mean in zip(solution.steps, metrics.step_mean_velocities):
        v = solution.params.l1 * np.cos(step.q[:, 0]) * step.dq[:, 0]
        ax.plot(step.t, v, color=COLORS["stance"], lw=1.0)
        ax.plot([step.t[0], step.t[-1]], [mean, mean], color="#f2a541", lw=2.0)
        if step.t_impact is not None:
            ax.axvline(step.t_impact, color="0.7", lw=0.6, ls=":")
    ax.plot([], [], color=COLORS["stance"], lw=1.0, label="hip velocity")
    ax.plot([], [], color="#f2a541", lw=2.0, label="step mean")
    if target is not None:
        ax.axhline(target, color="k", ls="--", lw=0.9, label=f"target {target:g} m/s")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("hip velocity [m/s]")
    ax.legend(loc="upper right", fontsize=8, ncol=3)


def _metrics_text(gait, metrics, reward, solution, elapsed, error) -> str:
    if metrics is None:
        return f"could not simulate: {error}"
    status = solution.status.value if solution is not None else metrics.status.value
    fell = "FELL – " if metrics.fell else ""
    lines = [
        f"{fell}{status}: {metrics.num_steps} steps in {metrics.duration:.2f} s  ({solution.message})",
        f"mean velocity (last step) {metrics.mean_velocity:.3f} m/s,  distance d {metrics.distance:.3f} m",
        f"effort {metrics.effort:.0f},  CoT {metrics.cost_of_transport:.0f}",
        f"reward f (eq. 14) {reward:.4g}",
        f"update took {1000 * elapsed:.0f} ms",
    ]
    return "\n".join(lines)


def gain_view(
    kp1: float, kd1: float, kp2: float, kd2: float, alpha: float, dq3_0: float,
    *,
    start: GaitParameters | None = None,
    num_steps: int = 10,
    objective: GaitObjective | None = None,
    target_velocity: float | None = None,
    params=None,
) -> GainView:
    """Slider values -> re-simulated walk, figure and metrics text (the panel's pure update function).

    The rest of the initial state comes from ``start`` (default: the course start). ``objective``
    (default: tracking ``target_velocity`` with w = (1, 0, 0), or the velocity itself) gives the shown
    reward. Never raises for a bad gait: a fall is drawn, an impossible start is reported in the text.
    """
    t0 = time.perf_counter()
    start = start or GaitParameters()
    gait = GaitParameters(q0=start.q0, dq0=(start.dq0[0], start.dq0[1], dq3_0), alpha=alpha,
                          kp1=kp1, kd1=kd1, kp2=kp2, kd2=kd2)
    if objective is None:
        objective = GaitObjective(w1=1.0, target_velocity=target_velocity or 0.0, num_steps=num_steps,
                                  on_ground=False, params=params)
    fig, ax_strip, ax_v = _figure()
    solution = metrics = reward = error = None
    try:
        q0, dq0 = gait.initial_state()
        solution = simulate(q0, dq0, gait.controller(), num_steps, params)
        metrics = analyse(solution)
        reward = objective.evaluate_solution(solution).value
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        error = str(exc)
    if solution is not None:
        draw_strip(ax_strip, solution)
        draw_velocity(ax_v, solution, metrics, target_velocity)
        title = "fell" if metrics.fell else solution.status.value
        ax_strip.set_title(f"{title}: {metrics.num_steps} steps, d = {metrics.distance:.2f} m", fontsize=10)
    else:
        _draw_pose(ax_strip, np.asarray(gait.q0), 0.0, 1.0, params)
        ax_strip.set_title("could not simulate this start", fontsize=10)
        ax_v.text(0.5, 0.5, error, ha="center", va="center", transform=ax_v.transAxes, wrap=True)
    png = _png(fig)  # rasterise now, so the measured latency includes the drawing
    elapsed = time.perf_counter() - t0
    text = _metrics_text(gait, metrics, reward, solution, elapsed, error)
    return GainView(fig, text, gait, solution, metrics, reward, elapsed, error, png)


class GainPanel(widgets.VBox):
    """Sliders + picture + metrics; ``sliders[name]``, ``image``, ``readout``, ``interactive``, ``view``."""

    def __init__(self, start: GaitParameters | None = None, *, num_steps: int = 10,
                 target_velocity: float | None = None, params=None):
        self.start = start or GaitParameters()
        self.num_steps, self.target_velocity, self.params = num_steps, target_velocity, params
        values = {"kp1": self.start.kp1, "kd1": self.start.kd1, "kp2": self.start.kp2, "kd2": self.start.kd2,
                  "alpha": self.start.alpha, "dq3_0": self.start.dq0[2]}
        style = {"description_width": "110px"}
        self.sliders = {
            name: widgets.FloatSlider(
                value=float(np.clip(values[name], lo, hi)), min=lo, max=hi, step=step, description=label,
                continuous_update=False, readout_format=".3g", style=style,
                layout=widgets.Layout(width="420px"),
            )
            for name, (lo, hi, step, label) in SLIDERS.items()
        }
        self.image = widgets.Image(format="png")
        self.readout = widgets.HTML()
        self.view: GainView | None = None
        self.updates = 0
        # interactive calls update once now and once per released slider
        self.interactive = widgets.interactive(self.update, **self.sliders)
        controls = widgets.VBox(list(self.sliders.values()) + [self.readout])
        super().__init__([widgets.HBox([controls]), self.image])

    def update(self, kp1, kd1, kp2, kd2, alpha, dq3_0) -> GainView:
        """Re-simulate and redraw from slider values; returns (and keeps) the :class:`GainView`."""
        view = gain_view(kp1, kd1, kp2, kd2, alpha, dq3_0, start=self.start, num_steps=self.num_steps,
                         target_velocity=self.target_velocity, params=self.params)
        self.image.value = view.png()
        self.readout.value = "<pre style='line-height:1.3'>" + html.escape(view.text) + "</pre>"
        self.view = view
        self.updates += 1
        return view


def gain_panel(start: GaitParameters | None = None, *, num_steps: int = 10,
               target_velocity: float | None = None, params=None) -> GainPanel:
    """The live gain panel (see the module docstring); ``start`` sets the slider defaults and the rest of
    the initial state (e.g. ``result.best`` of an optimisation)."""
    return GainPanel(start, num_steps=num_steps, target_velocity=target_velocity, params=params)


__all__ = ["SLIDERS", "GainPanel", "GainView", "draw_strip", "draw_velocity", "gain_panel", "gain_view"]
