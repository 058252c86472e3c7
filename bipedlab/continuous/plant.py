"""Simulating the continuous model: the CVODES plant, :func:`simulate_continuous`, its start (the standing
robot) and its end (the fall rule, shared with the three-link model)."""
from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from bipedlab.continuous.actuator import (ADMITTANCE_RANGE, LEG_RATE_HOLDS, LegActuator, casadi_admitted_rates,
                                         casadi_yielding_rates, leg_rate_response)
from bipedlab.continuous.casadi_model import casadi_dynamics
from bipedlab.continuous.contact import ground_forces, static_depth
from bipedlab.continuous.numeric import forward_kinematics, numpy_model, total_energy
from bipedlab.continuous.params import ContinuousParams, continuous_params
from bipedlab.continuous.state import NW, NX, full_input, full_state
from bipedlab.continuous.symbolic import JACOBIAN_POINTS, POINT_NAMES
from bipedlab.continuous.touchdown import loaded_feet
from bipedlab.three_link.rules import COURSE_RULES, HybridRules, torso_fall_margin
from bipedlab.validation import as_rows, as_vector, boolean, choice, instance, memory_budget, positive_int, real_number

CONTROL_PERIOD_RANGE = (1e-5, 1.0)
"""[s] Accepted control periods of :func:`simulate_continuous`."""
RTOL_RANGE = (1e-12, 1e-1)
ATOL_RANGE = (1e-14, 1.0)
"""Accepted relative and absolute tolerances of the CVODES plant."""
MAX_PLANT_SAMPLES = 100_000
"""Most samples of one :class:`Plant` interval."""
SAMPLE_BYTES = (NX + NW) * 8 * 2
"""[bytes] What one sample of a continuous run holds (state and input, and the lists they are gathered in)."""
MAX_START_DEPTH = 0.05
"""[m] Deepest a foot may start under the ground (a foot at rest under the whole weight sinks about 6 mm);
deeper, the contact force is saturated in a way CVODES cannot integrate."""
MAX_CVODES_STEPS = 50_000
"""Most internal CVODES steps per output sample (a run at rest takes a few; past this it labels the run
"integrator failed" with CV_TOO_MUCH_WORK instead of grinding on). 5,000 until 2026-12-18: a force-controlled
leg (:func:`~bipedlab.continuous.actuator.casadi_admitted_rates`) whose foot hovers at the floor damper's
onset makes CVODES crawl, and one 25 ms interval of the robot (the -O1 library at 0.4 m/s, the first step)
took 14,231 steps, more than 10,000 of them in one 2.5 ms sample: a knife edge (from a state 1e-14 away the
same interval integrates in ordinary steps), which the budget now covers with a margin. An interval that
stays under the old budget is integrated exactly as before (``docs/walking_nmpc.md``)."""
DEFAULT_WALL_BUDGET = 600.0
"""[s] Wall time after which :func:`simulate_continuous` stops and labels its result."""
STATUSES = ("completed", "integrator failed", "wall budget")
"""How a run of :func:`simulate_continuous` ends (:attr:`ContinuousSolution.status`)."""
CVODES_REASONS = {
    "CV_TOO_MUCH_WORK": "it took more internal steps than its budget (a violent impact or a stiff contact)",
    "CV_TOO_MUCH_ACC": "it could not reach the accuracy asked for",
    "CV_ERR_FAILURE": "its error test failed repeatedly (a discontinuity or a stiff contact)",
    "CV_CONV_FAILURE": "its corrector did not converge (a stiff contact)",
    "CV_FIRST_RHSFUNC_ERR": "the dynamics were not finite at the start",
    "CV_RHSFUNC_FAIL": "the dynamics were not finite",
    "CV_REPTD_RHSFUNC_ERR": "the dynamics were repeatedly not finite",
    "CV_ILL_INPUT": "an input of the integrator was illegal",
}
"""Plain words for the CVODES return codes."""


class IntegratorFailed(RuntimeError):
    """CVODES gave up on an interval of the :class:`Plant`: ``reason`` (the CVODES code and what it means)
    and the ``state`` (12,) the interval started from."""

    def __init__(self, reason: str, state: np.ndarray):
        self.reason = reason
        self.state = np.asarray(state, dtype=float)
        super().__init__(f"the integrator (CVODES) failed: {reason}, on the interval starting at the state "
                         f"x = {np.round(self.state, 4).tolist()}")


