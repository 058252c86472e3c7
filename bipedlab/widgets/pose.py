"""A slider panel that poses the biped by q1, q2, q3 (notebook 01, direct and inverse kinematics).

:func:`pose_panel` returns a :class:`PosePanel`, an ipywidgets ``VBox`` with three sliders, a picture of
the pose (drawn with :func:`bipedlab.viz.visualize` on an Agg canvas and shown as a PNG ``Image`` widget,
so it needs no interactive matplotlib backend) and a read-out: the hip, swing-foot and torso-tip
coordinates, the swing-foot height z_swf and the inverse-kinematics round trip q -> points -> q.

Everything the panel shows comes from :func:`pose_readout`, a pure function, and
:meth:`PosePanel.update` redraws from the slider values: tests drive both without a Jupyter kernel.
"""
from __future__ import annotations

import html
import math

import ipywidgets as widgets
import numpy as np

from bipedlab.validation import as_vector
from bipedlab.params import params_or_default
from bipedlab.three_link.kinematics import UnreachableError
from bipedlab.three_link.kinematics import forward_kinematics
from bipedlab.three_link.kinematics import inverse_kinematics
from bipedlab.three_link.kinematics import swing_foot_height
from bipedlab.params import BipedParams
from bipedlab.widgets.rendering import Blitter

SLIDER_RANGE = (-math.pi / 2, math.pi / 2)
SLIDER_STEP = 0.005  # [rad]; with the 640 px layout the track is ~470 px for pi rad (~150 px per rad)
DEFAULT_POSE = (0.3, -0.3, 0.1)


def pose_readout(q, params: BipedParams | None = None) -> dict:
    """What the panel shows for pose q [rad]: key points [m], swing-foot height [m], the IK round trip.

    Keys: ``q``, ``hip``, ``swing_foot``, ``torso_tip`` ((x, z) arrays), ``swing_foot_height``,
    ``ik_from_points`` (q from hip + swing foot + torso tip), ``ik_error`` (max |q - ik|, rad),
    ``ik_from_foot`` (q from the swing foot alone: the upright branch, or None when undetermined),
    ``ik_foot_message`` (why the foot-only inverse is undetermined or differs, else "").
    """
    p = params_or_default(params)
    q = as_vector(q, 3, "q")
    pts = forward_kinematics(q, p)
    back = inverse_kinematics(hip=pts.hip, swing_foot=pts.swing_foot, torso_tip=pts.torso_tip, params=p, tol=1e-7)
    try:
        from_foot = inverse_kinematics(swing_foot=pts.swing_foot, torso_angle=float(q[2]), params=p, tol=1e-7)
        differs = not np.allclose(from_foot, q, atol=1e-6)
        message = (
            "the swing foot alone gives the other branch (hip on the lower side of the foot-to-foot line)"
            if differs else ""
        )
    except UnreachableError as error:
        from_foot, message = None, f"swing foot alone: {error}"
    return {
        "q": q,
        "hip": pts.hip,
        "swing_foot": pts.swing_foot,
        "torso_tip": pts.torso_tip,
        "swing_foot_height": float(swing_foot_height(q, p)),
        "ik_from_points": back,
        "ik_error": float(np.max(np.abs(back - q))),
        "ik_from_foot": from_foot,
        "ik_foot_message": message,
    }


def _fmt(v) -> str:
    return "(" + ", ".join(f"{x:+.3f}" for x in v) + ")"


