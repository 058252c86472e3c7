"""Live panels and the animation of notebook 07 (the continuous model with soft contact, and its NMPC).

* :func:`drop_panel`: sliders for the contact constants k, d_x, d_z of eq. 49 and the drop height; each
  release re-simulates the passive drop of Figure 18 with CVODES (about 60 ms) and redraws the foot heights,
  the slip and the normal forces, with the report's claim checked (:func:`drop_view` is the pure update).
* :func:`gallery_panel`: a slider over closed-loop NMPC runs computed beforehand (one per velocity target,
  :func:`bipedlab.controllers.nmpc.velocity_sweep`): a stick-figure strip and the foot heights with the touchdowns
  (:func:`gallery_view` is the pure update). A run is drawn, never re-solved, so the slider is instant.
* :func:`animate_run`: a matplotlib animation of a run (an NMPC closed loop or a simulation of the
  continuous model) that follows the hip, with the legs coloured by identity (leg 1 / leg 2, as in
  :mod:`bipedlab.viz`) and a marker on every loaded (stance) foot; ``to_jshtml()`` plays it in a notebook.
  With ``contact_forces=True`` (:func:`animate_contact` for a run) it draws the ground forces as arrows and
  the friction cone (:class:`bipedlab.continuous.drawing.ContactArtists`; the static strip of the same
  picture is :func:`bipedlab.continuous.drawing.contact_strip`).

As in the other panels (:mod:`bipedlab.widgets.rendering`), each figure is made once on an Agg canvas; an
update moves its artists and blits them over the cached axes, and the picture is sent as a PNG.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import ipywidgets as widgets
import numpy as np

from bipedlab.continuous.drawing import FORCE_SCALE, FORCE_STYLES, ContactArtists, run_samples
from bipedlab.continuous.numeric import forward_kinematics
from bipedlab.continuous.params import DEFAULT_CONTINUOUS_PARAMS, ContinuousParams, continuous_params
from bipedlab.continuous.plant import ContinuousSolution, simulate_continuous, standing_state
from bipedlab.continuous.state import NX
from bipedlab.continuous.touchdown import loaded_feet
from bipedlab.validation import boolean
from bipedlab.viz import (COLORS, LEG_COLORS, LEG_LINESTYLES, LEG_NAMES, animation_canvas, animation_player_html,
                          plural)
from bipedlab.widgets.rendering import (PANEL_DPI, PANEL_FIGSIZE, Blitter,
                                       panel_image, readout_html, two_row_figure)

DROP_SLIDERS = {
    # name: (log10 low, log10 high, log10 step, description): log sliders, the constants span decades
    "k": (1.0, 3.5, 0.05, "k [N/m]"),
    "d_x": (2.0, 5.0, 0.05, "d_x [N s/m]"),
    "d_z": (3.0, 6.0, 0.05, "d_z [N s/m]"),
}
HEIGHT_SLIDER = (0.0, 0.05, 0.005, "drop height [m]")
DROP_DURATION = 0.5
"""[s] simulated per update (the drop of notebook 07)."""
DROP_LEGS = 0.2
"""[rad] leg angles of the dropped robot (+-, as in notebook 07)."""


# ------------------------------------------------------------------------------------------- the robot
class RobotArtists:
    """The continuous-model robot on ``ax``: legs 1 and 2 in their identity colours, torso, masses, a
    triangle on each loaded foot (filled in the leg's colour), the ground line; made once, moved by
    :meth:`update`."""

    def __init__(self, ax, params: ContinuousParams, *, linewidth: float = 2.5):
        self.ax, self.params = ax, params
        self.legs = [ax.plot([], [], color=c, ls=style, lw=linewidth, solid_capstyle="round", label=n)[0]
                     for c, style, n in zip(LEG_COLORS, LEG_LINESTYLES, LEG_NAMES)]
        self.torso = ax.plot([], [], color=COLORS["torso"], lw=linewidth + 0.5, label="torso")[0]
        self.masses = ax.plot([], [], "o", color=COLORS["mass"], mec="k", mew=0.8, ms=6, zorder=4)[0]
        self.feet = [ax.plot([], [], "^", ms=9, mfc=c, mec="k", mew=0.8, zorder=5)[0] for c in LEG_COLORS]

    @property
    def artists(self) -> tuple:
        return (*self.legs, self.torso, self.masses, *self.feet)

    def update(self, x: np.ndarray, loaded=(False, False)) -> None:
        pts = forward_kinematics(x[:5], self.params, x[10:12])
        for line, foot in zip(self.legs, (pts.foot1, pts.foot2)):
            line.set_data([pts.hip[0], foot[0]], [pts.hip[1], foot[1]])
        self.torso.set_data([pts.hip[0], pts.torso_tip[0]], [pts.hip[1], pts.torso_tip[1]])
        masses = np.array([pts.mass1, pts.mass2, pts.mass3])
        self.masses.set_data(masses[:, 0], masses[:, 1])
        for marker, foot, down in zip(self.feet, (pts.foot1, pts.foot2), loaded):
            marker.set_data([foot[0]], [max(foot[1], 0.0)])
            marker.set_visible(bool(down))


# ------------------------------------------------------------------------------------------ animation
@dataclass
class RunAnimation:
    """A run's animation: ``animation`` (matplotlib ``FuncAnimation``), the figure, the sample indices
    drawn (one per frame), the frame interval [ms] and the simulated time shown [s]."""

    animation: object
    figure: object
    frame_indices: np.ndarray
    interval_ms: float
    simulated_time: float
    contact: ContactArtists | None = None
    """The force arrows and cones (with ``contact_forces=True``), else None."""

    @property
    def num_frames(self) -> int:
        return len(self.frame_indices)

    def to_jshtml(self) -> str:
        """HTML + JavaScript player (what JupyterLab shows inline), with alt text (:attr:`alt_text`)."""
        return animation_player_html(self.animation, 1000.0 / self.interval_ms, self.alt_text)

    @property
    def alt_text(self) -> str:
        """What the animation shows, in words (the player's alt text, for readers who do not see it)."""
        alt = (f"Animation of the continuous-model robot walking, {self.simulated_time:.2f} s in {self.num_frames} "
               f"frames: {LEG_NAMES[0]} solid blue, {LEG_NAMES[1]} dashed vermillion, the torso grey.")
        if self.contact is not None:
            c = self.contact
            cone = ("no friction cone (the floor has no Coulomb limit)" if c.friction_coefficient is None else
                    f"the friction cone of mu = {c.friction_coefficient:g} as two dotted rays from each loaded foot")
            kinds = ("no_cone",) if c.friction_coefficient is None else ("inside", "at_edge", "outside")
            styles = "; ".join(f"{FORCE_STYLES[kind][3]}: {FORCE_STYLES[kind][2]}" for kind in kinds)
            alt += (f" The ground force on each loaded foot is an arrow, {1000 * c.force_scale:g} mm per N "
                    f"({styles}); {cone}.")
        return alt

    def _repr_html_(self) -> str:
        return self.to_jshtml()


def animate_run(t, x, forces, params: ContinuousParams | None = None, *, fps: float = 20.0,
                speed: float = 1.0, duration: float | None = None, window: float | None = None, touchdowns=(),
                title: str = "", figsize=None, dpi: int = 72, contact_forces: bool = False,
                force_scale: float = FORCE_SCALE, friction_coefficient: float | None = None) -> RunAnimation:
    """Animate samples ``t`` [s], ``x`` (n, 12) and ground ``forces`` (n, 2, 2) [N] of the continuous model.

    ``fps`` frames per second of playback, ``speed`` simulated seconds per second of playback (1: real
    time), ``duration`` [s] the simulated time shown (default all), ``window`` [m] the width of the view,
    which follows the hip (default: what the axes show at equal scales). ``touchdowns`` ((time, foot, x),
    as in ``ClosedLoopResult``) are drawn as footprints once they have happened. A foot's triangle shows
    while it is loaded (:func:`bipedlab.continuous.touchdown.loaded_feet`: the stance feet). ``figsize``
    defaults to (7, 2.9) inches, (7, 3.5) with the contact forces (room for their legend).

    ``contact_forces``: also draw each loaded foot's ground force as an arrow of ``force_scale`` [m per N],
    with a scale bar, and the floor's friction cone (:class:`bipedlab.continuous.drawing.ContactArtists`: mu
    from ``params.coulomb_limit``, or ``friction_coefficient`` to compare with; the arrow's style says whether
    the force is inside the cone, at its edge or outside it). :func:`animate_contact` does this for a run.
    """
    from matplotlib.animation import FuncAnimation
    from matplotlib.figure import Figure

    p = continuous_params(params)
    t, x, forces = np.asarray(t, float), np.asarray(x, float), np.asarray(forces, float)
    if x.ndim != 2 or x.shape[1] != NX or len(t) != len(x) or forces.shape != (len(t), 2, 2):
        raise ValueError(f"t, x, forces must have shapes (n,), (n, {NX}), (n, 2, 2); got {t.shape}, "
                         f"{x.shape}, {forces.shape}")
    for name, value in (("fps", fps), ("speed", speed), ("window", 1.0 if window is None else window)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive number, got {value!r}")
    contact_forces = boolean(contact_forces, "contact_forces")
    if figsize is None:
        figsize = (7.0, 3.5) if contact_forces else (7.0, 2.9)
    end = t[-1] if duration is None else min(t[-1], t[0] + float(duration))
    frame_times = np.arange(t[0], end + 1e-9, speed / fps)
    idx = np.clip(np.searchsorted(t, frame_times), 0, len(t) - 1)
    loaded = loaded_feet(forces, p)
    hip = np.array([forward_kinematics(xk[:5], p).hip[0] for xk in x[idx]])

    figure = Figure(figsize=figsize, dpi=dpi)
    animation_canvas()(figure)
    box = (0.08, 0.3, 0.9, 0.62) if contact_forces else (0.08, 0.17, 0.9, 0.72)
    ax = figure.add_axes(box)
    if window is None:
        window = 1.05 * (box[2] * figsize[0]) / (box[3] * figsize[1])
    ax.axhline(0.0, color=COLORS["ground"], lw=1.5, zorder=1)
    ax.set(xlabel="x [m]", ylabel="z [m]", ylim=(-0.05, 1.0), aspect="equal")
    robot = RobotArtists(ax, p)
    prints = [ax.plot([], [], "|", color=c, ms=10, mew=2, zorder=2)[0] for c in LEG_COLORS]
    clock = ax.text(0.01, 0.95, "", transform=ax.transAxes, va="top", fontsize=9)
    ax.legend(handles=robot.legs + [robot.torso], loc="upper right", fontsize=7, ncol=3, framealpha=1.0)
    contact = None
    if contact_forces:
        contact = ContactArtists(ax, p, force_scale=force_scale, friction_coefficient=friction_coefficient)
        figure.legend(handles=contact.legend_handles(), loc="lower center", ncol=2, fontsize=7, frameon=False)
    if title:
        ax.set_title(title, fontsize=10)
    td = np.array([(a, f, xf) for a, f, xf in touchdowns], dtype=float).reshape(-1, 3)

    def update(i):
        k = idx[i]
        robot.update(x[k], loaded[k])
        if contact is not None:
            contact.update(x[k], forces[k])
        for foot, line in enumerate(prints):
            seen = td[(td[:, 0] <= t[k]) & (td[:, 1] == foot)]
            line.set_data(seen[:, 2], np.zeros(len(seen)))
        ax.set_xlim(hip[i] - 0.45 * window, hip[i] + 0.55 * window)
        clock.set_text(f"t = {t[k]:.2f} s")
        return (*robot.artists, *prints, clock, *(contact.artists if contact is not None else ()))

    update(0)
    interval = 1000.0 / fps
    animation = FuncAnimation(figure, update, frames=len(idx), interval=interval, blit=False)
    return RunAnimation(animation, figure, idx, interval, float(t[idx[-1]] - t[0]), contact)


def animate_contact(run, **options) -> RunAnimation:
    """:func:`animate_run` of a closed-loop run (a ``ClosedLoopResult``) or a ``ContinuousSolution`` with
    its contact forces and the friction cone (``contact_forces=True``) and its touchdowns; ``options`` go to
    :func:`animate_run` (``force_scale``, ``friction_coefficient``, ``duration``, ``title``, ...)."""
    samples = run_samples(run)
    options.setdefault("touchdowns", samples.touchdowns)
    options.setdefault("contact_forces", True)
    return animate_run(samples.t, samples.x, samples.forces, samples.params, **options)


# ---------------------------------------------------------------------------------------- drop panel
@dataclass(frozen=True)
class DropMetrics:
    """The report's claim on the passive drop (Figure 18): ``lowest`` foot height [m] (negative: sunk),
    ``slip`` the largest horizontal travel of a foot after its first contact [m], ``rebound`` the largest
    rise of a foot after its first contact [m] (a bounce or an oscillation), ``peak_force`` [N]."""

    lowest: float
    slip: float
    rebound: float
    peak_force: float

    @property
    def claim_holds(self) -> bool:
        """"Feet don't slip and don't go through the ground ... no oscillation", read as: sunk less than
        5 mm, slid less than 1 cm (the passive robot folds slowly, its feet creep apart), rebound < 1 mm."""
        return self.lowest > -0.005 and self.slip < 0.01 and self.rebound < 0.001


def drop_metrics(solution: ContinuousSolution) -> DropMetrics:
    """:class:`DropMetrics` of a passive drop."""
    P = solution.points()
    forces = solution.forces()
    loaded = loaded_feet(forces, solution.params)
    lowest, slip, rebound = math.inf, 0.0, 0.0
    for i, name in enumerate(("foot1", "foot2")):
        z, xf = P[name][:, 1], P[name][:, 0]
        lowest = min(lowest, float(z.min()))
        if loaded[:, i].any():
            k = int(np.argmax(loaded[:, i]))
            slip = max(slip, float(np.ptp(xf[k:])))
            rebound = max(rebound, float(np.max(z[k:] - np.minimum.accumulate(z[k:]))))
    return DropMetrics(lowest, slip, rebound, float(forces[:, :, 1].max()))


@dataclass
class DropView:
    """One update of the drop panel: the figure, the text, the parameters, the run and its metrics, the
    latency [s], an error message (None when it ran) and the PNG."""

    figure: object
    text: str
    params: ContinuousParams | None
    solution: ContinuousSolution | None
    metrics: DropMetrics | None
    elapsed: float
    error: str | None = None
    png_bytes: bytes = b""

    def png(self) -> bytes:
        return self.png_bytes


class DropFigure:
    """Foot heights and slip (top) and the normal forces (bottom), with fixed limits (one background)."""

    def __init__(self, figsize=PANEL_FIGSIZE, dpi=PANEL_DPI):
        self.figure, self.ax_z, self.ax_f = two_row_figure(figsize, dpi)
        weight = DEFAULT_CONTINUOUS_PARAMS.weight
        self.heights = [self.ax_z.plot([], [], color=c, lw=1.4, label=f"{n} z")[0]
                        for c, n in zip(LEG_COLORS, LEG_NAMES)]
        self.slip = self.ax_z.plot([], [], color=LEG_COLORS[0], lw=1.0, ls="--", label="leg 1 foot x slip")[0]
        self.ax_z.axhline(0.0, color=COLORS["ground"], lw=1)
        self.ax_z.set(xlim=(0, DROP_DURATION), ylim=(-20, 55), ylabel="foot z, slip x [mm]")
        self.ax_z.legend(loc="upper right", fontsize=7, ncol=3, framealpha=1.0)
        self.forces = [self.ax_f.plot([], [], color=c, lw=1.2, label=f"f_z on the {n} foot")[0]
                       for c, n in zip(LEG_COLORS, LEG_NAMES)]
        self.ax_f.axhline(weight / 2, color="k", ls=":", lw=0.8, label="half the weight")
        self.min_force_top = 1.6 * weight  # [N]: room for the legend above the standing forces
        self.ax_f.set(xlim=(0, DROP_DURATION), ylim=(-20, self.min_force_top), xlabel="t [s]",
                      ylabel="normal force f_z [N]")
        self.ax_f.legend(loc="upper right", fontsize=7, ncol=3, framealpha=1.0)
        self.message = self.ax_f.text(0.5, 0.5, "", ha="center", va="center", transform=self.ax_f.transAxes)
        self.blitter = Blitter(self.figure, (*self.heights, self.slip, *self.forces, self.message,
                                             self.ax_z.title))

    def show(self, solution: ContinuousSolution, metrics: DropMetrics) -> None:
        P, F = solution.points(), solution.forces()
        for i, name in enumerate(("foot1", "foot2")):
            self.heights[i].set_data(solution.t, 1000 * np.clip(P[name][:, 1], -1, 1))
            self.forces[i].set_data(solution.t, np.clip(F[:, i, 1], -1e4, 1e4))
        self.slip.set_data(solution.t, 1000 * np.clip(P["foot1"][:, 0] - P["foot1"][0, 0], -1, 1))
        # the force axis holds the peak (a stiff contact peaks at about 1.2 kN from 2 cm), on a 250 N grid so
        # that nearby drops share the axes (no redrawn background); above it, room for the legend
        top = max(self.min_force_top, 250.0 * math.ceil(1.35 * metrics.peak_force / 250.0))
        self.ax_f.set_ylim(-0.04 * top, top)
        self.message.set_text("")
        verdict = "claim holds" if metrics.claim_holds else "claim fails"
        self.ax_z.set_title(f"passive drop: lowest foot {1000 * metrics.lowest:.1f} mm, slip "
                            f"{1000 * metrics.slip:.1f} mm, rebound {1000 * metrics.rebound:.2f} mm ({verdict})",
                            fontsize=10)

    def show_error(self, error: str) -> None:
        for line in (*self.heights, self.slip, *self.forces):
            line.set_data([], [])
        self.message.set_text(error)
        self.ax_z.set_title("could not simulate", fontsize=10)

    def png(self) -> bytes:
        return self.blitter.png()


def drop_view(k: float, d_x: float, d_z: float, height: float = 0.02, *, figure: DropFigure | None = None,
              params: ContinuousParams | None = None) -> DropView:
    """Contact constants (eq. 49: k [N/m], d_x, d_z [N s/m]) and drop height [m] -> the passive drop of
    the robot (legs at +-DROP_LEGS, no torque) over DROP_DURATION, simulated with CVODES, drawn and checked.
    A bad value is reported in the view (``error``), never raised."""
    t0 = time.perf_counter()
    figure = figure if figure is not None else DropFigure()
    base = continuous_params(params)
    p = solution = metrics = error = None
    try:
        if not (isinstance(height, (int, float)) and math.isfinite(height) and 0 <= height <= 0.5):
            raise ValueError(f"height must be in [0, 0.5] m, got {height!r}")
        p = base.replace(k=float(k), d_x=float(d_x), d_z=float(d_z))
        x0 = standing_state(p, q_legs=DROP_LEGS, settle=False)
        x0[1] += height
        solution = simulate_continuous(x0, None, DROP_DURATION, p)
        if solution.status != "completed":  # the integrator failed: its reason, not a partial drop
            raise ArithmeticError(solution.message)
        metrics = drop_metrics(solution)
    except (TypeError, ValueError, ArithmeticError, RuntimeError) as exc:
        error, solution, metrics = str(exc).splitlines()[0][:200], None, None
    if solution is not None:
        figure.show(solution, metrics)
        text = (f"k = {p.k:.4g} N/m, d_x = {p.d_x:.4g} N s/m, d_z = {p.d_z:.4g} N s/m, drop from "
                f"{1000 * height:.0f} mm\nlowest foot {1000 * metrics.lowest:.2f} mm, "
                f"slip {1000 * metrics.slip:.2f} mm,"
                f" rebound {1000 * metrics.rebound:.3f} mm, peak normal force {metrics.peak_force:.0f} N\n"
                f"report's claim (sinks < 5 mm, slips < 1 cm, no rebound > 1 mm): "
                f"{'holds' if metrics.claim_holds else 'FAILS'}")
    else:
        figure.show_error(error)
        text = f"could not simulate: {error}"
    png = figure.png()
    elapsed = time.perf_counter() - t0
    text += f"\nupdate took {1000 * elapsed:.0f} ms"
    return DropView(figure.figure, text, p, solution, metrics, elapsed, error, png)


class DropPanel(widgets.VBox):
    """Log sliders for k, d_x, d_z, a drop-height slider, the picture and the text; ``sliders[name]``,
    ``image``, ``readout``, ``view``."""

    def __init__(self, params: ContinuousParams | None = None):
        self.params = continuous_params(params)
        style = {"description_width": "110px"}
        layout = widgets.Layout(width="420px")
        # no read-out on the log sliders: its box is too narrow for "3.16e+4" (seen in JupyterLab); the text
        # beside the sliders gives each value
        self.sliders = {
            name: widgets.FloatLogSlider(value=getattr(self.params, name), base=10, min=lo, max=hi, step=step,
                                         description=label, continuous_update=False, readout=False,
                                         style=style, layout=layout)
            for name, (lo, hi, step, label) in DROP_SLIDERS.items()
        }
        lo, hi, step, label = HEIGHT_SLIDER
        self.sliders["height"] = widgets.FloatSlider(value=0.02, min=lo, max=hi, step=step, description=label,
                                                     continuous_update=False, readout_format=".3f", style=style,
                                                     layout=layout)
        self.figure = DropFigure()
        self.image = panel_image(self.figure.figure)
        self.readout = widgets.HTML()
        self.view: DropView | None = None
        self.interactive = widgets.interactive(self.update, **self.sliders)
        # the read-out below the sliders: beside them its long lines squeezed the sliders (seen in JupyterLab)
        super().__init__([widgets.VBox(list(self.sliders.values())), self.readout, self.image])

    def update(self, **values) -> DropView:
        view = drop_view(**values, figure=self.figure, params=self.params)
        self.image.value = view.png()
        self.readout.value = readout_html(view.text)
        self.view = view
        return view


def drop_panel(params: ContinuousParams | None = None) -> DropPanel:
    """The live passive-drop panel (see the module docstring); ``params`` gives the other constants."""
    return DropPanel(params)


# ------------------------------------------------------------------------------------- gallery panel
STRIP_POSES = 16


class GalleryFigure:
    """A stick-figure strip of a run (top) and the foot heights with the touchdowns (bottom)."""

    def __init__(self, figsize=PANEL_FIGSIZE, dpi=PANEL_DPI):
        from matplotlib.collections import LineCollection

        self.figure, self.ax_strip, self.ax_feet = two_row_figure(figsize, dpi)
        self.legs = [LineCollection([], colors=c, linestyles=style, linewidths=1.4, alpha=0.85)
                     for c, style in zip(LEG_COLORS, LEG_LINESTYLES)]
        self.torso = LineCollection([], colors=COLORS["torso"], linewidths=1.6, alpha=0.85)
        for collection in (*self.legs, self.torso):
            self.ax_strip.add_collection(collection)
        self.ax_strip.axhline(0.0, color=COLORS["ground"], lw=1.2)
        self.ax_strip.set(ylim=(-0.05, 1.0), ylabel="z [m]")
        self.heights = [self.ax_feet.plot([], [], color=c, lw=1.1, label=f"{n} foot z")[0]
                        for c, n in zip(LEG_COLORS, LEG_NAMES)]
        self.marks = [self.ax_feet.plot([], [], "^", color=c, mec="k", mew=0.5, ms=6, ls="",
                                        label=f"{n} touchdown")[0]
                      for c, n in zip(LEG_COLORS, LEG_NAMES)]
        self.ax_feet.set(ylim=(-10, 70), xlabel="t [s]", ylabel="foot height z [mm]")
        self.ax_feet.legend(loc="upper right", fontsize=7, ncol=4, framealpha=1.0)
        self._limits = None
        self.blitter = Blitter(self.figure, (*self.legs, self.torso, *self.heights, *self.marks,
                                             self.ax_strip.title))

    def show(self, result) -> None:
        P = result.points()
        poses = min(STRIP_POSES, int(math.ceil(result.t[-1] / 0.2)) + 1)  # at most one pose per 0.2 s
        idx = np.unique(np.linspace(0, len(result.t) - 1, poses).round().astype(int))
        hip, feet = P["hip"][idx], (P["foot1"][idx], P["foot2"][idx])
        for leg, foot in zip(self.legs, feet):
            leg.set_segments([np.array([h, f]) for h, f in zip(hip, foot)])
        self.torso.set_segments([np.array([h, s]) for h, s in zip(hip, P["torso_tip"][idx])])
        for i, name in enumerate(("foot1", "foot2")):
            self.heights[i].set_data(result.t, 1000 * np.clip(P[name][:, 1], -1, 1))
            td = [(a, 0.0) for a, f, _ in result.touchdowns if f == i]
            self.marks[i].set_data([a for a, _ in td], [-5.0] * len(td))
        lo = min(hip[:, 0].min(), feet[0][:, 0].min(), feet[1][:, 0].min()) - 0.2
        hi = max(hip[:, 0].max(), feet[0][:, 0].max(), feet[1][:, 0].max()) + 0.2
        box = self.ax_strip.get_position()
        width, height = self.figure.get_size_inches()
        span = max(hi - lo, 1.05 * (box.width * width) / (box.height * height))  # 1 m is 1 m, if it fits
        left = math.floor(2 * ((lo + hi) / 2 - span / 2)) / 2
        limits = (left, left + math.ceil(2 * span) / 2, math.ceil(result.t[-1] - 1e-6))
        if limits != self._limits:  # the axes (and the cached background) change only on a coarse grid
            self.ax_strip.set_xlim(limits[0], limits[1])
            self.ax_feet.set_xlim(0.0, max(limits[2], 0.1))
            self._limits = limits
        fate = f"fell at {result.fall_time:.2f} s" if result.fell else "no fall"
        self.ax_strip.set_title(f"{plural(result.steps, 'forward step')} in {result.t[-1]:.1f} s, {fate}, mean speed "
                                f"{result.mean_speed:.2f} m/s", fontsize=10)

    def png(self) -> bytes:
        return self.blitter.png()


@dataclass
class GalleryView:
    figure: object
    text: str
    result: object
    elapsed: float
    png_bytes: bytes = b""

    def png(self) -> bytes:
        return self.png_bytes


def run_summary(result) -> str:
    """The figures of a closed-loop run that notebook 07 reports (steps, fall, speed, flight, solves)."""
    return (f"{plural(result.steps, 'forward step')}, {'FELL at %.2f s' % result.fall_time if result.fell else 'no fall'}"
            f" in {result.t[-1]:.2f} s; mean speed {result.mean_speed:.2f} m/s; flight fraction "
            f"{result.flight_fraction:.2f}; torque saturated in {100 * result.saturation:.0f} % of the solves\n"
            f"solves: {len(result.solve_times)}, converged {100 * result.convergence_rate:.0f} %, median "
            f"{1000 * np.median(result.solve_times):.0f} ms (p90 {1000 * np.percentile(result.solve_times, 90):.0f}"
            f" ms), loop {result.loop_factor:.2f}x real time, whole call {result.wall_clock_factor:.2f}x")


def gallery_view(result, *, figure: GalleryFigure | None = None) -> GalleryView:
    """A precomputed closed-loop run -> the gallery figure and its summary."""
    t0 = time.perf_counter()
    figure = figure if figure is not None else GalleryFigure()
    figure.show(result)
    png = figure.png()
    return GalleryView(figure.figure, run_summary(result), result, time.perf_counter() - t0, png)


class GalleryPanel(widgets.VBox):
    """A selection slider over ``runs`` (label -> ClosedLoopResult), the picture and the summary."""

    def __init__(self, runs: dict, description: str = "v_target [m/s]"):
        if not runs:
            raise ValueError("runs must hold at least one closed-loop run")
        self.runs = dict(runs)
        labels = list(self.runs)
        self.slider = widgets.SelectionSlider(options=labels, value=labels[len(labels) // 2],
                                              description=description, continuous_update=True,
                                              style={"description_width": "110px"},
                                              layout=widgets.Layout(width="420px"))
        self.figure = GalleryFigure()
        self.image = panel_image(self.figure.figure)
        self.readout = widgets.HTML()
        self.view: GalleryView | None = None
        self.interactive = widgets.interactive(self.update, label=self.slider)
        super().__init__([widgets.HBox([self.slider, self.readout]), self.image])

    def update(self, label) -> GalleryView:
        view = gallery_view(self.runs[label], figure=self.figure)
        self.image.value = view.png()
        self.readout.value = readout_html(view.text)
        self.view = view
        return view


def gallery_panel(runs: dict, description: str = "v_target [m/s]") -> GalleryPanel:
    """The gallery of precomputed runs (see the module docstring)."""
    return GalleryPanel(runs, description)


__all__ = ["DROP_SLIDERS", "DropFigure", "DropMetrics", "DropPanel", "DropView", "GalleryFigure",
           "GalleryPanel", "GalleryView", "RobotArtists", "RunAnimation", "animate_contact", "animate_run",
           "drop_metrics", "drop_panel", "drop_view", "gallery_panel", "gallery_view", "run_summary"]
