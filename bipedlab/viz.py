"""Pictures of the biped: one frame, an animation of a walk, and time plots (report "Animate").

* :func:`visualize` draws one pose q in the global frame: the stance foot at x = r0 on the ground line,
  the stance leg, the swing leg, the torso and the three point masses. It returns a :class:`BipedFrame`
  whose :meth:`BipedFrame.update` moves the same artists to a new pose (use it in a loop).
* :func:`animate` turns a :class:`~bipedlab.simulation.results.Solution` into a matplotlib ``FuncAnimation`` wrapped
  in a :class:`BipedAnimation`: it plays inline in JupyterLab (``_repr_html_`` / ``to_jshtml()``), saves as
  a GIF (pillow writer) and reports its **real-time factor**

      real_time_factor = simulated time / animation time = (t_end - t_start) / (num_frames * interval)

  (1: plays in real time; > 1: faster than reality; < 1: slow motion). ``skip = k`` draws every k-th
  1 ms sample, so at a fixed frame interval a larger ``skip`` means fewer frames and a larger factor.
  :meth:`BipedAnimation.measure` also gives the *measured* factor: simulated time over the wall-clock
  time it takes this machine to render every frame (what you would see if drawing were the bottleneck).
* The global stance-foot position r0 of each step (it grows by the step length x_swf at every impact)
  places each step's pose in the world frame, so the figure moves forward.
* :func:`plot_angles`, :func:`plot_velocities`, :func:`plot_torques` plot a solution against time with the
  impacts marked; :func:`plot_strip` draws a stroboscopic picture of a walk (``docs/walk.png``).

Backend: this module never calls ``matplotlib.use``. Animations draw on their own Agg canvas (no pyplot
figure is registered, so nothing is shown twice in a notebook and it works head-less); the other
functions draw into ``ax`` when given, else into a new ``pyplot`` figure of the current backend.
"""
from __future__ import annotations

import html
import math
import re
import time
from dataclasses import dataclass, field
from functools import cache

import numpy as np

from bipedlab.validation import as_vector, choice, instance, positive_int, real_number
from bipedlab.params import params_or_default
from bipedlab.three_link.kinematics import forward_kinematics
from bipedlab.params import BipedParams
from bipedlab.simulation.hybrid import SAMPLE_PERIOD

COLORS = {  # Okabe-Ito blue and vermillion: told apart under deuteranopia and protanopia too
    "stance": "#0072B2",
    "swing": "#D55E00",
    "torso": "#3b3b3b",
    "mass": "#E69F00",
    "ground": "#6b5b45",
}
LEG_COLORS = (COLORS["stance"], COLORS["swing"])
"""Colours of the two legs by identity: leg 1 (the stance leg of the first step) and leg 2. At every
impact the legs swap roles (stance <-> swing) but keep their colours."""
LEG_LINESTYLES = ("-", "--")
"""Line styles of the two legs by identity, as :data:`LEG_COLORS`: leg 1 solid, leg 2 dashed, so that the
legs are told apart without seeing their hues (colour-blind readers, grey-scale prints). The continuous
model's snapshots (:mod:`bipedlab.continuous.drawing`), coloured by time, use the same styles."""
LEG_NAMES = ("leg 1", "leg 2")


def animation_player_html(animation, fps: float, alt: str) -> str:
    """matplotlib's HTML + JavaScript player of ``animation`` (a ``FuncAnimation``) at ``fps`` frames per
    second, its frame image described by ``alt`` (the alt text of the picture on the course site, for
    readers who do not see it).

    matplotlib's player links Font Awesome (its buttons' icons) from a content delivery network; that link is
    dropped, so the player works offline: the page's own Font Awesome draws the icons (JupyterLab ships one,
    and so does the course site's theme)."""
    player = animation.to_jshtml(fps=fps)
    frame_image = '<img id="_anim_img'  # matplotlib's player template: the one image its frames are shown in
    if frame_image not in player:
        raise RuntimeError("matplotlib's animation player has no frame image to describe")
    player = re.sub(r'<link rel="stylesheet"\s+href="https://[^"]*font-awesome[^"]*"\s*/?>', "", player)
    return player.replace(frame_image, f'<img alt="{html.escape(alt)}" id="_anim_img', 1)


