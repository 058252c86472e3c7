"""Stick figures of the continuous model on matplotlib axes (notebook 07's strips of snapshots), and the
ground reaction forces with the friction cone (:class:`ContactArtists`, :func:`contact_strip`).

The live panels and the animation (legs in their identity colours, and the contact forces with
``contact_forces=True``) are in :mod:`bipedlab.widgets.nmpc_panel`; both draw the forces with
:class:`ContactArtists`.

**The contact picture.** At each loaded foot (:func:`bipedlab.continuous.touchdown.loaded_feet`: at least 5 %
of the weight) the ground reaction force is an arrow from the foot, of length |f| x ``force_scale`` [m per N]
(a scale bar says how many N); a foot in the air has none. The friction cone of the floor,
|f_x| <= mu f_z, is two rays from the foot at atan(mu) either side of the vertical (mu from the run's
``ContinuousParams.coulomb_limit``, or a ``friction_coefficient`` given to compare with; a floor without a
Coulomb limit has no cone, and the legend says so). An arrow's style says where it lies
(:func:`bipedlab.continuous.touchdown.friction_cone_use`), by line style as well as colour (:data:`FORCE_STYLES`):
inside the cone, at its edge (the foot slides), or outside it (a slip demand: more than the floor can give).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from bipedlab.continuous.numeric import forward_kinematics
from bipedlab.continuous.params import ContinuousParams, continuous_params
from bipedlab.continuous.state import NX, full_state
from bipedlab.continuous.touchdown import friction_cone_use
from bipedlab.validation import boolean, positive_int, real_number
from bipedlab.viz import LEG_LINESTYLES

FORCE_SCALE = 1e-3
"""[m per N] the default length of a force arrow per newton: the robot's weight (304 N) is a 0.30 m arrow."""
MAX_ARROW_LENGTH = 0.85
"""[m] longer arrows (the brief spikes of a touchdown on the stiff floor) are cut to this length and labelled
with their force, so that they stay in the picture (the view is 1.05 m high)."""
CONE_RAY_LENGTH = 0.3
"""[m] the length of the friction cone's rays."""
FORCE_STYLES = {
    # class: (colour, line style, legend label, the style in words); Okabe-Ito colours, told apart without
    # their hue too
    "inside": ("#009E73", "-", "ground force, inside the cone", "solid green"),
    "at_edge": ("#000000", "-.", "at the cone's edge (the foot slides)", "dash-dotted black"),
    "outside": ("#CC79A7", "--", "outside the cone: a slip demand", "dashed purple"),
    "no_cone": ("#009E73", "-", "ground force", "solid green"),
}
"""How an arrow is drawn, by where its force lies against the friction cone (``"no_cone"``: the floor has none)."""
CONE_COLOR = "0.35"


def _nice_force(target: float) -> float:
    """A round force [N] (1, 2 or 5 times a power of ten) near ``target``, for the scale bar."""
    exponent = math.floor(math.log10(target))
    return min((m * 10.0**exponent for m in (1, 2, 5, 10)), key=lambda f: abs(math.log(f / target)))


def draw(ax, x, params: ContinuousParams | None = None, color: str = "tab:blue", alpha: float = 1.0,
         label: str | None = None, leg_colors=None):
    """Draw the robot of state ``x`` (length 10 or 12) on matplotlib axes: legs 1 (solid) and 2 (dashed),
    torso, masses; ``leg_colors`` (two colours, e.g. :data:`bipedlab.viz.LEG_COLORS`) colours the legs by
    identity, else they are ``color``."""
    p = continuous_params(params)
    x = full_state(x, p)
    pts = forward_kinematics(x[:5], p, x[10:12])
    for foot, style, c in zip((pts.foot1, pts.foot2), LEG_LINESTYLES, leg_colors or (color, color)):
        ax.plot([pts.hip[0], foot[0]], [pts.hip[1], foot[1]], style, color=c, alpha=alpha, lw=2)
    ax.plot([pts.hip[0], pts.torso_tip[0]], [pts.hip[1], pts.torso_tip[1]], "-", color=color, alpha=alpha,
            lw=3, label=label)
    masses = np.array([pts.mass1, pts.mass2, pts.mass3])
    ax.plot(masses[:, 0], masses[:, 1], "o", color=color, alpha=alpha, ms=5)


