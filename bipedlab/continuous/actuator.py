"""The leg actuators of section 3.3 as real machines: a prismatic force along each leg, with a force limit and
a rate limit, and the one formula for that force.

The legs are massless (section 3.3), so each leg transmits the ground force: the actuator's force is the
component of the foot's ground force along the leg, F_leg,i = f_i . e(q_i) (e(q) = (sin q, cos q), from the
foot to the hip), positive when the leg is compressed (it pushes the robot up). It is written once here in
sympy from the contact law (:func:`bipedlab.continuous.contact.symbolic_contact`) and evaluated with numpy
(:func:`leg_forces`: the plant's samples, the closed loop's check and its cost of transport) and with CasADi
(:func:`casadi_support_forces`: the NMPC predictor's constraints), the same expression.

The actuator's power is P_leg,i = F_leg,i L_dot_i (extending under compression is positive work). Its cost
counts |P_leg| (:func:`leg_power`), the convention of the hip motors' E = integral |P1| + |P2| dt in
:mod:`bipedlab.analysis.energetics` (a leg that yields under load spends energy too; nothing is recovered).

:data:`LEG_ACTUATOR`: a Festo EPCO-40 electric cylinder (stepper motor on a ball screw of 12.7 mm lead). Its
catalogue figures, as recalled (not checked against the data sheet here: verify before relying on them), are
a maximum feed force of 650 N and a maximum speed of 1.2 m/s. On this robot (31 kg, a weight
m g = 304 N, :mod:`bipedlab.params`) 650 N is 2.1 body weights, so one leg can carry the robot and the peak
loads of walking; we take the force limit at those 650 N and the rate limit at 1.0 m/s (below
the 1.2 m/s, since a screw drive slows under load). Nothing is scaled: the robot's mass is the report's, and
a cylinder of this size is what a robot of that mass would carry per leg.

How a drive follows its rate set-point over a control interval is :func:`leg_rate_response` (the one law,
:data:`LEG_RATE_HOLDS`): held (the rate jumps at each boundary), ramped, or the velocity loop's first-order
lag of ``LegActuator.time_constant``; the plant applies it and the NMPC's predictor models it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import numpy as np
import sympy as sp

from bipedlab.continuous.contact import symbolic_contact
from bipedlab.continuous.params import ContinuousParams, continuous_params
from bipedlab.continuous.state import NW, NX, full_state
from bipedlab.continuous.symbolic import direction, lambdified, symbols
from bipedlab.validation import as_rows, as_vector, real_number

LEG_FORCE_RANGE = (1.0, 1e5)
"""[N] Accepted leg force limits."""
LEG_RATE_RANGE = (1e-3, 100.0)
"""[m/s] Accepted leg rate limits."""
TIME_CONSTANT_RANGE = (1e-4, 1.0)
"""[s] Accepted time constants of a leg drive's velocity loop."""


@dataclass(frozen=True)
class LegActuator:
    """A prismatic leg actuator: |F_leg| <= ``force_limit`` [N] and |L_dot| <= ``rate_limit`` [m/s];
    ``name``: the machine the figures come from; ``time_constant`` [s]: its velocity loop as a first-order
    lag (the rate follows a step of its set-point as 1 - e^(-t / time_constant); used with
    ``leg_rate_hold="lag"``, :func:`leg_rate_response`). 2 ms is a velocity-loop bandwidth of
    1 / (2 pi 2 ms) = 80 Hz, the class of a small servo drive's velocity loop on a ball screw (our
    assumption, not a datasheet figure of the EPCO's motor controller: check it before relying on it; a
    slower loop, 5 ms or 32 Hz, left flight samples at the touchdowns, ``benchmarks/nmpc_closed_loop_runs.py
    --scheduled``)."""

    force_limit: float = 650.0
    rate_limit: float = 1.0
    name: str = "Festo EPCO-40, ball screw 12.7 mm lead (catalogue, as recalled: 650 N, 1.2 m/s)"
    time_constant: float = 0.002

    def __post_init__(self) -> None:
        object.__setattr__(self, "force_limit", real_number(self.force_limit, "LegActuator.force_limit",
                                                            low=LEG_FORCE_RANGE[0], high=LEG_FORCE_RANGE[1],
                                                            unit="N"))
        object.__setattr__(self, "rate_limit", real_number(self.rate_limit, "LegActuator.rate_limit",
                                                           low=LEG_RATE_RANGE[0], high=LEG_RATE_RANGE[1],
                                                           unit="m/s"))
        object.__setattr__(self, "time_constant", real_number(self.time_constant, "LegActuator.time_constant",
                                                              low=TIME_CONSTANT_RANGE[0], high=TIME_CONSTANT_RANGE[1],
                                                              unit="s"))
        if not isinstance(self.name, str):
            raise TypeError(f"LegActuator.name must be a str, got {type(self.name).__name__}")


