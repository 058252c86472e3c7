"""A live panel for the virtual-constraint controller (report eq. 13): gains, torso lean and start speed.

:func:`gain_panel` returns a :class:`GainPanel`: sliders for kP1, kD1, kP2, kD2, alpha and the initial
torso velocity dq3_0, each observed by :meth:`GainPanel.update` (``continuous_update``: the picture follows
a dragged handle; see "Speed" below for why no frames pile up). Each update re-simulates the walk and redraws

* a stick-figure strip of the walk in the world frame (each step shifted by its stance-foot position r0),
  the two legs coloured by identity (leg 1 starts as the stance leg), each foothold marked in the colour
  of the leg that stands on it,
* the forward hip velocity against time with each completed step's mean and the target velocity,
* the metrics of :func:`bipedlab.analyse` (with their units), the dimensionless cost of transport of
  :mod:`bipedlab.analysis.energetics`, the reward of report eq. 14, and the update's latency.

Speed: the figure and its artists are made once (:class:`GainFigure`); an update only moves them
(``set_segments`` / ``set_data``) and redraws the one Agg canvas, which is what makes an update take tens
of milliseconds instead of hundreds (``benchmarks/bench_widgets.py``). In a live front end the picture
is the canvas view (:mod:`.canvas_view`: the moving artists sent as pixel coordinates laid out by
matplotlib, drawn by the browser over the cached axes; no Agg drawing, PNG or text layout per update).
Until that view has rendered, and wherever it cannot (the course site, headless runs), the picture is an
indexed PNG in an ``Image`` widget (:class:`.rendering.IndexedPNG`: a third of the bytes of an RGBA PNG, a
quarter of them to inflate): no interactive matplotlib backend is needed, and nothing is displayed twice. The
sliders are observed directly, not through ``ipywidgets.interactive``, whose output capture cost every
update four flushes of stdout and stderr (each a round trip to the kernel's IOPub thread), a
``clear_output`` and two more widget messages. While a handle is dragged, ipywidgets keeps at most one
value of a slider in flight to the kernel and replaces any waiting one by the newest, so a drag never
builds a backlog of stale frames: the kernel draws the newest position next.

Everything shown comes from :func:`gain_view` (slider values -> :class:`GainView`, the figure and the
text), so tests drive it, and the panel's wiring, without a Jupyter kernel. A gait that falls is
drawn and reported, never raised. ``rules`` (default the course's) are the hybrid rules of every walk and
of the reward, e.g. ``LEVEL_GROUND_RULES``.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import ipywidgets as widgets
import numpy as np

from bipedlab.analysis.metrics import GaitMetrics

from bipedlab.analysis.metrics import analyse
from bipedlab.analysis.strides import MIN_STRIDE_INTERVAL, MIN_STRIDE_LENGTH
from bipedlab.three_link.kinematics import POINT_NAMES, positions_of_samples
from bipedlab.optimization.pd_objective import GaitObjective, GaitParameters
from bipedlab.optimization.scoring import PENALTY
from bipedlab.simulation.hybrid import Solution
from bipedlab.simulation.hybrid import simulate
from bipedlab.three_link.rules import COURSE_RULES, HybridRules
from bipedlab.viz import COLORS, LEG_COLORS, LEG_LINESTYLES, LEG_NAMES, plural
from bipedlab.widgets.canvas_view import PanelPicture
from bipedlab.widgets.rendering import (PANEL_DPI, PANEL_FIGSIZE, Blitter, IndexedPNG, grid_limits,
                                       live_slider, png_bytes, readout_html, set_limits,
                                       two_row_figure)

SLIDERS = {
    # name: (low, high, step, description); defaults come from the start GaitParameters
    "kp1": (0.0, 1000.0, 1.0, "kP1 (torso)"),
    "kd1": (0.0, 150.0, 0.5, "kD1 (torso)"),
    "kp2": (0.0, 1000.0, 1.0, "kP2 (swing)"),
    "kd2": (0.0, 50.0, 0.25, "kD2 (swing)"),
    "alpha": (-math.pi / 4, math.pi / 4, 0.005, "α [rad]"),
    "dq3_0": (-10.0, 10.0, 0.1, "dq3(0) [rad/s]"),
}
MEAN_COLOR = "#f2a541"
VELOCITY_COLOR = "#3b3b3b"
STRIP_POSES = 20  # poses in the strip (plus each pre-impact pose; at most STRIP_POSES in all)


@dataclass
class GainView:
    """What one update shows: the figure, the metrics text and what they came from.

    ``metrics`` is None when the simulation could not run at all (``error`` says why); ``elapsed`` is the
    wall-clock time of the update (simulate + analyse + draw + PNG) [s]. ``cost_of_transport`` is the
    dimensionless E / (m g d) (``GaitMetrics.dimensionless_cost_of_transport``). ``reward_reason`` is the
    objective's reason for the reward ("ok", or the corner case that gave the penalty, e.g. "walked
    backwards"; :class:`~bipedlab.optimization.scoring.Evaluation`).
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
    cost_of_transport: float | None = None
    reward_reason: str | None = None

    def png(self) -> bytes:
        """The figure as PNG (rendered once, during the update)."""
        if not self.png_bytes:
            self.png_bytes = png_bytes(self.figure)
        return self.png_bytes