def cvodes_reason(message: str) -> str:
    """The CVODES return code in a CasADi error message, with what it means (or the message's last line)."""
    found = re.search(r"CV_[A-Z_]+", message)
    if found is None:
        return message.strip().splitlines()[-1][:200] if message.strip() else "unknown reason"
    code = found.group(0)
    return f"{code} ({CVODES_REASONS.get(code, 'see the CVODES documentation')})"


def check_start(x, params: ContinuousParams, name: str = "x0") -> None:
    """Refuse a start (12,) with a foot deeper than :data:`MAX_START_DEPTH` under the ground or a leg length
    that is not positive (CVODES cannot integrate either)."""
    if np.any(x[10:12] <= 0):
        raise ValueError(f"{name} must have positive leg lengths L1, L2 (its entries 10, 11), got {x[10:12].tolist()}")
    pts = forward_kinematics(x[:5], params, x[10:12])
    for foot, point in (("foot 1", pts.foot1), ("foot 2", pts.foot2)):
        if point[1] < -MAX_START_DEPTH:
            raise ValueError(f"{name} puts {foot} {-point[1]:.3g} m under the ground; a start may have its feet at "
                             f"most {MAX_START_DEPTH} m deep (standing_state() gives a start at rest)")


class Plant:
    """The continuous model integrated with CasADi's CVODES (implicit BDF, adaptive, exact Jacobian by
    algorithmic differentiation) over one interval of length ``interval`` [s] with the input held,
    returning ``samples`` equally spaced states (the last at the end of the interval).

    With an ``actuator`` (:class:`bipedlab.continuous.actuator.LegActuator`) the legs are real: a leg whose
    force would exceed the actuator's limit gives way (:func:`~bipedlab.continuous.actuator.casadi_yielding_rates`),
    so the plant never exceeds it; :meth:`applied_leg_rates` gives the rates it integrated.

    ``leg_rate_hold`` (:data:`~bipedlab.continuous.actuator.LEG_RATE_HOLDS`): "zero" (default), the leg
    rates of the input are held over the interval; "ramp" or "lag" (with an ``actuator``: its
    ``time_constant``), the drives go from their rates at the interval's start (``start_rates`` of
    :meth:`step`; :meth:`end_rates` gives the next interval's) towards the input's
    (:func:`~bipedlab.continuous.actuator.leg_rate_response`), so the rates are continuous in time.

    ``stance_admittance`` [m/s per N] (None: off; with an ``actuator`` and the held rate only): legs can be
    force-controlled over an interval (:func:`~bipedlab.continuous.actuator.casadi_admitted_rates`): the
    ``leg_force`` of :meth:`step`, a :class:`LegForceCommand`, gives their commanded forces and which legs
    take them."""

    def __init__(self, params: ContinuousParams | None = None, interval: float = 0.02, samples: int = 20,
                 rtol: float = 1e-6, atol: float = 1e-8, actuator: LegActuator | None = None,
                 leg_rate_hold: str = "zero", stance_admittance: float | None = None):
        import casadi as ca

        interval = real_number(interval, "interval", above=0.0, unit="s")
        samples = positive_int(samples, "samples", high=MAX_PLANT_SAMPLES)
        rtol = real_number(rtol, "rtol", low=RTOL_RANGE[0], high=RTOL_RANGE[1])
        atol = real_number(atol, "atol", low=ATOL_RANGE[0], high=ATOL_RANGE[1])
        self.params = continuous_params(params)
        self.interval = float(interval)
        self.samples = samples
        if actuator is not None:
            instance(actuator, "actuator (a LegActuator, or None)", LegActuator)
        self.actuator = actuator
        self.leg_rate_hold = choice(leg_rate_hold, "leg_rate_hold", LEG_RATE_HOLDS)
        if self.leg_rate_hold == "lag" and actuator is None:
            raise ValueError("leg_rate_hold='lag' is the actuator's velocity loop: give an actuator (its "
                             "time_constant)")
        self._time_constant = 1.0 if actuator is None else actuator.time_constant
        self.stance_admittance = None
        if stance_admittance is not None:
            if actuator is None or self.leg_rate_hold != "zero":
                raise ValueError("stance_admittance force-controls a leg actuator's held rate: give an actuator and "
                                 f"leg_rate_hold='zero', got actuator {actuator!r}, leg_rate_hold {leg_rate_hold!r}")
            self.stance_admittance = real_number(stance_admittance, "stance_admittance", low=ADMITTANCE_RANGE[0],
                                                 high=ADMITTANCE_RANGE[1], unit="m/s per N")
        f = casadi_dynamics(self.params)
        x = ca.SX.sym("x", NX)
        w = ca.SX.sym("w", NW)
        previous = ca.SX.sym("start_rates", 2)
        time_in = ca.SX.sym("t")
        commanded = w
        if self.leg_rate_hold != "zero":  # the drive's rate from its start towards the set-point
            commanded = ca.vertcat(w[0:2], self._response(previous, w[2:4], time_in / self.interval))
        parameters = ca.vertcat(w, previous)
        if self.stance_admittance is not None:  # legs force-controlled where admitted, else as below
            force, admitted = ca.SX.sym("force", 2), ca.SX.sym("admitted", 2)
            self.leg_rates = casadi_admitted_rates(self.params, actuator, self.stance_admittance)
            applied = ca.vertcat(w[0:2], self.leg_rates(x, commanded, force, admitted))
            parameters = ca.vertcat(parameters, force, admitted)
        elif actuator is not None:  # the legs give way where their actuators cannot hold the force
            self.leg_rates = casadi_yielding_rates(self.params, actuator)
            applied = ca.vertcat(w[0:2], self.leg_rates(x, commanded))
        else:
            self.leg_rates = None
            applied = commanded
        grid = np.linspace(0.0, self.interval, samples + 1)[1:]
        self._fractions = grid / self.interval
        dae = {"x": x, "p": parameters, "ode": f(x, applied)}
        if self.leg_rate_hold != "zero":
            dae["t"] = time_in
        # a failure is said once, in the run's label: SUNDIALS' messages ("mxstep steps taken ...") go into
        # the error CasADi raises, and CasADi's warnings on each non-finite evaluation are not printed (both
        # went to stderr, where a notebook showed them beside the label)
        self._integrator = ca.integrator("plant", "cvodes", dae, 0.0, grid,
                                         {"abstol": atol, "reltol": rtol, "max_num_steps": MAX_CVODES_STEPS,
                                          "disable_internal_warnings": True, "show_eval_warnings": False})

    def _response(self, start, commanded, fraction):
        return leg_rate_response(self.leg_rate_hold, start, commanded, fraction, self.interval, self._time_constant)

    def _previous(self, w, start_rates) -> np.ndarray:
        """The drives' rates at the interval's start: ``start_rates``, or (None) the input's own."""
        if start_rates is None:
            return full_input(w)[2:4]
        return as_vector(start_rates, 2, "start_rates")

    def end_rates(self, w, start_rates=None) -> np.ndarray:
        """(2,) the drives' rates [m/s] at the end of an interval under the input ``w`` from ``start_rates``
        (before any yielding): where the next interval starts."""
        return np.asarray(self._response(self._previous(w, start_rates), full_input(w)[2:4], 1.0), dtype=float)

    def commanded_leg_rates(self, w, start_rates=None) -> np.ndarray:
        """(samples, 2) the leg rates [m/s] the drives run at the interval's samples (before any yielding):
        the input's, or with the ramp or the lag their response from ``start_rates``."""
        w = full_input(w)
        if self.leg_rate_hold == "zero":
            return np.tile(w[2:4], (self.samples, 1))
        return self._response(self._previous(w, start_rates)[None, :], w[None, 2:4], self._fractions[:, None])

    def _force_parameters(self, leg_force) -> np.ndarray:
        """The integrator's entries of a :class:`LegForceCommand` (none without ``stance_admittance``)."""
        if self.stance_admittance is None:
            if leg_force is not None:
                raise ValueError("leg_force needs a plant with stance_admittance (its legs are rate servos)")
            return np.zeros(0)
        command = NO_LEG_FORCE if leg_force is None else leg_force
        instance(command, "leg_force (a LegForceCommand, or None)", LegForceCommand)
        return np.r_[command.force, command.admitted]

    def step(self, x, w, start_rates=None, leg_force: "LegForceCommand | None" = None) -> np.ndarray:
        """States at the ``samples`` grid points of the next interval, shape (samples, 12); ``start_rates``
        (with the ramp or the lag): the drives' rates at the interval's start (None: the input's);
        ``leg_force`` (with ``stance_admittance``): the legs force-controlled over the interval (None: none).

        :class:`IntegratorFailed` when CVODES gives up (with its reason and the interval's start state), or
        when it returns a state that is not finite."""
        x = full_state(x, self.params)
        w = full_input(w)
        try:
            out = self._integrator(x0=x, p=np.r_[w, self._previous(w, start_rates), self._force_parameters(leg_force)])
        except RuntimeError as exc:
            raise IntegratorFailed(cvodes_reason(str(exc)), x) from None
        states = np.asarray(out["xf"], dtype=float).T
        if not np.all(np.isfinite(states)):
            raise IntegratorFailed("the state became non-finite", x)
        return states

    def applied_leg_rates(self, states, w, start_rates=None, leg_force: "LegForceCommand | None" = None) -> np.ndarray:
        """(n, 2) the leg rates [m/s] the plant integrated at ``states`` (n, 12) under the input ``w``: the
        commanded rates (:meth:`commanded_leg_rates`), or where a leg gave way, the yielding rates, or where
        ``leg_force`` admitted a leg, its admitted rate. With the ramp or the lag, ``states`` are the
        interval's samples as :meth:`step` returned them, and ``start_rates`` the drives' rates at the
        interval's start."""
        w = full_input(w)
        if self.stance_admittance is not None:
            extra = self._force_parameters(leg_force)
            return np.array([np.asarray(self.leg_rates(xk, w, extra[:2], extra[2:]), dtype=float).ravel()
                             for xk in np.atleast_2d(states)])
        if self.leg_rate_hold == "zero":
            commanded = np.tile(w[2:4], (len(states), 1))
        else:
            commanded = self.commanded_leg_rates(w, start_rates)
            if len(states) != len(commanded):
                raise ValueError(f"states must be the {self.samples} samples of one interval (the response's times), "
                                 f"got {len(states)}")
        if self.leg_rates is None:
            return commanded
        return np.array([np.asarray(self.leg_rates(xk, np.r_[w[:2], ck]), dtype=float).ravel()
                         for xk, ck in zip(states, commanded)])


