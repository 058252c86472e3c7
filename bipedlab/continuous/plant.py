"""Simulating the continuous model: the CVODES plant, :func:`simulate_continuous`, its start (the standing
robot) and its end (the fall rule, shared with the three-link model)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from bipedlab.continuous.casadi_model import casadi_dynamics
from bipedlab.continuous.contact import ground_forces, static_depth
from bipedlab.continuous.numeric import forward_kinematics, numpy_model, total_energy
from bipedlab.continuous.params import ContinuousParams, continuous_params
from bipedlab.continuous.state import NW, NX, full_input, full_state
from bipedlab.continuous.symbolic import POINT_NAMES
from bipedlab.three_link.rules import COURSE_RULES, HybridRules, torso_fall_margin


class Plant:
    """The continuous model integrated with CasADi's CVODES (implicit BDF, adaptive, exact Jacobian by
    algorithmic differentiation) over one interval of length ``interval`` [s] with the input held,
    returning ``samples`` equally spaced states (the last at the end of the interval)."""

    def __init__(self, params: ContinuousParams | None = None, interval: float = 0.02, samples: int = 20,
                 rtol: float = 1e-6, atol: float = 1e-8):
        import casadi as ca

        if not (isinstance(interval, (int, float)) and math.isfinite(interval) and interval > 0):
            raise ValueError(f"interval must be a positive number of seconds, got {interval!r}")
        if not (isinstance(samples, int) and samples >= 1):
            raise ValueError(f"samples must be a positive integer, got {samples!r}")
        self.params = continuous_params(params)
        self.interval = float(interval)
        self.samples = samples
        f = casadi_dynamics(self.params)
        x = ca.SX.sym("x", NX)
        w = ca.SX.sym("w", NW)
        grid = np.linspace(0.0, self.interval, samples + 1)[1:]
        self._integrator = ca.integrator("plant", "cvodes", {"x": x, "p": w, "ode": f(x, w)}, 0.0, grid,
                                         {"abstol": atol, "reltol": rtol, "max_num_steps": 200000})

    def step(self, x, w) -> np.ndarray:
        """States at the ``samples`` grid points of the next interval, shape (samples, 12)."""
        out = self._integrator(x0=full_state(x, self.params), p=full_input(w))
        return np.asarray(out["xf"], dtype=float).T


@dataclass(frozen=True)
class ContinuousSolution:
    """A run of the continuous model: times ``t`` [s], states ``x`` (n, 12) = [q, dq, L1, L2] and the inputs
    ``w`` (n, 4) = [u1, u2, L1_dot, L2_dot] applied over the interval ending at each sample (w[0] = 0)."""

    t: np.ndarray
    x: np.ndarray
    w: np.ndarray
    params: ContinuousParams = field(repr=False)

    def points(self) -> dict[str, np.ndarray]:
        """Every named point over time, each of shape (n, 2)."""
        f = numpy_model().points
        margs = self.params.model_args()
        arr = np.array([np.asarray(f(xk[:5], margs, xk[10:12]), dtype=float) for xk in self.x])
        return {name: arr[:, i, :] for i, name in enumerate(POINT_NAMES)}

    def forces(self) -> np.ndarray:
        """Ground forces (n, 2, 2) on the feet."""
        return np.array([ground_forces(xk, self.params, wk[2:4]) for xk, wk in zip(self.x, self.w)])

    def energy(self) -> np.ndarray:
        return np.array([total_energy(xk[:5], xk[5:10], self.params) for xk in self.x])


def has_fallen(x, params: ContinuousParams | None = None, rules: HybridRules = COURSE_RULES) -> bool:
    """The fall rule of the hybrid model (``rules``, :class:`bipedlab.three_link.rules.HybridRules`): the hip
    below ``rules.fall_hip_fraction`` of the leg length l1 above the ground, or the torso past
    ``rules.torso_fall_angle`` from the vertical."""
    p = continuous_params(params)
    if not isinstance(rules, HybridRules):
        raise TypeError(f"rules must be a HybridRules, got {type(rules).__name__}")
    x = full_state(x, p)
    hip = forward_kinematics(x[:5], p).hip
    return bool(hip[1] < rules.fall_hip_fraction * p.biped.l1 or torso_fall_margin(x[4], rules.torso_fall_angle) <= 0)


def simulate_continuous(x0, controller: Callable | None = None, duration: float = 1.0,
                        params: ContinuousParams | None = None, control_period: float = 1e-3,
                        rtol: float = 1e-6, atol: float = 1e-8) -> ContinuousSolution:
    """Simulate the continuous model from ``x0`` (length 10 or 12) for ``duration`` [s].

    ``controller(t, x) -> w`` (two torques [N m], or torques and two leg-length rates [m/s]) is sampled every
    ``control_period`` [s] and held in between (zero-order hold); torques are clipped to +-torque_limit.
    ``None`` is the passive robot. The states are returned at every ``control_period``. Integration: CVODES
    (:class:`Plant`), implicit and adaptive, because the contact law is stiff
    (:func:`bipedlab.continuous.casadi_model.stiffness`).
    """
    p = continuous_params(params)
    x = full_state(x0, p)
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
    if controller is not None and not callable(controller):
        raise TypeError(f"controller must be callable (t, x) -> w or None, got {type(controller).__name__}")
    n = int(round(duration / control_period))
    if n < 1:
        raise ValueError(f"duration must be at least one control_period ({control_period} s), got {duration}")
    limit = p.biped.torque_limit
    if controller is None:
        plant = Plant(p, interval=n * control_period, samples=n, rtol=rtol, atol=atol)
        xs = plant.step(x, np.zeros(NW))
        ws = np.zeros((n, NW))
    else:
        plant = Plant(p, interval=control_period, samples=1, rtol=rtol, atol=atol)
        xs = np.empty((n, NX))
        ws = np.empty((n, NW))
        for i in range(n):
            w = full_input(controller(i * control_period, x.copy()))
            w[:2] = np.clip(w[:2], -limit, limit)
            x = plant.step(x, w)[-1]
            xs[i] = x
            ws[i] = w
    t = np.arange(n + 1) * control_period
    return ContinuousSolution(t=t, x=np.vstack((full_state(x0, p), xs)), w=np.vstack((np.zeros(NW), ws)),
                              params=p)


def standing_state(params: ContinuousParams | None = None, q_legs: float = 0.0, x_g: float = 0.0,
                   settle: bool = True, q_torso: float = 0.0) -> np.ndarray:
    """A standing state [q, dq, L1, L2] at rest: legs at +-q_legs [rad], torso at q_torso, feet on the ground.

    With ``settle`` each foot sits at the depth where the spring carries its share of the weight
    (:func:`bipedlab.continuous.contact.static_depth`; shares from the horizontal lever arms about the centre
    of mass); otherwise the feet touch z = 0.
    """
    p = continuous_params(params)
    b = p.biped
    q = np.array([0.0, 0.0, q_legs, -q_legs, q_torso])
    pts = forward_kinematics(q, p)
    q[0] = x_g - (pts.foot1[0] + pts.foot2[0]) / 2
    q[1] = -min(pts.foot1[1], pts.foot2[1])
    if settle:
        pts = forward_kinematics(q, p)
        span = pts.foot2[0] - pts.foot1[0]
        share1 = 0.5 if abs(span) < 1e-12 else float(np.clip((pts.foot2[0] - pts.com[0]) / span, 0.0, 1.0))
        share = max(share1, 1.0 - share1)
        q[1] -= static_depth(share * p.weight, p)
    return np.concatenate((q, np.zeros(5), [b.l1, b.l2]))
