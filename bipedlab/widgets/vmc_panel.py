"""A live panel for the virtual-oscillator controller (report section 2, eq. 18-27).

:func:`vmc_panel` returns a :class:`VMCPanel`: sliders for the three dampings, the three targets, sigma_swf,
f_lift, the lift trigger and a horizontal push on the hip (0.2 s from the midpoint of step 5 of the
unpushed walk), each observed by :meth:`VMCPanel.update` with ``continuous_update`` (the picture follows a
dragged handle; ipywidgets keeps at most one value in flight and only the newest waiting, so a drag builds
no backlog: :mod:`bipedlab.widgets.gains`). Each move re-simulates the walk on the compiled path and
redraws a stick-figure strip, the hip torques with the ±limit lines, their saturated stretches shaded and
the push window, and the VMC metrics (strides beside impacts: :attr:`GaitMetrics.strides`). ``rules``
(default the course's) are the hybrid rules of every walk, e.g. ``LEVEL_GROUND_RULES``.
:func:`vmc_view` is the pure update function (slider values -> figure + text), so tests drive it without a
kernel. A gait that falls is drawn and reported, never raised.

Speed: as in the gains panel (:mod:`bipedlab.widgets.gains`), the figure (:class:`VMCFigure`) is made once
with the gains panel's strip (:class:`~bipedlab.widgets.gains.StripArtists`) and a :class:`TorqueArtists`;
an update moves their artists and blits them over the cached axes (:class:`.rendering.Blitter`), with the
axis limits held on a coarse grid, so it costs tens of milliseconds (``benchmarks/bench_widgets.py``), and
sent to the canvas view (:mod:`.canvas_view`) or, where that cannot show, as an indexed PNG
(:class:`.rendering.IndexedPNG`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import ipywidgets as widgets
import numpy as np

from bipedlab.analysis.metrics import GaitMetrics

from bipedlab.analysis.metrics import analyse
from bipedlab.controllers.vmc import VMCOscillators
from bipedlab.simulation.hybrid import COURSE_DQ0
from bipedlab.simulation.hybrid import COURSE_Q0
from bipedlab.simulation.hybrid import simulate
from bipedlab.simulation.inputs import Push
from bipedlab.simulation.results import Solution
from bipedlab.three_link.rules import COURSE_RULES, HybridRules
from bipedlab.viz import COLORS, plural
from bipedlab.widgets.gains import StripArtists
from bipedlab.widgets.canvas_view import PanelPicture
from bipedlab.widgets.rendering import (PANEL_DPI, PANEL_FIGSIZE, Blitter, IndexedPNG, grid_limits,
                                       live_slider, png_bytes, readout_html, set_limits,
                                       two_row_figure)

SLIDERS = {
    # name: (low, high, step, description, read-out format). The steps are fine because the optimised gait
    # is fragile: b_h = 100.75 N s/rad already falls (an arrow key moves one step, PageUp / PageDown five).
    "b_h": (20.0, 200.0, 0.1, "b_h [N s/rad]", ".1f"),
    "b_s": (20.0, 200.0, 0.1, "b_s [N s/rad]", ".1f"),
    "b_t": (20.0, 200.0, 0.1, "b_t [N s/rad]", ".1f"),
    "f_lift": (0.0, 200.0, 0.5, "f_lift [N]", ".1f"),
    "push_force": (-300.0, 300.0, 1.0, "push F_x [N]", ".0f"),
    "q_target_1": (0.0, 0.6, 0.001, "q_target,1 [rad]", ".3f"),
    "q_target_2": (-0.6, 0.0, 0.001, "q_target,2 [rad]", ".3f"),
    "q_target_3": (-0.2, 0.3, 0.001, "q_target,3 [rad]", ".3f"),
    "sigma_swf": (0.03, 0.4, 0.001, "σ_swf [rad]", ".3f"),
    "q1_lift_trigger": (-0.5, 0.0, 0.001, "q1,lift [rad]", ".3f"),
}
SLIDER_COLUMNS = (("b_h", "b_s", "b_t", "f_lift", "push_force"),
                  ("q_target_1", "q_target_2", "q_target_3", "sigma_swf", "q1_lift_trigger"))
"""The two columns of sliders: dampings, lift and push on the left, angles on the right."""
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
            self.png_bytes = png_bytes(self.figure)
        return self.png_bytes


TORQUE_COLORS = (COLORS["stance"], COLORS["swing"])
PUSH_COLOR = COLORS["mass"]
STRIP_POSES = 14


def _runs(mask: np.ndarray) -> np.ndarray:
    """(first, last) index of each run of True in ``mask``, as a (k, 2) array."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return np.column_stack((np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1))


