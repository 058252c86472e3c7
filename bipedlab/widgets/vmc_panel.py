"""A live panel for the virtual-oscillator controller (report section 2, eq. 18-27).

:func:`vmc_panel` returns a :class:`VMCPanel`: sliders for the three dampings, the three targets, sigma_swf,
f_lift, the lift trigger and a horizontal push on the hip (0.2 s from the midpoint of step 5 of the
unpushed walk), ``continuous_update=False``. Each release re-simulates the walk on the compiled path and
redraws a stick-figure strip, the hip torques with their saturated stretches shaded, and the VMC metrics.
:func:`vmc_view` is the pure update function (slider values -> figure + text), so tests drive it without a
kernel. A gait that falls is drawn and reported, never raised.
"""
from __future__ import annotations

import html
import time
from dataclasses import dataclass

import ipywidgets as widgets
import numpy as np

from ..analysis import GaitMetrics, analyse
from ..controllers.vmc import VMCOscillators
from ..simulate import COURSE_DQ0, COURSE_Q0, simulate
from ..simulation.inputs import Push
from ..simulation.results import Solution
from ._render import png_bytes as _png
from .gains import draw_strip

SLIDERS = {
    # name: (low, high, step, description)
    "b_h": (20.0, 200.0, 0.5, "b_h [N s/rad]"),
    "b_s": (20.0, 200.0, 0.5, "b_s [N s/rad]"),
    "b_t": (20.0, 200.0, 0.5, "b_t [N s/rad]"),
    "q_target_1": (0.0, 0.6, 0.005, "q_target,1 [rad]"),
    "q_target_2": (-0.6, 0.0, 0.005, "q_target,2 [rad]"),
    "q_target_3": (-0.2, 0.3, 0.005, "q_target,3 [rad]"),
    "sigma_swf": (0.03, 0.4, 0.005, "σ_swf [rad]"),
    "f_lift": (0.0, 200.0, 1.0, "f_lift [N]"),
    "q1_lift_trigger": (-0.5, 0.0, 0.005, "q1,lift [rad]"),
    "push_force": (-300.0, 300.0, 5.0, "push F_x [N]"),
}
PUSH_ONSET = 0.83
"""[s]: about the midpoint of step 5 of the optimised set's walk from the course start."""


@dataclass
class VMCView:
    """One update: the figure, the metrics text, the controller, the walk and its metrics, the latency [s]."""

    figure: object
    text: str
    controller: VMCOscillators | None
    solution: Solution | None
    metrics: GaitMetrics | None
    elapsed: float
    error: str | None = None
    png_bytes: bytes = b""

    def png(self) -> bytes:
        if not self.png_bytes:
            self.png_bytes = _png(self.figure)
        return self.png_bytes


def _figure():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 5.2), dpi=80)
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 1, height_ratios=(1.15, 1.0), left=0.08, right=0.98, bottom=0.1, top=0.94,
                            hspace=0.35)
    return fig, fig.add_subplot(grid[0]), fig.add_subplot(grid[1])


def _draw_torques(ax, solution: Solution, push: Push | None, every: int = 3) -> None:
    """u1, u2 against time (every ``every``-th sample: drawing is what costs), saturated stretches shaded."""
    limit = solution.params.torque_limit
    t, u = solution.t[::every], solution.u[::every]
    for i, color in ((0, "#1f5fa8"), (1, "#d1495b")):
        ax.plot(t, u[:, i], color=color, lw=0.9, label=f"u{i + 1}")
        saturated = np.abs(u[:, i]) >= limit * (1 - 1e-9)
        ax.fill_between(t, -limit, limit, where=saturated, color=color, alpha=0.08, lw=0)
    for sign in (1, -1):
        ax.axhline(sign * limit, color="k", ls="--", lw=0.8)
    if push is not None:
        ax.axvspan(push.start, push.end, color="#f2a541", alpha=0.3, label="push")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("torque [N m]")
    ax.legend(loc="upper right", fontsize=8, ncol=3)