@dataclass(frozen=True, eq=False)
class LegForceCommand:
    """Forces [N] commanded to the legs over one interval, ``force`` (2), and which legs take them,
    ``admitted`` (2, 1 or 0): the input of a plant with ``stance_admittance`` (:class:`Plant`,
    :func:`~bipedlab.continuous.actuator.casadi_admitted_rates`). A leg not admitted is its rate servo."""

    force: np.ndarray
    admitted: np.ndarray

    def __post_init__(self):
        force = as_vector(self.force, 2, "LegForceCommand force")
        admitted = as_vector(self.admitted, 2, "LegForceCommand admitted")
        if not np.all((admitted == 0.0) | (admitted == 1.0)):
            raise ValueError(f"LegForceCommand admitted must be two flags in {{0, 1}}, got {admitted}")
        object.__setattr__(self, "force", force)
        object.__setattr__(self, "admitted", admitted)


NO_LEG_FORCE = LegForceCommand(np.zeros(2), np.zeros(2))
"""No leg force-controlled: both legs rate servos."""


@dataclass(frozen=True)
class ContinuousSolution:
    """A run of the continuous model: times ``t`` [s], states ``x`` (n, 12) = [q, dq, L1, L2] and the inputs
    ``w`` (n, 4) = [u1, u2, L1_dot, L2_dot] applied over the interval ending at each sample (w[0] = 0).
    ``status`` (one of :data:`STATUSES`) says how the run ended, ``message`` in words: "completed", or the
    samples up to an "integrator failed" (CVODES's reason and the state) or a "wall budget" stop."""

    t: np.ndarray
    x: np.ndarray
    w: np.ndarray
    params: ContinuousParams = field(repr=False)
    status: str = "completed"
    message: str = "completed"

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
    instance(rules, "rules", HybridRules)
    x = full_state(x, p)
    hip = forward_kinematics(x[:5], p).hip
    return bool(hip[1] < rules.fall_hip_fraction * p.biped.l1 or torso_fall_margin(x[4], rules.torso_fall_angle) <= 0)