LEG_ACTUATOR = LegActuator()
"""The walking NMPC's leg actuator (module docstring)."""
LEG_RATE_HOLDS = ("zero", "ramp", "lag")
"""How a leg drive follows its rate set-point over a control interval (:func:`leg_rate_response`): "zero",
the set-point from the interval's start (a zero-order hold: the rate jumps at the boundary, the model of
the stored runs); "ramp", interpolated linearly from the previous set-point to the new one over the
interval; "lag", the drive's velocity loop, a first-order lag of ``time_constant`` from the rate it had at
the interval's start (a real drive cannot jump its speed: the rotor, the screw and the load have inertia)."""


def leg_rate_response(hold: str, start, commanded, fraction, interval: float, time_constant: float):
    """[m/s] A leg drive's rate at ``fraction`` in [0, 1] of a control interval of ``interval`` [s] (numbers,
    arrays or CasADi expressions), ``start`` its rate at the interval's start, ``commanded`` the set-point:
    "zero": commanded; "ramp": start + (commanded - start) fraction; "lag": commanded + (start - commanded)
    e^(-fraction interval / time_constant). The one law of the drive: the plant applies it, the NMPC's
    predictor models it (with :func:`mean_leg_rate`, its mean, and :func:`leg_rate_change`, its slope)."""
    if hold == "zero":
        return commanded + 0 * start
    if hold == "ramp":
        return start + (commanded - start) * fraction
    return commanded + (start - commanded) * _exp(-fraction * interval / time_constant)


def mean_leg_rate(hold: str, start, commanded, interval: float, time_constant: float):
    """[m/s] The mean of :func:`leg_rate_response` over the interval (its integral over [0, 1], in closed
    form): a leg's length changes by ``interval`` times this."""
    if hold == "zero":
        return commanded + 0 * start
    if hold == "ramp":
        return (start + commanded) / 2
    ratio = time_constant / interval
    return commanded + (start - commanded) * ratio * (1 - math.exp(-1 / ratio))


def leg_rate_change(hold: str, start, commanded, fraction, interval: float, time_constant: float):
    """[m/s^2] The time derivative of :func:`leg_rate_response` at ``fraction`` of the interval."""
    if hold == "zero":
        return 0 * (commanded - start)
    if hold == "ramp":
        return (commanded - start) / interval
    return (commanded - start) / time_constant * _exp(-fraction * interval / time_constant)


def _exp(value):
    """e^value for a number, an array or a CasADi expression."""
    if hasattr(value, "is_symbolic") or type(value).__module__.startswith("casadi"):
        import casadi as ca

        return ca.exp(value)
    return np.exp(value)


MIN_FORCE_SLOPE = 1.0
"""[N s/m] Smallest dF_leg / dL_dot the yield law divides by (a foot in the air has none: it never yields)."""


def leg_force_of(foot_force: sp.Matrix, angle) -> sp.Expr:
    """F_leg = f . e(angle) [N]: the ground force ``foot_force`` (a 1 x 2 row f_x, f_z) on the foot of a massless
    leg at ``angle`` along the leg, positive in compression (the one formula of the leg force)."""
    return (foot_force * direction(angle))[0, 0]