def _pick_samples(solution: Solution, max_poses: int) -> np.ndarray:
    """Sample indices for the strip: each pre-impact pose (the latest ones when there are many) plus
    poses spread evenly over the run, at most ``max_poses`` in all."""
    n = len(solution.t)
    ends = np.cumsum([len(s.t) for s in solution.steps]) - 1
    ends = ends[-(max_poses // 2):]
    spread = np.linspace(0, n - 1, max(2, max_poses - len(ends))).astype(int)
    return np.unique(np.concatenate((spread, ends)))


def _step_of_sample(solution: Solution) -> np.ndarray:
    return np.repeat(np.arange(len(solution.steps)), [len(s.t) for s in solution.steps])


def pose_segments(q: np.ndarray, r0: np.ndarray, params) -> dict[str, np.ndarray]:
    """World-frame segments of many poses: ``stance``, ``swing``, ``torso`` as (k, 2, 2) arrays."""
    points = positions_of_samples(q, params)  # (k, 6, 2), one call for all the poses
    foot = np.column_stack((np.asarray(r0, dtype=float), np.zeros(len(points))))
    hip, swing_foot, torso_tip = (points[:, POINT_NAMES.index(name)] + foot
                                  for name in ("hip", "swing_foot", "torso_tip"))
    return {"stance": np.stack((foot, hip), axis=1), "swing": np.stack((hip, swing_foot), axis=1),
            "torso": np.stack((hip, torso_tip), axis=1)}


def _rgba(color: str, alphas: np.ndarray) -> np.ndarray:
    from matplotlib.colors import to_rgba

    out = np.tile(np.array(to_rgba(color)), (len(alphas), 1))
    out[:, 3] = alphas
    return out


class StripArtists:
    """The stroboscopic strip of a walk on ``ax``, made once and moved by :meth:`update`.

    Three ``LineCollection`` s (leg 1, leg 2, torso: one segment per pose, older poses fainter), the
    ground line and the footholds (one triangle per step in the colour of the leg standing on it).
    """

    def __init__(self, ax, *, max_poses: int = STRIP_POSES, linewidth: float = 1.6, legend: bool = True,
                 sticky: bool = False):
        from matplotlib.collections import LineCollection
        from matplotlib.lines import Line2D

        self.ax, self.max_poses, self.sticky = ax, int(max_poses), sticky
        self._xlim = None
        kw = dict(linewidths=linewidth, capstyle="round", zorder=3)
        self.legs = [LineCollection([], linestyles=style, **kw) for style in LEG_LINESTYLES]
        self.torso = LineCollection([], **kw)
        for collection in (*self.legs, self.torso):
            ax.add_collection(collection)
        (self.ground,) = ax.plot([], [], color=COLORS["ground"], lw=1.2, zorder=1)
        self.footholds = [ax.plot([], [], "^", color=c, mec="k", mew=0.5, ms=6, ls="", zorder=4)[0]
                          for c in LEG_COLORS]
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("z [m]")
        if legend:
            handles = [Line2D([], [], color=c, ls=style, lw=2, label=name)
                       for c, style, name in zip(LEG_COLORS, LEG_LINESTYLES, LEG_NAMES)]
            handles += [Line2D([], [], color=COLORS["torso"], lw=2, label="torso"),
                        Line2D([], [], marker="^", color="0.5", mec="k", mew=0.5, ls="", label="stance foot")]
            ax.legend(handles=handles, loc="upper left", fontsize=7, ncol=4, framealpha=1.0,
                      handlelength=1.2, borderaxespad=0.3)

    def update(self, solution: Solution) -> None:
        p = solution.params
        picks = _pick_samples(solution, self.max_poses)
        step = _step_of_sample(solution)[picks]
        seg = pose_segments(solution.q[picks], solution.r0[picks], p)
        alphas = 0.25 + 0.75 * np.arange(1, len(picks) + 1) / len(picks)
        stance_leg = step % 2  # leg 1 stands in steps 1, 3, 5, ... (index 0, 2, 4, ...)
        for leg, collection in enumerate(self.legs):
            mine = np.concatenate((seg["stance"][stance_leg == leg], seg["swing"][stance_leg != leg]))
            a = np.concatenate((alphas[stance_leg == leg], alphas[stance_leg != leg]))
            collection.set_segments(mine)
            collection.set_color(_rgba(LEG_COLORS[leg], a))
        self.torso.set_segments(seg["torso"])
        self.torso.set_color(_rgba(COLORS["torso"], alphas))
        feet = np.array([s.r0 for s in solution.steps])
        for leg, marker in enumerate(self.footholds):
            mine = feet[leg::2]
            marker.set_data(mine, np.zeros_like(mine))
        # limits on a 0.5 m grid (sticky in a panel): nearby gaits share them, so no ticks are redrawn
        lo = min(-0.5, float(np.min(solution.hip_x)) - 0.6)
        self._xlim = x_min, x_max = grid_limits(self._xlim, lo, float(np.max(solution.hip_x)) + 0.6, 0.5, self.sticky)
        self.ground.set_data([x_min, x_max], [0.0, 0.0])
        set_limits(self.ax, (x_min, x_max), (-0.05, p.l1 + p.l3 + 0.25))  # room above the head for the legend

    @property
    def artists(self) -> tuple:
        """The artists that move with the walk."""
        return (*self.legs, self.torso, self.ground, *self.footholds)

    def clear(self) -> None:
        for collection in (*self.legs, self.torso):
            collection.set_segments([])
        for marker in self.footholds:
            marker.set_data([], [])


def _with_breaks(parts_x, parts_y):
    """Concatenate per-step arrays with a NaN between steps, so lines do not join across impacts."""
    xs, ys = [], []
    for x, y in zip(parts_x, parts_y):
        xs += [x, [np.nan]]
        ys += [y, [np.nan]]
    return (np.concatenate(xs), np.concatenate(ys)) if xs else (np.array([]), np.array([]))


class VelocityArtists:
    """Hip velocity l1 cos q1 dq1 against time, each completed step's mean, the target; impacts dotted."""

    def __init__(self, ax, legend: bool = True, sticky: bool = False):
        self.ax, self.sticky = ax, sticky
        self._xlim = self._ylim = None
        (self.velocity,) = ax.plot([], [], color=VELOCITY_COLOR, lw=1.0, label="hip velocity")
        (self.means,) = ax.plot([], [], color=MEAN_COLOR, lw=2.0, label="step mean")
        (self.impacts,) = ax.plot([], [], color="0.6", lw=0.7, ls=":", transform=ax.get_xaxis_transform(),
                                  label="impact")
        (self.target,) = ax.plot([], [], color="k", ls="--", lw=0.9, label="target")
        self.message = ax.text(0.5, 0.5, "", ha="center", va="center", transform=ax.transAxes, wrap=True)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("hip velocity [m/s]")
        ax.grid(alpha=0.3)
        self._legend = legend
        self._legend_target = "unset"

    @property
    def artists(self) -> tuple:
        """The artists that move with the walk."""
        return (self.velocity, self.means, self.impacts, self.target, self.message)

    def update(self, solution: Solution, metrics: GaitMetrics, target: float | None = None) -> None:
        steps = solution.steps
        v = [s.hip_velocity for s in steps]
        self.velocity.set_data(*_with_breaks([s.t for s in steps], v))
        done = [(s, m) for s, m in zip(steps, metrics.step_mean_velocities) if s.t_impact is not None
                or not metrics.fell]  # no "mean" for the step that fell
        self.means.set_data(*_with_breaks([[s.t[0], s.t[-1]] for s, _ in done], [[m, m] for _, m in done]))
        impacts = solution.impact_times
        self.impacts.set_data(*_with_breaks([[t, t] for t in impacts], [[0.0, 1.0] for _ in impacts]))
        t0, t1 = float(solution.t[0]), float(solution.t[-1])
        values = np.concatenate(v)
        lo, hi = float(np.min(values)), float(np.max(values))
        if target is not None:
            self.target.set_data([t0, t1], [target, target])
            self.target.set_label(f"target {target:g} m/s")
            lo, hi = min(lo, target), max(hi, target)
        else:
            self.target.set_data([], [])
        # limits on a 0.5 s / 0.25 m/s grid (sticky in a panel): nearby gaits share them, no ticks redrawn
        self._xlim = grid_limits(self._xlim, t0, t1, 0.5, self.sticky)
        self._ylim = grid_limits(self._ylim, lo - 0.05, hi + 0.3, 0.25, self.sticky)  # room for the legend
        set_limits(self.ax, self._xlim, self._ylim)
        self.message.set_text("")
        if self._legend and target != self._legend_target:  # a new legend only when its entries change
            handles = [self.velocity, self.means, self.impacts] + ([self.target] if target is not None else [])
            self.ax.legend(handles=handles, loc="upper right", fontsize=7, ncol=4, framealpha=1.0)
            self._legend_target = target

    def clear(self, message: str = "") -> None:
        for line in (self.velocity, self.means, self.impacts, self.target):
            line.set_data([], [])
        self.message.set_text(message)


def draw_strip(ax, solution: Solution, max_poses: int = STRIP_POSES) -> StripArtists:
    """A stroboscopic strip of the walk on ``ax``: poses spread over the run plus each pre-impact pose,
    older ones fainter, in the world frame (x = r0 + local x); legs coloured by identity."""
    strip = StripArtists(ax, max_poses=max_poses)
    strip.update(solution)
    return strip


def draw_velocity(ax, solution: Solution, metrics: GaitMetrics, target: float | None = None) -> VelocityArtists:
    """Forward hip velocity l1 cos q1 dq1 against time, each completed step's mean, the target; impacts
    dotted."""
    velocity = VelocityArtists(ax)
    velocity.update(solution, metrics, target)
    return velocity


class GainFigure:
    """The panel's figure (strip above, velocity below) on its own Agg canvas, made once, redrawn by
    :meth:`show` / :meth:`show_error` by moving its artists."""

    def __init__(self, figsize=PANEL_FIGSIZE, dpi=PANEL_DPI):
        self.figure, self.ax_strip, self.ax_velocity = two_row_figure(figsize, dpi)
        self.strip = StripArtists(self.ax_strip, sticky=True)
        self.velocity = VelocityArtists(self.ax_velocity, sticky=True)
        self.single = None  # the one pose drawn when a start cannot be simulated
        self.blitter = Blitter(self.figure, self.strip.artists + self.velocity.artists + (self.ax_strip.title,),
                               encoder=IndexedPNG())

    def show(self, solution: Solution, metrics: GaitMetrics, target: float | None = None) -> None:
        if self.single is not None:
            for artist in self.single.artists + (self.single.ground,):
                artist.remove()
                self.blitter.remove(artist)
            self.single = None
        self.strip.update(solution)
        self.velocity.update(solution, metrics, target)
        self.ax_strip.set_title(_title(metrics), fontsize=10)

    def show_error(self, q0, error: str, params=None) -> None:
        from bipedlab.viz import visualize

        self.strip.clear()
        if self.single is None:
            self.single = visualize(q0, 0.0, ax=self.ax_strip, params=params, ground=(-1.0, 1.0), limits=False,
                                    linewidth=1.6)
            self.blitter.add(*self.single.artists, self.single.ground)
        else:
            self.single.update(q0, 0.0)
        self.ax_strip.set_xlim(-1.0, 1.0)
        self.ax_strip.set_ylim(-0.05, 1.1)
        self.ax_strip.set_title("could not simulate this start", fontsize=10)
        self.velocity.clear(error)

    def png(self) -> bytes:
        """The figure as an indexed PNG: the moving artists redrawn over the cached axes
        (:class:`.rendering.Blitter`, :class:`.rendering.IndexedPNG`)."""
        return self.blitter.png()


def backward_steps(metrics: GaitMetrics) -> int:
    """How many completed steps landed behind the stance foot (step length <= 0: what the reward's
    ``forward_steps_only`` rule penalises)."""
    return int(np.count_nonzero(np.asarray(metrics.step_lengths[:metrics.num_steps]) <= 0))


def _backward_note(metrics: GaitMetrics) -> str:
    backward = backward_steps(metrics)
    return f" ({backward} of them backward)" if backward else ""


def _title(metrics: GaitMetrics) -> str:
    if metrics.fell:
        return (f"fell during step {metrics.num_steps + 1} after {plural(metrics.num_steps, 'completed step')}"
                f"{_backward_note(metrics)}, d = {metrics.distance:.2f} m")
    return (f"{metrics.status.value}: {plural(metrics.num_steps, 'step')}{_backward_note(metrics)}, "
            f"d = {metrics.distance:.2f} m")


def _last_completed_mean(metrics: GaitMetrics) -> float | None:
    """Mean hip velocity of the last step that ended in an impact (None if none did)."""
    n = metrics.num_steps
    return float(metrics.step_mean_velocities[n - 1]) if n >= 1 else None


def _reward_line(reward: float, reason: str | None, penalty: float) -> str:
    """The reward, and when it is the penalty, why (the objective's reason)."""
    if reason is None or reason == "ok":
        return f"reward f (eq. 14) {reward:.4g}"
    return f"reward f (eq. 14) {reward:.4g}: the penalty {penalty:g}, not the formula (reason: {reason})"


def metrics_text(metrics, reward, solution, elapsed, error, cost_of_transport=None, reward_reason=None,
                 penalty=PENALTY) -> str:
    """The panel's read-out: what happened, the metrics with their units, the reward (with the reason
    when it is the ``penalty``), the latency."""
    if metrics is None:
        return f"could not simulate: {error}"
    if metrics.fell:
        last = _last_completed_mean(metrics)
        head = (f"FELL during step {metrics.num_steps + 1}, after {plural(metrics.num_steps, 'completed step')}"
                f"{_backward_note(metrics)} in {metrics.duration:.2f} s  ({solution.message})")
        speed = ("mean velocity: none (no completed step)" if last is None else
                 f"mean velocity of the last completed step {last:.3f} m/s")
    else:
        head = (f"{solution.status.value}: {plural(metrics.num_steps, 'step')}{_backward_note(metrics)} in "
                f"{metrics.duration:.2f} s  ({solution.message})")
        speed = f"mean velocity (last step) {metrics.mean_velocity:.3f} m/s"
    lines = [
        head,
        f"{plural(metrics.strides.num_strides, 'stride')} among them (impacts at least "
        f"{100 * MIN_STRIDE_LENGTH:g} cm ahead, {1000 * MIN_STRIDE_INTERVAL:g} ms after the previous one)",
        f"{speed},  distance d {metrics.distance:.3f} m",
        f"effort (eq. 14) {metrics.effort:.0f} N·m/s per 1 ms sample,  CoT = effort/d {metrics.cost_of_transport:.0f} "
        f"per m (the report's; not dimensionless)",
        f"cost of transport E/(m g d) {cost_of_transport:.3g} (dimensionless: motor work per weight and distance)"
        if cost_of_transport is not None and math.isfinite(cost_of_transport) else
        "cost of transport E/(m g d): undefined (no forward distance)",
        _reward_line(reward, reward_reason, penalty),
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
    figure: GainFigure | None = None,
    rules: HybridRules = COURSE_RULES,
    picture: PanelPicture | None = None,
) -> GainView:
    """Slider values -> re-simulated walk, figure and metrics text (the panel's pure update function).

    The rest of the initial state comes from ``start`` (default: the course start). ``objective``
    (default: tracking ``target_velocity`` with w = (1, 0, 0), or the velocity itself) gives the shown
    reward. ``figure``: the :class:`GainFigure` to redraw (the panel passes its own; default a new one).
    ``rules``: the hybrid rules of the walk (and of the default objective). ``picture``: the panel's
    :class:`.canvas_view.PanelPicture` of ``figure``, which rasterises it for the view in use (the PNG, or
    the canvas view's scene, when ``png_bytes`` stays empty); default the PNG.
    Never raises for a bad gait: a fall is drawn, an impossible start is reported in the text.
    """
    t0 = time.perf_counter()
    start = start or GaitParameters()
    gait = GaitParameters(q0=start.q0, dq0=(start.dq0[0], start.dq0[1], dq3_0), alpha=alpha,
                          kp1=kp1, kd1=kd1, kp2=kp2, kd2=kd2)
    if objective is None:
        objective = GaitObjective(w1=1.0, target_velocity=target_velocity or 0.0, num_steps=num_steps,
                                  on_ground=False, params=params, rules=rules)
    figure = figure if figure is not None else GainFigure()
    solution = metrics = reward = reason = error = cot = None
    try:
        q0, dq0 = gait.initial_state()
        solution = simulate(q0, dq0, gait.controller(), num_steps, params, rules=rules)
        metrics = analyse(solution)
        evaluation = objective.reward(metrics)
        reward, reason = evaluation.value, evaluation.reason
        cot = metrics.dimensionless_cost_of_transport
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        error = str(exc)
        solution = metrics = None
    if solution is not None:
        figure.show(solution, metrics, target_velocity)
    else:
        figure.show_error(np.asarray(gait.q0, dtype=float), error, params)
    png = figure.png() if picture is None else picture.render()  # now: the latency includes the drawing
    elapsed = time.perf_counter() - t0
    text = metrics_text(metrics, reward, solution, elapsed, error, cot, reason, objective.penalty)
    return GainView(figure.figure, text, gait, solution, metrics, reward, elapsed, error, png, cot, reason)


class GainPanel(widgets.VBox):
    """Sliders + picture + metrics; ``sliders[name]``, ``image``, ``readout``, ``view``, ``updates``."""

    def __init__(self, start: GaitParameters | None = None, *, num_steps: int = 10,
                 target_velocity: float | None = None, params=None, rules: HybridRules = COURSE_RULES):
        self.start = start or GaitParameters()
        self.num_steps, self.target_velocity, self.params, self.rules = num_steps, target_velocity, params, rules
        values = {"kp1": self.start.kp1, "kd1": self.start.kd1, "kp2": self.start.kp2, "kd2": self.start.kd2,
                  "alpha": self.start.alpha, "dq3_0": self.start.dq0[2]}
        style = {"description_width": "110px"}
        self.sliders = {
            name: live_slider(
                value=float(np.clip(values[name], lo, hi)), min=lo, max=hi, step=step, description=label,
                continuous_update=True, readout_format=".3g", style=style,
                layout=widgets.Layout(width="420px"),
            )
            for name, (lo, hi, step, label) in SLIDERS.items()
        }
        self.figure = GainFigure()
        self.picture = PanelPicture(self.figure.blitter)  # the PNG, and the canvas view where it can be shown
        self.image = self.picture.image
        self.readout = self.picture.readout  # shown in the PNG view; the canvas view shows its own
        self.view: GainView | None = None
        self.updates = 0
        for slider in self.sliders.values():
            slider.observe(self._on_slider, names="value")
        self.update(**self.values())  # the first picture
        controls = widgets.VBox(list(self.sliders.values()) + [self.readout])
        super().__init__([widgets.HBox([controls]), *self.picture.widgets])

    def values(self) -> dict[str, float]:
        """The sliders' values by name (the keyword arguments of :meth:`update`)."""
        return {name: slider.value for name, slider in self.sliders.items()}

    def _on_slider(self, _change) -> None:
        self.update(**self.values())

    def update(self, kp1, kd1, kp2, kd2, alpha, dq3_0) -> GainView:
        """Re-simulate and redraw from slider values; returns (and keeps) the :class:`GainView`."""
        view = gain_view(kp1, kd1, kp2, kd2, alpha, dq3_0, start=self.start, num_steps=self.num_steps,
                         target_velocity=self.target_velocity, params=self.params, figure=self.figure,
                         rules=self.rules, picture=self.picture)
        self.picture.send(readout_html(view.text))
        self.view = view
        self.updates += 1
        return view


def gain_panel(start: GaitParameters | None = None, *, num_steps: int = 10,
               target_velocity: float | None = None, params=None,
               rules: HybridRules = COURSE_RULES) -> GainPanel:
    """The live gain panel (see the module docstring); ``start`` sets the slider defaults and the rest of
    the initial state (e.g. ``result.best`` of an optimisation), ``rules`` the hybrid rules of its walks."""
    return GainPanel(start, num_steps=num_steps, target_velocity=target_velocity, params=params, rules=rules)


__all__ = ["SLIDERS", "GainFigure", "GainPanel", "GainView", "StripArtists", "VelocityArtists", "draw_strip",
           "draw_velocity", "gain_panel", "gain_view", "metrics_text", "png_bytes",
           "backward_steps"]
