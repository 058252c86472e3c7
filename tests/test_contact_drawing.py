"""The contact picture of notebook 07 (issue 17): ground forces as arrows and the friction cone, in the
animation and in the static strip. Synthetic forces on a standing pose, so the expected geometry is
written from first principles (no simulation, no NMPC: a few tenths of a second)."""
import gc
import math
import re
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from bipedlab import continuous as cm  # noqa: E402
from bipedlab.continuous import drawing  # noqa: E402
from bipedlab.continuous.params import COULOMB_PARAMS, DEFAULT_CONTINUOUS_PARAMS  # noqa: E402
from bipedlab.continuous.touchdown import friction_cone_use  # noqa: E402
from bipedlab.widgets import nmpc_panel as npn  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore:Animation was deleted without rendering")
WEIGHT = COULOMB_PARAMS.weight  # 31 kg x 9.81 m/s^2 = 304.11 N
STAND = cm.standing_state(COULOMB_PARAMS, q_legs=0.2, settle=False)  # feet at z = 0, x = -+0.0993 m


def feet_of(x, p=COULOMB_PARAMS):
    pts = cm.forward_kinematics(x[:5], p, x[10:12])
    return pts.foot1, pts.foot2


def contact_on_new_axes(p=COULOMB_PARAMS, **options):
    ax = Figure().add_subplot()
    return drawing.ContactArtists(ax, p, **options)


def test_the_standing_pose_puts_the_feet_where_the_geometry_says():
    # the premise of the tests below: legs of 0.5 m at -+0.2 rad, feet on the ground l sin(0.2) either side
    foot1, foot2 = feet_of(STAND)
    assert abs(foot1[0] - foot2[0]) == pytest.approx(2 * 0.5 * math.sin(0.2), abs=1e-9)
    assert foot1[1] == pytest.approx(0.0, abs=1e-9) and foot2[1] == pytest.approx(0.0, abs=1e-9)


def test_an_arrow_at_a_loaded_foot_and_none_at_a_foot_in_the_air():
    contact = contact_on_new_axes()
    # foot 2 carries 4 % of the weight: below the 5 % rule, so it is in the air for the picture
    forces = np.array([[30.0, 200.0], [1.0, 0.04 * WEIGHT]])
    contact.update(STAND, forces)
    assert [a.get_visible() for a in contact.arrows] == [True, False]
    assert [r.get_visible() for r in contact.rays[0]] == [True, True]
    assert not any(r.get_visible() for r in contact.rays[1])
    assert contact.classes == ["inside", None]
    contact.update(STAND, np.array([[0.0, 0.0], [0.0, 0.06 * WEIGHT]]))  # now foot 1 is up, foot 2 down
    assert [a.get_visible() for a in contact.arrows] == [False, True]


def test_the_arrow_starts_at_the_foot_and_is_force_times_scale_long():
    scale = 2e-3  # [m per N]
    contact = contact_on_new_axes(force_scale=scale)
    forces = np.array([[30.0, 200.0], [-60.0, 150.0]])
    contact.update(STAND, forces)
    for arrow, foot, (fx, fz) in zip(contact.arrows, feet_of(STAND), forces):
        tail, tip = np.array(arrow.xyann), np.array(arrow.xy)
        assert tail == pytest.approx(foot, abs=1e-12)
        assert tip - tail == pytest.approx([fx * scale, fz * scale], abs=1e-12)
    # 30 N and 200 N at 2 mm per N: sqrt(30^2 + 200^2) = 202.24 N -> 0.40447 m
    assert np.hypot(*(np.array(contact.arrows[0].xy) - contact.arrows[0].xyann)) == pytest.approx(0.40447, abs=1e-5)


def test_a_force_too_long_for_the_view_is_cut_and_says_its_size():
    contact = contact_on_new_axes(force_scale=1e-3, max_length=0.5)
    contact.update(STAND, np.array([[0.0, 2000.0], [0.0, 0.0]]))  # 2 m of arrow at 1 mm per N
    arrow, label = contact.arrows[0], contact.labels[0]
    assert np.array(arrow.xy) - arrow.xyann == pytest.approx([0.0, 0.5], abs=1e-12)
    assert label.get_visible() and label.get_text() == "2000 N (cut)"