def plural(n: int, word: str) -> str:
    """``n`` and ``word``, plural unless n is 1 ("1 counted step", "2 counted steps")."""
    return f"{n} {word}{'' if n == 1 else 's'}"


def time_colorbar(ax, t_first: float, t_last: float, cmap: str = "viridis", label: str = "t [s]"):
    """A colour bar of time beside ``ax``, for poses coloured by time from ``t_first`` to ``t_last`` [s]
    (e.g. :func:`bipedlab.continuous.drawing.draw_frames`): without it the colours say nothing."""
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    mappable = ScalarMappable(Normalize(float(t_first), float(t_last)), cmap)
    return ax.figure.colorbar(mappable, ax=ax, label=label, fraction=0.025, pad=0.01)


def _pyplot():
    import matplotlib.pyplot as plt

    return plt


def _new_axes(ax, figsize):
    if ax is not None:
        return ax
    _, ax = _pyplot().subplots(figsize=figsize)
    return ax


@cache
def animation_canvas():
    """An Agg canvas whose ``draw_idle`` does nothing, for the figure of an animation. matplotlib's animation
    writers call ``draw_idle`` after each frame's update and then ``savefig``, and on a plain Agg canvas
    ``draw_idle`` draws at once: every frame was drawn twice (measured: half of ``to_jshtml``'s time). An
    animation's figure is never shown on screen, only saved frame by frame, so the idle draw has nothing
    to do."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    class FrameCanvas(FigureCanvasAgg):
        def draw_idle(self, *args, **kwargs):
            pass

    return FrameCanvas


def _agg_axes(figsize, dpi, canvas=None):
    """A figure on its own Agg canvas (not registered with pyplot): safe head-less and in notebooks;
    ``canvas``: the canvas class (default FigureCanvasAgg; an animation's :func:`animation_canvas`)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi)
    (canvas or FigureCanvasAgg)(fig)
    return fig.add_subplot(1, 1, 1)


def segments(q, r0: float = 0.0, params: BipedParams | None = None) -> dict[str, np.ndarray]:
    """World-frame polylines of one pose: each value a (k, 2) array of (x, z) points [m].

    ``stance_leg``: stance foot -> hip; ``swing_leg``: hip -> swing foot; ``torso``: hip -> torso tip;
    ``masses``: the stance, swing and torso mass points (3, 2).
    """
    pts = forward_kinematics(q, params)
    shift = np.array([float(r0), 0.0])
    foot = shift.copy()
    hip = pts.hip + shift
    return {
        "stance_leg": np.vstack((foot, hip)),
        "swing_leg": np.vstack((hip, pts.swing_foot + shift)),
        "torso": np.vstack((hip, pts.torso_tip + shift)),
        "masses": np.vstack((pts.stance_mass, pts.swing_mass, pts.torso_mass)) + shift,
    }


@dataclass
class BipedFrame:
    """The artists of one drawn pose; :meth:`update` moves them (for loops and animations)."""

    ax: object
    stance_leg: object
    swing_leg: object
    torso: object
    masses: object
    ground: object
    params: BipedParams
    q: np.ndarray = field(default_factory=lambda: np.zeros(3))
    r0: float = 0.0
    stance_foot: object = None
    stance: int = 0  # which leg stands: 0 = leg 1, 1 = leg 2 (colours follow the leg, not its role)

    @property
    def artists(self) -> tuple:
        extra = (self.stance_foot,) if self.stance_foot is not None else ()
        return (self.stance_leg, self.swing_leg, self.torso, self.masses) + extra

    def update(self, q, r0: float | None = None, stance: int | None = None) -> tuple:
        """Move the drawn biped to pose q (and stance-foot position r0; ``stance`` = 0 or 1, the leg on the
        ground, recolours the legs when it changes); returns the changed artists."""
        self.q = as_vector(q, 3, "q")
        if r0 is not None:
            self.r0 = float(r0)
        if stance is not None and int(stance) % 2 != self.stance:
            self.stance = int(stance) % 2
            self.stance_leg.set(color=LEG_COLORS[self.stance], linestyle=LEG_LINESTYLES[self.stance])
            self.swing_leg.set(color=LEG_COLORS[1 - self.stance], linestyle=LEG_LINESTYLES[1 - self.stance])
            if self.stance_foot is not None:
                self.stance_foot.set_markerfacecolor(LEG_COLORS[self.stance])
        seg = segments(self.q, self.r0, self.params)
        for name in ("stance_leg", "swing_leg", "torso", "masses"):
            getattr(self, name).set_data(seg[name][:, 0], seg[name][:, 1])
        if self.stance_foot is not None:
            self.stance_foot.set_data([self.r0], [0.0])
        return self.artists


def visualize(
    q,
    r0: float = 0.0,
    ax=None,
    params: BipedParams | None = None,
    *,
    ground: tuple[float, float] | None = None,
    limits: bool = True,
    alpha: float = 1.0,
    linewidth: float = 3.0,
    figsize=(5, 4),
    stance: int = 0,
    mark_stance_foot: bool = True,
) -> BipedFrame:
    """Draw the biped in pose q [rad] with its stance foot at global x = r0 [m] (report "Visualize").

    Draws the two legs in the colours and line styles of their identity (:data:`LEG_COLORS`,
    :data:`LEG_LINESTYLES`; ``stance`` = 0: leg 1 stands, blue and solid, and leg 2 swings, vermillion and
    dashed; ``stance`` = 1 the other way round, as after an odd number of
    impacts), the torso (dark grey), the three point masses, a triangle under the stance foot
    (``mark_stance_foot``) and the ground line (from ``ground = (x_min, x_max)``, default r0 +- 1 m).
    ``limits``: set equal-aspect axis limits around the pose. Returns a :class:`BipedFrame`; call
    ``frame.update(q, r0, stance)`` to move it.
    """
    p = params_or_default(params)
    q = as_vector(q, 3, "q")
    r0 = float(r0)
    stance = int(stance) % 2
    ax = _new_axes(ax, figsize)
    seg = segments(q, r0, p)
    x_ground = ground if ground is not None else (r0 - 1.0, r0 + 1.0)
    (ground_line,) = ax.plot(x_ground, [0.0, 0.0], color=COLORS["ground"], lw=1.5, zorder=1)
    kw = dict(lw=linewidth, solid_capstyle="round", alpha=alpha, zorder=3)
    (stance_line,) = ax.plot(*seg["stance_leg"].T, color=LEG_COLORS[stance], ls=LEG_LINESTYLES[stance],
                             label=f"stance leg ({LEG_NAMES[stance]})", **kw)
    (swing,) = ax.plot(*seg["swing_leg"].T, color=LEG_COLORS[1 - stance], ls=LEG_LINESTYLES[1 - stance],
                       label=f"swing leg ({LEG_NAMES[1 - stance]})", **kw)
    (torso,) = ax.plot(*seg["torso"].T, color=COLORS["torso"], label="torso", **kw)
    (masses,) = ax.plot(
        *seg["masses"].T, "o", color=COLORS["mass"], mec="k", mew=0.8, ms=7 * math.sqrt(linewidth / 3),
        alpha=alpha, zorder=4, label="point masses",
    )
    foot = None
    if mark_stance_foot:
        (foot,) = ax.plot([r0], [0.0], "^", ms=3.5 * math.sqrt(linewidth) + 2, mfc=LEG_COLORS[stance], mec="k",
                          mew=0.6, alpha=alpha, zorder=5, ls="", label="stance foot")
    if limits:
        reach = p.l1 + max(p.l2, p.l3)
        ax.set_xlim(r0 - reach, r0 + reach)
        ax.set_ylim(-0.1, p.l1 + p.l3 + 0.1)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]")
    return BipedFrame(ax, stance_line, swing, torso, masses, ground_line, p, q, r0, foot, stance)