@cache
def symbolic_leg_forces(smooth_eps: float | None = None) -> sp.Matrix:
    """(F_leg,1, F_leg,2): the ground force of each foot along its leg, f_i . e(q_i) [N] (compression > 0)."""
    s = symbols()
    feet = symbolic_contact(smooth_eps).feet
    return sp.Matrix([leg_force_of(feet[i, :], s.q[2 + i]) for i in range(2)])


@cache
def casadi_leg_force_law():
    """CasADi Function ``(f[2], angle) -> F_leg``: :func:`leg_force_of` for a given foot force (f_x, f_z)
    [N] (a predictor whose contact forces are unknowns of its dynamics rather than a law of the state)."""
    import casadi as ca

    from bipedlab.continuous.casadi_model import casadi_modules

    def build():
        force = sp.symbols("f_x f_z", real=True)
        angle = sp.Symbol("angle", real=True)
        return (force, angle), leg_force_of(sp.Matrix([list(force)]), angle)

    law = lambdified("casadi_leg_force_law", build, casadi_modules())
    f = ca.SX.sym("f", 2)
    angle = ca.SX.sym("angle")
    return ca.Function("leg_force_law", [f, angle], [law((f[0], f[1]), angle)], ["f", "angle"], ["leg_force"])


@cache
def _numpy_leg_forces():
    def build():
        s = symbols()
        return (s.q, s.dq, s.model, s.legs, s.dlegs, s.contact), list(symbolic_leg_forces())

    return lambdified("continuous_leg_forces", build)


def leg_forces(x, params: ContinuousParams | None = None, leg_rates=None) -> np.ndarray:
    """(2,) the leg actuators' forces [N] at state ``x`` (12, or 10 with the rest lengths) with ``leg_rates``
    (L1_dot, L2_dot) [m/s] (default zero): the ground force along each leg (module docstring)."""
    p = continuous_params(params)
    x = full_state(x, p)
    dl = np.zeros(2) if leg_rates is None else as_vector(leg_rates, 2, "leg_rates")
    with np.errstate(over="ignore"):
        out = _numpy_leg_forces()(x[:5], x[5:10], p.model_args(), x[10:12], dl, p.contact_args())
    return np.asarray(out, dtype=float).reshape(2)


def leg_forces_of_samples(x, leg_rates, params: ContinuousParams | None = None) -> np.ndarray:
    """(n, 2) the leg actuators' forces [N] at the states ``x`` (n, 12) with the leg rates ``leg_rates``
    (n, 2) [m/s]: :func:`leg_forces`' function called once on the columns instead of once per sample (it is
    element-wise: the same numbers, held equal to the last bit by a test), for the samples of a run."""
    p = continuous_params(params)
    x = as_rows(x, NX, "x (the samples, rows [q, q_dot, L1, L2])")
    rates = as_rows(leg_rates, 2, "leg_rates (one row [L1_dot, L2_dot] per sample)")
    if len(rates) != len(x):
        raise ValueError(f"leg_rates must have one row per state of x ({len(x)}), got {len(rates)}")
    columns, rate_columns = np.ascontiguousarray(x.T), np.ascontiguousarray(rates.T)
    with np.errstate(over="ignore"):
        out = _numpy_leg_forces()(columns[:5], columns[5:10], p.model_args(), columns[10:12], rate_columns,
                                  p.contact_args())
    return np.asarray(out, dtype=float).reshape(2, len(x)).T


def leg_power(leg_force, leg_rate) -> np.ndarray:
    """|P_leg| = |F_leg L_dot| [W] elementwise (the cost convention of the module docstring)."""
    return np.abs(np.asarray(leg_force, dtype=float) * np.asarray(leg_rate, dtype=float))


