"""Benchmark of the notebook sliders (issue 10, "sliders that feel live"): one update, kernel side.

An update is timed from the slider's value change to the redrawn figure encoded for the browser:

* **gains panel** (notebook 05): ``panel.sliders["kp1"].value = v`` on a :class:`~bipedlab.widgets.GainPanel`
  — the ``interactive`` callback, a 10-step walk, ``analyse``, the reward, the strip + velocity figure
  drawn on its Agg canvas and encoded as the PNG the ``Image`` widget sends;
* **integrators explorer** (notebook 04): ``explorer.children[0].value = dt`` — three integrators, the
  two-panel figure redrawn and encoded;
* **VMC panel** (notebook 06): ``panel.sliders["push_force"].value = f`` on a
  :class:`~bipedlab.widgets.vmc_panel.VMCPanel` — a 20-step VMC walk with a push, ``analyse``, the strip +
  torques (saturation lines, shaded saturated stretches, push window) figure drawn and encoded;
* **pose panel** (notebook 01, ``continuous_update=True``: one update per drag event):
  ``panel.sliders[0].value = q1`` — kinematics, inverse kinematics read-out, the pose redrawn and encoded.

Each is compared with a **baseline written out below as a fixed reference**: the implementation before
issue 10, which built a new figure and re-plotted every artist on every update (the gains panel: one
``visualize`` per strip pose, ``savefig`` to PNG; the explorer: a new pyplot figure per update shown by the
inline backend, i.e. ``savefig(..., bbox_inches="tight")``; the pose panel: its artists moved, then a full
``print_png``; the VMC panel: a new figure per update, the strip and torques plotted, fully drawn).
Baseline and new updates alternate over the
same slider values in one process, so both see the same machine load. Prints median and p90 [ms] of
the wall-clock time and of the process's CPU time (on a shared machine the wall clock includes waiting for
a core; on a quiet one the two agree, as drawing is single-threaded), the ratio baseline / new of the
medians, and how many of the new updates had to redraw the axes (new limits) instead of blitting.

``--breakdown`` instead times the parts of one update of the gain and VMC panels (the walk, moving the
artists, the blitted draw and the title's share of it, the PNG) and compares the indexed PNG the panels
send with the exact RGBA one (size, encoding time) on the same frames; then the same panels in their
canvas view (:mod:`bipedlab.widgets.canvas_view`: the scene of the moving artists instead of the blitted
draw and the PNG), with the bytes an update sends. The panels are made in their PNG view
(``BIPEDLAB_PANEL_VIEW=png``, unless set) except in that last part.

Run:  python benchmarks/bench_widgets.py [--repeats N] [--breakdown]
"""
from __future__ import annotations

import argparse
import io
import os
import platform
import time

import matplotlib

matplotlib.use("Agg")
os.environ.setdefault("BIPEDLAB_PANEL_VIEW", "png")  # the panels' PNG view (a kernel with a front end: canvas)

import numpy as np  # noqa: E402

import bipedlab  # noqa: E402
from bipedlab import analyse, simulate  # noqa: E402
from bipedlab.course.integrators import METHODS, Oscillator, amplification_matrix, integrate, spectral_radius  # noqa: E402
from bipedlab.three_link.kinematics import forward_kinematics  # noqa: E402
from bipedlab.optimization.pd_objective import GaitObjective, GaitParameters  # noqa: E402
from bipedlab.widgets import gain_panel, integrator_explorer  # noqa: E402

# ------------------------------------------------------------------ baseline: the gains panel before issue 10

_C = {"stance": "#1f5fa8", "swing": "#d1495b", "torso": "#3b3b3b", "mass": "#f2a541", "ground": "#6b5b45"}