SLIP_SPEED = 0.05
"""[m/s] A loaded foot sliding faster than this is slipping (at the report's d_x = 1e4 N s/m the damper alone
would give 500 N at this speed, more than the cone mu m g = 243 N of a foot under the whole weight: a foot
this fast is on the cone, not creeping in the viscous ground)."""
SLIP_DURATION = 0.05
"""[s] A slip lasts longer than this (so the foot slid at least SLIP_SPEED x SLIP_DURATION = 2.5 mm)."""


def foot_speeds(x, w, params: ContinuousParams | None = None) -> np.ndarray:
    """(n, 2) horizontal speed [m/s] of each foot at samples ``x`` (n, 12) with inputs ``w`` (n, 4):
    J q_dot - L_dot e(q), the foot velocity of the contact law."""
    p = continuous_params(params)
    x = as_rows(np.atleast_2d(x), NX, "x (the samples, rows [q, q_dot, L1, L2])")
    w = as_rows(np.atleast_2d(w), NW, "w (the inputs, rows [u1, u2, L1_dot, L2_dot])")
    if len(w) != len(x):
        raise ValueError(f"w must have one row per state of x ({len(x)}), got {len(w)}")
    speeds = np.empty((len(x), 2))
    # point_jacobian's function, called once per sample for both feet (its checks, once per foot and
    # sample, took most of the time of a run's slip rule)
    jacobians, margs = numpy_model().jacobians, p.model_args()
    feet = [JACOBIAN_POINTS.index(name) for name in ("foot1", "foot2")]
    for k, (xk, wk) in enumerate(zip(x, w)):
        jac = jacobians(xk[:5], margs, xk[10:12])
        for i, j in enumerate(feet):
            J = np.asarray(jac[j], dtype=float)
            speeds[k, i] = abs(J[0] @ xk[5:10] - wk[2 + i] * math.sin(xk[2 + i]))
    return speeds