@cache
def casadi_support_forces(params: ContinuousParams | None = None, smooth_eps: float | None = None):
    """CasADi Function ``(x[12], w[4]) -> (normal[2], leg[2], tangential[2])``: each foot's normal force f_z
    [N], its leg force F_leg [N] and its tangential force f_x [N], from the same sympy expressions (for the
    predictor's constraints: the leg force limit, the no-flight rule, the friction cone of the plan)."""
    import casadi as ca

    p = continuous_params(params)
    from bipedlab.continuous.casadi_model import casadi_modules

    modules = casadi_modules()

    def build():
        s = symbols()
        feet = symbolic_contact(smooth_eps).feet
        return ((s.q, s.dq, s.model, s.legs, s.dlegs, s.contact),
                [feet[0, 1], feet[1, 1], *list(symbolic_leg_forces(smooth_eps)), feet[0, 0], feet[1, 0]])

    name = "casadi_support3" if smooth_eps is None else f"casadi_support3_smooth_{float(smooth_eps)!r}"
    f = lambdified(name, build, modules)
    x = ca.SX.sym("x", NX)
    w = ca.SX.sym("w", NW)
    out = f([x[i] for i in range(5)], [x[5 + i] for i in range(5)], p.model_args(), [x[10], x[11]],
            [w[2], w[3]], p.contact_args())
    return ca.Function("support_forces", [x, w], [ca.vertcat(out[0], out[1]), ca.vertcat(out[2], out[3]),
                                                  ca.vertcat(out[4], out[5])],
                       ["x", "w"], ["normal", "leg", "tangential"])


UNSATURATED_FORCE = 1e7
"""[N] The ground's saturation level in the yield law's Newton step (the largest accepted, in effect none)."""
YIELD_SMOOTHING = 5.0
"""[N] The onset of yielding is rounded over about this force (CVODES integrates it without a kink): the leg
force the yielding law aims at, F - relu(F - limit) with relu(a) = (a + sqrt(a^2 + YIELD_SMOOTHING^2)) / 2,
is increasing in the commanded force F and below the limit for every F (it tends to the limit from below);
at F = limit it is limit - YIELD_SMOOTHING / 2."""
YIELD_NEWTON_STEPS = 4
"""Newton steps of the yielding law on F_leg(L_dot) = target (the first is the one-step law; the ground law is
piecewise linear in L_dot, the damper's min(z_dot, 0), and bends on the friction cone, so one step can
overshoot: at 0.3 m/s the plant's leg reached 686 N against 650 N with one)."""
YIELD_TOLERANCE = 1.0
"""[N] How far above the limit the plant's leg force may be after :data:`YIELD_NEWTON_STEPS` (the Newton
residual; the target itself is below the limit, :data:`YIELD_SMOOTHING`)."""


def _smooth_relu(a):
    import casadi as ca

    return (a + ca.sqrt(a * a + YIELD_SMOOTHING**2)) / 2


def yield_target(leg_force, limit: float):
    """The leg force a yielding leg holds when the commanded rate would give ``leg_force`` [N] (CasADi or
    float): F - relu(F - limit) + relu(-F - limit), the force clipped smoothly into (-limit, limit)
    (:data:`YIELD_SMOOTHING`); the same in tension."""
    return leg_force - _smooth_relu(leg_force - limit) + _smooth_relu(-leg_force - limit)


