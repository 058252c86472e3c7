"""Live comparison of the fixed-step integrators on the oscillator test problem (notebook 04).

:func:`plot_methods` is a plain function (usable from tests and scripts); :func:`integrator_explorer` is
a panel with sliders for the step dt and the damping d. The panel's figure and its lines are made once
(:class:`MethodsFigure`); moving a slider only re-integrates, moves the lines (``set_data``) and redraws
the Agg canvas into a PNG ``Image`` widget (``benchmarks/bench_widgets.py`` times it).
"""
from __future__ import annotations

import html

import numpy as np

from bipedlab.course.integrators import METHODS

from bipedlab.course.integrators import Oscillator

from bipedlab.course.integrators import amplification_matrix

from bipedlab.course.integrators import integrate

from bipedlab.course.integrators import spectral_radius
from bipedlab.widgets.rendering import Blitter

STYLES = {
    "explicit_euler": dict(color="tab:red", label="explicit Euler (eq. 9)"),
    "semi_implicit_euler": dict(color="tab:blue", label="semi-implicit Euler (eq. 10 variant)"),
    "rk4": dict(color="tab:green", label="RK4 (eq. 12)"),
}


class MethodsFigure:
    """y(t) and the state-space orbit (report Figure 5) of every method against the exact solution, on
    the axes pair ``(ax_t, ax_s)``; :meth:`update` re-integrates for (dt, d) and moves the lines."""

    def __init__(self, ax_t, ax_s, *, t_end: float = 5.0, oscillator: Oscillator | None = None,
                 rho_in_legend: bool = True):
        self.ax_t, self.ax_s, self.t_end = ax_t, ax_s, float(t_end)
        self.rho_in_legend = rho_in_legend  # False: a fixed legend (a panel shows ρ in its table)
        self.base = oscillator if oscillator is not None else Oscillator()
        self.t_fine = np.linspace(0.0, self.t_end, 600)
        kw = dict(color="k", lw=2.5, alpha=0.35, label="exact")
        (self.exact_t,) = ax_t.plot([], [], **kw)
        (self.exact_s,) = ax_s.plot([], [], **kw)
        self.lines = {}
        for name in METHODS:
            style = STYLES[name]
            self.lines[name] = (ax_t.plot([], [], ".-", ms=3, lw=1, color=style["color"])[0],
                                ax_s.plot([], [], ".-", ms=3, lw=1, color=style["color"])[0])
        ax_t.set(xlabel="t [s]", ylabel="y")
        ax_s.set(xlabel="y", ylabel="ẏ", title="state space")
        ax_t.set_xlim(0.0, self.t_end)
        ax_s.grid(True, alpha=0.3)
        ax_t.grid(True, alpha=0.3)
        if not rho_in_legend:
            for name in METHODS:
                self.lines[name][0].set_label(STYLES[name]["label"])
            self._legend()

    @property
    def artists(self) -> tuple:
        """The artists that change with dt and d."""
        return (self.exact_t, self.exact_s, *(line for pair in self.lines.values() for line in pair),
                self.ax_t.title)

    def _legend(self):
        self.ax_t.legend(handles=[self.exact_t] + [self.lines[n][0] for n in METHODS], fontsize=7,
                         loc="upper right", framealpha=1.0)

    def update(self, dt: float, d: float) -> dict:
        """Re-integrate every method for step dt and damping d; returns
        ``{method: {"spectral_radius": ρ(G(dt)), "max_error": max |x − x_exact|}}`` (``inf`` for a run
        that overflowed)."""
        base = self.base
        osc = Oscillator(m=base.m, d=d, k=base.k, y0=base.y0, u0=base.u0)
        x_exact = osc.exact(self.t_fine)
        self.exact_t.set_data(self.t_fine, x_exact[:, 0])
        self.exact_s.set_data(x_exact[:, 0], x_exact[:, 1])
        summary: dict = {}
        for name in METHODS:
            rho = spectral_radius(amplification_matrix(name, osc.A, dt))
            line_t, line_s = self.lines[name]
            if self.rho_in_legend:
                line_t.set_label(f"{STYLES[name]['label']}, ρ = {rho:.4f}")
            try:
                res = integrate(name, osc.rhs, osc.x0, dt, self.t_end)
            except ValueError:
                summary[name] = {"spectral_radius": rho, "max_error": float("inf")}
                line_t.set_data([], [])
                line_s.set_data([], [])
                continue
            err = float(np.max(np.linalg.norm(res.x - osc.exact(res.t), axis=1)))
            summary[name] = {"spectral_radius": rho, "max_error": err}
            line_t.set_data(res.t, res.x[:, 0])
            line_s.set_data(res.x[:, 0], res.x[:, 1])
        # Explicit Euler blows up: keep the exact solution readable rather than autoscaling to the blow-up.
        amp_y = 2.0 * max(np.max(np.abs(x_exact[:, 0])), 1e-12)
        amp_u = 2.0 * max(np.max(np.abs(x_exact[:, 1])), 1e-12)
        self.ax_t.set_ylim(-amp_y, amp_y)
        self.ax_s.set_xlim(-amp_y, amp_y)
        self.ax_s.set_ylim(-amp_u, amp_u)
        self.ax_t.set_title(f"dt = {dt:.3g}, d = {d:.3g}")
        if self.rho_in_legend:
            self._legend()
        return summary