# --------------------------------------------------------------------------------------------- animation


@dataclass
class BipedAnimation:
    """A walk animation and its timing.

    Attributes
    ----------
    animation : matplotlib.animation.FuncAnimation
    frame_indices : sample indices (into ``solution.t``) drawn, one per frame
    interval_ms : time between frames of the animation [ms]
    simulated_time : duration of the simulation shown [s]
    """

    animation: object
    figure: object
    frame: BipedFrame
    frame_indices: np.ndarray
    interval_ms: float
    simulated_time: float
    skip: int
    _update: object = field(repr=False, default=None)
    _measured: float | None = field(repr=False, default=None)

    @property
    def num_frames(self) -> int:
        return len(self.frame_indices)

    @property
    def animation_time(self) -> float:
        """Playback duration num_frames * interval [s]."""
        return self.num_frames * self.interval_ms / 1000.0

    @property
    def real_time_factor(self) -> float:
        """Simulated time / animation time: 1 real time, > 1 faster than reality, < 1 slow motion."""
        return self.simulated_time / self.animation_time

    @property
    def fps(self) -> float:
        return 1000.0 / self.interval_ms

    def render_time(self) -> float:
        """Wall-clock time [s] to draw every frame once on this machine (measured now)."""
        canvas = self.figure.canvas
        start = time.perf_counter()
        for i in range(self.num_frames):
            self._update(i)
            canvas.draw()
        return time.perf_counter() - start

    def measure(self) -> float:
        """Measured real-time factor: simulated time / wall-clock time to render all frames (cached)."""
        if self._measured is None:
            self._measured = self.simulated_time / self.render_time()
        return self._measured

    @property
    def measured_real_time_factor(self) -> float:
        return self.measure()

    def frames_rgb(self, dpi: float | None = None):
        """Yield every frame as an RGB ``PIL.Image`` (one draw per frame on the Agg canvas)."""
        from PIL import Image

        fig = self.figure
        old_dpi = fig.dpi
        if dpi is not None:
            fig.set_dpi(dpi)
        try:
            for i in range(self.num_frames):
                self._update(i)
                fig.canvas.draw()
                yield Image.fromarray(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
        finally:
            if dpi is not None:
                fig.set_dpi(old_dpi)

    def save(self, path, dpi: float | None = None, *, writer: str | None = None, colors: int = 32) -> None:
        """Write the animation to ``path``.

        A ``.gif`` is written with pillow, one frame per drawn sample, each shown for ``interval_ms``
        (GIF stores centiseconds, so intervals are rounded to 10 ms), with one ``colors``-colour palette. Any other suffix, or
        ``writer="pillow"`` / ``"ffmpeg"`` etc., goes through ``FuncAnimation.save``.
        """
        path = str(path)
        if writer is None and path.lower().endswith(".gif"):
            from PIL import Image

            frames = []
            for im in self.frames_rgb(dpi):  # one palette for all frames (from the first): smaller files
                palette = frames[0] if frames else im.quantize(colors=colors, method=Image.Quantize.FASTOCTREE)
                frames.append(im.quantize(palette=palette, dither=Image.Dither.NONE))
            frames[0].save(
                path, save_all=True, append_images=frames[1:], duration=int(round(self.interval_ms)),
                loop=0, optimize=False, disposal=1,
            )
            return
        if writer is None or writer == "pillow":
            from matplotlib.animation import PillowWriter

            writer = PillowWriter(fps=self.fps)
        # a writer instance carries its own fps: matplotlib refuses fps= beside it (the --out walk.png crash)
        fps = None if not isinstance(writer, str) else self.fps
        self.animation.save(path, writer=writer, fps=fps, dpi=dpi)

    def to_jshtml(self) -> str:
        """HTML + JavaScript player (what JupyterLab shows inline), with alt text."""
        alt = (f"Animation of the three-link biped walking, {self.simulated_time:.2f} s in {self.num_frames} "
               f"frames: {LEG_NAMES[0]} solid blue, {LEG_NAMES[1]} dashed vermillion, the torso grey.")
        return animation_player_html(self.animation, self.fps, alt)

    def _repr_html_(self) -> str:
        return self.to_jshtml()

    def __repr__(self) -> str:
        return (
            f"BipedAnimation({self.num_frames} frames, skip={self.skip}, interval={self.interval_ms:g} ms, "
            f"simulated {self.simulated_time:.3f} s, real-time factor {self.real_time_factor:.3g})"
        )


MAX_FRAME_INTERVAL_MS = 3.6e6  # one hour per frame
MAX_DPI = 1000.0


def _check_animate_input(solution, skip, interval_ms, speed, dpi, window) -> None:
    """TypeError / ValueError naming the bad argument of :func:`animate` (before any drawing)."""
    from bipedlab.simulation.hybrid import Solution

    instance(solution, "animate's solution", Solution)
    if interval_ms is None:
        slowest = 1000.0 * skip * SAMPLE_PERIOD / MAX_FRAME_INTERVAL_MS  # an hour per frame
        real_number(speed, "speed (at most an hour per frame)", low=slowest)
    else:
        real_number(interval_ms, "interval_ms", above=0.0, high=MAX_FRAME_INTERVAL_MS, unit="ms")
    real_number(dpi, "dpi", above=0.0, high=MAX_DPI)
    real_number(window, "window", above=0.0, unit="m")


def animate(
    solution,
    skip: int = 20,
    interval_ms: float | None = None,
    *,
    speed: float = 1.0,
    camera: str = "follow",
    window: float = 1.6,
    figsize=None,
    dpi: float = 70,
    show_time: bool = True,
    footprints: bool = True,
) -> BipedAnimation:
    """Animate a :class:`~bipedlab.simulation.results.Solution` (report "Animate").

    ``skip``: draw every k-th sample (the samples are 1 ms apart). ``interval_ms``: time between frames;
    by default ``skip * h / speed`` (h = 1 ms, the sample period), so that ``speed = 1`` plays in real time
    whatever ``skip`` is. Giving ``interval_ms`` fixes the frame rate instead; then the real-time factor
    grows with ``skip``. Each sample is drawn with its step's stance-foot position r0, so the walker moves
    forward; ``camera = "follow"`` keeps the hip in a ``window``-metre wide view, ``"fixed"`` shows the
    whole walk. The legs keep their colours through the impacts (leg 1 / leg 2, :data:`LEG_COLORS`), the
    stance foot is marked by a triangle in its leg's colour, and ``footprints`` marks on the ground each
    foothold r0 from the moment it is made (the impact that plants it), with a legend.
    """
    from matplotlib.animation import FuncAnimation

    skip = positive_int(skip, "skip")
    choice(camera, "camera", ("follow", "fixed"))
    _check_animate_input(solution, skip, interval_ms, speed, dpi, window)
    p = solution.params
    t, q, r0, hip_x = solution.t, solution.q, solution.r0, solution.hip_x
    if len(t) == 0:
        raise ValueError("the solution has no samples to animate")
    indices = np.arange(0, len(t), int(skip))
    if interval_ms is None:
        interval_ms = 1000.0 * skip * SAMPLE_PERIOD / speed
    interval_ms = float(interval_ms)

    y_range = (-0.08, p.l1 + p.l3 + 0.3)  # room above the head for the time label and the legend
    x_range = window if camera == "follow" else float(hip_x.max() - hip_x.min()) + 2 * 0.8
    pad = dict(left=0.6, right=0.1, bottom=0.5, top=0.05)  # margins [in]
    if figsize is None:  # axes box with the data's aspect ratio (equal scales) plus the margins
        box_w = 5.3
        box_h = box_w * (y_range[1] - y_range[0]) / x_range
        figsize = (box_w + pad["left"] + pad["right"], box_h + pad["bottom"] + pad["top"])
    margins = dict(left=pad["left"] / figsize[0], right=1 - pad["right"] / figsize[0],
                   bottom=pad["bottom"] / figsize[1], top=1 - pad["top"] / figsize[1])
    ax = _agg_axes(figsize, dpi, canvas=animation_canvas())
    fig = ax.figure
    fig.subplots_adjust(**margins)
    ground = (float(hip_x.min()) - max(window, 0.8), float(hip_x.max()) + max(window, 0.8))
    step_of = np.repeat(np.arange(len(solution.steps)), [len(s.t) for s in solution.steps])
    frame = visualize(q[0], r0[0], ax=ax, params=p, ground=ground, limits=False)
    ax.set_aspect("equal", adjustable="box")
    ax.set_ylim(*y_range)
    if camera == "fixed":
        ax.set_xlim(float(hip_x.min()) - 0.8, float(hip_x.max()) + 0.8)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    feet = np.array([s.r0 for s in solution.steps])
    (prints,) = ax.plot([], [], "|", color=COLORS["ground"], ms=8, mew=1.5, zorder=2, label="footholds")
    _walk_legend(ax, footholds=footprints)
    label = ax.text(0.02, 0.95, "", transform=ax.transAxes, va="top", fontsize=9) if show_time else None

    def update(i):
        k = indices[i]
        step = int(step_of[k])
        artists = frame.update(q[k], r0[k], stance=step % 2)
        if footprints:  # the footholds planted so far: the first stance foot and one per impact since
            prints.set_data(feet[:step + 1], np.zeros(step + 1))
            artists = artists + (prints,)
        if camera == "follow":
            ax.set_xlim(hip_x[k] - window / 2, hip_x[k] + window / 2)
        if label is not None:
            label.set_text(f"t = {t[k]:.3f} s   r0 = {r0[k]:.3f} m")
            artists = artists + (label,)
        return artists

    update(0)
    anim = FuncAnimation(fig, update, frames=len(indices), interval=interval_ms, blit=False, repeat=True)
    # The BipedAnimation keeps the animation alive and may only ever be measured or saved as a GIF frame by
    # frame: matplotlib's "deleted without rendering" warning would be a false alarm.
    anim._draw_was_started = True
    return BipedAnimation(
        animation=anim, figure=fig, frame=frame, frame_indices=indices, interval_ms=interval_ms,
        simulated_time=float(t[-1] - t[0]), skip=int(skip), _update=update,
    )


# --------------------------------------------------------------------------------------------- plots


def _mark_impacts(ax, solution, label=True):
    for n, t_imp in enumerate(solution.impact_times):
        ax.axvline(t_imp, color="0.6", ls=":", lw=1, zorder=0, label="impact" if (label and n == 0) else None)


def _with_breaks(solution, values):
    """Concatenate per-step arrays with NaN rows between steps so lines do not join across impacts."""
    parts_t, parts_v = [], []
    start = 0
    for s in solution.steps:
        n = len(s.t)
        parts_t += [s.t, [np.nan]]
        parts_v += [values[start:start + n], np.full((1,) + values.shape[1:], np.nan)]
        start += n
    return np.concatenate(parts_t), np.concatenate(parts_v)


def plot_angles(solution, ax=None):
    """Joint angles q1 (stance leg), q2 (swing leg), q3 (torso) [rad] against time; impacts dotted.

    At every impact the legs are relabelled (q1+ = q2-, q2+ = q1-), so q1 and q2 jump."""
    ax = _new_axes(ax, (7, 3.2))
    t, q = _with_breaks(solution, solution.q)
    for i, (name, color) in enumerate(zip(("q1 (stance leg)", "q2 (swing leg)", "q3 (torso)"),
                                          (COLORS["stance"], COLORS["swing"], COLORS["torso"]))):
        ax.plot(t, q[:, i], color=color, label=name)
    _mark_impacts(ax, solution)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("angle [rad]")
    ax.set_title("Joint angles")
    ax.legend(loc="best", fontsize=8, ncol=2)
    ax.grid(alpha=0.3)
    return ax


def plot_velocities(solution, ax=None, *, joints: bool = False):
    """Forward hip velocity l1 cos q1 dq1 [m/s] against time with each step's mean; impacts dotted.

    ``joints=True`` plots the joint rates dq1, dq2, dq3 [rad/s] instead."""
    ax = _new_axes(ax, (7, 3.2))
    if joints:
        t, dq = _with_breaks(solution, solution.dq)
        for i, color in enumerate((COLORS["stance"], COLORS["swing"], COLORS["torso"])):
            ax.plot(t, dq[:, i], color=color, label=f"dq{i + 1}")
        ax.set_ylabel("joint rate [rad/s]")
        ax.set_title("Joint velocities")
    else:
        t, v = _with_breaks(solution, solution.hip_velocity)
        ax.plot(t, v, color=COLORS["stance"], label="hip velocity")
        for n, s in enumerate(solution.steps):
            mean = float(np.mean(s.hip_velocity))
            ax.hlines(mean, s.t[0], s.t[-1], color=COLORS["mass"], lw=2, label="step mean" if n == 0 else None)
        ax.set_ylabel("hip velocity [m/s]")
        ax.set_title("Hip velocity")
    _mark_impacts(ax, solution)
    ax.set_xlabel("t [s]")
    ax.legend(loc="best", fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def plot_torques(solution, ax=None):
    """Hip torques u1 (torso-stance leg), u2 (torso-swing leg) [N m] and the limit; impacts dotted."""
    ax = _new_axes(ax, (7, 3.2))
    t, u = _with_breaks(solution, solution.u)
    ax.plot(t, u[:, 0], color=COLORS["stance"], label="u1")
    ax.plot(t, u[:, 1], color=COLORS["swing"], label="u2")
    limit = solution.params.torque_limit
    for sign in (1, -1):
        ax.axhline(sign * limit, color="k", ls="--", lw=0.8, label="torque limit" if sign == 1 else None)
    _mark_impacts(ax, solution)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("torque [N m]")
    ax.set_title("Hip torques")
    ax.legend(loc="best", fontsize=8, ncol=2)
    ax.grid(alpha=0.3)
    return ax


def plot_strip(solution, every: int = 70, ax=None, *, figsize=(10, 2.6), linewidth: float = 1.4):
    """Stroboscopic picture of a walk: the biped every ``every`` samples (and at each impact), in the world
    frame, older poses fainter, the legs coloured by identity (leg 1 / leg 2); the footholds r0 as
    triangles in the colour of the leg standing on them; a legend. Used for ``docs/walk.png``
    (:func:`save_walk_picture`)."""
    ax = _new_axes(ax, figsize)
    p = solution.params
    t, q, r0 = solution.t, solution.q, solution.r0
    picks = set(range(0, len(t), int(every)))
    start = 0
    for s in solution.steps:  # always show the pre-impact pose of every step
        start += len(s.t)
        picks.add(start - 1)
    picks = sorted(picks)
    x_all = solution.hip_x
    ground = (float(x_all.min()) - 0.6, float(x_all.max()) + 0.6)
    ax.plot(ground, [0, 0], color=COLORS["ground"], lw=1.5)
    step_of = np.repeat(np.arange(len(solution.steps)), [len(s.t) for s in solution.steps])
    for n, k in enumerate(picks):
        alpha = 0.25 + 0.75 * n / max(len(picks) - 1, 1)
        visualize(q[k], r0[k], ax=ax, params=p, ground=(r0[k], r0[k]), limits=False, alpha=alpha,
                  linewidth=linewidth, stance=int(step_of[k]) % 2, mark_stance_foot=False)
    feet = np.array([s.r0 for s in solution.steps])
    for leg, color in enumerate(LEG_COLORS):
        ax.plot(feet[leg::2], np.zeros_like(feet[leg::2]), "^", color=color, mec="k", mew=0.5, ms=6, ls="",
                zorder=5)
    _walk_legend(ax, stance_marker=True)
    ax.set_xlim(*ground)
    ax.set_ylim(-0.05, p.l1 + p.l3 + 0.3)  # room above the heads for the legend
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    return ax


def _walk_legend(ax, *, footholds: bool = False, stance_marker: bool = True):
    """Legend of a walk picture: the legs by identity, the torso, the stance foot (and the footholds)."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=c, ls=style, lw=2.5, label=name)
               for c, style, name in zip(LEG_COLORS, LEG_LINESTYLES, LEG_NAMES)]
    handles.append(Line2D([], [], color=COLORS["torso"], lw=2.5, label="torso"))
    if stance_marker:
        label = "stance foot" if footholds else "stance foot (foothold)"
        handles.append(Line2D([], [], marker="^", color="0.55", mec="k", mew=0.6, ls="", label=label))
    if footholds:
        handles.append(Line2D([], [], marker="|", color=COLORS["ground"], ms=8, mew=1.5, ls="", label="footholds"))
    return ax.legend(handles=handles, loc="upper right", fontsize=7, ncol=len(handles), framealpha=0.8,
                     handlelength=1.2, columnspacing=0.9, borderaxespad=0.3)


def save_walk_picture(path="docs/walk.png", solution=None, *, every: int = 70, dpi: int = 100) -> str:
    """Draw the default walk (or ``solution``) with :func:`plot_strip` and save it (the README picture)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if solution is None:
        from bipedlab.simulation.hybrid import default_walk

        solution = default_walk()
    fig = Figure(figsize=(10, 2.4))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    plot_strip(solution, every=every, ax=ax)
    ax.set_title(f"Default walk: {solution.num_impacts} steps, virtual-constraint PD controller (every "
                 f"{every} ms)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    return str(path)


__all__ = [
    "BipedAnimation",
    "BipedFrame",
    "animate",
    "plot_angles",
    "plot_strip",
    "plot_torques",
    "plot_velocities",
    "save_walk_picture",
    "segments",
    "visualize",
]