def slip_time(t, x, w, forces, params: ContinuousParams | None = None) -> float | None:
    """The slip rule: the first time [s] a foot has been loaded (at least 5 % of the weight,
    :func:`bipedlab.continuous.touchdown.loaded_feet`) and sliding faster than :data:`SLIP_SPEED` at every
    sample for longer than :data:`SLIP_DURATION`; None when no foot slipped. ``t`` (n,), ``x`` (n, 12),
    ``w`` (n, 4) the inputs held over the interval ending at each sample, ``forces`` (n, 2, 2)."""
    p = continuous_params(params)
    t = np.asarray(t, dtype=float)
    sliding = loaded_feet(forces, p) & (foot_speeds(x, w, p) > SLIP_SPEED)
    first = []
    for i in range(2):
        since = None
        for k in range(len(t)):
            if not sliding[k, i]:
                since = None
                continue
            since = t[k] if since is None else since
            if t[k] - since > SLIP_DURATION:
                first.append(float(t[k]))
                break
    return min(first) if first else None


def simulate_continuous(x0, controller: Callable | None = None, duration: float = 1.0,
                        params: ContinuousParams | None = None, control_period: float = 1e-3,
                        rtol: float = 1e-6, atol: float = 1e-8,
                        wall_budget: float = DEFAULT_WALL_BUDGET) -> ContinuousSolution:
    """Simulate the continuous model from ``x0`` (length 10 or 12) for ``duration`` [s].

    ``controller(t, x) -> w`` (two torques [N m], or torques and two leg-length rates [m/s]) is sampled every
    ``control_period`` [s] and held in between (zero-order hold); torques are clipped to +-torque_limit.
    ``None`` is the passive robot. The states are returned at every ``control_period``. Integration: CVODES
    (:class:`Plant`), implicit and adaptive, because the contact law is stiff
    (:func:`bipedlab.continuous.casadi_model.stiffness`).

    Budgets: the samples must fit in memory (:data:`~bipedlab.validation.MEMORY_LIMIT`), and the run stops
    after ``wall_budget`` seconds of wall time with status "wall budget". A CVODES failure ends the run with
    status "integrator failed" (its reason and the state in ``message``); a start with a foot more than
    :data:`MAX_START_DEPTH` under the ground is refused.
    """
    p = continuous_params(params)
    x = full_state(x0, p, "x0")
    duration = real_number(duration, "duration", above=0.0, unit="s")
    if controller is not None and not callable(controller):
        raise TypeError(f"controller must be callable (t, x) -> w or None, got {type(controller).__name__}")
    control_period = real_number(control_period, "control_period", low=CONTROL_PERIOD_RANGE[0],
                                 high=CONTROL_PERIOD_RANGE[1], unit="s")
    rtol = real_number(rtol, "rtol", low=RTOL_RANGE[0], high=RTOL_RANGE[1])
    atol = real_number(atol, "atol", low=ATOL_RANGE[0], high=ATOL_RANGE[1])
    wall_budget = real_number(wall_budget, "wall_budget", above=0.0, unit="s")
    n = int(round(duration / control_period))
    if n < 1:
        raise ValueError(f"duration must be at least one control_period ({control_period} s), got {duration}")
    memory_budget(n, SAMPLE_BYTES, f"simulate_continuous of duration {duration:g} s at control_period "
                                   f"{control_period:g} s ({n} samples)")
    check_start(x, p)  # last: it builds the model's kinematics (the sympy derivation, once per process)
    limit = p.biped.torque_limit
    # the passive robot is integrated over chunks of samples (one CVODES call each), a controlled one sample
    # by sample; either way the wall budget is checked between calls
    chunk = min(n, 100) if controller is None else 1
    plant = Plant(p, interval=chunk * control_period, samples=chunk, rtol=rtol, atol=atol)
    xs, ws = [x], [np.zeros(NW)]
    status, message = "completed", "completed"
    started = time.perf_counter()
    while len(xs) <= n:
        i = len(xs) - 1
        if time.perf_counter() - started > wall_budget:
            status, message = "wall budget", (f"stopped at t = {i * control_period:.4g} s of {duration:g} s: the "
                                              f"wall budget of {wall_budget:g} s ran out")
            break
        if controller is None:
            w = np.zeros(NW)
        else:
            returned = controller(i * control_period, x.copy())
            try:
                w = full_input(returned)
            except (TypeError, ValueError) as exc:
                raise type(exc)(f"controller(t, x) must return 2 torques or 4 inputs, all finite, at t = "
                                f"{i * control_period:g} s, got {returned!r}") from None
            w[:2] = np.clip(w[:2], -limit, limit)
        try:
            segment = plant.step(x, w)
        except IntegratorFailed as exc:
            status, message = "integrator failed", f"at t = {i * control_period:.4g} s, {exc}"
            break
        take = min(len(segment), n - i)
        xs.extend(segment[:take])
        ws.extend([w] * take)
        x = segment[take - 1]
    t = np.arange(len(xs)) * control_period
    return ContinuousSolution(t=t, x=np.array(xs), w=np.array(ws), params=p, status=status, message=message)


def standing_state(params: ContinuousParams | None = None, q_legs: float = 0.0, x_g: float = 0.0,
                   settle: bool = True, q_torso: float = 0.0) -> np.ndarray:
    """A standing state [q, dq, L1, L2] at rest: legs at +-q_legs [rad], torso at q_torso, feet on the ground.

    With ``settle`` each foot sits at the depth where the spring carries its share of the weight
    (:func:`bipedlab.continuous.contact.static_depth`; shares from the horizontal lever arms about the centre
    of mass); otherwise the feet touch z = 0.
    """
    p = continuous_params(params)
    b = p.biped
    q_legs = real_number(q_legs, "q_legs", above=-math.pi / 2, below=math.pi / 2, unit="rad")
    q_torso = real_number(q_torso, "q_torso", low=-math.pi, high=math.pi, unit="rad")
    x_g = real_number(x_g, "x_g", unit="m")
    settle = boolean(settle, "settle")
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
