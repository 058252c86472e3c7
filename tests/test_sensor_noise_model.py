"""SensorNoise's two models: the independent draws of every stored run, and the stance-kinematics model (the
body's position and velocity derived from the noisy angles, lengths and rates through the loaded foot), checked
against the model's kinematics written out here (foot = c + r(q, L), v_foot = J q_dot - L_dot e(q))."""
import math

import numpy as np
import pytest

from bipedlab.continuous import params as cp
from bipedlab.continuous.contact import ground_forces
from bipedlab.continuous.numeric import forward_kinematics, point_jacobian
from bipedlab.continuous.plant import standing_state
from bipedlab.controllers import nmpc
from bipedlab.controllers.loop_options import (
    SENSOR_POSITION_STD, SENSOR_VELOCITY_STD, SensorNoise, stance_foot, stance_kinematics_state)

P = cp.COULOMB_PARAMS
STANCE = "stance kinematics"


def foot_state(x, foot, leg_rates):
    """The foot's position and velocity: forward kinematics, and J(q, L) q_dot - L_dot e(q_i)."""
    name = f"foot{foot + 1}"
    angle = x[2 + foot]
    velocity = (point_jacobian(name, x[:5], P, x[10:12]) @ x[5:10]
                - leg_rates[foot] * np.array([math.sin(angle), math.cos(angle)]))
    return getattr(forward_kinematics(x[:5], P, x[10:12]), name), velocity


def moving_state():
    x = standing_state(P, q_legs=0.2)
    x[5:10] = [0.3, -0.05, 0.4, -0.6, 0.2]
    x[10:12] = [0.48, 0.49]
    return x


@pytest.mark.parametrize("anchor", [0, 1])
def test_the_seen_stance_foot_is_where_the_true_one_is_and_moves_as_it_moves(anchor):
    """With the stance-kinematics model the loaded foot, computed from the seen state, is at the true foot's
    position and velocity (to round-off), while the angles, rates and lengths seen are the true ones plus the
    draws of default_rng(seed) (the independent model's draws of the same seed); the other foot is not (its
    leg's errors are in it)."""
    x, rates = moving_state(), np.array([0.1, -0.2])
    forces = np.zeros((2, 2))
    forces[anchor, 1] = 200.0  # the foot switch: this foot carries the load
    noise = SensorNoise(seed=4, model=STANCE)
    seen = noise.seen_state(x, noise.rng(), forces, rates, P)
    draws = np.random.default_rng(4).normal(0.0, SensorNoise(seed=4).std())
    drawn = [2, 3, 4, 7, 8, 9, 10, 11]
    assert np.array_equal(seen[drawn], (x + draws)[drawn])
    true_point, true_velocity = foot_state(x, anchor, rates)
    seen_point, seen_velocity = foot_state(seen, anchor, rates)
    assert seen_point == pytest.approx(true_point, abs=1e-12)
    assert seen_velocity == pytest.approx(true_velocity, abs=1e-12)
    other_point, _ = foot_state(seen, 1 - anchor, rates)
    assert np.linalg.norm(other_point - foot_state(x, 1 - anchor, rates)[0]) > 1e-5
    assert np.linalg.norm(seen[[0, 1, 5, 6]] - x[[0, 1, 5, 6]]) > 1e-4  # the position and velocity were moved


def test_on_an_upright_leg_the_seen_height_error_is_that_leg_length_error():
    """Legs and torso upright (q = 0): to first order the height of the centre of mass depends on the angles
    not at all, on the stance leg's length one for one and on the swing leg's not at all. With angle errors of
    1e-5 rad (second order 1e-10 m) the seen z_g minus the true is the stance leg's drawn length error."""
    x = standing_state(P, q_legs=0.0)
    noise = SensorNoise(angles=1e-5, rates=0.0, lengths=1e-3, seed=9, model=STANCE)
    rng, draws = noise.rng(), np.random.default_rng(9)
    for _ in range(50):
        seen = noise.seen_state(x, rng, [[0.0, 10.0], [0.0, 290.0]], [0.0, 0.0], P)  # foot 2 carries the load
        length_error = draws.normal(0.0, noise.std())[11]
        assert seen[1] - x[1] == pytest.approx(length_error, abs=1e-9)