@cache
def casadi_yielding_rates(params: ContinuousParams | None = None, actuator: LegActuator = LEG_ACTUATOR):
    """CasADi Function ``(x[12], w[4]) -> L_dot[2]``: the leg rates the plant integrates when the actuator
    cannot hold its force. A leg whose force F_leg(x, L_dot_cmd) at the commanded rate exceeds ``force_limit``
    gives way (the screw is back-driven) at the rate where its force is :func:`yield_target` (the limit,
    smoothly): :data:`YIELD_NEWTON_STEPS` Newton steps on F_leg(x, L_dot) = target from L_dot_cmd,
    L_dot <- L_dot - (F_leg(L_dot) - target) / (dF_leg / dL_dot), unrolled in the expression (smooth for
    CVODES wherever the contact law is). Below the limit the target is the commanded force (to within
    YIELD_SMOOTHING^2 / (4 (limit - F))), so the commanded rate is applied. Each leg's force depends on its
    own rate only (the foot velocity J q_dot - L_dot e(q)). The slope is positive: extending a loaded leg
    pushes the foot into the damper. The steps are scaled by how far the leg is into yielding (1 above the
    limit, see the code), so a leg below its limit keeps its rate."""
    import casadi as ca

    p = continuous_params(params)
    limit = actuator.force_limit
    # the Newton steps run on the law without its saturation (force_limit, 5000 N by default, far above any
    # actuator's limit): in the saturation the slope is zero and the step would be unbounded
    unsaturated = p.replace(force_limit=UNSATURATED_FORCE)
    forces = casadi_support_forces(unsaturated, None)
    x = ca.SX.sym("x", NX)
    w = ca.SX.sym("w", NW)
    r = ca.SX.sym("r", 2)
    leg = forces(x, ca.vertcat(w[0:2], r))[1]
    slope = ca.vertcat(*[ca.fmax(ca.jacobian(leg[i], r[i]), MIN_FORCE_SLOPE) for i in range(2)])
    newton = ca.Function("yield_newton_step", [x, w, r], [leg, slope])
    commanded = w[2:4]
    force = newton(x, w, commanded)[0]
    target = yield_target(force, limit)
    # how far the leg is into yielding, smoothly: 1 well above the limit, 1/2 at it, ~0 well below (the
    # derivative of the smooth relu). It scales the steps so that a leg far below its limit, whose target is
    # its commanded force minus a smoothing residue of YIELD_SMOOTHING^2 / (4 (limit - F)), keeps its
    # commanded rate even where its force hardly depends on the rate (that residue over a slope of
    # MIN_FORCE_SLOPE would otherwise move it by cm/s); a yielding leg takes full Newton steps.
    engaged = (1 + (force - limit) / ca.sqrt((force - limit) ** 2 + YIELD_SMOOTHING**2)) / 2 \
        + (1 + (-force - limit) / ca.sqrt((force + limit) ** 2 + YIELD_SMOOTHING**2)) / 2
    rates = commanded
    for _ in range(YIELD_NEWTON_STEPS):
        force, dforce = newton(x, w, rates)
        rates = rates - engaged * (force - target) / dforce
    return ca.Function("yielding_leg_rates", [x, w], [rates], ["x", "w"], ["leg_rates"])


ADMITTANCE_RANGE = (1e-5, 5e-3)
"""[m/s per N] Accepted stance admittance gains (:func:`casadi_admitted_rates`): above about 5e-3 the admitted
leg stiffens the plant's equations past what CVODES integrates in the floor's damper (1e-2 failed in the first
interval from standing)."""
END_STOP_TIME = 5e-4
"""[s] An admitted leg approaches its full length (the cylinder's end stop, the leg's rest length l) no faster
than (l - L) / END_STOP_TIME: it stops there instead of running past it (the commanded rate is held inside
the lengths by closed_loop; the admittance's correction is not)."""
ADMITTANCE_NEWTON_STEPS = 6
"""Newton steps on the admittance law, each kept inside a bracket of the root (its residual is piecewise linear
in L_dot, the floor's damper, with a slope of at least 1 / admittance: no step divides by zero, and the
residual rises with the rate, so each step's sign halves the bracket from the other side; a foot in the air,
whose force is none at any rate, gets L_dot_cmd + admittance x force, held to the rate limit). A step that
would leave the bracket takes its middle: plain Newton can cycle between two pieces near a kink (where the
foot starts to sink into the floor's damper, or its friction saturates), the admitted rate then jumps with the
state, and CVODES gave up (under independent sensor noise, from standing: ``docs/walking_nmpc.md``)."""
ADMITTANCE_TOLERANCE = 1e-9
"""[N] The admittance law's residual below which its rate is kept as the Newton steps left it."""


