"""Which foot is down: the touchdown rule of the continuous model, written once for the NMPC's
event-driven gait clock (:meth:`bipedlab.controllers.nmpc.WalkingNMPC.observe`), the step count of a run
(:func:`detect_touchdowns`) and the stance markers of the panels (:func:`loaded_feet`).

The ground is a force field (eq. 49), so contact is a threshold on it: a foot is *loaded* while its normal
force exceeds FOOT_DOWN_FRACTION of the weight; it is *lifted* once it has been higher than FOOT_UP_HEIGHT;
a lifted foot that becomes loaded, at or below that height, *touches down* (and is no longer lifted).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from bipedlab.continuous.numeric import forward_kinematics
from bipedlab.continuous.params import ContinuousParams, continuous_params

FOOT_DOWN_FRACTION = 0.05
"""A foot is *down* (loaded) when its normal force exceeds this fraction of the body weight."""
FOOT_UP_FORCE = 1.0
"""Both feet below this normal force [N] count as flight."""
FOOT_UP_HEIGHT = 0.005
"""A foot counts as lifted (so that its next contact is a touchdown) once it is this high above z = 0 [m]."""


def loaded_feet(forces: np.ndarray, params: ContinuousParams) -> np.ndarray:
    """(..., 2) bool from ground forces (..., 2, 2): foot i carries more than FOOT_DOWN_FRACTION of the
    weight (the stance feet)."""
    return np.asarray(forces)[..., 1] > FOOT_DOWN_FRACTION * params.weight


class FootEvent(NamedTuple):
    """One foot after one sample: ``lifted`` (higher than FOOT_UP_HEIGHT since its last touchdown) and
    ``touchdown`` (this sample is a touchdown)."""

    lifted: bool
    touchdown: bool


def foot_event(lifted: bool, height: float, normal_force: float, weight: float) -> FootEvent:
    """The touchdown rule for one foot at one sample: ``lifted`` before the sample, the foot's ``height``
    [m], its ``normal_force`` [N] and the body ``weight`` [N]. A foot above FOOT_UP_HEIGHT is lifted and
    cannot touch down in that sample; a lifted foot at or below it touches down once loaded."""
    if height > FOOT_UP_HEIGHT:
        return FootEvent(lifted=True, touchdown=False)
    if lifted and normal_force > FOOT_DOWN_FRACTION * weight:
        return FootEvent(lifted=False, touchdown=True)
    return FootEvent(lifted=lifted, touchdown=False)


class Touchdown(NamedTuple):
    time: float  # [s]
    foot: int  # 0: foot 1, 1: foot 2
    x: float  # the foot's horizontal position [m]


class Footfalls(NamedTuple):
    """The touchdowns of a run in order, the forward steps among them and the flight fraction."""

    touchdowns: list
    steps: int
    flight_fraction: float


def detect_touchdowns(t, x, forces, params: ContinuousParams | None = None) -> Footfalls:
    """:class:`Footfalls` from plant samples ``t`` (n,), ``x`` (n, 12), ``forces`` (n, 2, 2): a touchdown
    follows :func:`foot_event`; a forward step is a touchdown of the other foot than the previous touchdown,
    ahead of it; flight: both normal forces below FOOT_UP_FORCE."""
    p = continuous_params(params)
    lifted = [False, False]
    touchdowns = []
    for k in range(len(t)):
        pts = forward_kinematics(x[k, :5], p, x[k, 10:12])
        for i, foot in enumerate((pts.foot1, pts.foot2)):
            event = foot_event(lifted[i], foot[1], forces[k, i, 1], p.weight)
            lifted[i] = event.lifted
            if event.touchdown:
                touchdowns.append(Touchdown(float(t[k]), i, float(foot[0])))
    steps = 0
    last = None
    for td in touchdowns:
        if last is not None and td.foot != last.foot and td.x > last.x:
            steps += 1
        if last is None or td.foot != last.foot:
            last = td
    both_up = np.mean((forces[:, 0, 1] < FOOT_UP_FORCE) & (forces[:, 1, 1] < FOOT_UP_FORCE)) if len(t) else 0.0
    return Footfalls(touchdowns, steps, float(both_up))
