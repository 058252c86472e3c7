"""Live comparison of the fixed-step integrators on the oscillator test problem (notebook 04).

:func:`plot_methods` is a plain function (usable from tests and scripts); :func:`integrator_explorer` wraps it in
an ``ipywidgets.interactive`` with sliders for the step dt and the damping d.
"""
from __future__ import annotations

import numpy as np

from ..integrators import METHODS, Oscillator, amplification_matrix, integrate, spectral_radius

STYLES = {
    "explicit_euler": dict(color="tab:red", label="explicit Euler (eq. 9)"),
    "semi_implicit_euler": dict(color="tab:blue", label="semi-implicit Euler (eq. 10 variant)"),
    "rk4": dict(color="tab:green", label="RK4 (eq. 12)"),
}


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
    import matplotlib.pyplot as plt

    base = oscillator if oscillator is not None else Oscillator()
    osc = Oscillator(m=base.m, d=d, k=base.k, y0=base.y0, u0=base.u0)
    if ax is None:
        fig, (ax_t, ax_s) = plt.subplots(1, 2, figsize=(11, 4))
    else:
        ax_t, ax_s = ax
        fig = ax_t.figure

    t_fine = np.linspace(0.0, t_end, 600)
    x_exact = osc.exact(t_fine)
    ax_t.plot(t_fine, x_exact[:, 0], color="k", lw=2.5, alpha=0.35, label="exact")
    ax_s.plot(x_exact[:, 0], x_exact[:, 1], color="k", lw=2.5, alpha=0.35, label="exact")

    summary: dict = {"figure": fig}
    for name in METHODS:
        rho = spectral_radius(amplification_matrix(name, osc.A, dt))
        try:
            res = integrate(name, osc.rhs, osc.x0, dt, t_end)
        except ValueError:
            summary[name] = {"spectral_radius": rho, "max_error": float("inf")}
            continue
        err = float(np.max(np.linalg.norm(res.x - osc.exact(res.t), axis=1)))
        summary[name] = {"spectral_radius": rho, "max_error": err}
        style = dict(STYLES[name])
        style["label"] = f"{style['label']}, ρ = {rho:.4f}"
        ax_t.plot(res.t, res.x[:, 0], ".-", ms=3, lw=1, **style)
        ax_s.plot(res.x[:, 0], res.x[:, 1], ".-", ms=3, lw=1, **style)

    # Explicit Euler blows up: keep the exact solution readable rather than autoscaling to the blow-up.
    amp_y = 2.0 * max(np.max(np.abs(x_exact[:, 0])), 1e-12)
    amp_u = 2.0 * max(np.max(np.abs(x_exact[:, 1])), 1e-12)
    ax_t.set_ylim(-amp_y, amp_y)
    ax_s.set_xlim(-amp_y, amp_y)
    ax_s.set_ylim(-amp_u, amp_u)
    ax_t.set(xlabel="t [s]", ylabel="y", title=f"dt = {dt:.3g}, d = {d:.3g}")
    ax_s.set(xlabel="y", ylabel="ẏ", title="state space")
    ax_t.legend(fontsize=7, loc="upper right")
    ax_s.grid(True, alpha=0.3)
    ax_t.grid(True, alpha=0.3)
    return summary


def integrator_explorer(dt: float = 0.1, d: float = 0.0, *, t_end: float = 5.0):
    """An ``ipywidgets.interactive`` with a dt slider (children[0]) and a damping slider (children[1]).

    Moving a slider reruns all three methods and redraws :func:`plot_methods`; ``widget.result`` holds the
    latest summary (without the figure, which is closed after display so figures do not pile up).
    """
    import ipywidgets as widgets
    import matplotlib.pyplot as plt

    def update(dt, d):
        summary = plot_methods(dt, d, t_end=t_end)
        fig = summary.pop("figure")
        plt.show()
        plt.close(fig)
        return summary

    return widgets.interactive(
        update,
        dt=widgets.FloatSlider(value=dt, min=0.01, max=1.5, step=0.01, description="dt", continuous_update=False),
        d=widgets.FloatSlider(value=d, min=0.0, max=6.0, step=0.1, description="damping d", continuous_update=False),
    )
