"""Issue 17's bar on the robot, WalkingNMPC's defaults: ``closed_loop(WalkingNMPC(v_target=v), 15.0)`` from
standing at rest, at two of its three speeds, the slow gait (0.3 m/s) and the fast one (0.5 m/s)
(``benchmarks/nmpc_closed_loop_runs.py --scheduled`` runs all three and stores them; the solve times, a
property of the machine, are the benchmark's, not a test's). What the robot does not meet yet is written as
a strict expected failure: the day it is met, the test says so."""
from __future__ import annotations

import pytest

from bipedlab.continuous.actuator import LEG_ACTUATOR, YIELD_TOLERANCE
from bipedlab.continuous.params import COULOMB_PARAMS
from bipedlab.continuous.touchdown import alternates_ahead, flight_episodes, gait_regularity
from bipedlab.controllers import nmpc

DURATION = 15.0
_WALKS = {}


def robot_walk(v_target: float) -> nmpc.ClosedLoopResult:
    """The 15 s walk at ``v_target`` [m/s], run once per test session."""
    if v_target not in _WALKS:
        _WALKS[v_target] = nmpc.closed_loop(nmpc.WalkingNMPC(v_target=v_target), DURATION)
    return _WALKS[v_target]


@pytest.mark.slow
@pytest.mark.parametrize("v_target", [0.3, 0.5])
def test_the_robot_walks_15_s_from_standing_as_a_robot_could(v_target):
    """No fall and no slip for the whole 15 s; at least 30 forward steps; period-1 after the first three
    steps (step length and duration within 5 %); the leg force within the actuator's limit (the plant's leg
    yields there) and every ground force inside the floor's cone; the delay modelled."""
    r = robot_walk(v_target)
    assert r.delay and r.params == COULOMB_PARAMS
    assert r.status == "completed" and not r.fell and not r.slipped
    assert r.t[-1] == pytest.approx(DURATION)
    assert r.steps >= 30
    assert gait_regularity(r.touchdowns, skip=3).period_one
    assert r.peak_leg_force <= LEG_ACTUATOR.force_limit + YIELD_TOLERANCE
    assert r.peak_friction_ratio <= COULOMB_PARAMS.friction_coefficient * (1 + 1e-9)


BOUNCE = pytest.mark.xfail(strict=True, reason="at 0.5 m/s foot 2's first touchdown bounces and it lands again, "
                                                "3 cm further back (t = 1.02 and 1.10 s)")


@pytest.mark.slow
@pytest.mark.parametrize("v_target", [0.3, pytest.param(0.5, marks=BOUNCE)])
def test_every_touchdown_is_of_the_other_foot_and_ahead_of_the_last(v_target):
    assert alternates_ahead(robot_walk(v_target).touchdowns)


FLIGHT = pytest.mark.xfail(strict=True, reason="at 0.5 m/s both feet carry under 5 % of the weight for one or two "
                                                "samples after each touchdown, where the old stance foot lifts and "
                                                "the new stance leg's rate is cut (flight fraction 0.5 %)")


@pytest.mark.slow
@pytest.mark.parametrize("v_target", [0.3, pytest.param(0.5, marks=FLIGHT)])
def test_no_flight_sample(v_target):
    """Some foot carries at least 5 % of the weight at every plant sample (at 0.3 m/s the slow gait's first step
    limits its held legs' rate drops, start_rate_drop)."""
    assert robot_walk(v_target).flight_fraction == 0.0


@pytest.mark.slow
def test_the_flight_samples_left_at_0_5_m_s_are_a_foot_letting_go_for_a_sample_not_a_flight_phase():
    """What the flight fraction of the fast gait is made of (:func:`bipedlab.continuous.touchdown.flight_episodes`):
    after the third touchdown every episode ends within two plant samples (5 ms) and the foot that catches the
    body has risen less than half a millimetre: a foot letting go of a floor that cannot pull, not a skip (a
    running flight lasts tens of milliseconds with the feet centimetres up)."""
    r = robot_walk(0.5)
    settled = r.touchdowns[2].time
    episodes = [e for e in flight_episodes(r.t, r.x, r.forces, r.params) if e.start > settled]
    assert episodes, "no flight sample left after the third touchdown: the xfail of test_no_flight_sample says so"
    sample = r.t[1] - r.t[0]
    assert max(e.duration for e in episodes) <= 2 * sample + 1e-9
    assert max(e.rise for e in episodes) < 5e-4