def _baseline_pose(ax, q, r0, alpha, params):
    # what viz.visualize drew per pose: ground tick, stance leg, swing leg, torso, the three masses
    pts = forward_kinematics(q, params)
    shift = np.array([r0, 0.0])
    hip = pts.hip + shift
    ax.plot((r0, r0), [0.0, 0.0], color=_C["ground"], lw=1.5, zorder=1)
    kw = dict(lw=1.6, solid_capstyle="round", alpha=alpha, zorder=3)
    for a, b, color in ((shift, hip, _C["stance"]), (hip, pts.swing_foot + shift, _C["swing"]),
                        (hip, pts.torso_tip + shift, _C["torso"])):
        ax.plot([a[0], b[0]], [a[1], b[1]], color=color, **kw)
    masses = np.vstack((pts.stance_mass, pts.swing_mass, pts.torso_mass)) + shift
    ax.plot(*masses.T, "o", color=_C["mass"], mec="k", mew=0.8, ms=7 * np.sqrt(1.6 / 3), alpha=alpha, zorder=4)


def _baseline_strip(ax, solution, max_poses=24):
    n = len(solution.t)
    ends = np.cumsum([len(s.t) for s in solution.steps]) - 1
    picks = set(np.linspace(0, n - 1, max(2, max_poses - len(ends))).astype(int).tolist())
    picks.update(int(e) for e in ends[-max_poses // 2:])
    picks = sorted(picks)
    r0 = solution.r0
    for k, i in enumerate(picks):
        _baseline_pose(ax, solution.q[i], float(r0[i]), 0.25 + 0.75 * (k + 1) / len(picks), solution.params)
    x_max = float(np.max(solution.hip_x)) + 0.6
    x_min = min(0.0, float(np.min(solution.hip_x))) - 0.6
    ax.plot([x_min, x_max], [0, 0], color=_C["ground"], lw=1.2)
    ax.plot(np.unique(r0), np.zeros(len(np.unique(r0))), "^", color=_C["ground"], ms=5)
    ax.set_xlim(x_min, x_max)
    ax.set_ylim(-0.05, 0.95)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")


def _baseline_velocity(ax, solution, metrics, target):
    for step, mean in zip(solution.steps, metrics.step_mean_velocities):
        v = solution.params.l1 * np.cos(step.q[:, 0]) * step.dq[:, 0]
        ax.plot(step.t, v, color=_C["stance"], lw=1.0)
        ax.plot([step.t[0], step.t[-1]], [mean, mean], color="#f2a541", lw=2.0)
        if step.t_impact is not None:
            ax.axvline(step.t_impact, color="0.7", lw=0.6, ls=":")
    ax.plot([], [], color=_C["stance"], lw=1.0, label="hip velocity")
    ax.plot([], [], color="#f2a541", lw=2.0, label="step mean")
    if target is not None:
        ax.axhline(target, color="k", ls="--", lw=0.9, label=f"target {target:g} m/s")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("hip velocity [m/s]")
    ax.legend(loc="upper right", fontsize=8, ncol=3)


def baseline_gain_update(kp1, kd1, kp2, kd2, alpha, dq3_0, target=0.4, num_steps=10) -> bytes:
    """The gains panel's update before issue 10: new figure, re-plot everything, savefig to PNG."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    start = GaitParameters()
    gait = GaitParameters(q0=start.q0, dq0=(start.dq0[0], start.dq0[1], dq3_0), alpha=alpha,
                          kp1=kp1, kd1=kd1, kp2=kp2, kd2=kd2)
    objective = GaitObjective(w1=1.0, target_velocity=target, num_steps=num_steps, on_ground=False)
    fig = Figure(figsize=(9.0, 5.2), dpi=80)
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 1, height_ratios=(1.15, 1.0), left=0.08, right=0.98, bottom=0.1, top=0.94,
                            hspace=0.35)
    ax_strip, ax_v = fig.add_subplot(grid[0]), fig.add_subplot(grid[1])
    q0, dq0 = gait.initial_state()
    solution = simulate(q0, dq0, gait.controller(), num_steps)
    metrics = analyse(solution)
    objective.evaluate_solution(solution)
    _baseline_strip(ax_strip, solution)
    _baseline_velocity(ax_v, solution, metrics, target)
    ax_strip.set_title(f"{solution.status.value}: {metrics.num_steps} steps, d = {metrics.distance:.2f} m", fontsize=10)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    return buffer.getvalue()


# ------------------------------------------------------------------ baseline: the integrators explorer before issue 10

_STYLES = {
    "explicit_euler": dict(color="tab:red", label="explicit Euler (eq. 9)"),
    "semi_implicit_euler": dict(color="tab:blue", label="semi-implicit Euler (eq. 10 variant)"),
    "rk4": dict(color="tab:green", label="RK4 (eq. 12)"),
}


def baseline_integrator_update(dt, d, t_end=5.0) -> bytes:
    """The explorer's update before issue 10: a new pyplot figure, every line re-plotted, shown by the
    inline backend (``savefig`` with ``bbox_inches="tight"``), closed."""
    import matplotlib.pyplot as plt

    base = Oscillator()
    osc = Oscillator(m=base.m, d=d, k=base.k, y0=base.y0, u0=base.u0)
    fig, (ax_t, ax_s) = plt.subplots(1, 2, figsize=(11, 4))
    t_fine = np.linspace(0.0, t_end, 600)
    x_exact = osc.exact(t_fine)
    ax_t.plot(t_fine, x_exact[:, 0], color="k", lw=2.5, alpha=0.35, label="exact")
    ax_s.plot(x_exact[:, 0], x_exact[:, 1], color="k", lw=2.5, alpha=0.35, label="exact")
    for name in METHODS:
        rho = spectral_radius(amplification_matrix(name, osc.A, dt))
        try:
            res = integrate(name, osc.rhs, osc.x0, dt, t_end)
        except ValueError:
            continue
        style = dict(_STYLES[name])
        style["label"] = f"{style['label']}, ρ = {rho:.4f}"
        ax_t.plot(res.t, res.x[:, 0], ".-", ms=3, lw=1, **style)
        ax_s.plot(res.x[:, 0], res.x[:, 1], ".-", ms=3, lw=1, **style)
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
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", bbox_inches="tight")  # what the inline backend does on plt.show()
    plt.close(fig)
    return buffer.getvalue()


# ------------------------------------------------------------------ baseline: the VMC panel before its rewrite

def _baseline_vmc_torques(ax, solution, push, every=3):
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


def baseline_vmc_update(values: dict, push_force: float, num_steps=20, push_onset=0.83) -> bytes:
    """The VMC panel's update before its rewrite: new figure, strip and torques plotted, full draw + PNG."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from bipedlab.controllers.vmc import VMCOscillators
    from bipedlab.simulation.hybrid import COURSE_DQ0, COURSE_Q0
    from bipedlab.simulation.inputs import Push
    from bipedlab.widgets.rendering import png_bytes
    from bipedlab.widgets.gains import draw_strip

    fig = Figure(figsize=(9.0, 5.2), dpi=80)
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 1, height_ratios=(1.15, 1.0), left=0.08, right=0.98, bottom=0.1, top=0.94,
                            hspace=0.35)
    ax_strip, ax_u = fig.add_subplot(grid[0]), fig.add_subplot(grid[1])
    push = Push((float(push_force), 0.0), push_onset) if push_force else None
    solution = simulate(COURSE_Q0, COURSE_DQ0, VMCOscillators(**values), num_steps, push=push)
    metrics = analyse(solution)
    draw_strip(ax_strip, solution, max_poses=14)
    _baseline_vmc_torques(ax_u, solution, push)
    title = "fell" if metrics.fell else solution.status.value
    ax_strip.set_title(f"{title}: {metrics.num_steps} impacts, d = {metrics.distance:.2f} m", fontsize=10)
    return png_bytes(fig)


# ------------------------------------------------------------------ timing

def _stats(times):
    ms = np.array(times) * 1000.0
    return float(np.median(ms)), float(np.percentile(ms, 90))


class _Clock:
    """Wall-clock and CPU time of one update."""

    def __init__(self):
        self.wall, self.cpu = [], []

    def __enter__(self):
        self._w, self._c = time.perf_counter(), time.process_time()

    def __exit__(self, *exc):
        self.wall.append(time.perf_counter() - self._w)
        self.cpu.append(time.process_time() - self._c)


def bench_gains(repeats: int):
    panel = gain_panel(target_velocity=0.4)
    slider = panel.sliders["kp1"]
    values = list(np.linspace(250.0, 650.0, repeats))
    fixed = dict(kd1=77.05, kp2=161.0, kd2=5.0, alpha=0.181514, dq3_0=8.0)
    baseline_gain_update(457.5, **fixed)  # warm up both (numba, fonts)
    slider.value = 460.0
    old, new = _Clock(), _Clock()
    full = panel.figure.blitter.full_draws
    for v in values:
        with old:
            baseline_gain_update(float(v), **fixed)
        before = panel.updates
        with new:
            slider.value = float(v)  # -> interactive -> panel.update -> simulate, analyse, draw, PNG, widgets
        assert panel.updates == before + 1
    return old, new, panel.figure.blitter.full_draws - full


def bench_integrators(repeats: int):
    explorer = integrator_explorer()
    slider = explorer.children[0]
    values = list(np.round(np.linspace(0.02, 1.4, repeats), 2))
    baseline_integrator_update(0.1, 0.0)
    slider.value = 0.11
    old, new = _Clock(), _Clock()
    full = explorer.blitter.full_draws
    for v in values:
        with old:
            baseline_integrator_update(float(v), 0.0)
        with new:
            slider.value = float(v)
    return old, new, explorer.blitter.full_draws - full


def baseline_pose_update(frame, height_line, figure, q) -> bytes:
    """The pose panel's update before issue 10: move the artists, full redraw + matplotlib's PNG writer."""
    from bipedlab.widgets.pose import pose_readout

    readout = pose_readout(q)
    frame.update(q, 0.0)
    foot = readout["swing_foot"]
    height_line.set_data([foot[0], foot[0]], [0.0, foot[1]])
    buffer = io.BytesIO()
    figure.canvas.print_png(buffer)
    return buffer.getvalue()


def bench_pose(repeats: int):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from bipedlab.viz import visualize
    from bipedlab.widgets import pose_panel

    figure = Figure(figsize=(4.2, 3.6), dpi=80)
    FigureCanvasAgg(figure)
    ax = figure.add_subplot(1, 1, 1)
    frame = visualize((0.3, -0.3, 0.1), 0.0, ax=ax)
    (height_line,) = ax.plot([], [], ":", color="0.4", lw=1, label="z_swf")
    ax.set_xlim(-1.0, 1.0)
    ax.set_ylim(-0.55, 0.9)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
    figure.tight_layout()
    panel = pose_panel()
    slider = panel.sliders[0]
    old, new = _Clock(), _Clock()
    full = panel.blitter.full_draws
    for v in np.linspace(-1.0, 1.0, repeats):
        with old:
            baseline_pose_update(frame, height_line, figure, (float(v), -0.3, 0.1))
        with new:
            slider.value = float(v)
    return old, new, panel.blitter.full_draws - full


def bench_vmc(repeats: int):
    from bipedlab.controllers.vmc import VMCOscillators
    from bipedlab.widgets.vmc_panel import vmc_panel

    start = VMCOscillators()
    values = {name: getattr(start, name) for name in VMCOscillators.parameter_names()}
    panel = vmc_panel(start)
    slider = panel.sliders["push_force"]
    baseline_vmc_update(values, 50.0)  # warm up both
    slider.value = 50.0
    old, new = _Clock(), _Clock()
    full = panel.figure.blitter.full_draws
    for i in range(repeats):
        f = 20.0 + 5.0 * (i % 13)  # 20 ... 80 N on the slider's 5 N grid, each differs from the one before
        with old:
            baseline_vmc_update(values, float(f))
        before = panel.updates
        with new:
            slider.value = float(f)  # -> interactive -> panel.update -> simulate, analyse, draw, PNG, widgets
        assert panel.updates == before + 1
    return old, new, panel.figure.blitter.full_draws - full


# ------------------------------------------------------------------ where one update's time goes

class _Parts:
    """Wall-clock and CPU time of named parts of an update, collected by wrapping the functions."""

    def __init__(self):
        self.times: dict[str, _Clock] = {}

    def wrap(self, owner, name: str, label: str) -> None:
        inner = getattr(owner, name)
        clock = self.times.setdefault(label, _Clock())

        def timed(*args, **kwargs):
            with clock:
                return inner(*args, **kwargs)

        setattr(owner, name, timed)


def breakdown(repeats: int) -> None:
    import bipedlab.widgets.gains as gains
    import bipedlab.widgets.vmc_panel as vmc
    from bipedlab.widgets.rendering import Blitter, IndexedPNG, encode_png
    from bipedlab.widgets.vmc_panel import vmc_panel

    panels = {
        "gains panel (kP2 161 ... 167)": (lambda: gain_panel(target_velocity=0.4), "kp2",
                                          [161.0 + i % 7 for i in range(repeats)], gains, gains.GainFigure),
        "VMC panel (b_h 100.0 ... 100.4)": (vmc_panel, "b_h", [100.0 + 0.1 * (i % 5) for i in range(repeats)],
                                           vmc, vmc.VMCFigure),
    }
    for title, (make, name, values, module, figure_class) in panels.items():
        parts = _Parts()
        panel = make()
        originals = [(module, "simulate"), (module, "analyse"), (figure_class, "show"), (Blitter, "draw"),
                     (panel.figure.ax_strip.title, "draw"), (IndexedPNG, "encode")]
        saved = [(owner, attr, getattr(owner, attr)) for owner, attr in originals]
        slider = panel.sliders[name]
        for value in values[:3]:
            slider.value = value + 0.5  # warm: caches, fonts, the background
        for owner, attr, label in zip([o for o, _ in originals], [a for _, a in originals],
                                      ["walk (simulate)", "metrics (analyse)", "move the artists", "blitted draw",
                                       "  of it: text (the title)", "indexed PNG"]):
            parts.wrap(owner, attr, label)
        whole, sizes, exact_sizes, exact = _Clock(), [], [], _Clock()
        full = panel.figure.blitter.full_draws
        try:
            for value in values:
                with whole:
                    slider.value = value
                sizes.append(len(bytes(panel.image.value)))
                with exact:
                    exact_sizes.append(len(encode_png(panel.figure.figure)))
        finally:
            for owner, attr, inner in saved:
                setattr(owner, attr, inner)
            del panel.figure.ax_strip.title.draw  # the instance's wrapper: back to the class's method
        print(f"{title}: {repeats} updates, {panel.figure.blitter.full_draws - full} redrew the axes")
        print(f"  {'part':<34} {'wall median':>11} {'p90':>7}   {'CPU median':>10}")
        for label, clock in list(parts.times.items()) + [("whole update (slider -> widgets)", whole),
                                                        ("(exact RGBA PNG, for comparison)", exact)]:
            (wm, wp), (cm, _) = _stats(clock.wall), _stats(clock.cpu)
            calls = len(clock.wall) / repeats
            note = f"  ({calls:.0f} calls an update)" if calls != 1 else ""
            print(f"  {label:<34} {wm:11.1f} {wp:7.1f}   {cm:10.1f}{note}")
        print(f"  PNG sent: median {np.median(sizes) / 1000:.1f} kB indexed, against {np.median(exact_sizes) / 1000:.1f} kB"
              f" exact RGBA\n")


def canvas_breakdown(repeats: int) -> None:
    """The parts of one update of the gain and VMC panels in their canvas view, and what it sends."""
    import json

    import bipedlab.widgets.canvas_view as canvas_view
    import bipedlab.widgets.gains as gains
    import bipedlab.widgets.vmc_panel as vmc
    from bipedlab.widgets.vmc_panel import vmc_panel

    panels = {
        "gains panel, canvas view (kP2 161 ... 167)": (lambda: gain_panel(target_velocity=0.4), "kp2",
                                                       [161.0 + i % 7 for i in range(repeats)], gains,
                                                       gains.GainFigure),
        "VMC panel, canvas view (b_h 100.0 ... 100.4)": (vmc_panel, "b_h", [100.0 + 0.1 * (i % 5) for i in range(repeats)],
                                                        vmc, vmc.VMCFigure),
    }
    for title, (make, name, values, module, figure_class) in panels.items():
        parts = _Parts()
        panel = make()
        panel.picture = canvas_view.PanelPicture(panel.figure.blitter, view="canvas")
        panel.picture.ready()  # as when the front end has rendered the view
        originals = [(module, "simulate"), (module, "analyse"), (figure_class, "show"), (canvas_view, "scene_of"),
                     (canvas_view.PanelPicture, "send")]
        saved = [(owner, attr, getattr(owner, attr)) for owner, attr in originals]
        slider = panel.sliders[name]
        for value in values[:3]:
            slider.value = value + 0.5  # warm: caches, fonts, the background
        for (owner, attr), label in zip(originals, ["walk (simulate)", "metrics (analyse)", "move the artists",
                                                     "the scene (canvas_view.scene_of)", "to the widgets (send)"]):
            parts.wrap(owner, attr, label)
        whole, coords, ops = _Clock(), [], []
        full = panel.figure.blitter.full_draws
        try:
            for value in values:
                with whole:
                    slider.value = value
                coords.append(len(panel.picture.canvas.coords))
                ops.append(len(json.dumps(panel.picture.canvas.scene)))
        finally:
            for owner, attr, inner in saved:
                setattr(owner, attr, inner)
        print(f"{title}: {repeats} updates, {panel.figure.blitter.full_draws - full} redrew the axes")
        print(f"  {'part':<34} {'wall median':>11} {'p90':>7}   {'CPU median':>10}")
        for label, clock in list(parts.times.items()) + [("whole update (slider -> widgets)", whole)]:
            (wm, wp), (cm, _) = _stats(clock.wall), _stats(clock.cpu)
            print(f"  {label:<34} {wm:11.1f} {wp:7.1f}   {cm:10.1f}")
        print(f"  sent: median {np.median(coords) / 1000:.1f} kB of float32 coordinates and {np.median(ops) / 1000:.1f} kB"
              f" of JSON draw operations (the background PNG, {len(panel.picture.canvas.background) / 1000:.1f} kB, "
              f"only with new limits)\n")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=30, help="updates per panel (default 30)")
    parser.add_argument("--breakdown", action="store_true", help="the parts of one update of the gain and VMC panels")
    args = parser.parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    if args.breakdown:
        print(f"bipedlab {bipedlab.__file__}; matplotlib {matplotlib.__version__}, nproc {os.cpu_count()}, "
              f"load average {load:.2f} at the start\n")
        breakdown(args.repeats)
        canvas_breakdown(args.repeats)
        print(f"load average {os.getloadavg()[0]:.2f} at the end")
        return
    print(f"bipedlab {bipedlab.__file__}; Python {platform.python_version()}, matplotlib {matplotlib.__version__}, "
          f"nproc {os.cpu_count()}, load average {load:.2f} at the start")
    print(f"{args.repeats} updates each, baseline and new alternating; times per update [ms]\n")
    print(f"{'':<50} {'wall median':>11} {'p90':>7} {'ratio':>7}   {'CPU median':>10} {'p90':>7} {'ratio':>7}")
    for name, bench in (("gains panel (10-step walk + strip + velocity)", bench_gains),
                        ("integrators explorer (3 methods, 2 panels)", bench_integrators),
                        ("pose panel (one pose + read-out)", bench_pose),
                        ("VMC panel (20-step walk + strip + torques)", bench_vmc)):
        old, new, full = bench(args.repeats)
        (om, op), (nm, np90) = _stats(old.wall), _stats(new.wall)
        (cm, cp), (dm, dp) = _stats(old.cpu), _stats(new.cpu)
        print(f"{name}")
        print(f"  {'baseline (new figure or full redraw per update)':<48} {om:11.1f} {op:7.1f} {1.0:7.2f}   "
              f"{cm:10.1f} {cp:7.1f} {1.0:7.2f}")
        print(f"  {'new (moving artists blitted, direct PNG)':<48} {nm:11.1f} {np90:7.1f} {om / nm:6.1f}x   "
              f"{dm:10.1f} {dp:7.1f} {cm / dm:6.1f}x")
        print(f"  ({full} of the {args.repeats} new updates redrew the axes: new limits)")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"\nload average {load:.2f} at the end (the machine may be shared; run again on a quiet one)")


if __name__ == "__main__":
    main()