class TorqueArtists:
    """u1, u2 against time on ``ax`` (every ``every``-th sample), their saturated stretches shaded, the
    ±torque-limit lines and the push window; made once and moved by :meth:`update`.

    The y limits hold the torque limit with room above it for the legend, so the torques (clipped at the
    limit) never pass under it; the x limits sit on a 0.5 s grid (sticky in a panel,
    see :func:`.rendering.grid_limits`).
    """

    def __init__(self, ax, *, every: int = 3, sticky: bool = False):
        from matplotlib.collections import PolyCollection
        from matplotlib.lines import Line2D
        from matplotlib.patches import Rectangle

        self.ax, self.every, self.sticky = ax, int(every), sticky
        self._xlim = None
        self._legend_key = None
        self.shading = [PolyCollection([], facecolors=c, alpha=0.08, linewidths=0) for c in TORQUE_COLORS]
        for collection in self.shading:
            ax.add_collection(collection)
        self.push = Rectangle((0.0, 0.0), 0.0, 1.0, transform=ax.get_xaxis_transform(), color=PUSH_COLOR,
                              alpha=0.3, lw=0, label="push", visible=False)
        ax.add_patch(self.push)
        self.torques = [ax.plot([], [], color=c, lw=0.9, label=f"u{i + 1}")[0] for i, c in enumerate(TORQUE_COLORS)]
        self.limits = [Line2D([0.0, 1.0], [0.0, 0.0], color="k", ls="--", lw=0.8, transform=ax.get_yaxis_transform())
                       for _ in (1, -1)]
        for line in self.limits:
            ax.add_line(line)
        self.message = ax.text(0.5, 0.5, "", ha="center", va="center", transform=ax.transAxes, wrap=True)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("torque [N m]")

    @property
    def artists(self) -> tuple:
        """The artists that move with the walk."""
        return (*self.shading, self.push, *self.torques, *self.limits, self.message)

    def update(self, solution: Solution, push: Push | None, push_reached: bool = True) -> None:
        """Draw the walk's torques; ``push_reached`` False keys the push window as never applied."""
        limit = float(solution.params.torque_limit)
        t, u = solution.t[:: self.every], solution.u[:: self.every]
        for i, (line, shade) in enumerate(zip(self.torques, self.shading)):
            line.set_data(t, u[:, i])
            runs = _runs(np.abs(u[:, i]) >= limit * (1 - 1e-9))
            shade.set_verts([[(t[a], -limit), (t[b], -limit), (t[b], limit), (t[a], limit)] for a, b in runs])
        for sign, line in zip((1, -1), self.limits):
            line.set_ydata([sign * limit, sign * limit])
        if push is not None:
            self.push.set_x(push.start)
            self.push.set_width(push.end - push.start)
        self.push.set_visible(push is not None)
        self.message.set_text("")
        self._xlim = grid_limits(self._xlim, float(solution.t[0]), float(solution.t[-1]), 0.5, self.sticky)
        set_limits(self.ax, self._xlim, (-1.15 * limit, 1.6 * limit))  # room above the limit for the legend
        key = (push is not None, push_reached, limit)
        if key != self._legend_key:  # a new legend (and a redrawn background) only when its entries change
            self.limits[0].set_label(f"±{limit:g} N m (saturation)")
            self.push.set_label("push" if push_reached else "push (not reached)")
            handles = [*self.torques, self.limits[0]] + ([self.push] if push is not None else [])
            self.ax.legend(handles=handles, loc="upper right", fontsize=7, ncol=4, framealpha=1.0,
                           borderaxespad=0.3)
            self._legend_key = key

    def clear(self, message: str = "") -> None:
        for line in self.torques:
            line.set_data([], [])
        for shade in self.shading:
            shade.set_verts([])
        self.push.set_visible(False)
        self.message.set_text(message)


