"""The rule of bipedlab.validation, helper by helper: a TypeError for a wrong type, a ValueError for a wrong
value, a message that names the argument and the accepted range or type, NumPy scalars accepted."""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from bipedlab.validation import (
    as_vector,
    boolean,
    choice,
    finite_result,
    instance,
    integer,
    interval_text,
    positive_int,
    real_number,
)

NOT_NUMBERS = [True, False, np.bool_(True), "7", b"7", None, 1j, [7.0], object()]


# ------------------------------------------------------------------------------------------- real_number

@pytest.mark.parametrize("value", [2, 2.5, np.float32(2.5), np.float64(2.5), np.int64(2), np.uint8(2), Fraction(5, 2)])
def test_real_number_takes_python_and_numpy_numbers(value):
    number = real_number(value, "x", low=0.0, high=3.0)
    assert type(number) is float and number == float(value)


@pytest.mark.parametrize("value", NOT_NUMBERS)
def test_real_number_refuses_a_wrong_type(value):
    with pytest.raises(TypeError, match=rf"^BipedParams\.m1 must be a real number in \[0\.01, 1000\] kg, "
                                        rf"got {type(value).__name__} "):
        real_number(value, "BipedParams.m1", low=0.01, high=1000.0, unit="kg")


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.float64("nan")])
def test_real_number_refuses_non_finite_values(value):
    with pytest.raises(ValueError, match=r"^tol must be a finite real number, got "):
        real_number(value, "tol")


def test_real_number_states_the_range_with_its_edges():
    assert real_number(0.01, "m", low=0.01, high=1000.0) == 0.01  # included edges
    assert real_number(1000, "m", low=0.01, high=1000.0) == 1000.0
    with pytest.raises(ValueError, match=r"^m must be a real number in \[0\.01, 1000\] kg, got 1e\+300$"):
        real_number(1e300, "m", low=0.01, high=1000.0, unit="kg")
    with pytest.raises(ValueError, match=r"^dt must be a real number in \(0, inf\), got 0\.0$"):
        real_number(0.0, "dt", above=0.0)  # excluded edge
    with pytest.raises(ValueError, match=r"^f must be a real number in \[0, 1\), got 1$"):
        real_number(1, "f", low=0.0, below=1.0)
    with pytest.raises(ValueError, match=r"^x must be a real number in \(-inf, 2\], got 2\.5$"):
        real_number(2.5, "x", high=2.0)


def test_real_number_may_let_infinity_through_but_never_nan():
    assert real_number(math.inf, "t_end", finite=False) == math.inf
    with pytest.raises(ValueError, match="t_end"):
        real_number(math.nan, "t_end", finite=False)


def test_interval_text():
    assert interval_text(0.01, 1000.0) == "[0.01, 1000]"
    assert interval_text(above=0.0) == "(0, inf)"
    assert interval_text(low=0.0, below=1.0) == "[0, 1)"
    assert interval_text(high=5.0) == "(-inf, 5]"


# ------------------------------------------------------------------------------------------- integers

@pytest.mark.parametrize("value, expected", [(16, 16), (np.int64(16), 16), (np.int32(3), 3), (1e3, 1000),
                                             (np.float64(3.0), 3)])
def test_integer_takes_ints_numpy_ints_and_integral_floats(value, expected):
    number = positive_int(value, "num_steps")
    assert type(number) is int and number == expected


@pytest.mark.parametrize("value", [True, np.bool_(False), "3", None, 2.7, np.float32(0.5), math.nan, math.inf,
                                   [3], 3j])
def test_integer_refuses_a_wrong_type(value):
    with pytest.raises(TypeError, match=rf"^num_steps must be an integer in \[1, inf\), got {type(value).__name__} "):
        positive_int(value, "num_steps")


def test_integer_states_its_range():
    with pytest.raises(ValueError, match=r"^num_steps must be an integer in \[1, inf\), got 0$"):
        positive_int(0, "num_steps")
    with pytest.raises(ValueError, match=r"^num_steps must be an integer in \[1, 2500\], got 2501$"):
        positive_int(2501, "num_steps", high=2500)
    assert positive_int(2500, "num_steps", high=2500) == 2500
    assert integer(0, "refine", low=0) == 0
    with pytest.raises(ValueError, match=r"^grid must be an integer in \[2, inf\), got 1$"):
        integer(1, "grid", low=2)
    with pytest.raises(ValueError, match=r"^seed must be an integer in \[0, 9\], got -1$"):
        integer(np.int64(-1), "seed", low=0, high=9)


# ------------------------------------------------------------------------------------------- boolean

def test_boolean():
    assert boolean(True, "on_ground") is True and boolean(np.bool_(False), "on_ground") is False
    for value in (1, 0, "yes", None, 1.0):
        with pytest.raises(TypeError, match=rf"^on_ground must be True or False, got {type(value).__name__} "):
            boolean(value, "on_ground")


# ------------------------------------------------------------------------------------------- as_vector

@pytest.mark.parametrize("value", [[0.1, 0.2, 0.3], (1, 2, 3), np.array([1, 2, 3], dtype=np.int64),
                                   np.array([0.1, 0.2, 0.3], dtype=np.float32), [np.float32(1), 2, 3.0],
                                   [Fraction(1, 2), 1, 2]])
def test_as_vector_takes_sequences_of_numbers(value):
    array = as_vector(value, 3, "q")
    assert array.dtype == np.float64 and array.shape == (3,)
    np.testing.assert_array_equal(array, [float(v) for v in value])


