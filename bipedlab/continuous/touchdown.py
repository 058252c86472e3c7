"""Which foot is down: the touchdown rule of the continuous model, written once for the NMPC's
event-driven gait clock (:meth:`bipedlab.controllers.nmpc.WalkingNMPC.observe`), the step count of a run
(:func:`detect_touchdowns`) and the stance markers of the panels (:func:`loaded_feet`).

The ground is a force field (eq. 49), so contact is a threshold on it: a foot is *loaded* while its normal
force exceeds FOOT_DOWN_FRACTION of the weight; it is *lifted* once it has been higher than FOOT_UP_HEIGHT;
a lifted foot that becomes loaded, at or below that height, *touches down* (and is no longer lifted).
A sample is *flight* when no foot is loaded (walking has none: some foot carries at least 5 % of the weight
at every sample); :func:`flight_episodes` says how long each flight lasts and how far the robot leaves the
floor in it. :func:`gait_regularity` measures how alike the steps of a run are (period-1 or not).
:func:`friction_cone_use` says where each loaded foot's force lies against the floor's friction cone.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from bipedlab.continuous.numeric import points_of_samples
from bipedlab.continuous.params import ContinuousParams, continuous_params
from bipedlab.continuous.symbolic import POINT_NAMES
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


class FlightEpisode(NamedTuple):
    """One run of consecutive flight samples (:func:`flight_episodes`): its ``start`` [s] (the first flight
    sample), its ``duration`` [s] (from there to the first sample at which a foot is loaded again: the
    episode to the sampling resolution), the ``foot`` that catches the body (0: foot 1, 1: foot 2; the one
    with the larger normal force at that sample) and its ``rise`` [m], how far that foot rose during the
    episode above its height at the sample before it: how far the robot left the floor."""

    start: float
    duration: float
    foot: int
    rise: float


def flight_episodes(t, x, forces, params: ContinuousParams | None = None) -> tuple[FlightEpisode, ...]:
    """The flight episodes of plant samples ``t`` (n,), ``x`` (n, 12), ``forces`` (n, 2, 2) (:func:`flight_samples`
    grouped into consecutive runs), in time order: what a flight fraction is made of. A skip or a run has
    episodes of tens of milliseconds with the feet centimetres up; a foot that lets go of the floor for a
    sample at a touchdown has one of a sample, with its foot a fraction of a millimetre up. An episode still
    running at the last sample ends there (its catching foot: the lower one)."""
    p = continuous_params(params)
    t = np.asarray(t, dtype=float)
    forces = np.asarray(forces, dtype=float)
    if t.ndim != 1 or forces.shape != (len(t), 2, 2) or np.shape(x) != (len(t), 12):
        raise ValueError(f"flight_episodes needs t (n,), x (n, 12) and forces (n, 2, 2) of one run, got shapes "
                         f"{t.shape}, {np.shape(x)}, {forces.shape}")
    flight = np.flatnonzero(flight_samples(forces, p))
    if len(flight) == 0:
        return ()
    heights = feet_of_samples(x, p)[:, :, 1]
    episodes = []
    for run in np.split(flight, np.flatnonzero(np.diff(flight) > 1) + 1):
        first, last = int(run[0]), int(run[-1])
        caught = last + 1 < len(t)
        end = last + 1 if caught else last
        foot = int(np.argmax(forces[end, :, 1])) if caught else int(np.argmin(heights[end]))
        before = heights[max(first - 1, 0), foot]
        episodes.append(FlightEpisode(float(t[first]), float(t[end] - t[first]), foot,
                                      float(heights[first:last + 1, foot].max() - before)))
    return tuple(episodes)


CONE_EDGE_FRACTION = 0.01
"""A loaded foot's force is *at the edge* of the friction cone when |f_x| / f_z is within this fraction of mu
below mu: the foot slides, or is about to (the Coulomb plant's smooth clip reaches mu N only asymptotically)."""
CONE_ROUND_OFF = 1e-9
"""Relative round-off allowed above mu before a force counts as *outside* the cone (the Coulomb plant's clip
never leaves the cone in exact arithmetic; its floating-point value may exceed mu f_z by a few ulps)."""


class FrictionConeUse(NamedTuple):
    """Where each loaded foot's ground force lies relative to the friction cone |f_x| <= mu f_z, per sample
    and foot (arrays of shape (..., 2)): ``loaded`` (:func:`loaded_feet`), ``ratio`` |f_x| / f_z (NaN where
    not loaded), and the three exclusive classes of a loaded foot, ``inside``, ``at_edge`` (within
    CONE_EDGE_FRACTION of mu) and ``outside`` (above mu: a *slip demand*, more than the floor can give).
    ``friction_coefficient``: the mu compared with; None when there is no cone (then all three are False)."""

    friction_coefficient: float | None
    loaded: np.ndarray
    ratio: np.ndarray
    inside: np.ndarray
    at_edge: np.ndarray
    outside: np.ndarray

    @property
    def outside_samples(self) -> int:
        """Samples where some foot's force lies outside the cone."""
        return int(np.count_nonzero(np.any(self.outside, axis=-1)))

    @property
    def edge_samples(self) -> int:
        """Samples where some foot's force is at the cone's edge (and none outside it)."""
        return int(np.count_nonzero(np.any(self.at_edge, axis=-1) & ~np.any(self.outside, axis=-1)))

    @property
    def loaded_samples(self) -> int:
        """Samples where some foot is loaded (the samples the cone is compared on)."""
        return int(np.count_nonzero(np.any(self.loaded, axis=-1)))


def friction_cone_use(forces, params: ContinuousParams, friction_coefficient: float | None = None
                      ) -> FrictionConeUse:
    """:class:`FrictionConeUse` of ground forces (..., 2, 2) [N]. The cone is the floor's
    (``params.coulomb_limit``) unless ``friction_coefficient`` gives one to compare with (for example a real
    floor's mu = 0.8 against a run on the report's floor, which has none)."""
    forces = np.asarray(forces, dtype=float)
    if forces.ndim < 2 or forces.shape[-2:] != (2, 2):
        raise ValueError(f"forces must have shape (..., 2, 2) (foot, [f_x, f_z]), got {forces.shape}")
    mu = params.coulomb_limit if friction_coefficient is None else real_number(
        friction_coefficient, "friction_coefficient", above=0.0, high=10.0)
    loaded = loaded_feet(forces, params)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(loaded, np.abs(forces[..., 0]) / forces[..., 1], np.nan)
    if mu is None:
        none = np.zeros(loaded.shape, dtype=bool)
        return FrictionConeUse(None, loaded, ratio, none, none.copy(), none.copy())
    outside = loaded & (ratio > mu * (1.0 + CONE_ROUND_OFF))
    at_edge = loaded & ~outside & (ratio >= mu * (1.0 - CONE_EDGE_FRACTION))
    inside = loaded & ~outside & ~at_edge
    return FrictionConeUse(float(mu), loaded, ratio, inside, at_edge, outside)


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


FEET = (POINT_NAMES.index("foot1"), POINT_NAMES.index("foot2"))
"""Where the two feet are among the points of :func:`bipedlab.continuous.numeric.points_of_samples`."""


def feet_of_samples(x, params: ContinuousParams) -> np.ndarray:
    """(n, 2, 2) the two feet's positions (foot, [x, z]) [m] at the states ``x`` (n, 12), in one call."""
    return points_of_samples(x, params)[:, FEET, :]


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
    feet = feet_of_samples(x, p).tolist()  # (n, foot, [x, z]); plain floats: the rule runs per sample
    normal = np.asarray(forces, dtype=float)[:, :, 1].tolist()
    weight = p.weight
    for k in range(len(t)):
        for i in range(2):
            event = foot_event(lifted[i], feet[k][i][1], normal[k][i], weight)
            lifted[i] = event.lifted
            if event.touchdown:
                touchdowns.append(Touchdown(float(t[k]), i, feet[k][i][0]))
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


def alternates_ahead(touchdowns) -> bool:
    """Whether every touchdown (in time order) is of the other foot than the one before it and ahead of it:
    issue 17's "alternating touchdowns, each ahead of the last" (a repeated touchdown of one foot, a bounce,
    or a foot put down behind the last breaks it; fewer than two touchdowns: True)."""
    return all(b.foot != a.foot and b.x > a.x for a, b in zip(touchdowns, touchdowns[1:]))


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


def _largest_relative_change(values: np.ndarray) -> float:
    """max_j |v_j - v_{j-1}| / |v_{j-1}|, with inf where v_{j-1} = 0 (no NaN, no division warning)."""
    previous = np.abs(values[:-1])
    change = np.abs(np.diff(values))
    safe = np.where(previous > 0, previous, 1.0)
    return float(np.max(np.where(previous > 0, change / safe, np.inf)))


def gait_regularity(touchdowns, skip: int = 3, tolerance: float = 0.05) -> GaitRegularity:
    """How alike the steps are after the first ``skip`` forward steps: a step is the foot's advance and the
    time from one touchdown to the next of :func:`alternating_touchdowns`; the change of step j is
    |s_j - s_{j-1}| / s_{j-1}. Period-1: every change of length and of duration within ``tolerance``.
    Fewer than two steps after the skipped ones: NaN changes and ``period_one`` False. A step of zero length
    or duration (two touchdowns in one sample) makes the next change infinite: such a gait is not period-1."""
    skip = integer(skip, "skip", low=0, high=10_000)
    tolerance = real_number(tolerance, "tolerance", above=0.0, high=1.0)
    chain = alternating_touchdowns(touchdowns)
    forward = [b.x > a.x for a, b in zip(chain, chain[1:])]
    lengths = np.array([b.x - a.x for a, b in zip(chain, chain[1:])])[skip:]
    durations = np.array([b.time - a.time for a, b in zip(chain, chain[1:])])[skip:]
    if len(lengths) < 2:
        return GaitRegularity(lengths, durations, float("nan"), float("nan"), False, skip, tolerance)
    length_change = _largest_relative_change(lengths)
    duration_change = _largest_relative_change(durations)
    period_one = bool(all(forward[skip:]) and length_change <= tolerance and duration_change <= tolerance)
    return GaitRegularity(lengths, durations, length_change, duration_change, period_one, skip, tolerance)