@cache
def casadi_admitted_rates(params: ContinuousParams | None, actuator: LegActuator, admittance: float):
    """CasADi Function ``(x[12], w[4], force[2], admitted[2]) -> L_dot[2]``: the leg rates of legs whose drives
    are force-controlled in stance, by an admittance law on a load cell in the leg. A leg with ``admitted``
    1 runs at the rate L_dot where

        L_dot = L_dot_cmd + admittance (force - F_leg(x, L_dot)),

    ``force`` [N] its commanded force and F_leg the force it carries (:func:`leg_force_of`, the floor's law):
    it extends faster than commanded while it carries less than asked, and slower while it carries more. The
    equation is implicit, since a massless leg's force depends on its own rate through the floor's damper,
    and is solved by :data:`ADMITTANCE_NEWTON_STEPS` Newton steps from the commanded rate, kept inside a bracket
    of the root, a rate kept once its residual is below :data:`ADMITTANCE_TOLERANCE`. The result is then
    held to the actuator's rate limit and its force limit (:func:`casadi_yielding_rates`: it gives way above
    the limit). A leg with ``admitted`` 0 is the rate servo of :func:`casadi_yielding_rates` (its force is
    unused). ``admittance`` [m/s per N] (:data:`ADMITTANCE_RANGE`): 0 would be the rate servo, an infinite
    one pure force control, which the floor cannot take (below the spring's load a foot carries the same
    force at every rising rate, so a force under it has no rate: the leg would leave the floor at its rate
    limit). A foot in the air carries nothing, so its admitted leg extends at L_dot_cmd + admittance x force
    (up to the rate limit): admit only legs that stand. Near its full length an admitted leg slows to its end
    stop (:data:`END_STOP_TIME`). The load cell and the drive's velocity loop are
    instantaneous here, as the rate servo is."""
    import casadi as ca

    p = continuous_params(params)
    gain = real_number(admittance, "admittance", low=ADMITTANCE_RANGE[0], high=ADMITTANCE_RANGE[1], unit="m/s per N")
    support = casadi_support_forces(p.replace(force_limit=UNSATURATED_FORCE), None)
    x, w = ca.SX.sym("x", NX), ca.SX.sym("w", NW)
    force, admitted, r = ca.SX.sym("force", 2), ca.SX.sym("admitted", 2), ca.SX.sym("r", 2)
    leg = support(x, ca.vertcat(w[0:2], r))[1]
    slope = ca.vertcat(*[ca.fmax(ca.jacobian(leg[i], r[i]), 0.0) for i in range(2)])
    newton = ca.Function("admittance_newton_step", [x, w, r], [leg, slope])
    commanded = w[2:4]
    limit = actuator.rate_limit
    low, high = -2.0 * limit * ca.DM.ones(2), 2.0 * limit * ca.DM.ones(2)  # the rates a bracket starts from
    rates = commanded
    for _ in range(ADMITTANCE_NEWTON_STEPS):
        carried, dcarried = newton(x, w, rates)
        residual = (rates - commanded) / gain + carried - force
        low, high = ca.if_else(residual < 0, rates, low), ca.if_else(residual < 0, high, rates)
        stepped = rates - residual / (1.0 / gain + dcarried)
        inside = ca.if_else(ca.logic_and(stepped > low, stepped < high), stepped, (low + high) / 2)
        rates = ca.if_else(ca.fabs(residual) < ADMITTANCE_TOLERANCE, rates, inside)
    full = ca.DM([p.biped.l1, p.biped.l2])
    rates = ca.fmin(ca.fmax(rates, -limit), ca.fmin(limit, (full - x[10:12]) / END_STOP_TIME))
    yielding = casadi_yielding_rates(p, actuator)
    applied = admitted * yielding(x, ca.vertcat(w[0:2], rates)) + (1 - admitted) * yielding(x, w)
    return ca.Function("admitted_leg_rates", [x, w, force, admitted], [applied],
                       ["x", "w", "force", "admitted"], ["leg_rates"])