class VMCFigure:
    """The panel's figure (strip above, torques below) on its own Agg canvas, made once; :meth:`show` and
    :meth:`show_error` move its artists, :meth:`png` blits them over the cached axes (``rendering.Blitter``)."""

    def __init__(self, figsize=PANEL_FIGSIZE, dpi=PANEL_DPI):
        self.figure, self.ax_strip, self.ax_torque = two_row_figure(figsize, dpi)
        self.strip = StripArtists(self.ax_strip, max_poses=STRIP_POSES, sticky=True)
        self.torques = TorqueArtists(self.ax_torque, sticky=True)
        self.blitter = Blitter(self.figure, self.strip.artists + self.torques.artists + (self.ax_strip.title,),
                               encoder=IndexedPNG())

    def show(self, solution: Solution, metrics: GaitMetrics, push: Push | None) -> None:
        self.strip.update(solution)
        missed = missed_push(solution, metrics, push)
        self.torques.update(solution, push, push_reached=missed is None)
        title = "fell" if metrics.fell else solution.status.value
        self.ax_strip.set_title(f"{title}: {plural(metrics.num_steps, 'impact')}, d = {metrics.distance:.2f} m"
                                + ("" if missed is None else f"; {missed}"), fontsize=10)

    def show_error(self, error: str) -> None:
        self.strip.clear()
        self.torques.clear(error)
        self.ax_strip.set_title("could not simulate", fontsize=10)

    def png(self) -> bytes:
        return self.blitter.png()


def missed_push(solution: Solution, metrics: GaitMetrics, push: Push | None) -> str | None:
    """Why ``push`` never acted on the walk (it fell or ended before the push's onset), or None when it did
    (or there is no push): a push slider that changes nothing must say so."""
    if push is None or float(solution.t[-1]) > push.start:
        return None
    ended = "fell" if metrics.fell else "stopped"
    return f"no push: the walker {ended} at t = {float(solution.t[-1]):.2f} s, before the push at {push.start:.2f} s"


def _text(solution: Solution, metrics: GaitMetrics, push: Push | None) -> str:
    # short lines: the read-out sits below the sliders and never wraps (see rendering.readout_html)
    sat = metrics.saturation_fraction
    lines = [f"{'FELL - ' if metrics.fell else ''}{solution.message}"]
    missed = missed_push(solution, metrics, push)
    if missed is not None:
        lines.append(missed)
    return "\n".join(lines + [
        f"velocity d/T {metrics.average_velocity:.3f} m/s, last 10 impacts {metrics.window_velocity(10):.3f} m/s",
        f"peak hip velocity {metrics.max_velocity:.2f} m/s, peak step length {metrics.peak_step_length:.3f} m",
        f"d/impacts {metrics.distance_per_impact:.3f} m, mean 1/T {metrics.mean_step_frequency:.1f} Hz, "
        f"{metrics.impact_rate:.1f} impacts/s",
        f"{plural(metrics.strides.num_strides, 'stride')} of {plural(metrics.num_steps, 'impact')} "
        f"({plural(metrics.strides.num_scuffs, 'scuff')}, {metrics.strides.num_backward} backward)",
        f"saturated: u1 {100 * sat[0]:.0f} %, u2 {100 * sat[1]:.0f} % of the samples; effort {metrics.effort:.0f}",
    ])


