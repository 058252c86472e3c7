"""Issue 17's bar on the robot, WalkingNMPC's defaults: ``closed_loop(WalkingNMPC(v_target=v), 15.0)`` from
standing at rest, at one of its three speeds (``benchmarks/nmpc_closed_loop_runs.py --scheduled`` runs all
three and stores them; the solve times, a property of the machine, are the benchmark's, not a test's)."""
from __future__ import annotations

import pytest

from bipedlab.continuous.actuator import LEG_ACTUATOR, YIELD_TOLERANCE
from bipedlab.continuous.params import COULOMB_PARAMS
from bipedlab.continuous.touchdown import alternating_touchdowns, gait_regularity
from bipedlab.controllers import nmpc

SPEEDS = (0.3, 0.5)
"""[m/s] The speeds of the test (of issue 17's 0.3, 0.4 and 0.5 m/s): the slow gait and the fast one."""
DURATION = 15.0


@pytest.fixture(scope="module", params=SPEEDS, ids=lambda v: f"{v} m/s")
def robot_walk(request):
    return nmpc.closed_loop(nmpc.WalkingNMPC(v_target=request.param), DURATION)


@pytest.mark.slow
def test_the_robot_walks_15_s_from_standing_as_a_robot_could(robot_walk):
    """No fall and no slip for the whole 15 s; at least 30 forward steps, the touchdowns alternating and each
    ahead of the last; period-1 after the first three steps (step length and duration within 5 %); the leg
    force within the actuator's limit (the plant's leg yields there) and every ground force inside the
    floor's cone; the delay modelled."""
    r = robot_walk
    assert r.delay and r.params == COULOMB_PARAMS
    assert r.status == "completed" and not r.fell and not r.slipped
    assert r.t[-1] == pytest.approx(DURATION)
    chain = alternating_touchdowns(r.touchdowns)
    assert len(chain) == len(r.touchdowns)  # every touchdown is of the other foot than the one before
    assert all(b.x > a.x for a, b in zip(chain, chain[1:]))  # and lands ahead of it
    assert r.steps >= 30
    assert gait_regularity(r.touchdowns, skip=3).period_one
    assert r.peak_leg_force <= LEG_ACTUATOR.force_limit + YIELD_TOLERANCE
    assert r.peak_friction_ratio <= COULOMB_PARAMS.friction_coefficient * (1 + 1e-9)