def vmc_view(b_h, b_s, b_t, q_target_1, q_target_2, q_target_3, sigma_swf, f_lift, q1_lift_trigger,
             push_force=0.0, *, num_steps: int = 20, push_onset: float = PUSH_ONSET, params=None) -> VMCView:
    """Slider values -> re-simulated walk from the course start, figure and metrics text."""
    t0 = time.perf_counter()
    fig, ax_strip, ax_u = _figure()
    controller = solution = metrics = error = None
    push = Push((float(push_force), 0.0), push_onset) if push_force else None
    try:
        controller = VMCOscillators(b_h, b_s, b_t, q_target_1, q_target_2, q_target_3, sigma_swf, f_lift,
                                    q1_lift_trigger)
        solution = simulate(COURSE_Q0, COURSE_DQ0, controller, num_steps, params, push=push)
        metrics = analyse(solution)
    except (TypeError, ValueError, ArithmeticError) as exc:
        error = str(exc)
    if solution is not None:
        draw_strip(ax_strip, solution, max_poses=14)
        _draw_torques(ax_u, solution, push)
        title = "fell" if metrics.fell else solution.status.value
        ax_strip.set_title(f"{title}: {metrics.num_steps} impacts, d = {metrics.distance:.2f} m", fontsize=10)
        sat = metrics.saturation_fraction
        text = "\n".join([
            f"{'FELL - ' if metrics.fell else ''}{solution.message}",
            f"velocity d/T {metrics.average_velocity:.3f} m/s, last 10 impacts {metrics.window_velocity(10):.3f} m/s,"
            f" peak hip velocity {metrics.max_velocity:.2f} m/s",
            f"d/impacts {metrics.distance_per_impact:.3f} m, peak step length {metrics.peak_step_length:.3f} m",
            f"mean 1/T {metrics.mean_step_frequency:.1f} Hz, {metrics.impact_rate:.1f} impacts/s",
            f"saturated: u1 {100 * sat[0]:.0f} %, u2 {100 * sat[1]:.0f} % of the samples; effort {metrics.effort:.0f}",
        ])
    else:
        ax_strip.set_title("could not simulate", fontsize=10)
        text = f"could not simulate: {error}"
    png = _png(fig)
    elapsed = time.perf_counter() - t0
    text += f"\nupdate took {1000 * elapsed:.0f} ms"
    return VMCView(fig, text, controller, solution, metrics, elapsed, error, png)


class VMCPanel(widgets.VBox):
    """Sliders + picture + metrics; ``sliders[name]``, ``image``, ``readout``, ``interactive``, ``view``."""

    def __init__(self, start: VMCOscillators | None = None, *, num_steps: int = 20, params=None):
        start = start or VMCOscillators()
        self.num_steps, self.params = num_steps, params
        values = {name: getattr(start, name) for name in VMCOscillators.parameter_names()}
        values["push_force"] = 0.0
        style = {"description_width": "120px"}
        self.sliders = {
            name: widgets.FloatSlider(value=float(np.clip(values[name], lo, hi)), min=lo, max=hi, step=step,
                                      description=label, continuous_update=False, readout_format=".4g",
                                      style=style, layout=widgets.Layout(width="420px"))
            for name, (lo, hi, step, label) in SLIDERS.items()
        }
        self.image = widgets.Image(format="png")
        self.readout = widgets.HTML()
        self.view: VMCView | None = None
        self.interactive = widgets.interactive(self.update, **self.sliders)
        super().__init__([widgets.HBox([widgets.VBox(list(self.sliders.values())), self.readout]), self.image])

    def update(self, **values) -> VMCView:
        view = vmc_view(**values, num_steps=self.num_steps, params=self.params)
        self.image.value = view.png()
        self.readout.value = "<pre style='line-height:1.3'>" + html.escape(view.text) + "</pre>"
        self.view = view
        return view


def vmc_panel(start: VMCOscillators | None = None, *, num_steps: int = 20, params=None) -> VMCPanel:
    """The live VMC panel (see the module docstring); ``start`` sets the slider defaults."""
    return VMCPanel(start, num_steps=num_steps, params=params)


__all__ = ["SLIDERS", "VMCPanel", "VMCView", "vmc_panel", "vmc_view"]
