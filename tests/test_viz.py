"""bipedlab.viz: frames match the kinematics, animation timing, GIF output, time plots."""
import math
import re

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from PIL import Image  # noqa: E402

import bipedlab  # noqa: E402
from bipedlab import viz  # noqa: E402
from bipedlab.three_link.kinematics import forward_kinematics  # noqa: E402


@pytest.fixture(scope="module")
def walk():
    return bipedlab.default_walk(num_steps=3)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.mark.parametrize("q, r0", [([0.3, -0.3, 0.2], 0.0), ([-0.1, 0.4, -0.2], 1.25), ([0.0, 0.0, 0.0], -0.5)])
def test_visualize_segments_match_forward_kinematics(q, r0):
    frame = viz.visualize(q, r0)
    pts = forward_kinematics(q)
    shift = np.array([r0, 0.0])
    stance = np.column_stack(frame.stance_leg.get_data())
    swing = np.column_stack(frame.swing_leg.get_data())
    torso = np.column_stack(frame.torso.get_data())
    masses = np.column_stack(frame.masses.get_data())
    np.testing.assert_allclose(stance, [shift, pts.hip + shift])
    np.testing.assert_allclose(swing, [pts.hip + shift, pts.swing_foot + shift])
    np.testing.assert_allclose(torso, [pts.hip + shift, pts.torso_tip + shift])
    np.testing.assert_allclose(masses, [pts.stance_mass + shift, pts.swing_mass + shift, pts.torso_mass + shift])
    ground_y = frame.ground.get_ydata()
    assert np.all(np.asarray(ground_y) == 0.0)


def test_frame_update_moves_artists():
    _, ax = plt.subplots()
    frame = viz.visualize([0.2, -0.2, 0.0], ax=ax)
    q_new, r0_new = [0.1, 0.3, -0.1], 0.7
    frame.update(q_new, r0_new)
    pts = forward_kinematics(q_new)
    np.testing.assert_allclose(np.column_stack(frame.swing_leg.get_data())[1], pts.swing_foot + [r0_new, 0])
    assert frame.ax is ax


def test_visualize_rejects_bad_pose():
    with pytest.raises(ValueError):
        viz.visualize([0.1, np.nan, 0.0])
    with pytest.raises(ValueError):
        viz.visualize([0.1, 0.2])


@pytest.mark.parametrize("skip", [1, 7, 20, 50])
def test_animation_frames_and_real_time_factor(walk, skip):
    anim = viz.animate(walk, skip=skip, interval_ms=20)
    assert anim.num_frames == math.ceil(len(walk.t) / skip)
    duration = walk.t[-1] - walk.t[0]
    assert anim.real_time_factor == pytest.approx(duration / (anim.num_frames * 0.020))
    assert anim.interval_ms == 20 and anim.fps == pytest.approx(50)


def test_default_interval_plays_in_real_time(walk):
    anim = viz.animate(walk, skip=20)
    assert anim.interval_ms == pytest.approx(20.0)
    assert anim.real_time_factor == pytest.approx(1.0, abs=0.03)
    faster = viz.animate(walk, skip=20, speed=2.0)
    assert faster.real_time_factor == pytest.approx(2 * anim.real_time_factor)


def test_larger_skip_raises_real_time_factor_at_fixed_interval(walk):
    factors = [viz.animate(walk, skip=k, interval_ms=20).real_time_factor for k in (5, 10, 20)]
    assert factors[0] < factors[1] < factors[2]


def test_animation_follows_r0(walk):
    anim = viz.animate(walk, skip=25)
    last = anim.num_frames - 1
    anim._update(last)
    k = anim.frame_indices[last]
    stance = np.column_stack(anim.frame.stance_leg.get_data())
    assert stance[0, 0] == pytest.approx(walk.r0[k])
    assert walk.r0[k] > 0.5  # three steps forward
    lo, hi = anim.frame.ax.get_xlim()
    assert lo < walk.hip_x[k] < hi