@pytest.mark.parametrize("value", [[True, False, True], [True, 0.5, 0.0], np.array([True, False, True]),
                                   ["0.1", "0.2", "0.3"], "abc", None, [None, 1.0, 2.0], [1j, 0, 0],
                                   np.array([1j, 0, 0]), object()])
def test_as_vector_refuses_entries_that_are_not_real_numbers(value):
    with pytest.raises(TypeError, match=r"^q must be a sequence of 3 real numbers, got "):
        as_vector(value, 3, "q")


@pytest.mark.parametrize("value, got", [([0.1, 0.2], r"got shape \(2,\)"), (0.1, r"got shape \(\)"),
                                        ([[0.1, 0.2, 0.3]], r"got shape \(1, 3\)"),
                                        ([[0.1], [0.2, 0.3]], "got the ragged"),
                                        ([0.1, math.nan, 0.3], r"\(all finite\), got \[0\.1, nan, 0\.3\]"),
                                        ([0.1, 0.2, -math.inf], r"\(all finite\)")])
def test_as_vector_refuses_a_wrong_shape_or_non_finite_entries(value, got):
    with pytest.raises(ValueError, match=rf"^q must be a sequence of 3 real numbers.*{got}"):
        as_vector(value, 3, "q")


# ------------------------------------------------------------------------------------------- choice, instance

def test_choice():
    assert choice("rk4", "method", ("rk4", "explicit_euler")) == "rk4"
    assert choice(np.int64(-1), "direction", (1, -1)) == -1
    with pytest.raises(ValueError, match=r"^engine must be one of \('auto', 'compiled', 'scipy'\), got 'gpu'$"):
        choice("gpu", "engine", ("auto", "compiled", "scipy"))
    for value in (None, 3, ["auto"], np.array(["auto"])):
        with pytest.raises(TypeError, match=rf"^engine must be one of \(.*\), got {type(value).__name__} "):
            choice(value, "engine", ("auto", "compiled", "scipy"))
    with pytest.raises(TypeError, match=r"^direction must be one of \(1, -1\), got bool True$"):
        choice(True, "direction", (1, -1))  # True == 1, but a bool is no direction
    with pytest.raises(ValueError, match=r"^direction must be one of \(1, -1\), got 0$"):
        choice(0, "direction", (1, -1))
    with pytest.raises(TypeError, match="direction"):
        choice(np.array([1, -1]), "direction", (1, -1))


def test_instance():
    class Rules:
        pass

    rules = Rules()
    assert instance(rules, "rules", Rules) is rules
    with pytest.raises(TypeError, match=r"^rules must be a Rules, got str 'course'$"):
        instance("course", "rules", Rules)
    with pytest.raises(TypeError, match=r"^controller must be a int or float, got NoneType None$"):
        instance(None, "controller", (int, float))


# ------------------------------------------------------------------------------------------- finite_result

def test_finite_result():
    value = np.array([1.0, 2.0])
    assert finite_result(value, "M(q)", q=[0.0]) is value
    with pytest.raises(ValueError, match=r"^M\(q\) overflowed \(non-finite result\) for q=\[1e\+300\]"):
        finite_result(np.array([np.inf]), "M(q)", q=[1e300])


# ------------------------------------------------------------------------------------------- the callers

def test_a_bool_is_the_same_error_in_every_dataclass():
    # issue 18: a bool was a ValueError in BipedParams and a TypeError in HybridRules
    from bipedlab import BipedParams, HybridRules, Push, SampledControl, VirtualConstraintPD

    for make, name in [(lambda: BipedParams(m1=True), "BipedParams.m1"),
                       (lambda: HybridRules(rtol=True), "HybridRules.rtol"),
                       (lambda: HybridRules(max_integrator_steps=True), "HybridRules.max_integrator_steps"),
                       (lambda: VirtualConstraintPD(kp1=True), "VirtualConstraintPD.kp1"),
                       (lambda: Push(force=(True, 0.0), start=0.0), r"Push.force\[0\]"),
                       (lambda: SampledControl(seed=True), "SampledControl.seed")]:
        with pytest.raises(TypeError, match=rf"^{name} must be .*, got bool True$"):
            make()


def test_hybrid_rules_ranges():
    from bipedlab import HybridRules

    with pytest.raises(ValueError, match=r"^HybridRules\.fall_hip_fraction must be a real number in \[0, 1\), got 1\.0$"):
        HybridRules(fall_hip_fraction=1.0)
    with pytest.raises(ValueError, match=r"^HybridRules\.sample_period must be a real number in \(0, inf\) s, got 0$"):
        HybridRules(sample_period=0)
    with pytest.raises(ValueError, match=r"^HybridRules\.max_step_duration / HybridRules\.sample_period must be at "
                                         r"most 1e\+07 samples per step, got 2e\+07$"):
        HybridRules(sample_period=1e-7)
    rules = HybridRules(max_integrator_steps=np.int64(500), rtol=np.float32(1e-4), clearance_const=-1e-3)
    assert type(rules.max_integrator_steps) is int and type(rules.rtol) is float


def test_simulate_checks_num_steps_by_the_rule():
    from bipedlab import COURSE_DQ0, COURSE_Q0, simulate

    with pytest.raises(TypeError, match=r"^num_steps must be an integer in \[1, \d+\], got float 2\.5$"):
        simulate(COURSE_Q0, COURSE_DQ0, None, 2.5)
    with pytest.raises(ValueError, match=r"^num_steps must be an integer in \[1, 24987\], got 24988$"):
        simulate(COURSE_Q0, COURSE_DQ0, None, 24988)  # 5e7 samples / 2001 per step