def plot_methods(dt: float = 0.1, d: float = 0.0, ax=None, *, t_end: float = 5.0, oscillator: Oscillator | None = None):
    """Plot y(t) and the state-space orbit (report Figure 5) of every method against the exact solution.

    Parameters
    ----------
    dt, d : float
        Time step and damping coefficient (the other parameters are those of ``oscillator``, default the
        course exercise m = 1, k = 5, y0 = -5, u0 = 0).
    ax : pair of matplotlib Axes, optional
        (time axes, state-space axes); a new figure with both is created if omitted.

    Returns
    -------
    dict
        ``{"figure": fig, method: {"spectral_radius": ρ(G(dt)), "max_error": max |x − x_exact|}}``; the
        errors are ``inf`` for a run that overflowed.
    """
    if ax is None:
        import matplotlib.pyplot as plt

        fig, (ax_t, ax_s) = plt.subplots(1, 2, figsize=(11, 4))
    else:
        ax_t, ax_s = ax
        fig = ax_t.figure
    summary = MethodsFigure(ax_t, ax_s, t_end=t_end, oscillator=oscillator).update(dt, d)
    return {"figure": fig, **summary}


def _summary_html(summary: dict) -> str:
    rows = "".join(
        f"<tr><td style='padding-right:1em'>{html.escape(STYLES[n]['label'])}</td>"
        f"<td><code>ρ = {s['spectral_radius']:.4f}</code></td>"
        f"<td><code>max error {s['max_error']:.3g}</code></td></tr>"
        for n, s in summary.items())
    return f"<table>{rows}</table>"


def _explorer_class():
    import ipywidgets as widgets

    class IntegratorExplorer(widgets.VBox):
        """dt slider (``children[0]``), damping slider (``children[1]``), picture, table; ``result`` is the
        latest summary; :meth:`update` redraws from the slider values."""

        def __init__(self, dt, d, t_end, dpi):
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self.figure = Figure(figsize=(11, 4), dpi=dpi)
            FigureCanvasAgg(self.figure)
            self.figure.subplots_adjust(left=0.07, right=0.985, bottom=0.13, top=0.92, wspace=0.18)
            ax_t, ax_s = self.figure.subplots(1, 2)
            self.methods = MethodsFigure(ax_t, ax_s, t_end=t_end, rho_in_legend=False)
            self.blitter = Blitter(self.figure, self.methods.artists)
            layout = dict(continuous_update=False, layout=widgets.Layout(width="520px"))
            self.sliders = (
                widgets.FloatSlider(value=dt, min=0.01, max=1.5, step=0.01, description="dt", **layout),
                widgets.FloatSlider(value=d, min=0.0, max=6.0, step=0.1, description="damping d", **layout),
            )
            self.image = widgets.Image(format="png")
            self.table = widgets.HTML()
            self.result: dict = {}
            self.updates = 0
            super().__init__([*self.sliders, self.image, self.table])
            for slider in self.sliders:
                slider.observe(self._on_change, names="value")
            self.update()

        def _on_change(self, change) -> None:
            self.update()

        def update(self) -> dict:
            self.result = self.methods.update(self.sliders[0].value, self.sliders[1].value)
            self.image.value = self.blitter.png()
            self.table.value = _summary_html(self.result)
            self.updates += 1
            return self.result

    return IntegratorExplorer


def integrator_explorer(dt: float = 0.1, d: float = 0.0, *, t_end: float = 5.0, dpi: int = 80):
    """A panel with a dt slider (``children[0]``) and a damping slider (``children[1]``) over the picture
    of :func:`plot_methods` and a table of spectral radii and errors.

    Releasing a slider re-integrates all three methods and redraws; ``panel.result`` holds the latest
    summary (as :func:`plot_methods`, without the figure).
    """
    return _explorer_class()(dt, d, t_end, dpi)