def test_measured_real_time_factor_positive(walk):
    anim = viz.animate(walk, skip=100)
    assert anim.measure() > 0
    assert anim.measured_real_time_factor == anim.measure()  # cached


def test_gif_save_is_readable(walk, tmp_path):
    anim = viz.animate(walk, skip=40, dpi=40)
    path = tmp_path / "walk.gif"
    anim.save(path)
    with Image.open(path) as im:
        assert im.format == "GIF"
        assert im.n_frames == anim.num_frames
        assert im.info["duration"] == pytest.approx(anim.interval_ms, abs=10)


@pytest.mark.slow
def test_jshtml_and_repr(walk):
    anim = viz.animate(walk, skip=50, dpi=30)
    html = anim._repr_html_()
    assert "<script" in html and "img" in html.lower()
    assert "real-time factor" in repr(anim)


def test_animate_rejects_bad_arguments(walk):
    for bad, error in ((0, ValueError), (-1, ValueError), (1.5, TypeError), (True, TypeError)):
        with pytest.raises(error, match=r"skip must be an integer in \[1, inf\)"):
            viz.animate(walk, skip=bad)
    with pytest.raises(ValueError):
        viz.animate(walk, interval_ms=0)
    with pytest.raises(ValueError):
        viz.animate(walk, camera="drone")


@pytest.mark.parametrize("plot", [viz.plot_angles, viz.plot_velocities, viz.plot_torques])
def test_time_plots_return_axes_with_lines(walk, plot):
    ax = plot(walk)
    assert ax.get_xlabel() == "t [s]"
    assert len(ax.get_lines()) >= 2
    assert ax.get_ylabel()
    impact_lines = [ln for ln in ax.get_lines() if ln.get_linestyle() == ":"]
    assert len(impact_lines) == walk.num_impacts
    _, given = plt.subplots()
    assert plot(walk, ax=given) is given


def test_joint_velocity_plot(walk):
    ax = viz.plot_velocities(walk, joints=True)
    assert "rad/s" in ax.get_ylabel()


def test_plot_strip(walk):
    ax = viz.plot_strip(walk, every=100)
    assert len(ax.get_lines()) > 10


# ------------------------------------------------------------------ issue 10, defect 7: colours, stance foot, footholds

def _step_index(walk, k):
    return int(np.searchsorted(np.cumsum([len(s.t) for s in walk.steps]), k, side="right"))


def _frame_in_step(anim, walk, step):
    """Draw the first animation frame whose sample lies in ``step`` (0-based) and return its sample."""
    for i, k in enumerate(anim.frame_indices):
        if _step_index(walk, k) == step:
            anim._update(i)
            return k
    raise AssertionError(f"no frame in step {step}")


def test_legs_keep_their_colours_through_impacts(walk):
    anim = viz.animate(walk, skip=10)
    frame = anim.frame
    _frame_in_step(anim, walk, 0)
    leg1 = frame.stance_leg.get_color()  # leg 1 stands in the first step ...
    leg2 = frame.swing_leg.get_color()
    assert leg1 != leg2
    _frame_in_step(anim, walk, 1)
    assert frame.swing_leg.get_color() == leg1  # ... and swings in the second: same colour
    assert frame.stance_leg.get_color() == leg2
    _frame_in_step(anim, walk, 2)
    assert frame.stance_leg.get_color() == leg1


def test_the_legs_differ_in_line_style_not_only_in_hue(walk):
    """Colour-blind readers (and grey-scale prints) tell the legs apart by their line style, which follows
    the leg through the impacts as its colour does."""
    anim = viz.animate(walk, skip=10)
    frame = anim.frame
    _frame_in_step(anim, walk, 0)
    leg1, leg2 = frame.stance_leg.get_linestyle(), frame.swing_leg.get_linestyle()
    assert {leg1, leg2} == {"-", "--"}
    _frame_in_step(anim, walk, 1)
    assert (frame.stance_leg.get_linestyle(), frame.swing_leg.get_linestyle()) == (leg2, leg1)
    key = {text.get_text(): handle.get_linestyle() for text, handle in
           zip(anim.frame.ax.get_legend().get_texts(), anim.frame.ax.get_legend().legend_handles)}
    assert key["leg 1"] == leg1 and key["leg 2"] == leg2


