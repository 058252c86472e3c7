"""Which foot is down: the touchdown rule of the continuous model, written once for the NMPC's
event-driven gait clock (:meth:`bipedlab.controllers.nmpc.WalkingNMPC.observe`), the step count of a run
(:func:`detect_touchdowns`) and the stance markers of the panels (:func:`loaded_feet`).

The ground is a force field (eq. 49), so contact is a threshold on it: a foot is *loaded* while its normal
force exceeds FOOT_DOWN_FRACTION of the weight; it is *lifted* once it has been higher than FOOT_UP_HEIGHT;
a lifted foot that becomes loaded, at or below that height, *touches down* (and is no longer lifted).
A sample is *flight* when no foot is loaded (walking has none: some foot carries at least 5 % of the weight
at every sample). :func:`gait_regularity` measures how alike the steps of a run are (period-1 or not).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from bipedlab.continuous.numeric import forward_kinematics
from bipedlab.continuous.params import ContinuousParams, continuous_params
from bipedlab.validation import integer, real_number

FOOT_DOWN_FRACTION = 0.05
"""A foot is *down* (loaded) when its normal force exceeds this fraction of the body weight."""
FOOT_UP_HEIGHT = 0.005
"""A foot counts as lifted (so that its next contact is a touchdown) once it is this high above z = 0 [m]."""


def loaded_feet(forces: np.ndarray, params: ContinuousParams) -> np.ndarray:
    """(..., 2) bool from ground forces (..., 2, 2): foot i carries at least FOOT_DOWN_FRACTION of the
    weight (the stance feet)."""
    return np.asarray(forces)[..., 1] >= FOOT_DOWN_FRACTION * params.weight


def flight_samples(forces: np.ndarray, params: ContinuousParams) -> np.ndarray:
    """(...,) bool from ground forces (..., 2, 2): no foot is loaded (:func:`loaded_feet`), a flight phase."""
    return ~np.any(loaded_feet(forces, params), axis=-1)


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
    if lifted and normal_force >= FOOT_DOWN_FRACTION * weight:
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
    ahead of it; flight fraction: the share of samples where no foot is loaded (:func:`flight_samples`)."""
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
    flight = float(np.mean(flight_samples(forces, p))) if len(t) else 0.0
    return Footfalls(touchdowns, forward_steps(touchdowns), flight)


def alternating_touchdowns(touchdowns) -> list:
    """The touchdowns with a repeated touchdown of the same foot dropped (the chain :func:`detect_touchdowns`
    counts along: each of its pairs is a forward step when the second is ahead of the first)."""
    chain = []
    for td in touchdowns:
        if not chain or td.foot != chain[-1].foot:
            chain.append(td)
    return chain


def forward_steps(touchdowns) -> int:
    """The forward steps among ``touchdowns`` (in time order): a touchdown of the other foot than the previous
    one of :func:`alternating_touchdowns`, ahead of it. Prepend the last touchdown before a stretch of a run
    to count the steps of that stretch from its first touchdown on."""
    chain = alternating_touchdowns(touchdowns)
    return sum(1 for a, b in zip(chain, chain[1:]) if b.x > a.x)


class GaitRegularity(NamedTuple):
    """Step lengths [m] and durations [s] of consecutive forward steps after the first ``skipped``, and the
    largest relative change of each from one step to the next (``length_change``, ``duration_change``: 0.05 is
    5 %); ``period_one``: both within ``tolerance``, and every touchdown counted was a forward step."""

    lengths: np.ndarray
    durations: np.ndarray
    length_change: float
    duration_change: float
    period_one: bool
    skipped: int
    tolerance: float


def gait_regularity(touchdowns, skip: int = 3, tolerance: float = 0.05) -> GaitRegularity:
    """How alike the steps are after the first ``skip`` forward steps: a step is the foot's advance and the
    time from one touchdown to the next of :func:`alternating_touchdowns`; the change of step j is
    |s_j - s_{j-1}| / s_{j-1}. Period-1: every change of length and of duration within ``tolerance``.
    Fewer than two steps after the skipped ones: NaN changes and ``period_one`` False."""
    skip = integer(skip, "skip", low=0, high=10_000)
    tolerance = real_number(tolerance, "tolerance", above=0.0, high=1.0)
    chain = alternating_touchdowns(touchdowns)
    forward = [b.x > a.x for a, b in zip(chain, chain[1:])]
    lengths = np.array([b.x - a.x for a, b in zip(chain, chain[1:])])[skip:]
    durations = np.array([b.time - a.time for a, b in zip(chain, chain[1:])])[skip:]
    if len(lengths) < 2:
        return GaitRegularity(lengths, durations, float("nan"), float("nan"), False, skip, tolerance)
    length_change = float(np.max(np.abs(np.diff(lengths)) / np.abs(lengths[:-1])))
    duration_change = float(np.max(np.abs(np.diff(durations)) / durations[:-1]))
    period_one = bool(all(forward[skip:]) and length_change <= tolerance and duration_change <= tolerance)
    return GaitRegularity(lengths, durations, length_change, duration_change, period_one, skip, tolerance)
