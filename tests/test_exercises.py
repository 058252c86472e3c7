"""bipedlab.course.exercises: every check passes its reference solution, fails typical wrong answers, says "not
attempted" for the stub, and never lets the student's exception escape."""
from __future__ import annotations

import numpy as np
import pytest

from bipedlab.course.exercises import CORRECT, NOT_ATTEMPTED, WRONG, check, evaluate, exercises
from tests.exercise_solutions.solutions import REFERENCE, WRONG as WRONG_ANSWERS

KEYS = [e.key for e in exercises()]
FUNCTION_EXERCISES = ("01.jacobian_entry", "01.swing_foot_height", "02.potential_energy", "02.gravity_vector",
                      "04.semi_implicit_euler", "05.outputs", "07.contact_force")  # the answer is a function the student writes


def _value(answer):
    return answer() if callable(answer) and getattr(answer, "__code__", None) is not None \
        and answer.__code__.co_argcount == 0 else answer


def test_every_exercise_has_a_reference_and_wrong_answers():
    assert set(KEYS) == set(REFERENCE) == set(WRONG_ANSWERS)
    for nb in ("01", "02", "03", "04", "05", "06", "07"):
        assert 2 <= len(exercises(nb)) <= 5, nb


@pytest.mark.parametrize("key", KEYS)
def test_reference_solution_passes(key):
    feedback = evaluate(key, _value(REFERENCE[key]))
    assert feedback.status == CORRECT, str(feedback)
    assert str(feedback).startswith("✔")


@pytest.mark.parametrize("key", KEYS)
def test_typical_wrong_answers_fail_with_a_hint(key):
    for answer in WRONG_ANSWERS[key]:
        feedback = evaluate(key, _value(answer))
        assert feedback.status == WRONG, (answer, str(feedback))
        assert str(feedback).startswith("✘") and "Hint:" in feedback.message


def _stub_function(*args):
    ...


def _stub_raising(*args):
    raise NotImplementedError


@pytest.mark.parametrize("key", KEYS)
def test_stubs_are_not_attempted(key):
    assert evaluate(key, ...).status == NOT_ATTEMPTED
    if key in FUNCTION_EXERCISES:
        # the function exercises: a body of ``...`` or ``raise NotImplementedError`` is not an attempt
        assert evaluate(key, _stub_function).status == NOT_ATTEMPTED
        assert evaluate(key, _stub_raising).status == NOT_ATTEMPTED


def test_student_exceptions_are_one_line(capsys):
    def broken(q):
        return q[7]

    feedback = evaluate("01.swing_foot_height", broken)
    assert feedback.status == WRONG and "IndexError" in feedback.message and "Traceback" not in feedback.message
    check("01.swing_foot_height", broken)
    out = capsys.readouterr().out
    assert out.startswith("✘ 01.swing_foot_height") and "\n" == out[-1] and out.count("\n") == 1
    check("01.swing_foot_height", ...)
    assert "not attempted yet" in capsys.readouterr().out


def test_wrong_types_are_reported_not_raised():
    assert evaluate("02.mass_matrix_entry", "six").status == WRONG
    assert evaluate("02.mass_matrix_entry", [1.0, 2.0]).status == WRONG
    assert evaluate("01.double_support_ik", [0.1, 0.2]).status == WRONG
    assert evaluate("02.gravity_vector", lambda q: np.nan * np.ones(3)).status == WRONG
    assert evaluate("04.semi_implicit_euler", 3.0).status == WRONG


def test_hints_name_the_typical_mistake():
    assert "eq. 2" in evaluate("02.gravity_vector", WRONG_ANSWERS["02.gravity_vector"][0]).message
    assert "linear in the velocities" in evaluate("03.loss_at_double_speed", "larger").message
    assert "explicit Euler" in evaluate("04.semi_implicit_euler", WRONG_ANSWERS["04.semi_implicit_euler"][0]).message
    assert "report prints" in evaluate("01.jacobian_entry", 0 * WRONG_ANSWERS["01.jacobian_entry"][1]).message


def test_hints_of_06_and_07_name_the_typical_mistake():
    from tests.exercise_solutions import solutions as s

    assert "B+ is missing" in evaluate("06.vmc_torque", s.vmc_torque_without_pinv()).message
    assert "saturation" in evaluate("07.contact_force", s.contact_force_unsaturated).message
    assert "two-sided" in evaluate("07.contact_force", s.contact_force_two_sided).message
    assert "explicit Euler" in evaluate("07.rk4_step_limit", s.euler_step_limit()).message


PREDICTIONS = {
    "03.clearance_vs_step_length": "the shallower the catch",
    "03.loss_at_double_speed": "linear in the velocities",
    "04.euler_limit_vs_stiffness": "the limit goes like 1/k",
    "05.where_the_clearance_goes": "the invisible staircase pays the rest",
    "06.sample_period": "delays the feedback",
    "06.push_friction": "the foot would slip",
    "07.ground_step_limit_factors": "dying out on the damper",
    "07.first_gait_on_coulomb_floor": "however light the load",
}
"""The exercises that ask for a prediction, judged by a simulation (or the model) at check time, and the
words of the physics their feedback explains."""


@pytest.mark.parametrize("key", PREDICTIONS)
def test_predictions_explain_the_physics_right_or_wrong(key):
    # the feedback gives the measured values and the physics, whether the prediction was right or not
    right = evaluate(key, _value(REFERENCE[key]))
    wrong = evaluate(key, WRONG_ANSWERS[key][0])
    assert right.status == CORRECT and wrong.status == WRONG
    for feedback in (right, wrong):
        explanation = feedback.message.split("Hint:")[0]
        assert PREDICTIONS[key] in explanation, feedback.message
        assert any(char.isdigit() for char in explanation), feedback.message  # the measured values


def test_predictions_name_the_typical_mistake():
    assert "1/omega" in evaluate("04.euler_limit_vs_stiffness", 1 / 2**0.5).message
    assert "seconds" in evaluate("06.sample_period", 0.005).message
    assert "slip" in evaluate("06.push_friction", "no").message
    assert "spring" in evaluate("07.ground_step_limit_factors", [2**-0.5, 2**-0.5]).message
    assert "swapped" in evaluate("07.ground_step_limit_factors", [0.53, 1.0]).message
    assert "times what mu = 0.8 allows" in evaluate("07.first_gait_on_coulomb_floor", "walks").message


def test_choice_predictions_ignore_case_and_spaces_but_not_other_words():
    assert evaluate("03.loss_at_double_speed", "  Same ").status == CORRECT
    for answer in ("the same", "equal", 1.0):
        feedback = evaluate("03.loss_at_double_speed", answer)
        assert feedback.status == WRONG and "'larger', 'smaller', 'same'" in feedback.message


def test_unknown_exercise_is_a_value_error():
    with pytest.raises(ValueError, match="unknown exercise"):
        evaluate("99.nothing", 1)