def test_the_gain_panels_strip_draws_the_legs_in_two_line_styles():
    from bipedlab.widgets.gains import StripArtists

    fig, ax = plt.subplots()
    strip = StripArtists(ax)
    styles = [tuple(map(str, collection.get_linestyle())) for collection in strip.legs]
    assert len(set(styles)) == 2, styles
    plt.close(fig)


def _marked_stance_foot(ax):
    return [ln for ln in ax.get_lines() if ln.get_marker() == "^" and len(ln.get_xdata()) == 1]


def test_the_stance_foot_is_marked_in_its_legs_colour(walk):
    anim = viz.animate(walk, skip=10)
    for step in (0, 1, 2):
        k = _frame_in_step(anim, walk, step)
        (marker,) = _marked_stance_foot(anim.frame.ax)
        assert marker.get_xdata()[0] == pytest.approx(walk.r0[k]) and marker.get_ydata()[0] == 0.0
        assert marker.get_markerfacecolor() == anim.frame.stance_leg.get_color()


def test_footholds_appear_as_they_are_made(walk):
    anim = viz.animate(walk, skip=10)
    prints = [ln for ln in anim.frame.ax.get_lines() if ln.get_marker() == "|"]
    assert len(prints) == 1
    feet = [s.r0 for s in walk.steps]
    for step in range(len(walk.steps)):
        _frame_in_step(anim, walk, step)
        np.testing.assert_allclose(prints[0].get_xdata(), feet[:step + 1])  # none from the future


def test_walk_pictures_have_a_legend(walk):
    anim = viz.animate(walk, skip=50)
    texts = [t.get_text() for t in anim.frame.ax.get_legend().get_texts()]
    assert {"leg 1", "leg 2", "torso", "stance foot", "footholds"} <= set(texts)
    ax = viz.plot_strip(walk, every=100)
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "leg 1" in texts and "leg 2" in texts


def test_strip_colours_legs_and_footholds_by_identity(walk):
    ax = viz.plot_strip(walk, every=100)
    feet = np.array([s.r0 for s in walk.steps])
    triangles = [ln for ln in ax.get_lines() if ln.get_marker() == "^"]
    assert len(triangles) == 2  # one per leg, in the leg's colour
    np.testing.assert_allclose(sorted(np.concatenate([t.get_xdata() for t in triangles])), np.sort(feet))
    first = next(t for t in triangles if np.isclose(t.get_xdata()[0], feet[0]))
    np.testing.assert_allclose(first.get_xdata(), feet[0::2])  # leg 1 stands on steps 1, 3, 5, ...
    legs = {ln.get_color() for ln in ax.get_lines()
            if ln.get_marker() == "None" and ln.get_color() not in (viz.COLORS["torso"], viz.COLORS["ground"])}
    assert legs == {first.get_color(), next(t for t in triangles if t is not first).get_color()}


# ------------------------------------------------------------------ issue 16: keys and colour bars

def test_plural_says_one_step_and_two_steps():
    assert viz.plural(1, "counted step") == "1 counted step"
    assert viz.plural(0, "counted step") == "0 counted steps"
    assert viz.plural(2, "forward step") == "2 forward steps"


def test_poses_coloured_by_time_get_a_colour_bar_and_the_dashed_leg_a_key():
    from bipedlab import continuous as cm

    p = cm.DEFAULT_CONTINUOUS_PARAMS
    x = np.tile(cm.standing_state(p, settle=False), (5, 1))
    t = np.linspace(0.0, 0.4, 5)
    fig, ax = plt.subplots()
    cm.draw_frames(ax, t, x, p, every=0.1)
    (bar_axes,) = [a for a in fig.axes if a is not ax]
    assert bar_axes.get_ylabel() == "t [s]" and bar_axes.get_ylim() == pytest.approx((0.0, 0.4))
    key = {text.get_text(): handle.get_linestyle() for text, handle in
           zip(ax.get_legend().get_texts(), ax.get_legend().legend_handles)}
    assert key["leg 1"] == "-" and key["leg 2"] == "--" and "torso" in key


