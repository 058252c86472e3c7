"""Level ground as a choice of rules (LEVEL_GROUND_RULES): impact at z_swf = 0 exactly, touchdown only
with the swing foot at least min_step_length ahead, earlier crossings ignored (the foot passes through)."""
import math

import numpy as np
import pytest

from bipedlab.analysis.metrics import analyse
from bipedlab.controllers import VirtualConstraintPD
from bipedlab.controllers.vmc import VMCOscillators
from bipedlab.optimization.level_ground import (
    DEFAULT_GAIT_VELOCITY, LEVEL_GROUND_PD_GAIT, LEVEL_GROUND_VMC, SEARCH_STEPS, search_level_ground,
    vmc_level_ground_objective,
)
from bipedlab.params import BipedParams
from bipedlab.simulation.batch import simulate_many
from bipedlab.simulation.hybrid import COURSE_DQ0, COURSE_Q0, default_walk, simulate
from bipedlab.simulation.inputs import SampledControl
from bipedlab.simulation.results import StopReason
from bipedlab.three_link.dynamics import potential_energy
from bipedlab.three_link.impact import impact_map
from bipedlab.three_link.rules import (
    COURSE_RULES, LEVEL_GROUND_RULES, HybridRules, touchdown_admissible,
)

P = BipedParams()


def foot(q):
    """(x_swf, z_swf) of the swing foot in the stance frame, written out here: stance leg up from the
    origin at angle q1, swing leg down from the hip at angle q2 (angles from the vertical)."""
    q1, q2 = q[..., 0], q[..., 1]
    return P.l1 * np.sin(q1) - P.l2 * np.sin(q2), P.l1 * np.cos(q1) - P.l2 * np.cos(q2)


def relabelling_gains(solution):
    """V(q+) - V(q-) [J] at each impact: the potential energy the relabelling adds."""
    gains = []
    for step in solution.steps:
        if step.q_minus is not None:
            q_plus, _ = impact_map(step.q_minus, step.dq_minus, P)
            gains.append(potential_energy(q_plus, P) - potential_energy(step.q_minus, P))
    return np.array(gains)


@pytest.fixture(scope="module")
def level_walk():
    return default_walk(10, rules=LEVEL_GROUND_RULES)


def test_level_ground_rules_are_the_stated_convention():
    assert LEVEL_GROUND_RULES.clearance_cos == 0 and LEVEL_GROUND_RULES.clearance_const == 0
    assert LEVEL_GROUND_RULES.min_step_length == 0.05
    assert COURSE_RULES.min_step_length == -math.inf  # the course: every crossing is a touchdown


@pytest.mark.parametrize("value, error", [(math.nan, ValueError), (math.inf, ValueError), ("5 cm", TypeError)])
def test_min_step_length_is_checked(value, error):
    with pytest.raises(error, match="min_step_length"):
        HybridRules(min_step_length=value)


def test_touchdown_needs_the_foot_ahead():
    # x_swf = 0.5 sin(0.1) - 0.5 sin(-0.1) = 0.0998 m; at q1 = -q2 = 0.04 it is 0.0400 m
    assert touchdown_admissible(0.1, -0.1, 0.5, 0.5, 0.05)
    assert not touchdown_admissible(0.04, -0.04, 0.5, 0.5, 0.05)
    assert touchdown_admissible(-0.3, 0.3, 0.5, 0.5, -math.inf)  # a backward impact counts on the course


def test_impacts_at_ground_level_with_no_energy_gain(level_walk):
    q_minus = np.array([s.q_minus for s in level_walk.steps])
    x_swf, z_swf = foot(q_minus)
    assert level_walk.status is StopReason.COMPLETED and len(q_minus) == 10
    assert np.all(np.abs(z_swf) <= 1e-9)
    assert np.all(x_swf >= 0.05)
    assert np.all(np.abs(relabelling_gains(level_walk)) <= 1e-6)


def test_course_impacts_gain_energy():
    """The contrast (and what makes the test above able to fail): the course's impacts fire ~1 cm below
    the ground, and each relabelling lifts the robot (docs/model.md: 2.88 J per impact)."""
    course = default_walk(10)
    _, z_swf = foot(np.array([s.q_minus for s in course.steps]))
    gains = relabelling_gains(course)
    assert np.all(z_swf < -0.009)
    assert np.all((gains > 2.5) & (gains < 3.2))


def test_level_walk_passes_through_the_ground_before_the_minimum_step(level_walk):
    """The default PD swing target q2 = -q1 leaves the knee-less foot no clearance: mid-swing it dips
    below the ground (crossings that are ignored) and lands later, ahead of the minimum step."""
    ignored = 0
    for step in level_walk.steps[1:]:
        x_swf, z_swf = foot(step.q[:-1])
        ignored += np.sum((z_swf < -1e-6) & (x_swf < 0.05))
    assert ignored > 0


def test_engines_agree_on_level_ground(level_walk):
    reference = default_walk(10, rules=LEVEL_GROUND_RULES, engine="scipy")
    assert reference.status is level_walk.status
    t_ref = np.array([s.t_impact for s in reference.steps])
    t = np.array([s.t_impact for s in level_walk.steps])
    np.testing.assert_allclose(t, t_ref, rtol=0, atol=1e-6)
    np.testing.assert_allclose(level_walk.q, reference.q, rtol=0, atol=1e-6)


