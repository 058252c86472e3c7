"""Issue 17's bar on the robot, WalkingNMPC's defaults: ``closed_loop(WalkingNMPC(v_target=v), 15.0)`` from
standing at rest, at its three speeds: the slow gait (0.3 m/s, rate-servo legs) and the fast one (0.4 and
0.5 m/s, the held legs force-controlled) (``benchmarks/nmpc_closed_loop_runs.py --speed-range`` runs them and
the targets between and stores them; the solve times, a property of the machine, are the benchmark's,
``benchmarks/bench_nmpc.py``, not a test's)."""
from __future__ import annotations

import pytest

from bipedlab.continuous.actuator import LEG_ACTUATOR, YIELD_TOLERANCE
from bipedlab.continuous.params import COULOMB_PARAMS
from bipedlab.continuous.touchdown import alternates_ahead, gait_regularity
from bipedlab.controllers import nmpc
from bipedlab.controllers.loop_options import SensorNoise

DURATION = 15.0
SPEEDS = (0.3, 0.4, 0.5)
_WALKS = {}


def robot_walk(v_target: float) -> nmpc.ClosedLoopResult:
    """The 15 s walk at ``v_target`` [m/s], run once per test session."""
    if v_target not in _WALKS:
        _WALKS[v_target] = nmpc.closed_loop(nmpc.WalkingNMPC(v_target=v_target), DURATION)
    return _WALKS[v_target]


@pytest.mark.slow
@pytest.mark.parametrize("v_target", SPEEDS)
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


@pytest.mark.slow
@pytest.mark.parametrize("v_target", SPEEDS)
def test_every_touchdown_is_of_the_other_foot_and_ahead_of_the_last(v_target):
    assert alternates_ahead(robot_walk(v_target).touchdowns)


@pytest.mark.slow
@pytest.mark.parametrize("v_target", SPEEDS)
def test_no_flight_sample(v_target):
    """Some foot carries at least 5 % of the weight at every plant sample (at 0.3 m/s the slow gait's first step
    limits its held legs' rate drops, start_rate_drop; at 0.4 and 0.5 m/s the held legs stand under force
    control, FORCE_STANCE)."""
    assert robot_walk(v_target).flight_fraction == 0.0


@pytest.mark.parametrize("seed", [2, 5])
def test_the_robot_takes_its_first_step_under_independent_sensor_noise(seed):
    """0.4 m/s, SensorNoise(seed=s) (model "independent", which sees the body apart from the feet), 0.2 s from
    standing: the plant integrates (the run completes; a fall or a slip would be a result, an integrator failure
    is not). At these seeds CVODES gave up in the second interval while the admittance law's Newton steps
    cycled across a kink of the floor's force (ADMITTANCE_NEWTON_STEPS, docs/walking_nmpc.md)."""
    r = nmpc.closed_loop(nmpc.WalkingNMPC(v_target=0.4), 0.2, sensor_noise=SensorNoise(seed=seed))
    assert r.status == "completed", r.message
