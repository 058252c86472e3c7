"""NMPC on the continuous model: short closed-loop runs (a few IPOPT solves each), never wall-time checks."""
import numpy as np
import pytest

from bipedlab import nmpc
from bipedlab.models import continuous as cm


def test_collocation_matrices_integrate_polynomials_exactly():
    """Radau collocation of degree d reproduces x' = t^(d-1) exactly (C: derivatives, D: end point)."""
    for d in (1, 2, 3):
        C, D = nmpc._radau(d)
        import casadi as ca

        tau = np.append(0.0, ca.collocation_points(d, "radau"))
        values = tau**d  # x(tau) = tau^d
        for j in range(1, d + 1):
            assert C[:, j] @ values == pytest.approx(d * tau[j] ** (d - 1), abs=1e-10)
        assert D @ values == pytest.approx(1.0, abs=1e-12)


def test_detect_touchdowns_counts_alternating_forward_steps():
    p = cm.DEFAULT_CONTINUOUS_PARAMS
    t = np.arange(8) * 0.1
    w = p.total_mass * p.biped.g
    # foot 2 lifts (leg 2 retracted by 2 cm) and lands, then foot 1 lifts and lands: two touchdowns
    x = np.tile(cm.standing_state(p), (8, 1))
    x[1, 11] -= 0.02
    x[4, 10] -= 0.02
    fz = np.array([[w / 2, w / 2], [w, 0.0], [w / 2, w / 2], [w / 2, w / 2], [0.0, w], [w / 2, w / 2],
                   [w / 2, w / 2], [w / 2, w / 2]])
    forces = np.zeros((8, 2, 2))
    forces[:, :, 1] = fz
    touchdowns, steps, flight = nmpc.detect_touchdowns(t, x, forces, p)
    assert [(round(a, 3), f) for a, f, _ in touchdowns] == [(0.2, 1), (0.5, 0)]
    assert steps == 0  # both feet at the same x: not ahead
    assert flight == 0.0


def test_report_nmpc_fixed_legs_runs_and_takes_no_step():
    """Three solves of the report's formulation from standing: no fall, no forward step, IPOPT iterates."""
    controller = nmpc.ReportNMPC()
    result = nmpc.closed_loop(controller, 3 * controller.dt)
    assert len(result.solve_times) == 3
    assert not result.fell
    assert result.steps == 0
    assert np.all(result.iterations > 0)
    assert np.all(np.abs(result.w[:, :2]) <= 30.0 + 1e-9)
    assert np.all(result.w[:, 2:] == 0.0)  # fixed legs


def test_walking_nmpc_short_run_stays_up_and_moves_forward():
    controller = nmpc.WalkingNMPC()
    result = nmpc.closed_loop(controller, 4 * controller.dt)
    assert not result.fell
    # the first solves from the cold start hit the iteration cap (convergence is checked in the slow test)
    assert np.all((result.iterations > 0) & (result.iterations <= controller.max_iter))
    assert result.real_time_factor > 0
    b = result.params.biped
    assert np.all(result.x[:, 10] <= b.l1 + 1e-9) and np.all(result.x[:, 10] >= 0.8 * b.l1 - 1e-9)
    # the first solve drives the hip forward (velocity term): positive commanded hip speed after 4 intervals
    assert result.x[-1, 5] > 0.0


def test_closed_loop_rejects_bad_input():
    with pytest.raises(TypeError, match="controller"):
        nmpc.closed_loop("ipopt", 1.0)
    with pytest.raises(ValueError, match="duration"):
        nmpc.closed_loop(nmpc.ReportNMPC(), -1.0)
    with pytest.raises(ValueError, match="horizon"):
        nmpc.ReportNMPC(horizon=0)
    with pytest.raises(ValueError, match="r_red"):
        nmpc.ReportNMPC(r_red=1.5)


def test_hip_push_changes_linear_momentum_by_the_impulse():
    p = cm.DEFAULT_CONTINUOUS_PARAMS
    x = cm.standing_state(p, q_legs=0.2)
    pushed = nmpc.hip_push(x, 12.0, p)
    assert p.total_mass * (pushed[5] - x[5]) == pytest.approx(12.0, rel=1e-12)
    assert pushed[6] - x[6] == pytest.approx(0.0, abs=1e-12)
    hip_velocity = cm.point_jacobian("hip", pushed[:5], p) @ pushed[5:10]
    assert hip_velocity[0] > 0.3


def test_walking_reference_is_event_driven():
    """The phase clock restarts at a touchdown and the reference swaps the legs at the nominal step end."""
    c = nmpc.WalkingNMPC()
    ref = c.reference(0.0)
    assert ref[1, 0] < 0 < ref[0, 0]  # leg 2 (stance) ahead, leg 1 behind at the start
    late = c.reference(10.0)  # no touchdown for 10 s: the clock waits at the end of the step
    assert np.allclose(late[:, 0], c.reference(c.step_time - c.dt)[:, 1])
    c.stance, c._t_touchdown = 0, 1.0
    after = c.reference(1.0)
    assert after[0, 0] < 0 < after[1, 0]  # now leg 1 is the stance leg, ahead


@pytest.mark.slow
def test_walking_nmpc_walks_from_standing():
    """From standing at rest: at least 3 forward steps in 1.7 s without a fall (the full run: 22 in 12 s)."""
    result = nmpc.closed_loop(nmpc.WalkingNMPC(), 1.7)
    assert not result.fell
    assert result.steps >= 3
    assert result.convergence_rate >= 0.8
    assert result.flight_fraction < 0.25