@pytest.mark.slow
def test_engines_agree_on_level_ground_under_sampled_control():
    sampling = SampledControl(period=0.005)
    walks = [simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 4, engine=engine, sampling=sampling,
                      rules=LEVEL_GROUND_RULES) for engine in ("compiled", "scipy")]
    assert walks[0].status is walks[1].status
    np.testing.assert_allclose([s.t_impact for s in walks[0].steps], [s.t_impact for s in walks[1].steps],
                               rtol=0, atol=1e-6)


def test_simulate_many_takes_the_rules(level_walk):
    batch = simulate_many(COURSE_Q0, COURSE_DQ0, [VirtualConstraintPD()], 10, rules=LEVEL_GROUND_RULES)
    np.testing.assert_array_equal(batch.solutions[0].t, level_walk.t)


def test_course_gaits_on_level_ground():
    """Neither course gait keeps walking on level ground: the default PD accelerates and falls within 20
    steps, the report's VMC set falls within 3."""
    pd = default_walk(SEARCH_STEPS, rules=LEVEL_GROUND_RULES)
    vmc = simulate(COURSE_Q0, COURSE_DQ0, VMCOscillators(), SEARCH_STEPS, rules=LEVEL_GROUND_RULES)
    assert pd.status is StopReason.FELL and vmc.status is StopReason.FELL
    assert len(vmc.steps) <= 3


def test_stored_level_ground_gaits_walk():
    q0, dq0 = LEVEL_GROUND_PD_GAIT.initial_state()
    pd = simulate(q0, dq0, LEVEL_GROUND_PD_GAIT.controller(), SEARCH_STEPS, rules=LEVEL_GROUND_RULES)
    vmc = simulate(COURSE_Q0, COURSE_DQ0, LEVEL_GROUND_VMC, SEARCH_STEPS, rules=LEVEL_GROUND_RULES)
    for walk in (pd, vmc):
        m = analyse(walk)
        assert walk.status is StopReason.COMPLETED
        assert np.all(np.asarray(m.step_lengths)[1:] >= 0.05)
        assert np.all(np.abs(relabelling_gains(walk)) <= 1e-6)
    assert abs(analyse(pd).mean_velocity - DEFAULT_GAIT_VELOCITY) < 0.05


def test_vmc_objective_takes_the_rules():
    level = vmc_level_ground_objective()
    assert level.evaluate(VMCOscillators()).reason == "fell"
    assert level.evaluate(LEVEL_GROUND_VMC).reason == "ok"


@pytest.mark.slow
def test_small_search_finds_a_level_ground_pd_gait():
    """The search of benchmarks/search_level_ground.py on a test budget: from the course gait (which
    falls within 20 level-ground steps, the penalty) Nelder-Mead reaches a gait that walks."""
    with pytest.warns(UserWarning, match="penalty"):
        found = search_level_ground(pd_evaluations=60, vmc_evaluations=20)
    assert found.pd.start_value == 10000 and found.pd.reason == "ok"
    assert found.pd.best_value < 0.2


def test_table1_search_runs_under_the_rules_given():
    from bipedlab.optimization.level_ground import TABLE1_STEPS, search_table1, table1_objective
    from bipedlab.three_link.rules import COURSE_RULES

    objective = table1_objective(0.4)
    assert objective.rules is LEVEL_GROUND_RULES and objective.num_steps == TABLE1_STEPS == 10
    assert objective.w1 == 1.0 and objective.w2 == 0.0 and objective.w3 == 0.0
    assert table1_objective(0.4, COURSE_RULES).rules is COURSE_RULES
    (level,) = search_table1(evaluations=14, targets=(0.4,))
    assert level.rules is LEVEL_GROUND_RULES and level.evaluations <= 14 and level.best_value < level.start_value
    # from the course start on level ground the first impact is at once (both feet on the floor; on the
    # course rules it comes tens of milliseconds later)
    assert level.metrics.impact_times[0] == 0.0


def test_stored_table1_rows_are_the_walks_of_their_parameters():
    from bipedlab.course.results import load_result
    from bipedlab.optimization.level_ground import TABLE1_STEPS, TABLE1_TARGETS
    from bipedlab.optimization.pd_objective import PARAMETER_NAMES, GaitParameters
    from bipedlab.three_link.rules import COURSE_RULES

    table1 = load_result("level_ground").results["table 1"]
    for method in ("nelder-mead", "differential-evolution"):
        for rules_name, rules in (("course", COURSE_RULES), ("level ground", LEVEL_GROUND_RULES)):
            rows = table1[method][rules_name]
            assert [row["target [m/s]"] for row in rows] == list(TABLE1_TARGETS)
            for row in rows:
                gait = GaitParameters.from_vector([row["parameters"][name] for name in PARAMETER_NAMES])
                m = analyse(gait.simulate(TABLE1_STEPS, rules=rules))
                assert m.mean_velocity == pytest.approx(row["velocity [m/s]"], abs=1e-9)
                assert m.cost_of_transport == pytest.approx(row["cost of transport"], rel=1e-9)
                assert m.strides.num_strides == row["strides"] and m.num_steps == row["impacts"]