def test_a_zero_noise_sees_the_true_state_and_a_seed_repeats_its_draws():
    x, rates, forces = moving_state(), [0.1, -0.2], ground_forces(moving_state(), P)
    silent = SensorNoise(0.0, 0.0, 0.0, seed=3, model=STANCE)
    assert np.array_equal(silent.seen_state(x, silent.rng(), forces, rates, P), x)
    noise = SensorNoise(seed=3, model=STANCE)
    first = [noise.seen_state(x, rng, forces, rates, P) for rng in [noise.rng()] for _ in range(3)]
    again = [noise.seen_state(x, rng, forces, rates, P) for rng in [noise.rng()] for _ in range(3)]
    assert all(np.array_equal(a, b) for a, b in zip(first, again))
    assert not np.array_equal(first[0], first[1])
    independent = SensorNoise(seed=3)
    assert np.array_equal(independent.seen_state(x, independent.rng(), forces, rates, P),
                          x + np.random.default_rng(3).normal(0.0, independent.std()))


def test_the_anchor_is_the_foot_with_the_larger_normal_force_or_on_a_tie_the_lower_one():
    x = moving_state()
    assert stance_foot([[0.0, 5.0], [0.0, 80.0]], x, P) == 1
    assert stance_foot([[0.0, 80.0], [0.0, 5.0]], x, P) == 0
    points = forward_kinematics(x[:5], P, x[10:12])
    lower = 0 if points.foot1[1] <= points.foot2[1] else 1
    assert stance_foot(np.zeros((2, 2)), x, P) == lower


def test_the_models_check_their_arguments_and_the_independent_defaults_stay():
    assert SensorNoise() == SensorNoise(position=SENSOR_POSITION_STD, velocity=SENSOR_VELOCITY_STD)
    assert SensorNoise().model == "independent"
    assert SensorNoise(seed=2, model=STANCE).with_seed(5) == SensorNoise(seed=5, model=STANCE)
    assert SensorNoise(model=STANCE).std()[[0, 1, 5, 6]].tolist() == [0.0] * 4  # derived, not drawn
    with pytest.raises(ValueError, match="model"):
        SensorNoise(model="kalman")
    with pytest.raises(TypeError, match="model"):
        SensorNoise(model=1)
    with pytest.raises(ValueError, match="position is derived"):
        SensorNoise(position=0.001, model=STANCE)
    with pytest.raises(ValueError, match="velocity is derived"):
        SensorNoise(velocity=0.01, model=STANCE)
    with pytest.raises(ValueError, match="stance"):
        stance_kinematics_state(moving_state(), moving_state(), 2, [0.0, 0.0], P)


@pytest.mark.slow
def test_the_closed_loop_controller_sees_the_loaded_foot_where_it_is():
    """In closed_loop, each solve's seen state puts the foot that carries more of the weight (the true forces of
    the plant at that instant) where the plant has it, and the angles are the true ones plus the seed's draws;
    the same seed gives the same run."""
    noise = SensorNoise(seed=11, model=STANCE)
    controller = nmpc.WalkingNMPC(**nmpc.FIRST_WALKING)
    seen, solve = [], controller.solve

    def recording_solve(t, x):
        seen.append(np.array(x, dtype=float))
        return solve(t, x)

    controller.solve = recording_solve
    run = nmpc.closed_loop(controller, 3 * controller.dt, sensor_noise=noise)
    rng = np.random.default_rng(11)
    for k, state in enumerate(seen):
        true, forces = run.x[10 * k], run.forces[10 * k]
        anchor = int(np.argmax(forces[:, 1]))
        assert foot_state(state, anchor, [0.0, 0.0])[0] == pytest.approx(foot_state(true, anchor, [0.0, 0.0])[0],
                                                                          abs=1e-12)
        assert np.array_equal(state[2:5], true[2:5] + rng.normal(0.0, noise.std())[2:5])
    again = nmpc.closed_loop(nmpc.WalkingNMPC(**nmpc.FIRST_WALKING), 3 * controller.dt, sensor_noise=noise)
    assert np.array_equal(again.x, run.x)