FRAMES_Z_RANGE = (-0.05, 1.0)
"""[m] The heights :func:`draw_frames` shows: the floor and the standing robot."""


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
    time_colorbar(ax, t[idx[0]], t[idx[-1]], cmap)
    # a short run widens its x range to the axes' own proportions, so that the equal aspect does not shrink
    # the axes into a corner (the floor and the z range stay as they are)
    box = ax.get_position()
    box_proportion = box.width * ax.figure.get_figwidth() / (box.height * ax.figure.get_figheight())
    width = max(hi - lo, (FRAMES_Z_RANGE[1] - FRAMES_Z_RANGE[0]) * box_proportion)
    centre = 0.5 * (lo + hi)
    ax.set_xlim(centre - 0.5 * width, centre + 0.5 * width)
    ax.set_ylim(*FRAMES_Z_RANGE)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    key = [Line2D([], [], color="0.35", ls=style, lw=2, label=f"leg {i + 1}") for i, style in enumerate(LEG_LINESTYLES)]
    ax.legend(handles=key + [Line2D([], [], color="0.35", lw=3, label="torso")], loc="upper right", fontsize=8,
              ncol=3, framealpha=0.9)


class RunSamples(NamedTuple):
    """The samples of a run that the contact pictures draw: ``t`` [s], ``x`` (n, 12), ``forces`` (n, 2, 2) [N],
    ``params`` and ``touchdowns`` ((time, foot, x), empty for a plain simulation)."""

    t: np.ndarray
    x: np.ndarray
    forces: np.ndarray
    params: ContinuousParams
    touchdowns: list


def run_samples(run) -> RunSamples:
    """:class:`RunSamples` of a closed-loop run (:class:`bipedlab.controllers.nmpc.ClosedLoopResult`: its
    ``forces`` array) or a simulation (:class:`bipedlab.continuous.plant.ContinuousSolution`: its
    ``forces()``); a TypeError for anything else."""
    if not all(hasattr(run, name) for name in ("t", "x", "forces", "params")):
        raise TypeError(f"run must be a ClosedLoopResult or a ContinuousSolution, got {type(run).__name__}")
    forces = run.forces() if callable(run.forces) else run.forces
    t, x, forces = np.asarray(run.t, float), np.asarray(run.x, float), np.asarray(forces, float)
    if x.ndim != 2 or x.shape[1] != NX or len(t) != len(x) or forces.shape != (len(t), 2, 2):
        raise ValueError(f"t, x, forces must have shapes (n,), (n, {NX}), (n, 2, 2); got {t.shape}, "
                         f"{x.shape}, {forces.shape}")
    return RunSamples(t, x, forces, continuous_params(run.params), list(getattr(run, "touchdowns", [])))


