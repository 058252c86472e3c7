"""The optimisers' warning for a start in the penalty region, as a student meets it (issue 16): it names
the function the student called, gives that controller's advice, points at the student's line (not at a
file of the package), and is not raised where it is untrue (the global methods sample the whole bounds)."""
from __future__ import annotations

import warnings

import pytest

from bipedlab.controllers.vmc import VMCOscillators
from bipedlab.optimization.driver import optimize_gait, optimize_vmc
from bipedlab.optimization.pd_objective import GaitObjective, GaitParameters
from bipedlab.optimization.vmc_objective import VMCObjective

STEPS = 3
FALLING_VMC = VMCOscillators(b_h=20.0, b_s=20.0, b_t=20.0, q_target_1=0.0, q_target_2=0.0, q_target_3=0.3,
                             sigma_swf=0.4, f_lift=0.0, q1_lift_trigger=0.0)


def test_a_vmc_search_warning_names_optimize_vmc_and_the_student_line():
    objective = VMCObjective(num_steps=STEPS)
    assert objective.evaluate(FALLING_VMC.parameter_vector()).reason != "ok"  # the start really is penalised
    with pytest.warns(UserWarning, match="penalty region") as record:
        optimize_vmc(objective, "nelder-mead", x0=FALLING_VMC, max_evaluations=3, progress=False)
    (warning,) = [w for w in record if "penalty region" in str(w.message)]
    text = str(warning.message)
    assert text.startswith("optimize_vmc:")
    assert "optimize_gait" not in text and "torso lean" not in text and "VMCOscillators()" in text
    assert warning.filename == __file__  # the student's line, not a file of bipedlab


def test_a_pd_search_warning_names_optimize_gait_and_the_torso_lean():
    objective = GaitObjective(w1=1.0, target_velocity=0.4, num_steps=STEPS)
    falls = GaitParameters(kp1=0.0, kd1=0.0, kp2=0.0, kd2=0.0)
    with pytest.warns(UserWarning, match="penalty region") as record:
        optimize_gait(objective, x0=falls, max_evaluations=3, progress=False)
    (warning,) = [w for w in record if "penalty region" in str(w.message)]
    assert str(warning.message).startswith("optimize_gait:") and "torso lean" in str(warning.message)
    assert warning.filename == __file__


def test_a_global_search_from_a_penalised_start_does_not_warn():
    objective = VMCObjective(num_steps=STEPS)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        optimize_vmc(objective, "multi-start", x0=FALLING_VMC, max_evaluations=12, scatter=4, starts=1,
                     progress=False)
