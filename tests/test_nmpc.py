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
    x = np.tile(cm.standing_state(p), (8, 1))
    t = np.arange(8) * 0.1
    w = p.total_mass * p.biped.g
    # foot 2 lifts and lands, then foot 1 lifts and lands: two touchdowns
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


def test_walking_nmpc_short_run_converges_and_stays_up():
    controller = nmpc.WalkingNMPC()
    result = nmpc.closed_loop(controller, 4 * controller.dt)
    assert not result.fell
    assert result.convergence_rate >= 0.5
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