@pytest.mark.parametrize("mu", [0.8, 0.3])
def test_the_cone_rays_are_atan_mu_either_side_of_the_vertical(mu):
    contact = contact_on_new_axes(COULOMB_PARAMS.replace(friction_coefficient=mu))
    contact.update(STAND, np.array([[10.0, 200.0], [0.0, 0.0]]))
    foot = feet_of(STAND)[0]
    slopes = []
    for ray in contact.rays[0]:
        xs, zs = ray.get_data()
        assert (xs[0], zs[0]) == pytest.approx(tuple(foot), abs=1e-12)  # from the contact point
        dx, dz = xs[1] - xs[0], zs[1] - zs[0]
        assert dz > 0  # upward: the floor pushes, it cannot pull
        slopes.append(dx / dz)
    assert sorted(slopes) == pytest.approx([-mu, mu], rel=1e-12)  # tan(half-angle) = mu
    half_angle = math.degrees(math.atan2(abs(slopes[0]), 1.0))
    assert half_angle == pytest.approx({0.8: 38.6598, 0.3: 16.6992}[mu], abs=1e-4)


def test_a_floor_without_a_coulomb_limit_draws_no_cone_and_says_so():
    assert DEFAULT_CONTINUOUS_PARAMS.coulomb_limit is None and COULOMB_PARAMS.coulomb_limit == 0.8
    contact = contact_on_new_axes(DEFAULT_CONTINUOUS_PARAMS)
    contact.update(STAND, np.array([[500.0, 200.0], [0.0, 0.0]]))  # |f_x| / f_z = 2.5: no cone to leave
    assert contact.arrows[0].get_visible() and not any(r.get_visible() for r in contact.rays[0])
    assert contact.classes[0] == "no_cone"
    labels = [h.get_label() for h in contact.legend_handles()]
    assert any("no cone" in label for label in labels)
    # the same floor compared with a real one's mu: the same force is a slip demand
    compared = contact_on_new_axes(DEFAULT_CONTINUOUS_PARAMS, friction_coefficient=0.8)
    compared.update(STAND, np.array([[500.0, 200.0], [0.0, 0.0]]))
    assert compared.classes[0] == "outside" and all(r.get_visible() for r in compared.rays[0])


def test_a_force_outside_the_cone_gets_the_slip_style_not_by_hue_alone():
    contact = contact_on_new_axes()  # mu = 0.8
    contact.update(STAND, np.array([[-0.9 * 200.0, 200.0], [0.5 * 150.0, 150.0]]))  # 0.9 > mu; 0.5 < mu
    assert contact.classes == ["outside", "inside"]
    slip, fine = (a.arrow_patch for a in contact.arrows)
    assert slip.get_linestyle() == "--" and fine.get_linestyle() == "-"  # told apart by line style ...
    assert slip.get_edgecolor() != fine.get_edgecolor()  # ... and by colour
    contact.update(STAND, np.array([[0.795 * 200.0, 200.0], [0.0, 0.0]]))  # within 1 % below mu: at the edge
    assert contact.classes[0] == "at_edge" and contact.arrows[0].arrow_patch.get_linestyle() == "-."


def test_friction_cone_use_counts_samples_outside_and_at_the_edge():
    f_z = 200.0
    forces = np.array([
        [[0.5 * f_z, f_z], [0.0, 0.0]],          # inside, foot 2 in the air
        [[0.9 * f_z, f_z], [0.85 * f_z, f_z]],   # both outside: one sample
        [[0.8 * f_z, f_z], [0.1 * f_z, f_z]],    # exactly at mu: at the edge, not outside
        [[5.0, 0.04 * WEIGHT], [0.0, 0.0]],      # ratio 0.41 but below 5 % of the weight: not loaded
    ])
    use = friction_cone_use(forces, COULOMB_PARAMS)
    assert use.friction_coefficient == 0.8
    assert use.outside_samples == 1 and use.edge_samples == 1 and use.loaded_samples == 3
    assert use.inside.tolist() == [[True, False], [False, False], [False, True], [False, False]]
    assert np.isnan(use.ratio[3, 0]) and use.ratio[1, 0] == pytest.approx(0.9)
    none = friction_cone_use(forces, DEFAULT_CONTINUOUS_PARAMS)  # the report's floor: no cone
    assert none.friction_coefficient is None and none.outside_samples == 0 and none.loaded_samples == 3
    assert friction_cone_use(forces, DEFAULT_CONTINUOUS_PARAMS, friction_coefficient=0.8).outside_samples == 1
    with pytest.raises(ValueError, match="friction_coefficient"):
        friction_cone_use(forces, COULOMB_PARAMS, friction_coefficient=-1.0)
    with pytest.raises(ValueError, match="forces"):
        friction_cone_use(forces[:, 0], COULOMB_PARAMS)