class ContactArtists:
    """The ground reaction forces and the friction cone on ``ax`` (see the module docstring): made once,
    moved by :meth:`update` (one sample). ``force_scale`` [m per N]; ``friction_coefficient``: a mu to draw
    and compare with instead of the floor's own (``params.coulomb_limit``, None: no cone); ``max_length`` [m]
    the longest arrow drawn (longer ones are cut and labelled with their force); ``scale_bar``: where a bar of a
    round force goes (a matplotlib legend location; None: no bar); ``annotate``: label every arrow with its force and
    |f_x| / f_z (the static strip does: the largest ratios come with light loads, whose arrows are short).

    After :meth:`update`: ``arrows[i]`` (an annotation: ``xyann`` the tail at the foot, ``xy`` the tip) and
    ``rays[i]`` (two lines from the foot) of foot i are visible only while it is loaded; ``classes[i]`` is
    the arrow's class in :data:`FORCE_STYLES` (None in the air)."""

    def __init__(self, ax, params: ContinuousParams, *, force_scale: float = FORCE_SCALE,
                 friction_coefficient: float | None = None, max_length: float = MAX_ARROW_LENGTH,
                 scale_bar: str | None = "lower left", annotate: bool = False):
        from matplotlib import patheffects
        from matplotlib.patches import Polygon

        self.ax, self.params = ax, continuous_params(params)
        self.force_scale = real_number(force_scale, "force_scale", above=0.0, high=1.0, unit="m/N")
        self.max_length = real_number(max_length, "max_length", above=0.0, high=100.0, unit="m")
        self.annotate = boolean(annotate, "annotate")
        self.friction_coefficient = (self.params.coulomb_limit if friction_coefficient is None else
                                     real_number(friction_coefficient, "friction_coefficient", above=0.0, high=10.0))
        self.arrows, self.rays, self.wedges, self.labels = [], [], [], []
        for _ in range(2):
            wedge = Polygon(np.zeros((3, 2)), closed=True, facecolor=CONE_COLOR, edgecolor="none", alpha=0.12,
                            zorder=2, visible=False)
            ax.add_patch(wedge)
            self.wedges.append(wedge)
            self.rays.append([ax.plot([], [], ls=":", color=CONE_COLOR, lw=1.2, zorder=2, visible=False)[0]
                              for _ in range(2)])
            arrow = ax.annotate("", xy=(0.0, 0.0), xytext=(0.0, 0.0), zorder=6, annotation_clip=False,
                                arrowprops=dict(arrowstyle="-|>", mutation_scale=10, lw=2.0, shrinkA=0,
                                                shrinkB=0, color=FORCE_STYLES["inside"][0]))
            # a white outline: the force of a massless leg runs along the leg, and must not vanish into it
            arrow.arrow_patch.set_path_effects([patheffects.Stroke(linewidth=4.0, foreground="white"),
                                                patheffects.Normal()])
            arrow.set_visible(False)
            arrow.arrow_patch.set_clip_on(True)
            self.arrows.append(arrow)
            self.labels.append(ax.text(0.0, 0.0, "", fontsize=7, ha="left", va="top", zorder=7, visible=False,
                                       clip_on=True, bbox=dict(boxstyle="round,pad=0.15", fc="white", ec="none",
                                                               alpha=0.8)))
        self.classes: list[str | None] = [None, None]
        self.scale_bar = None
        if scale_bar is not None:
            from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

            force = _nice_force(0.2 / self.force_scale)
            self.scale_bar_force = force
            self.scale_bar = AnchoredSizeBar(ax.transData, force * self.force_scale, f"{force:g} N", scale_bar,
                                             pad=0.3, borderpad=0.3, sep=2, frameon=True, size_vertical=0.01,
                                             color="k", fontproperties={"size": 7})
            self.scale_bar.patch.set_alpha(0.85)
            ax.add_artist(self.scale_bar)

    @property
    def artists(self) -> tuple:
        return (*self.wedges, *(ray for rays in self.rays for ray in rays), *self.arrows, *self.labels)

    def update(self, x: np.ndarray, forces: np.ndarray) -> None:
        """Draw the forces ``forces`` (2, 2) [N] of state ``x`` (length 12)."""
        forces = np.asarray(forces, dtype=float)
        use = friction_cone_use(forces, self.params, self.friction_coefficient)
        pts = forward_kinematics(x[:5], self.params, x[10:12])
        for i, foot in enumerate((pts.foot1, pts.foot2)):
            down = bool(use.loaded[i])
            arrow, label = self.arrows[i], self.labels[i]
            arrow.set_visible(down)
            label.set_visible(False)
            for artist in (*self.rays[i], self.wedges[i]):
                artist.set_visible(down and self.friction_coefficient is not None)
            if not down:
                self.classes[i] = None
                continue
            force = forces[i]
            length = float(np.hypot(*force)) * self.force_scale
            tip = foot + force * self.force_scale * min(1.0, self.max_length / length)
            kind = ("no_cone" if self.friction_coefficient is None else
                    "outside" if use.outside[i] else "at_edge" if use.at_edge[i] else "inside")
            self.classes[i] = kind
            color, style, _, _ = FORCE_STYLES[kind]
            arrow.xy = tuple(tip)
            arrow.set_position(tuple(foot))  # the tail (xyann): the contact point
            arrow.arrow_patch.set_color(color)
            arrow.arrow_patch.set_linestyle(style)
            if length > self.max_length or self.annotate:
                low = tip[1] < 0.5  # the label above a low tip (near the ground), below a high one
                rear = foot[0] < (pts.foot2 if i == 0 else pts.foot1)[0]  # the rear foot's label to its left
                label.set_position(tuple(tip + np.array([-0.03 if rear else 0.03, 0.02 if low else -0.02])))
                label.set_verticalalignment("bottom" if low else "top")
                label.set_horizontalalignment("right" if rear else "left")
                text = f"{np.hypot(*force):.0f} N" + (" (cut)" if length > self.max_length else "")
                if self.annotate:
                    text += f"\n|f_x|/f_z {use.ratio[i]:.2f}"
                label.set_text(text)
                label.set_visible(True)
            if self.friction_coefficient is not None:
                spread = math.atan(self.friction_coefficient)
                ends = [foot + CONE_RAY_LENGTH * np.array([side * math.sin(spread), math.cos(spread)])
                        for side in (-1.0, 1.0)]
                for ray, end in zip(self.rays[i], ends):
                    ray.set_data([foot[0], end[0]], [foot[1], end[1]])
                self.wedges[i].set_xy(np.array([foot, ends[0], ends[1]]))

    def legend_handles(self) -> list:
        """Legend entries: the arrow classes this floor can show, the cone (or that there is none)."""
        from matplotlib.lines import Line2D

        def entry(kind):
            color, style, label, _ = FORCE_STYLES[kind]
            return Line2D([], [], color=color, ls=style, lw=2.0, label=label)

        if self.friction_coefficient is None:
            return [entry("no_cone"), Line2D([], [], ls="none", label="floor without a Coulomb limit: no cone")]
        return [entry("inside"), entry("at_edge"), entry("outside"),
                Line2D([], [], color=CONE_COLOR, ls=":", lw=1.2,
                       label=f"friction cone, mu = {self.friction_coefficient:g}")]