def readout_html(readout: dict) -> str:
    """The read-out as a small HTML table."""
    rows = [
        ("hip (x, z)", _fmt(readout["hip"]) + " m"),
        ("swing foot (x, z)", _fmt(readout["swing_foot"]) + " m"),
        ("torso tip (x, z)", _fmt(readout["torso_tip"]) + " m"),
        ("swing-foot height z<sub>swf</sub>", f"{readout['swing_foot_height']:+.4f} m"
         + (" &nbsp;<b>(below ground)</b>" if readout["swing_foot_height"] < -1e-12 else "")),
        ("IK(hip, swing foot, tip)", _fmt(readout["ik_from_points"]) + " rad"),
        ("round-trip error", f"{readout['ik_error']:.1e} rad"),
        ("IK(swing foot only)", "—" if readout["ik_from_foot"] is None else _fmt(readout["ik_from_foot"]) + " rad"),
    ]
    body = "".join(f"<tr><td style='padding-right:1em'>{k}</td><td><code>{v}</code></td></tr>" for k, v in rows)
    note = readout["ik_foot_message"]
    extra = f"<p style='max-width:28em'><i>{html.escape(note)}</i></p>" if note else ""
    return f"<table>{body}</table>{extra}"


class PosePanel(widgets.VBox):
    """Sliders q1, q2, q3 [rad] -> picture + read-out. ``update()`` redraws from the slider values."""

    def __init__(self, params: BipedParams | None = None, q0=DEFAULT_POSE, *, dpi: int = 80):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        from bipedlab.viz import visualize

        self.params = params_or_default(params)
        q0 = as_vector(q0, 3, "q0")
        labels = ("q1 stance", "q2 swing", "q3 torso")
        self.sliders = [
            widgets.FloatSlider(value=float(v), min=SLIDER_RANGE[0], max=SLIDER_RANGE[1], step=SLIDER_STEP,
                                description=f"{name} [rad]", continuous_update=True, readout_format=".3f",
                                style={"description_width": "110px"}, layout=widgets.Layout(width="640px"))
            for v, name in zip(q0, labels)
        ]
        self.figure = Figure(figsize=(4.2, 3.6), dpi=dpi)
        FigureCanvasAgg(self.figure)
        ax = self.figure.add_subplot(1, 1, 1)
        self.frame = visualize(q0, 0.0, ax=ax, params=self.params)
        (self._height_line,) = ax.plot([], [], ":", color="0.4", lw=1, label="z_swf")
        reach = self.params.l1 + max(self.params.l2, self.params.l3)
        ax.set_xlim(-reach, reach)
        ax.set_ylim(-self.params.l2 - 0.05, self.params.l1 + self.params.l3 + 0.05)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=7, framealpha=1.0)
        self.figure.tight_layout()
        # the axes never change: only the biped and the z_swf line are redrawn, over a cached background
        self.blitter = Blitter(self.figure, self.frame.artists + (self._height_line,))
        self.image = widgets.Image(format="png", layout=widgets.Layout(width="340px"))
        self.readout = widgets.HTML()
        self.last = None
        super().__init__([widgets.VBox(self.sliders), widgets.HBox([self.image, self.readout])])
        for slider in self.sliders:
            slider.observe(self._on_change, names="value")
        self.update()

    @property
    def q(self) -> np.ndarray:
        return np.array([s.value for s in self.sliders])

    def _on_change(self, change) -> None:
        self.update()

    def update(self, q=None) -> dict:
        """Redraw for q (default: the slider values; a given q also moves the sliders) and return the
        :func:`pose_readout` shown."""
        if q is not None:
            q = as_vector(q, 3, "q")
            for slider, value in zip(self.sliders, q):
                slider.unobserve(self._on_change, names="value")
                slider.value = float(np.clip(value, slider.min, slider.max))
                slider.observe(self._on_change, names="value")
        q = self.q
        readout = pose_readout(q, self.params)
        self.frame.update(q, 0.0)
        foot = readout["swing_foot"]
        self._height_line.set_data([foot[0], foot[0]], [0.0, foot[1]])
        self.image.value = self.blitter.png()
        self.readout.value = readout_html(readout)
        self.last = readout
        return readout


def pose_panel(params: BipedParams | None = None, q0=DEFAULT_POSE) -> PosePanel:
    """The slider panel posing the biped by q1, q2, q3 (display it as the last expression of a cell)."""
    return PosePanel(params, q0)


__all__ = ["PosePanel", "pose_panel", "pose_readout", "readout_html"]