def synthetic_run(p=COULOMB_PARAMS):
    """Four samples of the standing pose: both feet loaded, then foot 2 lifted, then a slip demand."""
    t = np.array([0.0, 0.05, 0.10, 0.15])
    x = np.tile(STAND, (4, 1))
    forces = np.array([[[10.0, 150.0], [-10.0, 150.0]], [[20.0, 300.0], [0.0, 0.0]],
                       [[300.0, 300.0], [0.0, 0.0]], [[0.0, 0.0], [0.0, 310.0]]])
    return SimpleNamespace(t=t, x=x, forces=forces, params=p, touchdowns=[(0.15, 1, 0.1)])


def test_the_animation_draws_the_arrows_of_each_frame_and_keeps_its_old_options():
    run = synthetic_run()
    anim = npn.animate_contact(run, fps=20.0)
    assert anim.num_frames == 4 and anim.contact is not None
    shown = []
    for i in range(anim.num_frames):
        anim.animation._func(i)
        shown.append(([a.get_visible() for a in anim.contact.arrows], list(anim.contact.classes)))
    assert shown == [([True, True], ["inside", "inside"]), ([True, False], ["inside", None]),
                     ([True, False], ["outside", None]), ([False, True], [None, "inside"])]
    texts = [t.get_text() for t in anim.figure.findobj(matplotlib.text.Text)]
    assert "200 N" in texts  # the scale bar: 0.2 m of arrow is 200 N at 1 mm per N
    assert "1 mm per N" in anim.alt_text and "mu = 0.8" in anim.alt_text  # the player's alt text
    plain = npn.animate_run(run.t, run.x, run.forces, run.params, fps=20.0)  # the old call, unchanged
    assert plain.contact is None and plain.figure.get_size_inches().tolist() == [7.0, 2.9]
    with pytest.raises(TypeError, match="contact_forces"):
        npn.animate_run(run.t, run.x, run.forces, run.params, contact_forces="yes")
    with pytest.raises(TypeError, match="ClosedLoopResult"):
        npn.animate_contact(object())
    del anim, plain  # never rendered: matplotlib warns when it collects them, so collect them here (filtered)
    gc.collect()


def test_the_static_strip_shows_one_panel_per_time_with_its_forces():
    run = synthetic_run(DEFAULT_CONTINUOUS_PARAMS)
    strip = drawing.contact_strip(run, [0.0, 0.1], friction_coefficient=0.8, title="strip")
    try:
        assert len(strip.axes) == 2 and strip.sample_indices.tolist() == [0, 2]
        assert [c.classes for c in strip.contacts] == [["inside", "inside"], ["outside", None]]
        assert [ax.get_title() for ax in strip.axes] == ["t = 0.000 s", "t = 0.100 s"]
        # each arrow of the strip says its force and ratio: 300 N and 300 N -> 424 N, ratio 1.00
        assert strip.contacts[1].labels[0].get_text() == "424 N\n|f_x|/f_z 1.00"
        legend = [t.get_text() for t in strip.figure.legends[0].get_texts()]
        assert "outside the cone: a slip demand" in legend and "friction cone, mu = 0.8" in legend
        assert len(drawing.contact_strip(run, frames=3).axes) == 3
        with pytest.raises(ValueError, match="within the run"):
            drawing.contact_strip(run, [1.0])
        # the most demanding sample of each half of the run: |f_x| / f_z = 1/15 of t = 0 vs 1/15 of t = 0.05,
        # then 1 (t = 0.10) vs none loaded but foot 2 (0, t = 0.15)
        assert drawing.demanding_times(run, 2).tolist() == [0.0, 0.1]
    finally:
        plt.close("all")


def test_the_animation_canvas_draws_each_frame_once_and_the_same_frames(monkeypatch):
    """animate_run's canvas skips the idle draw the animation writer asks for before it saves each frame
    (every frame was drawn twice): the frames must be the very ones a plain Agg canvas gives."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    run = synthetic_run()
    run.t, run.x, run.forces = run.t[:2], run.x[:2], run.forces[:2]
    fast = npn.animate_contact(run, fps=20.0)
    draws = []
    original = FigureCanvasAgg.draw
    monkeypatch.setattr(FigureCanvasAgg, "draw", lambda self, *a, **k: (draws.append(1), original(self, *a, **k))[1])
    fast_html = fast.to_jshtml()
    assert len(draws) <= fast.num_frames + 1  # once per frame (and at most one initial draw)
    monkeypatch.setattr(npn, "animation_canvas", lambda: FigureCanvasAgg)
    plain_html = npn.animate_contact(run, fps=20.0).to_jshtml()
    frames = [re.findall(r"data:image/png;base64,([A-Za-z0-9+/=\\n]+)", html) for html in (fast_html, plain_html)]
    assert len(frames[0]) == fast.num_frames and frames[0] == frames[1]  # the player's ids are random; the frames not