def demanding_times(run, count: int = 4) -> np.ndarray:
    """Instants [s] for a strip that asks most of the floor: the run split into ``count`` spans of equally
    many samples, in each the sample whose loaded foot has the largest |f_x| / f_z (a span without a loaded
    foot gives none). ``run`` as in :func:`run_samples`."""
    samples = run_samples(run)
    count = positive_int(count, "count", high=50)
    use = friction_cone_use(samples.forces, samples.params)
    ratio = np.where(use.loaded, use.ratio, -np.inf).max(axis=-1)
    spans = np.array_split(np.arange(len(samples.t)), count)
    picks = [span[np.argmax(ratio[span])] for span in spans if len(span) and np.isfinite(ratio[span]).any()]
    return samples.t[np.array(picks, dtype=int)]


class ContactStrip(NamedTuple):
    """:func:`contact_strip`'s figure, its axes (one per frame), the sample index of each frame and the
    :class:`ContactArtists` of each panel."""

    figure: object
    axes: list
    sample_indices: np.ndarray
    contacts: list


def contact_strip(run, times=None, *, frames: int = 4, force_scale: float = FORCE_SCALE,
                  friction_coefficient: float | None = None, width: float = 1.2, axes=None,
                  figsize=None, title: str = "") -> ContactStrip:
    """A static strip of a run's frames with the ground forces and the friction cone (a picture for the
    course site and for MPLBACKEND=Agg, where an animation does not play): one panel per time in ``times``
    [s] (default ``frames`` times evenly over the run), each ``width`` [m] wide around the hip, with the
    robot (:func:`draw`), the forces (:class:`ContactArtists`, each arrow labelled with its force and
    |f_x| / f_z), and a shared legend. ``run``: a
    ClosedLoopResult or a ContinuousSolution (:func:`run_samples`). ``axes``: the panels to draw into (else a
    new pyplot figure)."""
    from matplotlib.lines import Line2D
    from matplotlib.ticker import MultipleLocator

    from bipedlab.viz import COLORS, LEG_COLORS, LEG_NAMES

    samples = run_samples(run)
    t, p = samples.t, samples.params
    width = real_number(width, "width", above=0.0, high=100.0, unit="m")
    if times is None:
        frames = positive_int(frames, "frames", high=50)
        times = np.linspace(t[0], t[-1], frames)
    times = np.atleast_1d(np.asarray(times, dtype=float))
    if times.ndim != 1 or not len(times) or not np.all(np.isfinite(times)):
        raise ValueError(f"times must be a non-empty sequence of finite times [s], got {times!r}")
    if np.any(times < t[0] - 1e-9) or np.any(times > t[-1] + 1e-9):
        raise ValueError(f"times must lie within the run, [{t[0]:g}, {t[-1]:g}] s, got {times.tolist()}")
    idx = np.clip(np.searchsorted(t, times - 1e-9), 0, len(t) - 1)
    if axes is None:
        import matplotlib.pyplot as plt

        figsize = figsize or (2.4 * len(idx) + 0.6, 3.6)
        figure, axes = plt.subplots(1, len(idx), figsize=figsize, squeeze=False)
        axes = list(axes[0])
    else:
        axes = list(np.ravel(axes))
        if len(axes) != len(idx):
            raise ValueError(f"axes must hold one panel per time ({len(idx)}), got {len(axes)}")
        figure = axes[0].figure
    contacts = []
    for n, (ax, k) in enumerate(zip(axes, idx)):
        draw(ax, samples.x[k], p, color=COLORS["torso"], leg_colors=LEG_COLORS)
        contact = ContactArtists(ax, p, force_scale=force_scale, friction_coefficient=friction_coefficient,
                                 scale_bar="upper left" if n == 0 else None, annotate=True)
        contact.update(samples.x[k], samples.forces[k])
        contacts.append(contact)
        hip = forward_kinematics(samples.x[k, :5], p).hip[0]
        ax.axhline(0.0, color=COLORS["ground"], lw=1.2, zorder=1)
        ax.set(xlim=(hip - width / 2, hip + width / 2), ylim=(-0.05, 1.05), aspect="equal")
        ax.set_title(f"t = {t[k]:.3f} s", fontsize=9)
        ax.xaxis.set_major_locator(MultipleLocator(0.5))  # few ticks: neighbouring panels' labels would touch
        ax.set_xlabel("x [m]", fontsize=8)
        ax.tick_params(labelsize=7)
        if n == 0:
            ax.set_ylabel("z [m]", fontsize=8)
        else:
            ax.tick_params(labelleft=False)
    legs = [Line2D([], [], color=c, ls=style, lw=2, label=name)
            for c, style, name in zip(LEG_COLORS, LEG_LINESTYLES, LEG_NAMES)]
    figure.legend(handles=legs + contacts[0].legend_handles(), loc="lower center", ncol=3, fontsize=8,
                  frameon=False)
    if title:
        figure.suptitle(title, fontsize=10)
    figure.subplots_adjust(left=0.06, right=0.99, bottom=0.27, top=0.86 if title else 0.92, wspace=0.06)
    return ContactStrip(figure, axes, idx, contacts)