def vmc_view(b_h, b_s, b_t, q_target_1, q_target_2, q_target_3, sigma_swf, f_lift, q1_lift_trigger,
             push_force=0.0, *, num_steps: int = 20, push_onset: float = PUSH_ONSET, params=None,
             figure: VMCFigure | None = None, rules: HybridRules = COURSE_RULES,
             picture: PanelPicture | None = None) -> VMCView:
    """Slider values -> re-simulated walk from the course start under ``rules``, figure and metrics text.

    ``figure``: the :class:`VMCFigure` to redraw (the panel passes its own; default a new one); ``picture``
    its :class:`.canvas_view.PanelPicture` (the panel's: it rasterises for the view in use; default the PNG).
    """
    t0 = time.perf_counter()
    figure = figure if figure is not None else VMCFigure()
    controller = solution = metrics = error = None
    push = Push((float(push_force), 0.0), push_onset) if push_force else None
    try:
        controller = VMCOscillators(b_h, b_s, b_t, q_target_1, q_target_2, q_target_3, sigma_swf, f_lift,
                                    q1_lift_trigger)
        solution = simulate(COURSE_Q0, COURSE_DQ0, controller, num_steps, params, push=push, rules=rules)
        metrics = analyse(solution)
    except (TypeError, ValueError, ArithmeticError) as exc:
        error = str(exc)
        solution = metrics = None
    if solution is not None:
        figure.show(solution, metrics, push)
        text = _text(solution, metrics, push)
    else:
        figure.show_error(error)
        text = f"could not simulate: {error}"
    png = figure.png() if picture is None else picture.render()  # now: the latency includes the drawing
    elapsed = time.perf_counter() - t0
    text += f"\nupdate took {1000 * elapsed:.0f} ms"
    return VMCView(figure.figure, text, controller, solution, metrics, elapsed, error, png)


class VMCPanel(widgets.VBox):
    """Sliders + picture + metrics; ``sliders[name]``, ``image``, ``readout``, ``view``, ``updates``."""

    def __init__(self, start: VMCOscillators | None = None, *, num_steps: int = 20, params=None,
                 rules: HybridRules = COURSE_RULES):
        start = start or VMCOscillators()
        self.num_steps, self.params, self.rules = num_steps, params, rules
        values = {name: getattr(start, name) for name in VMCOscillators.parameter_names()}
        values["push_force"] = 0.0
        style = {"description_width": "110px"}
        self.sliders = {
            name: live_slider(value=float(np.clip(values[name], lo, hi)), min=lo, max=hi, step=step,
                                      description=label, continuous_update=True, readout_format=form,
                                      style=style, layout=widgets.Layout(width="100%"))
            for name, (lo, hi, step, label, form) in SLIDERS.items()
        }
        self.figure = VMCFigure()
        self.picture = PanelPicture(self.figure.blitter)  # the PNG, and the canvas view where it can be shown
        self.image = self.picture.image
        self.readout = self.picture.readout  # shown in the PNG view; the canvas view shows its own
        self.view: VMCView | None = None
        self.updates = 0
        for slider in self.sliders.values():  # observed directly (why not ``interactive``: gains.py)
            slider.observe(self._on_slider, names="value")
        self.update(**self.values())  # the first picture
        # two columns of sliders (one when the notebook is narrower than two), the read-out below them:
        # beside them it squeezed the sliders' read-outs and wrapped inside its numbers (JupyterLab at
        # 1280 px with the file browser open)
        columns = [widgets.VBox([self.sliders[name] for name in column], layout=widgets.Layout(width="100%"))
                   for column in SLIDER_COLUMNS]
        grid = widgets.GridBox(columns, layout=widgets.Layout(
            grid_template_columns="repeat(auto-fit, minmax(380px, 1fr))", grid_gap="0px 12px", width="100%"))
        super().__init__([grid, self.readout, *self.picture.widgets])

    def values(self) -> dict[str, float]:
        """The sliders' values by name (the keyword arguments of :meth:`update`)."""
        return {name: slider.value for name, slider in self.sliders.items()}

    def _on_slider(self, _change) -> None:
        self.update(**self.values())

    def update(self, **values) -> VMCView:
        view = vmc_view(**values, num_steps=self.num_steps, params=self.params, figure=self.figure,
                        rules=self.rules, picture=self.picture)
        self.picture.send(readout_html(view.text))
        self.view = view
        self.updates += 1
        return view


def vmc_panel(start: VMCOscillators | None = None, *, num_steps: int = 20, params=None,
              rules: HybridRules = COURSE_RULES) -> VMCPanel:
    """The live VMC panel (see the module docstring); ``start`` sets the slider defaults, ``rules`` the
    hybrid rules of its walks (the course's by default)."""
    return VMCPanel(start, num_steps=num_steps, params=params, rules=rules)


__all__ = ["SLIDERS", "TorqueArtists", "VMCFigure", "VMCPanel", "VMCView", "vmc_panel", "vmc_view",
           "SLIDER_COLUMNS", "missed_push"]