def test_a_short_run_widens_its_frames_instead_of_shrinking_the_axes():
    """A run that travels a few centimetres in a wide axes: equal aspect by widening the x range (the axes keep
    their box), with every drawn pose inside the limits and the floor line from 5 cm below z = 0."""
    from bipedlab import continuous as cm

    p = cm.DEFAULT_CONTINUOUS_PARAMS
    x = np.tile(cm.standing_state(p, settle=False), (5, 1))
    x[:, 0] += np.linspace(0.0, 0.04, 5)
    fig, ax = plt.subplots(figsize=(13, 3.5))
    cm.draw_frames(ax, np.linspace(0.0, 0.25, 5), x, p, every=0.05)
    fig.canvas.draw()
    kept, drawn = ax.get_position(original=True), ax.get_position(original=False)
    assert drawn.width == pytest.approx(kept.width) and drawn.height == pytest.approx(kept.height)
    (x_lo, x_hi), (z_lo, z_hi) = ax.get_xlim(), ax.get_ylim()
    box = ax.get_window_extent()
    assert (x_hi - x_lo) / (z_hi - z_lo) == pytest.approx(box.width / box.height, rel=1e-3)
    assert x_hi - x_lo > 2.0 and z_lo == pytest.approx(-0.05) and z_hi == pytest.approx(1.0)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(4, 4))   # a narrow axes keeps the floor and the heights, the x range widened
    cm.draw_frames(ax, np.linspace(0.0, 0.25, 5), x, p, every=0.05)
    fig.canvas.draw()
    assert ax.get_ylim() == pytest.approx((-0.05, 1.0)) and ax.get_xlim()[1] - ax.get_xlim()[0] >= 1.2
    plt.close(fig)


def test_the_animation_player_describes_its_picture():
    """The course site shows the player's frame image: it carries alt text for readers who do not see it."""
    from matplotlib.animation import FuncAnimation

    fig, ax = plt.subplots(figsize=(1, 1), dpi=20)
    (line,) = ax.plot([0, 1], [0, 1])
    animation = FuncAnimation(fig, lambda i: (line,), frames=2)
    player = viz.animation_player_html(animation, 10.0, 'two "frames" of a line')
    plt.close(fig)
    images = re.findall(r"<img[^>]*>", player)
    assert len(images) == 1 and 'alt="two &quot;frames&quot; of a line"' in images[0]
    assert "https://" not in player  # matplotlib's Font Awesome link: the player works offline


def test_the_animation_draws_each_frame_once_and_the_same_frames(walk, monkeypatch):
    """The animation's canvas skips the idle draw the writer asks for before it saves each frame (every frame
    was drawn twice): the frames must be the very ones a plain Agg canvas gives."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    skip = len(walk.t) // 4  # 5 frames
    anim = viz.animate(walk, skip=skip)
    draws = []
    original = FigureCanvasAgg.draw
    monkeypatch.setattr(FigureCanvasAgg, "draw", lambda self, *a, **k: (draws.append(1), original(self, *a, **k))[1])
    fast_html = anim.to_jshtml()
    assert len(draws) <= anim.num_frames + 1  # once per frame (and at most one initial draw)
    draws.clear()
    monkeypatch.setattr(viz, "animation_canvas", lambda: FigureCanvasAgg)
    plain = viz.animate(walk, skip=skip)
    plain_html = plain.to_jshtml()
    assert len(draws) >= 2 * plain.num_frames  # what the plain canvas did: the test can fail
    frames = [re.findall(r"data:image/png;base64,([A-Za-z0-9+/=\\n]+)", html) for html in (fast_html, plain_html)]
    assert len(frames[0]) == anim.num_frames and frames[0] == frames[1]
