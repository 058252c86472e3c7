"""Nonlinear MPC on the continuous model (report section 3.2.5, 3.3 and 3.4), with CasADi and IPOPT (or fatrop).

Both controllers solve, every ``dt`` seconds, an optimal-control problem over ``horizon`` intervals by
direct collocation (Radau, degree ``degree``) on the continuous model of :mod:`bipedlab.continuous`,
warm-started from the shifted previous solution. The first input is applied to the plant, which is the
continuous model with the report's contact law (eq. 49) integrated by CVODES with the input held
(:class:`bipedlab.continuous.plant.Plant`). Inputs w = [u1, u2, L1_dot, L2_dot]: the two hip torques
(|u| <= 30 N m) and the rates of the massless leg extensions of section 3.3 (zero with fixed legs).

* :class:`ReportNMPC`: the report's formulation (section 3.4): stage cost
  -w_g x_g - w_l (L1 + L2) + w_q q3^2 + w_u |u|^2, leg lengths in [r_red l, l] with r_red = 0.8 (or fixed),
  a bound on z_g to keep the robot up, and the report's contact law in the predictor.
* :class:`WalkingNMPC`: a formulation that walks (our departure, explained in notebook 07): it tracks a
  phase-clock gait reference (stance leg rotating through +-step_angle, the swing leg mirroring it as in the
  hybrid controller, q_sw = -q_st, the swing leg retracted by a sin^2 profile), with the report's
  unimplemented velocity term w_v (x_hip_dot - v_target)^2; the clock restarts and the stance/swing labels
  swap at each touchdown of the swing foot in the plant (an event-driven schedule; the touchdown rule is
  :func:`bipedlab.continuous.touchdown.foot_event`, the one that also counts the steps of a run). The
  predictor uses a softened, C-infinity version of the contact law (or, with ``contact="scheduled"``, held
  feet on a contact schedule, :mod:`bipedlab.controllers.scheduled_contact`); the plant keeps the report's law. Its
  first formulation is :data:`FIRST_WALKING`; its defaults are the robot of issue 17 (a Coulomb floor, a leg
  actuator, the computation delay, held feet in the plan, a gait by speed whose fast gait stands on
  force-controlled legs): notebook 07, and why each default is what it is in ``docs/walking_nmpc.md``.

The NLP is built stage by stage (:class:`CollocationNMPC`): one collocation interval as a CasADi function,
mapped over the horizon, so its generated C code is compact. ``compiled=True`` (WalkingNMPC's default)
compiles that code once per machine into a cache directory and loads it from there
(:mod:`bipedlab.controllers.casadi_compile`): a solve is about 3× faster than on CasADi's virtual machine. The weights,
references and velocity target are parameters of the NLP, so every WalkingNMPC with the same horizon, degree,
time step and predictor shares one compiled library.

:func:`closed_loop` runs either controller against the plant and returns a :class:`ClosedLoopResult`;
:func:`velocity_sweep` runs WalkingNMPC for several velocity targets. The closed loop lives here, next to
the controllers, because it is their protocol (:meth:`~CollocationNMPC.solve` each interval,
:meth:`~CollocationNMPC.observe` the plant samples, :meth:`~CollocationNMPC.default_x0`) run against the
continuous plant; the hybrid model's simulation (:mod:`bipedlab.simulation`) shares none of it.
"""
from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from bipedlab.continuous.actuator import (
    ADMITTANCE_RANGE, LEG_ACTUATOR, LEG_RATE_HOLDS, LegActuator, casadi_support_forces, leg_forces_of_samples,
    leg_power, leg_rate_change, leg_rate_response, mean_leg_rate)
from bipedlab.continuous.casadi_model import casadi_dynamics, casadi_ground_forces, casadi_points
from bipedlab.continuous.contact import friction_cone_rows, ground_forces
from bipedlab.continuous.numeric import forward_kinematics, mass_matrix, point_jacobian
from bipedlab.continuous.params import COULOMB_PARAMS, ContinuousParams, continuous_params
from bipedlab.continuous.plant import (
    DEFAULT_WALL_BUDGET, NO_LEG_FORCE, SAMPLE_BYTES, ContinuousSolution, IntegratorFailed, LegForceCommand, Plant,
    check_start, has_fallen, slip_time, standing_state)
from bipedlab.continuous.state import NW, NX, full_state
from bipedlab.continuous.symbolic import INPUT_MATRIX
from bipedlab.continuous.touchdown import (
    FEET, FOOT_DOWN_FRACTION, detect_touchdowns, feet_of_samples, foot_event, friction_cone_use, loaded_feet)
from bipedlab.controllers.estimation import UNPREDICTED_AFTER_TOUCHDOWN, EstimationRecord, StateEstimator
from bipedlab.controllers.loop_options import ClosedLoopStart, ControllerState, SensorNoise
from bipedlab.controllers.scheduled_contact import (
    BAUMGARTE_RANGE, BAUMGARTE_RATE, CONTACT_MODES, HELD_CONE_SMOOTHING, scheduled_dynamics)
from bipedlab.validation import (
    boolean, choice, instance, integer, memory_budget, positive_int, real_number, real_sequence)

PREDICTOR_CONTACT = dict(k=2000.0, d_x=2000.0, d_z=2.0e4, alpha=200.0, beta=200.0, gamma=200.0,
                         friction_smoothing=10.0)
"""The softer contact constants of the WalkingNMPC predictor (the plant keeps the report's): a shallower
exponential (beta = 200 1/m, so a foot at rest under half the weight sinks about 1 cm instead of 5.6 mm), smoother sigmoids and
five times less damping than the report's d_x and d_z, and the corner of the friction cone rounded over 10 N
instead of 0.5 N (the optimiser needs smooth derivatives; the smooth clip stays inside the cone)."""
SOLVERS = ("ipopt", "fatrop", "sqpmethod")
"""The NLP solvers the controllers accept (all ship with CasADi); "sqpmethod" solves a QP (qrqp) per SQP
iteration, and with ``max_iter=1`` is a real-time iteration (one QP per control interval). fatrop (1.1.8 in
CasADi 3.8) takes the stage-wise NLP but is not safe in a closed loop here (``docs/results/nmpc_solvers.json``),
and the real-time iteration fell: ``docs/walking_nmpc.md``."""
MAX_HORIZON = 100
"""Most intervals of the NMPC horizon (the NLP grows linearly with it; 16 walks)."""
MAX_DEGREE = 4
"""Highest collocation degree."""
DT_RANGE = (1e-3, 0.5)
"""[s] Accepted NMPC time steps."""
MAX_SOLVER_ITERATIONS = 1000
MAX_WEIGHT = 1e8
"""Largest |weight| of a stage cost."""
MAX_V_TARGET = 5.0
"""[m/s] Fastest velocity target of WalkingNMPC."""
MAX_SWEEP = 20
"""Most velocity targets of one :func:`velocity_sweep`."""
MAX_SAMPLES_PER_INTERVAL = 1000
MAX_IMPULSE = 1e4
"""[N s] Largest |impulse| of a closed-loop push."""
MAX_PLAN_MU = 2.0
"""Largest friction coefficient of the plan's cone (``plan_mu``)."""
FIRST_LEG_RATE = 1.0
"""[m/s] The leg rate bound of the first walking formulation (the report's "maximal extension rate")."""
PLAN_MU = 0.7
"""The friction coefficient of the real robot's plan (``plan_mu``): below the floor's mu = 0.8, a margin for
what the predictor gets wrong (its softer contact law, the plant's state a step ahead under the delay)."""
FIRST_WALKING = dict(params=None, actuator=None, no_flight=False, delay=False, plan_mu=None, max_iter=15,
                     contact="soft", w_v=50.0, tuned_ipopt=False, w_a=0.0, landing_slide=None,
                     tuned_line_search=False, warm_multipliers=False, clock_warm_start=False,
                     clock_ramp=False, late_retraction=False, gait="fast", held_rate_drop=None,
                     start_rate_drop=math.inf, swap_rate_drop=None, steady_max_iter=None, tolerance=1e-4,
                     optimised_code=False, w_l=2000.0, continuity_rows=True)
"""The WalkingNMPC options of the first walking formulation (notebook 07, section 6; WalkingNMPC's defaults
before issue 17): the report's ground (no Coulomb limit), free massless legs (|L_dot| <= FIRST_LEG_RATE, any
force), no computation delay, the soft predictor (a softened copy of the plant's contact law), 15 IPOPT
iterations per solve and w_v = 50. It walks, but skips: notebook 07, ``docs/walking_nmpc.md``."""
REAL_ROBOT = dict(params=COULOMB_PARAMS, actuator=LEG_ACTUATOR, no_flight=True, delay=True, plan_mu=PLAN_MU,
                  max_iter=60, contact="soft", w_v=50.0, tuned_ipopt=False, w_a=0.0, landing_slide=None,
                  tuned_line_search=False, warm_multipliers=False, clock_warm_start=False,
                  clock_ramp=False, late_retraction=False, gait="fast", held_rate_drop=None,
                  start_rate_drop=math.inf, swap_rate_drop=None, steady_max_iter=None, tolerance=1e-4,
                  optimised_code=False, w_l=2000.0, continuity_rows=True)
"""The WalkingNMPC options of a robot that could be built (issue 17) with the first, soft predictor: a Coulomb
floor, the leg actuator :data:`~bipedlab.continuous.actuator.LEG_ACTUATOR`, no flight phase in the plan, the
computation delay, the friction cone as rows of the plan (``plan_mu`` = :data:`PLAN_MU`) and 60 IPOPT iterations
per solve. It does not walk as issue 17 asks (``docs/results/nmpc_real_robot.json``): ``docs/walking_nmpc.md``."""
DOUBLE_SUPPORT = 0.0
"""[s] The scheduled predictor's double support after a touchdown: both feet are held over the intervals
that end within this time after a touchdown (or a predicted swap)."""
START_SUPPORT = 0.4
"""[s] The scheduled predictor's double support in the first step, from standing at rest: the rear foot
pushes the body over the stance foot (with a point foot and the body behind it, a single stance from rest
only tips the robot back). 0.4 s with the first step's ramped clock (``clock_ramp``: 0.16 s by that clock with
the 0.5 s ramp); 0.15 s before it (the stored runs before issue 17's first-step levers)."""
SWING_CLEARANCE = 0.02
"""[m] The scheduled predictor's least mid-swing height of the swing foot (the profile
swing_clearance sin(pi phase)): above the 5 mm the touchdown rule needs to call the next contact a touchdown
(:data:`~bipedlab.continuous.touchdown.FOOT_UP_HEIGHT`), with a margin for the plant's sunken stance foot."""
LATE_LANDING_INTERVALS = 2.5
"""How many control intervals before the nominal step end the scheduled predictor's gait clock waits when
the touchdown is late: the swing foot's landing interval is then the second (the first input is committed
under the delay) and it is held from the third on."""
LANDING_HEIGHT = 0.002
"""[m] The swing foot of the scheduled predictor ends its landing interval at most this high."""
MAX_LANDING_HEIGHT = 0.05
"""[m] Largest ``landing_height``."""
FORCE_STANCE = dict(stance_admittance=3e-3, w_l=3000.0)
"""The held legs force-controlled (the fast gait's, :data:`FAST_WALK`): each leg whose foot the plan holds and
whose load cell reads a load takes the plan's leg force through an admittance law (``stance_admittance``
3e-3 m/s per N, :func:`bipedlab.continuous.actuator.casadi_admitted_rates`, :meth:`WalkingNMPC.held_leg_forces`),
with the leg-length weight ``w_l`` 3000. At 0.4 and 0.5 m/s over 15 s from standing: no flight sample,
alternating and ahead, period-1; given to the slow gait (0.3 m/s) it is not period-1. Measured in
``docs/walking_nmpc.md``, ``docs/results/nmpc_force_stance.json`` (every target with it) and
``docs/results/nmpc_rate_servos.json`` (every target without it)."""
RATE_SERVOS = dict(stance_admittance=0.0, w_l=2000.0)
"""Every leg a rate servo (the slow gait's, :data:`SLOW_WALK`, and the fast gait's before :data:`FORCE_STANCE`):
the plant's legs follow the plan's rates, whatever force that takes up to the yield, with ``w_l`` 2000. Given to
the fast gait it lifts off (flight samples at 0.4 and 0.5 m/s): ``docs/results/nmpc_rate_servos.json``; the
stored runs of the scheduled predictor (``nmpc_scheduled_contact.json``) were made with it."""
SLOW_WALK = dict(max_step_time=0.4, w_t=200.0, torso_lean=0.1, w_v=400.0, start_rate_drop=0.005, **RATE_SERVOS)
"""The options of the slow walk (issue 17's 0.3 m/s), on top of the defaults: steps of at most 0.4 s
(``max_step_time``, :func:`step_for_speed`), the torso held harder and leaning further forward (w_t = 200, torso
lean 0.1 rad), a heavier velocity term (w_v = 400), the held legs' rate drops at most 0.005 m/s between
intervals in the first step (``start_rate_drop``), and rate-servo legs (:data:`RATE_SERVOS`: force control
made it skip). ``gait="by speed"`` walks it below :data:`SLOW_SPEED`: ``docs/walking_nmpc.md``."""
FAST_WALK = dict(max_step_time=None, w_t=50.0, torso_lean=0.05, w_v=200.0, start_rate_drop=math.inf, **FORCE_STANCE)
"""The options of the walk at 0.4 m/s and faster (the steps of ``step_angle``, the torso at 0.05 rad held with
w_t = 50, w_v = 200, no limit on the held legs' rate drops in the first step, the held legs force-controlled:
:data:`FORCE_STANCE`): the defaults there. The first formulation's w_t and torso lean too."""
GAITS = {"fast": FAST_WALK, "slow": SLOW_WALK}
"""WalkingNMPC's ``gait``: the steps and weights of each walk (``max_step_time``, ``w_t``, ``torso_lean``,
``w_v``, ``start_rate_drop``, ``stance_admittance``, ``w_l``); ``gait="by speed"`` (the default) takes the slow
one below :data:`SLOW_SPEED`."""
SLOW_SPEED = 0.39
"""[m/s] Below this ``v_target`` the defaults walk the slow gait (:data:`SLOW_WALK`), from it on the fast one
(:data:`FAST_WALK`): a gait schedule by speed, as people shorten their steps when they walk slowly. Where the
gaits walk: the stored ``gait_scan`` of ``docs/results/nmpc_scheduled_contact.json``, ``docs/walking_nmpc.md``."""
GAIT_CHOICES = ("by speed", "fast", "slow")


def gait_for_speed(v_target: float) -> str:
    """The gait of ``gait="by speed"`` at ``v_target`` [m/s]: "slow" below :data:`SLOW_SPEED`, else "fast"."""
    return "slow" if v_target < SLOW_SPEED else "fast"


LAGGED_DRIVES = dict(leg_rate_hold="lag")
"""The option of leg drives that cannot jump their rate (``leg_rate_hold="lag"``: the actuator's velocity
loop, a first-order lag of :data:`~bipedlab.continuous.actuator.LEG_ACTUATOR`'s 2 ms, in the plant and in the
predictor). Opt-in, not in the defaults: it removed the steady gait's flight sample at each touchdown (on the
robot before the first-step levers) but falls from standing. The figures: ``docs/walking_nmpc.md``."""
DESCENT_LANDING = dict(landing_height=0.01, landing_speed=0.1, landing_descent=0.03)
"""The landing levers against sensor noise (scheduled contact; opt-in, not in the defaults): the landing foot
ends its landing interval at most 10 mm high (``landing_height``, instead of LANDING_HEIGHT = 2 mm), still
descending, at 0.03-0.1 m/s (``landing_descent``, ``landing_speed``), so that a foot still in the air keeps
descending until the plant's touchdown swaps the labels. It traded falls under noise for slips: ``docs/walking_nmpc.md``."""
IPOPT_WARM_START = dict(mu_strategy="monotone", mu_init=1e-5, warm_start_bound_push=1e-6,
                        warm_start_slack_bound_push=1e-6, warm_start_mult_bound_push=1e-6)
"""IPOPT told that its start, the shifted previous solution, is close: a monotone barrier from mu = 1e-5 instead
of the adaptive one (whose quality-function search solves the linear system several more times per
iteration) and the variables pushed 1e-6 instead of 1e-2 from their bounds. With :data:`IPOPT_LINEAR_ALGEBRA`,
``tuned_ipopt``: on in WalkingNMPC's defaults, off in FIRST_WALKING and REAL_ROBOT. The figures: ``docs/walking_nmpc.md``."""
IPOPT_LINEAR_ALGEBRA = dict(mumps_permuting_scaling=0, mumps_scaling=0, fast_step_computation="yes",
                            min_refinement_steps=0, mumps_pivot_order=0)
"""The KKT system's solves, cheaper: MUMPS without its permutation and scaling passes (alone, the solutions
differ at round-off: 1e-8 in the inputs), the search direction taken without computing its residual
(``fast_step_computation``), no compulsory iterative refinement step, and MUMPS's fill-reducing ordering
fixed to AMD (0) instead of its automatic choice (7): the same iterations, 3 % less CPU per iteration on the
robot's NLPs (AMF, PORD: 0-1 %; METIS 30 % more; ``docs/walking_nmpc.md``)."""
IPOPT_LINE_SEARCH = dict(watchdog_shortened_iter_trigger=1, max_soc=0)
"""IPOPT's line search for a warm-started replan whose first step the filter keeps cutting (``tuned_line_search``):
the watchdog after one shortened step (default 10) and no second-order correction (default up to 4 trial
points). After a touchdown the shifted plan starts with a collocation residual of about 1, and IPOPT cut its
steps for 13 iterations at 0.4 m/s; with these options 6. The figures: ``docs/walking_nmpc.md``."""
IPOPT_WARM_MULTIPLIERS = dict(warm_start_mult_bound_push=1e-3)
"""IPOPT's option with ``warm_multipliers``: the bounds' multipliers it is given pushed at least 1e-3 from zero
(IPOPT's default; :data:`IPOPT_WARM_START` has 1e-6, for the zero multipliers of a start without them), so that
the steps of the bounds that become active after a touchdown are not cut by the fraction to the boundary. The
figures: ``docs/walking_nmpc.md``."""
MAX_HELD_RATE_DROP = 2.0
"""[m/s] Largest ``held_rate_drop`` (twice the leg actuator's rate limit: no limit at all)."""
MAX_SWAP_RATE_WINDOW = 8
"""Largest ``swap_rate_window`` (pairs of intervals after a swap boundary; 8 intervals = 0.2 s, a third of a step)."""
STEADY_TOLERANCE = 1e-3
"""WalkingNMPC's default ``tolerance``: IPOPT's ``tol`` and ``compl_inf_tol`` 1e-3 instead of 1e-4, its
``constr_viol_tol`` (the dynamics, the contact rows) kept at 1e-4: the same plan to within what the walk shows,
without the last iterations that only polish optimality. Off (1e-4) in FIRST_WALKING, REAL_ROBOT and
:class:`ReportNMPC`, as their stored runs were made. The figures: ``docs/walking_nmpc.md``."""
STEADY_MAX_ITER = 8
"""WalkingNMPC's default ``steady_max_iter``: at most 8 IPOPT iterations per solve from the first touchdown on
(the first step from standing keeps ``max_iter`` = 60). A bound on the solve's work, so on its time: 8
iterations are about 18 ms of CPU (the NLP without continuity rows), under dt = 25 ms; with
:data:`STEADY_TOLERANCE` it rarely binds (7, the cap before, stopped about one solve per step at 0.5 m/s).
The figures: ``docs/walking_nmpc.md``."""
MAX_LANDING_SPEED = 5.0
"""[m/s] Largest ``landing_speed`` cap of the scheduled predictor's landing row."""
DEADLINE_MARGIN = 0.004
"""[s] How much earlier than ``solve_deadline`` IPOPT is told to stop (its ``max_wall_time`` is the deadline
minus this): IPOPT checks its clock once per iteration, after the iteration, and CasADi spends time outside
IPOPT's clock around the call, so a stopped solve overruns ``max_wall_time`` by up to about one iteration. The
margin covers the median overrun, not the tail: ``docs/walking_nmpc.md``."""
MAX_SOLVE_DEADLINE = 10.0
"""[s] Largest ``solve_deadline``."""
DEADLINE_STATUSES = ("Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded")
"""IPOPT's return statuses of a solve stopped by its clock (:attr:`SolveResult.stopped`): never converged."""


def step_for_speed(step_angle: float, v_target: float, max_step_time: float, leg_length: float) -> float:
    """[rad] The step angle of WalkingNMPC at ``v_target`` [m/s] with ``max_step_time`` [s]: ``step_angle`` while
    its step, 2 l sin(step_angle) (l = ``leg_length`` [m]), takes at most max_step_time at v_target; below that
    speed the step length v_target max_step_time (shorter steps at lower speed, as people take them: at least
    1 / max_step_time steps per second, where the step time 2 l sin(step_angle) / v_target would grow as
    1 / v_target). The one rule of ``max_step_time``."""
    longest = v_target * max_step_time
    if longest >= 2 * leg_length * math.sin(step_angle):
        return float(step_angle)
    return float(math.asin(longest / (2 * leg_length)))


def ramped_clock_time(t: float, ramp_time: float) -> float:
    """[s] The time a clock shows at ``t`` [s] when it runs at the pace min(1, t / ``ramp_time``) from t = 0 (the
    pace of WalkingNMPC's ramped speed reference): t^2 / (2 ramp_time) during the ramp, t - ramp_time / 2 after
    it; t with ramp_time = 0. The one formula of ``clock_ramp``."""
    if ramp_time <= 0.0:
        return t
    if t < ramp_time:
        return t * t / (2.0 * ramp_time)
    return t - ramp_time / 2.0


def leg_acceleration(w_previous, w, dt):
    """[m/s^2] The mean acceleration of the two telescoping legs between two intervals of length ``dt`` [s]
    whose inputs are ``w_previous`` and ``w`` (w = [u1, u2, L1_dot, L2_dot]): (L_dot_k - L_dot_{k-1}) / dt.
    The leg rate is an input held over each interval, so its jump at a boundary is this times dt; the one
    formula of WalkingNMPC's ``w_a`` term (numpy arrays or CasADi expressions)."""
    return (w[2:4] - w_previous[2:4]) / dt


def _rate_change(leg_acceleration):
    """The scheduled predictor's leg acceleration argument: the drives' response's slope, or 0 (held rates)."""
    return np.zeros(2) if leg_acceleration is None else leg_acceleration


MAX_SNAPSHOTS = 10_000
"""Most snapshots one :func:`closed_loop` run takes (``snapshot_times``)."""
CLOSED_LOOP_STATUSES = ("completed", "fell", "slipped", "integrator failed", "wall budget")
"""How a :func:`closed_loop` run ends (:attr:`ClosedLoopResult.status`)."""


def _ca():
    import casadi as ca

    return ca


class Collocation(NamedTuple):
    """Collocation matrices: ``C[r, j]`` the derivative at point j of the Lagrange polynomial of point r,
    ``D[r]`` its value at the end of the interval (points tau_0 = 0, then the collocation points)."""

    C: np.ndarray
    D: np.ndarray


def radau_collocation(degree: int) -> Collocation:
    """Collocation matrices of the Radau IIA points of ``degree``, as in CasADi's example."""
    ca = _ca()
    tau = np.append(0.0, ca.collocation_points(degree, "radau"))
    C = np.zeros((degree + 1, degree + 1))
    D = np.zeros(degree + 1)
    for j in range(degree + 1):
        p = np.poly1d([1.0])
        for r in range(degree + 1):
            if r != j:
                p *= np.poly1d([1.0, -tau[r]]) / (tau[j] - tau[r])
        D[j] = p(1.0)
        dp = np.polyder(p)
        for r in range(degree + 1):
            C[j, r] = dp(tau[r])
    return Collocation(C, D)


@dataclass
class SolveResult:
    """One NMPC solve: the input ``w`` (4) it decided (the first of the horizon; with a modelled computation
    delay the second, the first being the input already committed), the solver's ``iterations``, whether it
    ``converged``, the wall time ``seconds`` of the solve, and whether IPOPT was ``stopped`` at the
    controller's ``solve_deadline`` (then not converged: its input is the last iterate's); ``cpu_seconds``: the
    CPU time of the solving thread over the solve (``time.thread_time``: the solver's work, which a busy machine
    inflates less than the wall time, as long as the linear algebra runs in this thread, e.g.
    OMP_NUM_THREADS=1)."""

    w: np.ndarray
    iterations: int
    converged: bool
    seconds: float
    stopped: bool = False
    cpu_seconds: float = float("nan")


IPOPT_ONLY = dict(tuned_line_search=False, warm_multipliers=False, solve_deadline=None, steady_max_iter=None,
                  tolerance=1e-4)
"""The controllers' options of IPOPT only, with the value that turns each off (another ``solver`` takes them
off: WalkingNMPC's defaults have the first two on)."""
SCHEDULED_ONLY = dict(clock_ramp=False, late_retraction=False, clock_warm_start=False, landing_speed=None,
                      landing_slide=None, w_land=0.0, landing_height=None, landing_descent=None,
                      held_rate_drop=None, start_rate_drop=math.inf, swap_rate_drop=None)
"""The WalkingNMPC options of the scheduled predictor only, with the value that turns each off (the defaults
have most of them on: ``contact="soft"`` takes them off, as FIRST_WALKING and REAL_ROBOT do)."""
STAGE_COUPLING = dict(w_a=0.0, held_rate_drop=None, swap_rate_drop=None, start_rate_drop=math.inf)
"""The WalkingNMPC options that couple consecutive stages (a cost or rows on consecutive inputs), which fatrop's
stage structure does not take, with the value that turns each off."""



def refuse_options_that_do_not_apply(given: dict, only: dict, applies: bool, where: str, what: str) -> None:
    """A clear error for the options among ``given`` (name: value) that belong to ``only`` (name: the value
    that turns it off) when they do not apply (``applies`` False), naming all of them and their off values in
    one message: "<names> are options of <where> only: with <what> give <name>=<off>, ..."."""
    if applies:
        return
    wrong = [name for name, off in only.items() if given[name] != off]
    if wrong:
        raise ValueError(f"{', '.join(wrong)} {'is an option' if len(wrong) == 1 else 'are options'} of {where} "
                         f"only: with {what} give " + ", ".join(f"{name}={only[name]!r}" for name in wrong)
                         + " (FIRST_WALKING and REAL_ROBOT do)")


class CollocationNMPC:
    """The shared machinery: the collocation NLP (stage-wise), its solver (compiled or not), warm start.

    Decision variables, stage by stage (the order a structure-exploiting solver such as fatrop needs):
    z = [x_0, u_0, x_1, u_1, ..., x_{N-1}, u_{N-1}, x_N] with u_k = [w_k (4), the collocation states of
    interval k]. Radau's last collocation point is the interval's end, so for IPOPT and sqpmethod that
    collocation state *is* x_{k+1}: u_k holds the other ``degree - 1`` (none at degree 1: the implicit Euler
    step), and stage k's rows are written on x_{k+1}. Constraints, stage by stage: x_0 = the plant state for
    k = 0, then the path rows of stage k (the collocation equations of interval k; the subclass's rows on the
    state at the end of interval k, :meth:`_path_constraints`); the bounds on x_k and w_k are bounds on z.
    fatrop's stage structure refuses a row on x_{k+1}: for it u_k holds all ``degree`` collocation states and
    stage k starts with the continuity rows x_{k+1} = its last collocation state (the end point of interval
    k from stage k's own variables, on which its rows are written), followed by x_0 = the plant state for
    k = 0, else the state bounds on x_k; the input bounds on w_k; last, the state bounds on x_N. Both layouts
    are the same NLP on the feasible set (:attr:`continuity_rows`); IPOPT's has 12 N variables and 12 N
    equality rows fewer, and an IPOPT iteration on it takes about a sixth less CPU (``docs/walking_nmpc.md``).
    The cost is separable: sum_k dt [L_x(x_{k+1}, p_k) + L_u(w_k, p_k)] with per-stage parameters p_k
    (references and weights are parameters, so one compiled NLP serves every choice of them).
    """

    def __init__(self, *, dt: float, horizon: int, degree: int, predictor: ContinuousParams,
                 smooth_eps: float | None, variable_legs: bool, leg_rate: float, r_red: float,
                 max_iter: int, plant_params: ContinuousParams, solver: str = "ipopt",
                 compiled: bool = False, delay: bool = False, tuned_ipopt: bool = False,
                 solve_deadline: float | None = None, tuned_line_search: bool = False,
                 warm_multipliers: bool = False, optimised_code: bool = False, leg_rate_hold: str = "zero",
                 rate_time_constant: float = 1.0, steady_max_iter: int | None = None, tolerance: float = 1e-4,
                 continuity_rows: bool | None = None):
        dt = real_number(dt, "dt", low=DT_RANGE[0], high=DT_RANGE[1], unit="s")
        leg_rate = real_number(leg_rate, "leg_rate", above=0.0, high=100.0, unit="m/s")
        r_red = real_number(r_red, "r_red", above=0.0, high=1.0)
        horizon = positive_int(horizon, "horizon", high=MAX_HORIZON)
        degree = integer(degree, "degree", low=1, high=MAX_DEGREE)
        choice(solver, "solver", SOLVERS)
        max_iter = positive_int(max_iter, "max_iter", high=MAX_SOLVER_ITERATIONS)
        instance(predictor, "predictor (a ContinuousParams, or None)", ContinuousParams)
        if smooth_eps is not None:
            smooth_eps = real_number(smooth_eps, "smooth_eps (or None)", above=0.0, high=1.0)
        variable_legs = boolean(variable_legs, "variable_legs")
        compiled = boolean(compiled, "compiled")
        self.tuned_ipopt = boolean(tuned_ipopt, "tuned_ipopt")
        """IPOPT solves with :data:`IPOPT_WARM_START` and :data:`IPOPT_LINEAR_ALGEBRA` (the stored runs were made
        without)."""
        self.solve_deadline = (None if solve_deadline is None else real_number(
            solve_deadline, "solve_deadline (or None)", above=DEADLINE_MARGIN, high=MAX_SOLVE_DEADLINE, unit="s"))
        """[s] The solve's deadline (None: none): IPOPT stops at ``max_wall_time`` = this - DEADLINE_MARGIN and
        the controller applies its last iterate, counted as not converged (:attr:`SolveResult.stopped`). The
        first plan (:meth:`plan_before_start`) has no deadline: the robot waits for it."""
        self.tuned_line_search = boolean(tuned_line_search, "tuned_line_search")
        """IPOPT with :data:`IPOPT_LINE_SEARCH` (off: the stored runs were made without)."""
        self.warm_multipliers = boolean(warm_multipliers, "warm_multipliers")
        """The solver starts from the previous solve's multipliers, shifted by one interval as the plan is
        (:meth:`_shift_multipliers`; off: from zero multipliers, as the stored runs did)."""
        self.optimised_code = boolean(optimised_code, "optimised_code")
        """With ``compiled``: the NLP compiled with :data:`~bipedlab.controllers.casadi_compile.OPTIMISED_COMPILE_FLAGS`
        (-O3 -march=native; off: -O1, the stored runs' library). Without ``compiled`` there is no C code to
        optimise: it has no effect (so ``WalkingNMPC(compiled=False, optimised_code=True)`` runs on the virtual machine)."""
        self.steady_max_iter = (None if steady_max_iter is None else positive_int(
            steady_max_iter, "steady_max_iter (or None)", high=MAX_SOLVER_ITERATIONS))
        """IPOPT's iterations per solve once the controller is in its steady phase (:meth:`_steady`; a
        subclass's: WalkingNMPC's from the first touchdown on), instead of ``max_iter``; None: ``max_iter``
        throughout. A bound on the solve's work, so on its time: the steady solves take at most this many
        iterations (a solve stopped by it is not converged; its last iterate is applied)."""
        self.tolerance = real_number(tolerance, "tolerance", low=1e-10, high=1e-1)
        """IPOPT's convergence tolerance on the scaled optimality error (``tol``) and on the complementarity
        (``compl_inf_tol``); 1e-4 (both IPOPT's defaults here before) unless given. The constraints keep
        IPOPT's own ``constr_viol_tol`` of 1e-4 whatever this is: a looser tolerance stops at a plan as
        feasible as before, less optimal."""
        refuse_options_that_do_not_apply(
            dict(tuned_line_search=self.tuned_line_search, warm_multipliers=self.warm_multipliers,
                 solve_deadline=self.solve_deadline, steady_max_iter=self.steady_max_iter,
                 tolerance=self.tolerance), IPOPT_ONLY, solver == "ipopt", "solver='ipopt'",
            f"solver={solver!r}")
        self.leg_rate_hold = choice(leg_rate_hold, "leg_rate_hold", LEG_RATE_HOLDS)
        """How the plant's leg drives follow a rate set-point over an interval, and the predictor models it
        (:data:`~bipedlab.continuous.actuator.LEG_RATE_HOLDS`, :func:`~bipedlab.continuous.actuator.leg_rate_response`):
        "zero", held; "ramp", or "lag" (``rate_time_constant`` [s]): in the NLP each interval's leg rates at
        its collocation points are the drive's response from its rates at the interval's start (the first
        interval's from :attr:`ramp_start`, a parameter; the next one's from where the response before ends),
        the leg lengths change by dt times the response's mean (exact at the interval's end), and the held
        feet of the scheduled predictor see its slope (the foot's -L_ddot e(q))."""
        self.rate_time_constant = real_number(rate_time_constant, "rate_time_constant", above=0.0, high=10.0, unit="s")
        """[s] The time constant of the leg drives' lag (``leg_rate_hold="lag"``)."""
        if self.leg_rate_hold != "zero" and solver == "fatrop":
            raise ValueError(f"leg_rate_hold={self.leg_rate_hold!r} couples consecutive stages (each interval starts "
                             "where the one before ends), which fatrop's stage structure does not take: use "
                             "solver='ipopt'")
        self.delay = boolean(delay, "delay")
        """The computation delay is modelled: the input decided from the state at t_k is applied over
        [t_{k+1}, t_{k+2}); the NLP's first input is fixed to the one committed at t_{k-1} (:meth:`solve`)."""
        self.dt = float(dt)
        self.horizon = horizon
        self.degree = degree
        self.predictor = predictor
        self.plant_params = plant_params
        self.smooth_eps = smooth_eps
        self.variable_legs = variable_legs
        self.leg_rate = float(leg_rate)
        self.r_red = float(r_red)
        self.max_iter = max_iter
        self.solver = solver
        if continuity_rows is None:
            continuity_rows = solver == "fatrop"
        self.continuity_rows = boolean(continuity_rows, "continuity_rows (or None)")
        """Whether each stage holds its interval's end point as its own last collocation state, made equal to
        x_{k+1} by continuity rows (fatrop's layout, and the NLP of the formulations before 2026-12-18: the
        first walking one's, the real robot's), instead of taking x_{k+1} as that collocation state (the class
        docstring). None: only for fatrop, whose stage structure refuses a row on x_{k+1}."""
        if solver == "fatrop" and not self.continuity_rows:
            raise ValueError("fatrop's stage structure needs continuity_rows (each row of a stage on its own "
                             "variables): give continuity_rows=None or True with solver='fatrop'")
        self.compiled = bool(compiled)
        self.compile_info = None
        """How the compiled NLP was obtained (:class:`bipedlab.controllers.casadi_compile.CompileInfo`), after the
        first solve; None when it runs uncompiled."""
        self.last_cpu_seconds = float("nan")
        """[s] The CPU time of the solving thread over the last solve (:attr:`SolveResult.cpu_seconds`)."""
        self.last_return_status = None
        """The return status of the last solve (IPOPT's, e.g. "Solve_Succeeded", "Maximum_WallTime_Exceeded")."""
        self._built = False
        self._guess = None
        self._committed = np.zeros(NW)
        self._multipliers = None
        """With :attr:`warm_multipliers`: (lam_x, lam_g) of the next solve's start, else None."""
        # the last solve's (lam_x, lam_g, stage-0 costate or None), not shifted (warm_multipliers)
        self._last_multipliers = None
        self._last_solution = None  # the last solve's z, not shifted (:attr:`_guess` is it shifted)
        self._prediction = None  # the state at the next boundary (:meth:`predicted_state`)
        self._ramp_start = np.zeros(NW)
        self._g_pairs = None
        """The rows of :meth:`_input_change_rows` in g after the build: (their first row, rows per pair), or None."""

    # -- problem (the subclasses' part) -------------------------------------------------------------------
    def _state_cost(self, x, par):  # pragma: no cover - abstract
        raise NotImplementedError

    def _input_cost(self, w, par):  # pragma: no cover - abstract
        raise NotImplementedError

    def _parameters(self, t, x) -> np.ndarray:
        """Per-stage parameters of the cost, shape (m, horizon) (references, weights)."""
        return np.zeros((1, self.horizon))

    def _input_change_cost(self, w_previous, w, par):
        """The cost rate of the change of the input from one interval to the next (``w_previous`` the input of
        interval k-1, ``w`` that of interval k, ``par`` stage k's parameters), added as
        dt * this for k = 1..N-1; None (the default): no such term, and the cost stays separable by stages.
        With the delay, interval 0's input is the committed one, so the pair (0, 1) is the change from the
        committed input to the first free one."""
        return None

    def _input_change_rows(self, w_previous, w, par) -> list:
        """Constraints on the change of the input from one interval to the next (``w_previous`` the input of
        interval k-1, ``w`` that of interval k, ``par`` stage k's parameters), for k = 1..N-1: (CasADi
        expression, lower, upper) triples (none here). They couple consecutive stages (not fatrop's stage
        structure); with the delay the pair (0, 1) is the committed input and the first free one. In g they
        follow every stage's rows, pair by pair (:attr:`_g_pairs`)."""
        return []

    STAGE_PARAMETERS_IN_INTERVAL = False
    """Whether :meth:`_stage_dynamics` or :meth:`_path_constraints` use the stage's parameters (a subclass
    that does sets it; without, the parameters enter the cost only)."""

    def _stage_dynamics(self, x, w, par, leg_acceleration=None):
        """x_dot of the predictor at a collocation point (``par``: the stage's parameters; ``leg_acceleration``:
        the leg rates' change there, None when they are held): the continuous model with the predictor's
        contact law (:func:`bipedlab.continuous.casadi_model.casadi_dynamics`, whose forces depend on the leg
        rates, not on their change)."""
        return casadi_dynamics(self.predictor, self.smooth_eps)(x, w)

    def _path_constraints(self, x_next, w, par, leg_acceleration=None) -> list:
        """Extra constraints of each stage on the state at the end of its interval (``x_next``: the end point
        of :meth:`_path_state`), its input and its parameters ``par`` (``leg_acceleration`` as for
        :meth:`_stage_dynamics`, at the end point): (CasADi expression, lower, upper) triples (none here)."""
        return []

    def _path_state(self, end, x_next):
        """The state the path rows of a stage are written on: ``end``, the end point of its interval from the
        stage's own variables, equal to ``x_next`` (x_{k+1}) on the feasible set. (A test overrides it with
        ``x_next``, the formulation before fatrop could take it, to check both give the same solution.)"""
        return end

    def _state_bounds(self) -> list:
        """Bounds on each predicted state x_1..x_N: a list of (index into x, lower, upper)."""
        b = self.predictor.biped
        if self.variable_legs:
            return [(10, self.r_red * b.l1, b.l1), (11, self.r_red * b.l2, b.l2)]
        return []

    # -- the NLP -------------------------------------------------------------------------------------------
    @property
    def stage_size(self) -> int:
        """Variables per stage: state, input and collocation states (:attr:`collocation_states`)."""
        return NX + NW + NX * self.collocation_states

    @property
    def collocation_states(self) -> int:
        """The collocation states each stage holds: ``degree``, or with x_{k+1} as the last one ``degree - 1``."""
        return self.degree if self.continuity_rows else self.degree - 1

    def _build(self):
        ca = _ca()
        b = self.predictor.biped
        N, d, h, nx, nw = self.horizon, self.degree, self.dt, NX, NW
        held = self.collocation_states
        nu = nw + nx * held
        C, D = radau_collocation(d)
        npar = self._parameters(0.0, np.zeros(nx)).shape[0]
        # one interval: collocation equations, input bounds, continuity (SX, mapped over the horizon)
        xk, uk, xk1 = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("x_next", nx)
        pk = ca.SX.sym("p", npar)
        wk = uk[0:nw]
        pts = [xk] + [uk[nw + nx * j: nw + nx * (j + 1)] for j in range(held)] + ([] if self.continuity_rows else [xk1])
        hold, constant = self.leg_rate_hold, self.rate_time_constant
        responds = hold != "zero"
        # with the ramp or the lag: the drives' rates at the interval's start, where their response starts
        start = ca.SX.sym("rate_start", 2)
        tau = np.append(0.0, ca.collocation_points(d, "radau"))

        def input_at(j):  # the input at collocation point j: the drives' rates there
            return ca.vertcat(wk[0:2], leg_rate_response(hold, start, wk[2:4], tau[j], h, constant)) if responds else wk

        def rate_change(j):  # the rates' slope there (None: held)
            return leg_rate_change(hold, start, wk[2:4], tau[j], h, constant) if responds else None

        def derivative(j):
            x_dot = self._stage_dynamics(pts[j], input_at(j), pk, rate_change(j))
            # the leg lengths grow by dt times the response's mean over the interval (exact at its end)
            return ca.vertcat(x_dot[0:10], mean_leg_rate(hold, start, wk[2:4], h, constant)) if responds else x_dot

        coll = ca.vertcat(*[h * derivative(j) - sum(C[r, j] * pts[r] for r in range(d + 1)) for j in range(1, d + 1)])
        # the state at the end of interval k (for Radau, the last collocation state): with the end point in
        # the stage, its own variable, which the continuity row makes equal to x_{k+1}; else x_{k+1} itself
        end = sum(D[r] * pts[r] for r in range(d + 1))
        gap = xk1 - end
        lim = b.torque_limit
        rate = self.leg_rate if self.variable_legs else 0.0
        ubounds = [(0, -lim, lim), (1, -lim, lim), (2, -rate, rate), (3, -rate, rate)]
        xbounds = self._state_bounds()
        # the path rows of stage k are on the state at the end of its interval, written with that end point
        # rather than with x_{k+1}: the same rows on the feasible set, but each depends on stage k's own
        # variables only, the stage structure fatrop needs (a row on x_{k+1} couples two stages)
        extra = self._path_constraints(self._path_state(end, xk1), wk, pk, rate_change(d))  # Radau: tau_d = 1
        extra_lo = [lo for _, lo, _ in extra]
        extra_hi = [hi for _, _, hi in extra]
        # IPOPT and sqpmethod take the bounds as bounds on the variables; fatrop as stage-wise constraints
        simple = self.solver != "fatrop"
        lbz, ubz = np.full(N * (nx + nu) + nx, -np.inf), np.full(N * (nx + nu) + nx, np.inf)
        if simple:
            for k in range(N):
                for i, lo, hi in ubounds:
                    lbz[k * (nx + nu) + nx + i], ubz[k * (nx + nu) + nx + i] = lo, hi
                for i, lo, hi in xbounds:
                    lbz[(k + 1) * (nx + nu) + i], ubz[(k + 1) * (nx + nu) + i] = lo, hi
            ubounds, xbounds = [], []
        self._lbz, self._ubz = lbz, ubz
        self._fixed_input_rows = [i for i, _, _ in ubounds]  # fatrop: where stage 0's input rows sit in g
        # the stage's parameters enter an interval only where its dynamics or rows use them (a formulation
        # without keeps the NLP, and so the compiled library, it had before they could)
        staged = ([pk] if self.STAGE_PARAMETERS_IN_INTERVAL else []) + ([start] if responds else [])
        rows = ca.vertcat(coll, *[wk[i] for i, _, _ in ubounds], *[e for e, _, _ in extra])
        if staged:  # the path rows evaluate the predictor again at the end point (Radau: a collocation point)
            rows = ca.cse(rows)
        interval = ca.Function("interval", [xk, uk, xk1, *staged], [rows, gap])
        xs = ca.SX.sym("x", nx)
        state_bounds = ca.Function("state_bounds", [xs], [ca.vertcat(*[xs[i] for i, _, _ in xbounds])])
        cost = ca.Function("cost", [xk1, uk, pk], [h * (self._state_cost(xk1, pk) + self._input_cost(wk, pk))])
        # the whole horizon (MX over mapped SX functions: compact generated code)
        z = ca.MX.sym("z", N * (nx + nu) + nx)
        # the plant state, the stages' parameters, and with a rate response the drives' rates at the start
        P = ca.MX.sym("p", nx + npar * N + (2 if responds else 0))
        X = [z[k * (nx + nu): k * (nx + nu) + nx] for k in range(N + 1)]
        U = [z[k * (nx + nu) + nx: (k + 1) * (nx + nu)] for k in range(N)]
        Xk, Uk, Xk1 = ca.horzcat(*X[:N]), ca.horzcat(*U), ca.horzcat(*X[1:])
        Pk = ca.reshape(P[nx: nx + npar * N], npar, N)
        starts = []
        if responds:  # interval 0 starts from the parameter, interval k where interval k-1's response ends
            starts = [P[nx + npar * N:]]
            for k in range(N - 1):
                starts.append(leg_rate_response(hold, starts[-1], U[k][2:4], 1.0, h, constant))
            starts = [ca.horzcat(*starts)]
        inputs = [Xk, Uk, Xk1, *([Pk] if self.STAGE_PARAMETERS_IN_INTERVAL else []), *starts]  # stage k: column k
        path, gaps = interval.map(N)(*inputs)
        self._end_costate = None
        if not self.continuity_rows:  # the continuity rows' multipliers the other layout would have at stage 0
            lam = ca.SX.sym("lam", rows.shape[0])
            end_costate = ca.Function("end_costate", [xk, uk, xk1, *staged, lam], [ca.jtimes(rows, xk1, lam, True)])
            lam0 = ca.MX.sym("lam", rows.shape[0])
            self._end_costate = ca.Function("stage0_costate", [z, P, lam0],
                                            [end_costate(*[m[:, 0] for m in inputs], lam0)])
        XB = state_bounds.map(N)(Xk1) if xbounds else None
        g, lbg, ubg = [], [], []
        zero = np.zeros(nx)
        stage_rows = []  # per stage, the number of its rows of g (for the shift of their multipliers)
        for k in range(N):
            rows_before = len(g)
            if self.continuity_rows:
                g.append(gaps[:, k])
                lbg.append(zero), ubg.append(zero)
            if k == 0:
                g.append(X[0] - P[0:nx])
                lbg.append(zero), ubg.append(zero)
            elif xbounds:
                g.append(XB[:, k - 1])
                lbg.append([lo for _, lo, _ in xbounds]), ubg.append([hi for _, _, hi in xbounds])
            g.append(path[:, k])
            # with the delay, stage 0's input is the committed one: the state at its end is decided already,
            # so its path constraints could only make the NLP infeasible (they start at stage 1)
            free = k == 0 and self.delay
            lbg.append(np.r_[np.zeros(nx * d), [lo for _, lo, _ in ubounds],
                             np.full(len(extra), -np.inf) if free else extra_lo])
            ubg.append(np.r_[np.zeros(nx * d), [hi for _, _, hi in ubounds],
                             np.full(len(extra), np.inf) if free else extra_hi])
            stage_rows.append(sum(np.size(b) for b in lbg[rows_before:]))
        if xbounds:
            g.append(XB[:, N - 1])
            lbg.append([lo for _, lo, _ in xbounds]), ubg.append([hi for _, _, hi in xbounds])
        J = ca.sum2(cost.map(N)(Xk1, Uk, Pk))
        wp = ca.SX.sym("w_previous", nw)
        pair_rows = self._input_change_rows(wp, wk, pk)
        self._g_pairs = None
        if pair_rows and N > 1:  # couples consecutive stages (not fatrop's stage structure)
            pairs = ca.Function("input_change_rows", [wp, uk, pk], [ca.vertcat(*[e for e, _, _ in pair_rows])])
            self._g_pairs = (sum(np.size(b) for b in lbg), len(pair_rows))
            g.append(ca.vec(pairs.map(N - 1)(Uk[0:nw, 0:N - 1], Uk[:, 1:N], Pk[:, 1:N])))
            lbg.append(np.tile([lo for _, lo, _ in pair_rows], N - 1))
            ubg.append(np.tile([hi for _, _, hi in pair_rows], N - 1))
        change_rate = self._input_change_cost(wp, wk, pk)
        if change_rate is not None and N > 1:  # couples consecutive stages (not fatrop's stage structure)
            change = ca.Function("input_change", [wp, uk, pk], [h * change_rate])
            J = J + ca.sum2(change.map(N - 1)(Uk[0:nw, 0:N - 1], Uk[:, 1:N], Pk[:, 1:N]))
        self._objective = ca.Function("objective", [z, P], [J])
        self._g_stages = np.cumsum([0, *stage_rows])  # stage k's rows: [_g_stages[k], _g_stages[k + 1])
        self._lbg = np.concatenate([np.ravel(a) for a in lbg]).astype(float)
        self._ubg = np.concatenate([np.ravel(a) for a in ubg]).astype(float)
        nlp = {"x": z, "p": P, "f": J, "g": ca.vertcat(*g)}
        opts = self.solver_options()
        if self.solver == "fatrop":  # the stage structure: per stage the continuity rows, then its path rows
            npath = nx * d + len(ubounds) + len(extra)
            opts.update({"structure_detection": "manual", "N": N, "nx": [nx] * (N + 1), "nu": [nu] * N + [0],
                         "ng": [nx + npath] + [len(xbounds) + npath] * (N - 1) + [len(xbounds)],
                         "equality": [bool(e) for e in self._lbg == self._ubg]})
        opts.update({"print_time": False, "error_on_fail": False})
        self._solver = None
        if self.compiled:
            from bipedlab.controllers.casadi_compile import COMPILE_FLAGS, OPTIMISED_COMPILE_FLAGS, compiled_nlpsol

            tag = f"nmpc_{type(self).__name__.lower()}_{self.solver}"
            flags = OPTIMISED_COMPILE_FLAGS if self.optimised_code else COMPILE_FLAGS
            self._solver, self.compile_info = compiled_nlpsol("nmpc", self.solver, nlp, opts, tag=tag, flags=flags)
        if self._solver is None:
            self._solver = ca.nlpsol("nmpc", self.solver, nlp, dict(opts, expand=True))
        self._planner = None
        if self.solve_deadline is not None:  # the first plan has no deadline: the same solver without the clock
            self._planner = self._same_nlp_solver("plan", nlp, dict(opts, ipopt=self._ipopt_options(deadline=False)))
        self._steady_solver = None
        if self.steady_max_iter is not None:  # the same NLP (the same library), fewer iterations
            self._steady_solver = self._same_nlp_solver(
                "steady", nlp, dict(opts, ipopt=dict(opts["ipopt"], max_iter=self.steady_max_iter)))
        if self.solver == "fatrop":  # the first plan, from the cold start (plan_before_start), is IPOPT's
            planner = {"ipopt": dict(self._ipopt_options(warm=False, deadline=False), warm_start_init_point="no")}
            self._planner = ca.nlpsol("plan", "ipopt", nlp, dict(planner, print_time=False, error_on_fail=False,
                                                                  expand=True))
        self._nz, self._nu = z.shape[0], nu
        self._built = True

    def _same_nlp_solver(self, name: str, nlp: dict, opts: dict):
        """IPOPT on the NLP already built, with other options: the compiled library when there is one (no second
        compile), else the expression graph."""
        import casadi as ca

        if self.compile_info is not None:
            return ca.nlpsol(name, "ipopt", str(self.compile_info.library), opts)
        return ca.nlpsol(name, "ipopt", nlp, dict(opts, expand=True))

    def solver_options(self) -> dict:
        """The options of IPOPT, fatrop or sqpmethod (not part of the compiled code: a subclass may change
        them; fatrop's stage structure is added by the build)."""
        if self.solver == "fatrop":
            return {"fatrop": {"print_level": 0, "max_iter": self.max_iter, "tol": 1e-4, "mu_init": 1e-3}}
        if self.solver == "sqpmethod":
            quiet = {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False}
            return {"qpsol": "qrqp", "qpsol_options": quiet, "max_iter": self.max_iter, "print_header": False,
                    "print_iteration": False, "print_status": False, "convexify_strategy": "regularize"}
        return {"ipopt": self._ipopt_options()}

    def _ipopt_options(self, warm: bool = True, deadline: bool = True) -> dict:
        """IPOPT's options; ``warm`` False: for a plan from the cold start (the adaptive barrier, no pushes);
        ``deadline`` False: without the ``solve_deadline`` clock (the first plan's)."""
        options = {"print_level": 0, "max_iter": self.max_iter, "tol": self.tolerance,
                   "compl_inf_tol": self.tolerance, "constr_viol_tol": 1e-4, "acceptable_tol": 1e-2,
                   "acceptable_iter": 3, "sb": "yes", "mu_strategy": "adaptive", "warm_start_init_point": "yes",
                   "linear_solver": "mumps"}
        if self.tuned_ipopt:
            options.update(IPOPT_LINEAR_ALGEBRA, **(IPOPT_WARM_START if warm else {}))
        if self.tuned_line_search:
            options.update(IPOPT_LINE_SEARCH)
        if self.warm_multipliers:
            options.update(IPOPT_WARM_MULTIPLIERS)
        if deadline and self.solve_deadline is not None:
            options["max_wall_time"] = self.solve_deadline - DEADLINE_MARGIN
        return options

    def build(self):
        """Build the NLP and its solver now (otherwise the first :meth:`solve` does); returns ``self``."""
        if not self._built:
            self._build()
        return self

    def reset(self):
        """Forget the warm start and the committed input (and any controller state)."""
        self._guess = None
        self._committed = np.zeros(NW)
        self._multipliers = None
        self._ramp_start = np.zeros(NW)
        self._prediction = None

    @property
    def ramp_start(self) -> np.ndarray:
        """(4,) entries 2-3: the leg drives' rates [m/s] at the next solve's time, where its first interval
        starts with ``leg_rate_hold`` "ramp" or "lag" (zero before the first solve: the robot starts at
        rest); entries 0-1 the torques of the input applied before (unused)."""
        return self._ramp_start.copy()

    STATE_ATTRIBUTES = ("_guess", "_committed", "_multipliers", "_ramp_start", "_prediction")
    """What the controller carries from one interval to the next (:meth:`state`); a subclass adds its own."""

    def state(self) -> ControllerState:
        """A copy of what the controller carries between intervals (the warm start, the committed input, and
        a subclass's :attr:`STATE_ATTRIBUTES`), for :meth:`restore` (a run resumed from a snapshot)."""
        return ControllerState.of(self, self.STATE_ATTRIBUTES)

    def restore(self, state: ControllerState):
        """Put back a :meth:`state` of a controller of the same class and NLP size; returns ``self``."""
        instance(state, "state (a ControllerState from controller.state())", ControllerState)
        if state.controller != type(self).__name__ or set(state.values) != set(self.STATE_ATTRIBUTES):
            raise ValueError(f"state must come from a {type(self).__name__}, got one of a {state.controller} "
                             f"with {sorted(state.values)}")
        guess = state.values["_guess"]
        size = self.horizon * self.stage_size + NX
        if guess is not None and np.shape(guess) != (size,):
            raise ValueError(f"state's warm start has {np.size(guess)} entries, this controller's NLP {size} "
                             "(another horizon or degree)")
        for name, value in state.values.items():
            setattr(self, name, copy.deepcopy(value))
        return self

    def predicted_state(self) -> np.ndarray | None:
        """(12,) The last plan's state at the next interval boundary (its stage-1 state: the model integrated
        from the state that solve was given through the input the plant applies until then, the committed one
        with :attr:`delay`, else the one that solve decided), for a
        :class:`~bipedlab.controllers.estimation.StateEstimator`; None before the first solve and after a
        solve that did not converge (its iterate need not satisfy the model)."""
        return None if self._prediction is None else self._prediction.copy()

    @property
    def committed_input(self) -> np.ndarray:
        """With :attr:`delay`: the input decided by the previous solve, applied over the current interval
        (zero before the first solve: the robot starts at rest with the motors off)."""
        return self._committed.copy()

    def _initial_guess(self, x):
        N = self.horizon
        stage = np.r_[x, np.zeros(NW), np.tile(x, self.collocation_states)]
        return np.r_[np.tile(stage, N), x]

    def _split(self, z):
        """(X (12, N+1), W (4, N)) from the decision vector."""
        N, s = self.horizon, self.stage_size
        stages = z[: N * s].reshape(N, s)
        X = np.hstack((stages[:, : NX].T, z[N * s:, None]))
        return X, stages[:, NX: NX + NW].T

    def _shift(self, z):
        """The solution shifted by one interval (the last interval repeated): the next warm start."""
        N, s = self.horizon, self.stage_size
        stages = z[: N * s].reshape(N, s)
        shifted = np.vstack((stages[1:], stages[-1:]))
        shifted[-1, : NX] = z[N * s:]
        return np.r_[shifted.ravel(), z[N * s:]]

    def _shift_multipliers(self, lam_x, lam_g, costate=None):
        """The multipliers of a solution shifted by one interval, as :meth:`_shift` shifts its variables: the
        bounds' (lam_x) stage by stage, the last stage repeated; the constraints' (lam_g) stage by stage, each
        stage's continuity and path rows from the next stage's (the last repeated), and stage 0's rows x_0 =
        the plant state from the old stage 0's continuity rows (both multipliers are the costate of the state
        that becomes x_0: the row x_{k+1} - end_k = 0 and the row x_0 - x = 0 enter the stationarity of
        x_{k+1} and x_0 alike). Without continuity rows (x_{k+1} as the last collocation state) their
        multipliers are given, ``costate`` (:meth:`_stage0_costate`, kept with the solve's multipliers), so
        both layouts start the next solve from the same multipliers. Rows after the last stage (fatrop's bounds
        on x_N) are kept."""
        N, s, nx = self.horizon, self.stage_size, NX
        bounds = lam_x[: N * s].reshape(N, s)
        lam_x = np.r_[np.vstack((bounds[1:], bounds[-1:])).ravel(), lam_x[N * s:]]
        rows, shifted = self._g_stages, lam_g.copy()
        if N == 1:  # one interval: no next stage to shift from
            return lam_x, shifted
        for k in range(N):
            source = min(k + 1, N - 1)
            block = lam_g[rows[source]: rows[source + 1]]
            if k == 0 and self.continuity_rows:  # stage 0 has the rows x_0 = x after its continuity rows
                shifted[rows[0]: rows[0] + nx] = block[:nx]
                shifted[rows[0] + nx: rows[0] + 2 * nx] = lam_g[rows[0]: rows[0] + nx]
                shifted[rows[0] + 2 * nx: rows[1]] = block[nx:]
            elif k == 0:  # stage 0's rows x_0 = x, then its path rows
                if costate is None:
                    raise ValueError("without continuity rows the shift needs the stage-0 costate "
                                     "(_stage0_costate of the solution the multipliers are of)")
                shifted[rows[0]: rows[0] + nx] = costate
                shifted[rows[0] + nx: rows[1]] = block
            else:
                shifted[rows[k]: rows[k + 1]] = block
        if self._g_pairs is not None:  # the rows on consecutive inputs: pair k takes pair k + 1's (the last its own)
            first, size = self._g_pairs
            pairs = lam_g[first: first + size * (N - 1)].reshape(N - 1, size)
            shifted[first: first + size * (N - 1)] = np.vstack((pairs[1:], pairs[-1:])).ravel()
        return lam_x, shifted

    def _stage0_costate(self, z, p, lam_g) -> np.ndarray | None:
        """(12,) The multipliers stage 0's continuity rows would have at the solution ``z`` of the NLP with
        parameters ``p`` and constraint multipliers ``lam_g``, where it has none (:meth:`_shift_multipliers`):
        J^T lam, stage 0's rows' Jacobian in x_1 transposed times their multipliers (at a solution, the
        stationarity of the other layout's last collocation state). None with continuity rows (their
        multipliers are in ``lam_g``)."""
        if self.continuity_rows:
            return None
        rows = self._g_stages
        return np.asarray(self._end_costate(z, p, lam_g[rows[0] + NX: rows[1]]), dtype=float).ravel()

    def plan_before_start(self, t: float, x, rounds: int = 40) -> int:
        """Solve the first plan to convergence before the run starts, while the robot stands at ``x``: up to
        ``rounds`` solves of ``max_iter`` iterations, each warm-started from the last, without moving the
        horizon (a robot waits for its first plan; no deadline applies). The first :meth:`solve` then starts
        from it. Returns the iterations spent (a negative count if it never converged). With fatrop the first
        plan is IPOPT's, on the same NLP (CasADi's virtual machine): from the cold start (every state the
        standing one) fatrop entered its restoration phase on REAL_ROBOT's NLP and did not return within
        5 minutes, while warm-started from a plan it converges in tens of milliseconds."""
        rounds = positive_int(rounds, "rounds", high=1000)
        x = np.asarray(x, dtype=float)
        total = 0
        for _ in range(rounds):
            z, converged, iterations, _ = self._solve_nlp(t, x, self._planner)
            self._guess = z
            self._multipliers = None if self._last_multipliers is None else self._last_multipliers[:2]  # not shifted
            total += max(iterations, 0)
            if converged:
                return total
        return -total

    def _solve_nlp(self, t, x, solver=None):
        """(z, converged, iterations, seconds) of one solve from ``x`` at ``t``, warm-started from the guess
        (by ``solver``, default the controller's); the solver's return status is left in
        :attr:`last_return_status`."""
        if not self._built:
            self._build()
        if solver is None:
            solver = self._steady_solver if self._steady_solver is not None and self._steady() else self._solver
        z0 = self._guess.copy() if self._guess is not None else self._initial_guess(x)
        z0[: NX] = x
        p = np.r_[x, self._parameters(t, x).ravel(order="F"),
                  self._ramp_start[2:4] if self.leg_rate_hold != "zero" else []]
        lbz, ubz, lbg, ubg = self._lbz, self._ubz, self._lbg, self._ubg
        if self.delay:  # the first interval's input is the one already committed: the NLP predicts through it
            w0 = self._committed
            z0[NX: NX + NW] = w0
            if self.solver != "fatrop":  # IPOPT and sqpmethod take the input bounds as bounds on z
                lbz, ubz = lbz.copy(), ubz.copy()
                lbz[NX: NX + NW] = ubz[NX: NX + NW] = w0
            else:  # fatrop: the input bounds of stage 0 are rows of g after its gaps, x_0 and collocation
                lbg, ubg = lbg.copy(), ubg.copy()
                row = 2 * NX + NX * self.degree
                for j, i in enumerate(self._fixed_input_rows):
                    lbg[row + j] = ubg[row + j] = w0[i]
        start_multipliers = {}
        if self.warm_multipliers and self._multipliers is not None:
            start_multipliers = {"lam_x0": self._multipliers[0], "lam_g0": self._multipliers[1]}
        self._last_multipliers = None
        start, cpu_start = time.perf_counter(), time.thread_time()
        try:
            out = solver(x0=z0, p=p, lbg=lbg, ubg=ubg, lbx=lbz, ubx=ubz, **start_multipliers)
            z = np.asarray(out["x"], dtype=float).ravel()
            stats = solver.stats()
            if self.warm_multipliers:
                self._last_multipliers = (np.asarray(out["lam_x"], dtype=float).ravel(),
                                          np.asarray(out["lam_g"], dtype=float).ravel())
        except RuntimeError:  # the solver did not even start (e.g. NaN at the initial point)
            z, stats = self._initial_guess(x), {"success": False, "iter_count": 0}
        seconds = time.perf_counter() - start
        self.last_cpu_seconds = time.thread_time() - cpu_start
        self.last_return_status = str(stats.get("return_status", "not started"))
        # a solve stopped by its clock is not converged, whatever CasADi's success flag says
        converged = bool(stats.get("success", False)) and self.last_return_status not in DEADLINE_STATUSES
        iterations = int(stats.get("iter_count", -1))
        if not np.all(np.isfinite(z)):
            z = self._initial_guess(x)
            converged = False
            self._last_multipliers = None
        if self._last_multipliers is not None and not all(np.all(np.isfinite(m)) for m in self._last_multipliers):
            self._last_multipliers = None
        if self._last_multipliers is not None:  # and what the shift needs without continuity rows
            self._last_multipliers += (self._stage0_costate(z, p, self._last_multipliers[1]),)
        self._last_solution = z
        return z, converged, iterations, seconds

    def _steady(self) -> bool:
        """Whether the next solve is in the steady phase, where ``steady_max_iter`` caps it (never, here)."""
        return False

    def solve(self, t: float, x) -> SolveResult:
        """One NMPC solve from the plant state ``x`` (length 12) at time ``t``; returns the input it decides
        (the first of the horizon, or with :attr:`delay` the second)."""
        x = np.asarray(x, dtype=float)
        z, converged, iterations, seconds = self._solve_nlp(t, x)
        self._guess = self._shift(z)
        self._multipliers = (None if self._last_multipliers is None
                             else self._shift_multipliers(*self._last_multipliers))
        X, W = self._split(z)
        self._prediction = X[:, 1].copy() if converged else None
        w = W[:, 1 if self.delay and self.horizon > 1 else 0].copy()
        w[:2] = np.clip(w[:2], -self.plant_params.biped.torque_limit, self.plant_params.biped.torque_limit)
        rate = self.leg_rate if self.variable_legs else 0.0
        w[2:] = np.clip(w[2:], -rate, rate)
        # the drives' rates at the end of the interval starting now, under the input applied over it: where
        # the next solve's first interval starts
        applied, start = (self._committed if self.delay else w).copy(), self._ramp_start[2:4]
        applied[2:4] = leg_rate_response(self.leg_rate_hold, start, applied[2:4], 1.0, self.dt, self.rate_time_constant)
        self._ramp_start = applied
        if self.delay:
            self._committed = w.copy()
        return SolveResult(w=w, iterations=iterations, converged=converged, seconds=seconds,
                           stopped=self.last_return_status in DEADLINE_STATUSES, cpu_seconds=self.last_cpu_seconds)

    def observe(self, t: float, x_samples: np.ndarray, forces: np.ndarray) -> None:
        """Called by :func:`closed_loop` after each plant interval (event-driven controllers use it)."""

    def default_x0(self) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    # helpers for the cost
    def _hip_velocity(self, x):
        ca = _ca()
        if not hasattr(self, "_hipvel"):
            xs = ca.SX.sym("x", NX)
            pts = casadi_points(self.predictor)(xs)
            hip = pts[0, :].T
            self._hipvel = ca.Function("hip_velocity", [xs], [ca.jtimes(hip, xs[0:5], xs[5:10])])
        return self._hipvel(x)


class ReportNMPC(CollocationNMPC):
    """The report's NMPC (section 3.4) on the report's contact law.

    Stage cost -w_g x_g - w_l (L1 + L2) + w_q q3^2 + w_u (u1^2 + u2^2); with ``variable_legs`` the leg lengths
    are in [r_red l, l] (r_red = 0.8) with |L_dot| <= leg_rate [m/s] (the report's "maximal extension
    rate"); otherwise they are fixed at l. Constraints: |u| <= 30 N m, |q_i| <= q_max [rad], z_g >= z_min [m].
    Default start: standing with the legs at +-0.15 rad (:meth:`default_x0`).
    """

    def __init__(self, *, variable_legs: bool = False, w_g: float = 10.0, w_l: float = 10.0, w_q: float = 10.0,
                 w_u: float = 1e-3, dt: float = 0.02, horizon: int = 15, degree: int = 2, leg_rate: float = 1.0,
                 r_red: float = 0.8, q_max: float = 1.2, z_min: float = 0.3, max_iter: int = 20,
                 params: ContinuousParams | None = None, solver: str = "ipopt", compiled: bool = False):
        p = continuous_params(params)
        super().__init__(dt=dt, horizon=horizon, degree=degree, predictor=p, smooth_eps=None,
                         variable_legs=variable_legs, leg_rate=leg_rate, r_red=r_red, max_iter=max_iter,
                         plant_params=p, solver=solver, compiled=compiled)
        self.weights = {name: real_number(value, name, low=-MAX_WEIGHT, high=MAX_WEIGHT)
                        for name, value in dict(w_g=w_g, w_l=w_l, w_q=w_q, w_u=w_u).items()}
        self.q_max = real_number(q_max, "q_max", above=0.0, high=math.pi, unit="rad")
        self.z_min = real_number(z_min, "z_min", low=0.0, high=p.biped.l1 + p.biped.l3, unit="m")

    def _parameters(self, t, x):
        wt = self.weights
        return np.tile([[wt["w_g"]], [wt["w_l"]], [wt["w_q"]], [wt["w_u"]]], (1, self.horizon))

    def _state_cost(self, x, par):
        legs = x[10] + x[11] if self.variable_legs else 0
        return -par[0] * x[0] - par[1] * legs + par[2] * x[4] ** 2

    def _input_cost(self, w, par):
        return par[3] * (w[0] ** 2 + w[1] ** 2)

    def _state_bounds(self):
        return super()._state_bounds() + [(i, -self.q_max, self.q_max) for i in (2, 3, 4)] + [
            (1, self.z_min, math.inf)]

    def default_x0(self) -> np.ndarray:
        return standing_state(self.plant_params, q_legs=0.15)


class WalkingNMPC(CollocationNMPC):
    """An NMPC that tracks an event-driven gait reference (our formulation; see notebook 07).

    The reference is a phase clock that is **reset at every touchdown** of the swing foot in the plant (the
    stance/swing labels swap then), so the schedule is event-driven; within the horizon the clock runs on at
    the nominal step period ``step_time`` (a predicted swap if the horizon passes the nominal end of the step;
    if the touchdown is late, the current phase waits at the end of the step). With phase phi in [0, 1]:

        stance leg q_s = -step_angle + 2 step_angle phi,  swing leg q_w = -q_s (the mirror of notebook 05),
        swing leg length L_w = l - retraction sin^2(pi phi) (no extension rate at touchdown), L_s = l,
        hip speed v_target (ramped up over ``ramp_time`` from the start), torso at ``torso_lean``.

    Stage cost: w_q |q_legs - ref|^2 + w_l |L - L_ref|^2 + w_v (x_hip_dot - v_ref)^2 (the report's
    unimplemented velocity term) + w_t (q3 - torso_lean)^2 + w_u |u|^2 + w_r |L_dot|^2 (+ the ``w_a`` and
    ``w_land`` terms below). Leg lengths in [r_red l, l], |u| <= 30 N m. The predictor: with
    ``contact="scheduled"`` (the default) a contact schedule from the gait clock
    (:mod:`bipedlab.controllers.scheduled_contact`, :meth:`contact_schedule`: a held foot is a constraint of
    the dynamics, eq. 42 with the contact forces of eq. 44 as unknowns, and carries at least
    FOOT_DOWN_FRACTION of the weight inside the cone of ``plan_mu``; a swing foot keeps the clearance profile,
    carries no force and lands on its interval: :meth:`_scheduled_rows`); with ``contact="soft"`` the
    plant's contact law (the Coulomb cone too, unless ``plan_mu`` is given) with softer constants
    (``predictor``) and |.| smoothed by ``smooth_eps``. The defaults are the robot of issue 17 (a Coulomb
    floor, a leg actuator, the computation delay, held feet in the plan); :data:`FIRST_WALKING` and
    :data:`REAL_ROBOT` are the formulations before it. Default start (:meth:`default_x0`): standing at rest
    in double support, legs at +-step_angle.

    Options (keyword-only; [unit], default):

    - ``v_target`` [m/s], 0.45: the hip speed reference, ramped over ``ramp_time`` [s], 0.5.
    - ``step_angle`` [rad], 0.2: the legs' amplitude; ``step_time`` [s], None: the nominal step period (None:
      the step 2 l sin(step_angle) at v_target); ``retraction`` [m], 0.08: the swing leg's shortening.
    - ``gait``, "by speed": the steps and weights walked, :data:`GAITS` ("fast", "slow"; "by speed": the slow
      one below :data:`SLOW_SPEED`, :func:`gait_for_speed`). ``torso_lean`` [rad], ``w_v``, ``w_t``, ``w_l``,
      ``max_step_time``, ``start_rate_drop`` and ``stance_admittance``, None: the gait's; a value given wins.
    - ``max_step_time`` [s] (slow gait 0.4, fast gait None: off): the step length at most v_target
      max_step_time (:func:`step_for_speed`, the one rule; ``step_angle`` is then the rule's).
    - ``w_q`` 500, ``w_l`` (fast gait 3000, slow gait 2000), ``w_u`` 1e-3, ``w_r`` 50 (and ``w_v``, ``w_t``): the
      stage cost's weights.
    - ``dt`` [s], 0.025; ``horizon``, 16 intervals; ``degree``, 1 (Radau); ``r_red``, 0.8.
    - ``max_iter``, 60: IPOPT's iterations per solve (the first step; ``steady_max_iter`` after it).
    - ``params``, :data:`~bipedlab.continuous.params.COULOMB_PARAMS`: the plant (None: the report's floor).
    - ``predictor``, None: the soft predictor's constants (None: the plant's with :data:`PREDICTOR_CONTACT`);
      ``smooth_eps``, 1e-2: its smoothing of |.|.
    - ``solver``, "ipopt" (:data:`SOLVERS`; fatrop takes none of :data:`STAGE_COUPLING`).
    - ``continuity_rows``, None: x_{k+1} is each interval's last collocation state (None: except with fatrop,
      whose stages hold their end points, tied to x_{k+1} by continuity rows; FIRST_WALKING and REAL_ROBOT
      pin True, the NLP they were stored with; the class docstring of :class:`CollocationNMPC`).
    - ``compiled``, True: the NLP as compiled C, cached on disk (no C compiler: a warning, CasADi's VM);
      ``optimised_code``, True: with :data:`~bipedlab.controllers.casadi_compile.OPTIMISED_COMPILE_FLAGS`.
    - ``actuator``, :data:`~bipedlab.continuous.actuator.LEG_ACTUATOR` (None: free legs, |L_dot| <=
      FIRST_LEG_RATE): |L_dot| and the predicted |F_leg| within its limits; the plant's legs yield at its force.
    - ``no_flight``, True: the predicted normal forces sum to at least FOOT_DOWN_FRACTION (5 %) of the weight
      at the end of every interval.
    - ``delay``, True: the input decided at t_k is applied over [t_{k+1}, t_{k+2}): the NLP's first interval
      holds the committed input (no path row there), the solve returns its second.
    - ``plan_mu``, :data:`PLAN_MU` (None: off): |f_x| <= plan_mu N for each foot at the end of every interval
      (:func:`~bipedlab.continuous.contact.friction_cone_rows`); the soft predictor then keeps the smooth damper.
    - ``contact``, "scheduled" (above; "soft": FIRST_WALKING's and REAL_ROBOT's).
    - ``double_support`` [s], :data:`DOUBLE_SUPPORT`: both feet held after a touchdown; ``start_support`` [s],
      :data:`START_SUPPORT`: from standing.
    - ``swing_clearance`` [m], :data:`SWING_CLEARANCE`: the swing foot's least mid-swing height.
    - ``baumgarte_rate`` [1/s], :data:`~bipedlab.controllers.scheduled_contact.BAUMGARTE_RATE`.
    - ``clock_ramp``, True: the first step's clock at the ramped speed's pace (:func:`ramped_clock_time`);
      ``late_retraction``, True: the swing leg retracts over the swing only, after the double support.
    - ``w_a``, 0.03 (0: off): from the first touchdown on, dt w_a sum_i |(L_dot_i,k - L_dot_i,k-1) / dt|^2 on
      the held legs (:func:`leg_acceleration`).
    - ``landing_slide`` [m/s], 0.2, ``landing_speed`` [m/s], None: caps on the landing foot's |v_x| and
      downward speed at the end of its landing interval (None: off).
    - ``landing_height`` [m], None (:data:`LANDING_HEIGHT`), ``landing_descent`` [m/s], None (off), ``w_land``,
      0 (off): that interval's bound on the foot's height, its least downward speed, a cost w_land z^2 on its
      height (:data:`DESCENT_LANDING`).
    - ``swap_window_behind``, False: with ``swap_rate_drop``, a swap's window bounds its pairs in the later
      solves too (:meth:`rate_drop_limits`), not in the solve that saw the swap only.
    - ``held_rate_drop`` [m/s], None (off): L_dot_i,k-1 - L_dot_i,k <= this for each foot held over interval k
      (:meth:`_input_change_rows`).
    - ``start_rate_drop`` [m/s] (None: the gait's; inf: no limit): the same before the first touchdown.
    - ``swap_rate_drop`` [m/s], None (off): the same at the swap boundaries only (:meth:`rate_drop_limits`);
      ``swap_rate_window``, 1: how many pairs of intervals from each swap boundary it bounds.
    - ``leg_rate_hold``, "zero" (:data:`~bipedlab.continuous.actuator.LEG_RATE_HOLDS`): how the leg drives
      follow the rate set-points (plant and predictor): held, "ramp", or "lag" (:data:`LAGGED_DRIVES`).
    - ``stance_admittance`` [m/s per N] (fast gait 3e-3: :data:`FORCE_STANCE`; slow gait 0: rate servos,
      :data:`RATE_SERVOS`): the legs whose feet the plan holds and the plant loads are force-controlled in the
      plant, at the plan's leg force, by an admittance law
      (:func:`~bipedlab.continuous.actuator.casadi_admitted_rates`, :meth:`held_leg_forces`,
      :attr:`leg_force_command`); the plan is unchanged. The gait's value applies only with scheduled contact,
      an actuator and ``leg_rate_hold="zero"`` (else rate servos); a value above 0 given elsewhere is refused.
    - ``tuned_ipopt``, True: IPOPT with :data:`IPOPT_WARM_START`, :data:`IPOPT_LINEAR_ALGEBRA`;
      ``tuned_line_search``, True: with :data:`IPOPT_LINE_SEARCH`.
    - ``warm_multipliers``, True: from the last solve's multipliers, shifted (:data:`IPOPT_WARM_MULTIPLIERS`).
    - ``clock_warm_start``, True: the plan shifted as far as its contact schedule moved (:meth:`solve`).
    - ``tolerance``, :data:`STEADY_TOLERANCE`: IPOPT's ``tol`` and ``compl_inf_tol`` (``constr_viol_tol`` 1e-4).
    - ``steady_max_iter``, :data:`STEADY_MAX_ITER` (None: ``max_iter`` throughout): IPOPT's iterations per solve
      from the first touchdown on (:meth:`_steady`); a solve it stops is applied, counted as not converged.
    - ``solve_deadline`` [s], None (off): IPOPT stopped at ``max_wall_time`` = this - :data:`DEADLINE_MARGIN`,
      its last iterate applied, counted as not converged.

    Options that do not apply are refused (:data:`IPOPT_ONLY`, :data:`SCHEDULED_ONLY`, :data:`STAGE_COUPLING`).

    Why each default is what it is, and the levers measured and not kept: ``docs/walking_nmpc.md``.
    """

    def __init__(self, *, v_target: float = 0.45, step_angle: float = 0.2, step_time: float | None = None,
                 retraction: float = 0.08, torso_lean: float | None = None, ramp_time: float = 0.5,
                 w_q: float = 500.0, w_l: float | None = None, w_v: float | None = None, w_t: float | None = None,
                 w_u: float = 1e-3, w_r: float = 50.0,
                 dt: float = 0.025, horizon: int = 16, degree: int = 1, r_red: float = 0.8,
                 max_iter: int = 60, params: ContinuousParams | None = COULOMB_PARAMS,
                 predictor: ContinuousParams | None = None, smooth_eps: float = 1e-2, solver: str = "ipopt",
                 compiled: bool = True, actuator: LegActuator | None = LEG_ACTUATOR, no_flight: bool = True,
                 delay: bool = True, plan_mu: float | None = PLAN_MU, contact: str = "scheduled",
                 tuned_ipopt: bool = True,
                 double_support: float = DOUBLE_SUPPORT, start_support: float = START_SUPPORT,
                 swing_clearance: float = SWING_CLEARANCE,
                 baumgarte_rate: float = BAUMGARTE_RATE, w_a: float = 0.03, landing_speed: float | None = None,
                 landing_slide: float | None = 0.2, solve_deadline: float | None = None,
                 tuned_line_search: bool = True, warm_multipliers: bool = True,
                 clock_warm_start: bool = True, optimised_code: bool = True,
                 max_step_time: float | None = None, clock_ramp: bool = True, late_retraction: bool = True,
                 gait: str = "by speed",
                 leg_rate_hold: str = "zero", w_land: float = 0.0, landing_height: float | None = None,
                 landing_descent: float | None = None, held_rate_drop: float | None = None,
                 start_rate_drop: float | None = None, swap_rate_drop: float | None = None,
                 swap_rate_window: int = 1, steady_max_iter: int | None = STEADY_MAX_ITER,
                 tolerance: float = STEADY_TOLERANCE, swap_window_behind: bool = False,
                 stance_admittance: float | None = None, continuity_rows: bool | None = None):
        p = continuous_params(params)
        v_target = real_number(v_target, "v_target", above=0.0, high=MAX_V_TARGET, unit="m/s")
        self.v_target = float(v_target)
        self.contact = choice(contact, "contact", CONTACT_MODES)
        self.gait = choice(gait, "gait", GAIT_CHOICES)
        """The steps and weights walked (:data:`GAITS`): "fast", "slow", or "by speed" (:func:`gait_for_speed`)."""
        walk = GAITS[gait_for_speed(self.v_target) if self.gait == "by speed" else self.gait]
        if start_rate_drop is None:  # the gait's
            start_rate_drop = walk["start_rate_drop"]
        refuse_options_that_do_not_apply(
            dict(clock_ramp=clock_ramp, late_retraction=late_retraction, clock_warm_start=clock_warm_start,
                 landing_speed=landing_speed, landing_slide=landing_slide, w_land=w_land,
                 landing_height=landing_height, landing_descent=landing_descent, held_rate_drop=held_rate_drop,
                 start_rate_drop=start_rate_drop, swap_rate_drop=swap_rate_drop),
            SCHEDULED_ONLY,
            self.contact == "scheduled", "contact='scheduled'", f"contact={self.contact!r}")
        self.plan_mu = (None if plan_mu is None else
                        real_number(plan_mu, "plan_mu (or None)", above=0.0, high=MAX_PLAN_MU))
        if predictor is None:  # with the cone as a constraint, the predictor's floor is the smooth damper
            predictor = p.replace(**PREDICTOR_CONTACT, **({} if plan_mu is None else {"friction": "report"}))
        if actuator is not None:
            instance(actuator, "actuator (a LegActuator, or None)", LegActuator)
        self.actuator = actuator
        self.no_flight = boolean(no_flight, "no_flight")
        leg_rate = FIRST_LEG_RATE if actuator is None else actuator.rate_limit
        super().__init__(dt=dt, horizon=horizon, degree=degree, predictor=predictor, smooth_eps=smooth_eps,
                         variable_legs=True, leg_rate=leg_rate, r_red=r_red, max_iter=max_iter,
                         plant_params=p, solver=solver, compiled=compiled, delay=delay, tuned_ipopt=tuned_ipopt,
                         solve_deadline=solve_deadline, tuned_line_search=tuned_line_search,
                         warm_multipliers=warm_multipliers, optimised_code=optimised_code, leg_rate_hold=leg_rate_hold,
                         rate_time_constant=1.0 if actuator is None else actuator.time_constant,
                         steady_max_iter=steady_max_iter, tolerance=tolerance, continuity_rows=continuity_rows)
        if self.leg_rate_hold == "lag" and actuator is None:
            raise ValueError("leg_rate_hold='lag' is the leg actuator's velocity loop: give an actuator (its "
                             "time_constant)")
        given = dict(w_v=w_v, w_t=w_t, torso_lean=torso_lean, max_step_time=max_step_time, w_l=w_l)
        w_v, w_t, torso_lean, max_step_time, w_l = (walk[name] if value is None else value
                                                    for name, value in given.items())
        self.weights = {name: real_number(value, name, low=0.0, high=MAX_WEIGHT)
                        for name, value in dict(w_q=w_q, w_l=w_l, w_v=w_v, w_t=w_t, w_u=w_u, w_r=w_r).items()}
        # the reference stays inside the predictor's state bounds |q| <= 1.2 rad
        self.step_angle = real_number(step_angle, "step_angle", above=0.0, high=1.2, unit="rad")
        self.max_step_time = (None if max_step_time is None else real_number(
            max_step_time, "max_step_time (or None)", above=0.0, high=10.0, unit="s"))
        """[s] The longest nominal step (None: no cap); with it, ``step_angle`` is :func:`step_for_speed`'s."""
        if self.max_step_time is not None:
            if step_time is not None:
                raise ValueError("max_step_time sets the step time from v_target: give step_time or max_step_time, "
                                 "not both")
            self.step_angle = step_for_speed(self.step_angle, self.v_target, self.max_step_time, p.biped.l1)
        step_length = 2 * p.biped.l1 * math.sin(self.step_angle)
        self.step_time = (real_number(step_time, "step_time (or None)", above=0.0, high=10.0, unit="s")
                          if step_time is not None else step_length / self.v_target)
        # (1 - r_red) l with a round-off margin: the edge itself (0.1 m for r_red 0.8, l 0.5 m) computes as
        # 0.09999999999999998, and a student's 0.1 is the edge, not past it
        self.retraction = real_number(retraction, "retraction", low=0.0,
                                      high=(1.0 - self.r_red) * p.biped.l1 * (1 + 1e-12), unit="m")
        self.torso_lean = real_number(torso_lean, "torso_lean", low=-1.2, high=1.2, unit="rad")
        self.ramp_time = real_number(ramp_time, "ramp_time", low=0.0, high=100.0, unit="s")
        self.double_support = real_number(double_support, "double_support", low=0.0, high=10.0, unit="s")
        self.start_support = real_number(start_support, "start_support", low=0.0, high=10.0, unit="s")
        self.clock_ramp = boolean(clock_ramp, "clock_ramp")
        """The first step's gait clock runs at the ramped speed's pace (:meth:`clock_time`); False: at the nominal
        pace from the start."""
        self.late_retraction = boolean(late_retraction, "late_retraction")
        """The swing leg's retraction reference runs over the swing part of a step, after its double support
        (:meth:`reference`); False: over the whole step, the double support included."""
        for name in ("double_support", "start_support") if self.contact == "scheduled" else ():
            support = getattr(self, name)
            if name == "start_support" and self.clock_ramp:  # the support as the first step's clock counts it
                support = ramped_clock_time(support, self.ramp_time)
            if support >= self.step_time:  # a support as long as the step leaves no swing
                raise ValueError(f"{name} ({getattr(self, name):g} s) must be shorter than the step time, "
                                 f"{self.step_time:g} s (step_time, or 2 l sin(step_angle) / v_target)"
                                 + (", by the first step's ramped clock (clock_ramp): "
                                    f"{support:g} s" if support != getattr(self, name) else ""))
        self.swing_clearance = real_number(swing_clearance, "swing_clearance", low=0.0, high=0.2, unit="m")
        self.baumgarte_rate = real_number(baumgarte_rate, "baumgarte_rate", low=BAUMGARTE_RANGE[0],
                                          high=BAUMGARTE_RANGE[1], unit="1/s")
        self.w_a = real_number(w_a, "w_a", low=0.0, high=MAX_WEIGHT)
        """The weight of the leg-acceleration term (:func:`leg_acceleration`); 0: no term (the NLP of before)."""
        self.landing_speed = (None if landing_speed is None else real_number(
            landing_speed, "landing_speed (or None)", above=0.0, high=MAX_LANDING_SPEED, unit="m/s"))
        """[m/s] The cap on the swing foot's downward speed at the end of its landing interval (scheduled
        contact only; None: no cap)."""
        self.landing_slide = (None if landing_slide is None else real_number(
            landing_slide, "landing_slide (or None)", above=0.0, high=MAX_LANDING_SPEED, unit="m/s"))
        """[m/s] The cap on the swing foot's horizontal speed |v_x| at the end of its landing interval (scheduled
        contact only; None: no cap)."""
        self.w_land = real_number(w_land, "w_land", low=0.0, high=MAX_WEIGHT)
        """[1/m^2 per s] The soft landing's weight (scheduled contact; 0: off): w_land h^2 on the landing foot's
        height h at the end of its landing interval, a cost rather than the hard row alone, so that a seen
        height a millimetre off moves the plan by a cost, not by a constraint it must meet at any price."""
        self.landing_height = (LANDING_HEIGHT if landing_height is None else real_number(
            landing_height, "landing_height (or None)", above=0.0, high=MAX_LANDING_HEIGHT, unit="m"))
        """[m] The hard row's bound on the landing foot's height at the end of its landing interval (None:
        LANDING_HEIGHT)."""
        self.landing_descent = (None if landing_descent is None else real_number(
            landing_descent, "landing_descent (or None)", above=0.0, high=MAX_LANDING_SPEED, unit="m/s"))
        """[m/s] The landing foot's least downward speed at the end of its landing interval (scheduled contact
        only; None: none): a foot that is still in the air keeps descending until the plant's touchdown (the
        foot switch) swaps the labels, rather than waiting at a height that the plan saw."""
        if (self.landing_descent is not None and self.landing_speed is not None
                and self.landing_descent >= self.landing_speed):
            raise ValueError(f"landing_descent ({self.landing_descent:g} m/s) must be below landing_speed "
                             f"({self.landing_speed:g} m/s), the cap on the same downward speed")
        self.held_rate_drop = (None if held_rate_drop is None else real_number(
            held_rate_drop, "held_rate_drop (or None)", low=0.0, high=MAX_HELD_RATE_DROP, unit="m/s"))
        """[m/s] The largest drop of a held leg's rate from one interval to the next (scheduled contact only;
        None: no limit): :meth:`_input_change_rows`."""
        self.start_rate_drop = real_number(start_rate_drop, "start_rate_drop (or None: the gait's; inf: no limit)",
                                           low=0.0, unit="m/s", finite=False)
        """[m/s] The largest drop of a held leg's rate from one interval to the next in the first step from standing,
        before the first touchdown (inf: no limit; given as None, the gait's: :data:`SLOW_WALK`, :data:`FAST_WALK`)."""
        self.swap_rate_drop = (None if swap_rate_drop is None else real_number(
            swap_rate_drop, "swap_rate_drop (or None)", low=0.0, high=MAX_HELD_RATE_DROP, unit="m/s"))
        """[m/s] The largest drop of a held leg's rate at the swap boundaries only: the pairs of intervals at
        which the other foot is released, and the ``swap_rate_window`` - 1 pairs after (scheduled contact only;
        None: no limit there beyond ``held_rate_drop``): :meth:`rate_drop_limits`. Opt-in; measured in
        ``docs/walking_nmpc.md`` (0.03 m/s with a window of 3: no steady-gait flight sample at 0.4 m/s; not at
        0.3 or 0.5 m/s)."""
        self.swap_rate_window = integer(swap_rate_window, "swap_rate_window", low=1, high=MAX_SWAP_RATE_WINDOW)
        """How many pairs of intervals from each swap boundary on ``swap_rate_drop`` bounds (1: the swap pair only), in
        the plan of the solve that sees the swap; in the later solves too with ``swap_window_behind``."""
        self.swap_window_behind = boolean(swap_window_behind, "swap_window_behind")
        """The ``swap_rate_window`` of a swap also bounds its pairs in the solves after the one that saw it (the
        boundary remembered: a predicted swap's from the solve whose returned input begins it, a touchdown's
        from the solve that observed it), so that every applied input of the window is bounded; False: each
        solve bounds only the windows of the swaps ahead of it and of a touchdown just observed, and of a
        window only the pair its own returned input makes is applied."""
        refuse_options_that_do_not_apply(
            dict(w_a=self.w_a, held_rate_drop=self.held_rate_drop, swap_rate_drop=self.swap_rate_drop,
                 start_rate_drop=self.start_rate_drop), STAGE_COUPLING, self.solver != "fatrop",
            "solver='ipopt' or 'sqpmethod' (coupling consecutive stages, which fatrop's structure does not take)",
            "solver='fatrop'")
        self.clock_warm_start = boolean(clock_warm_start, "clock_warm_start")
        """The warm start moves with the contact schedule: the last plan shifted by as many intervals as its
        schedule moved (:meth:`solve`; off: always by one, as the stored runs)."""
        self.stance_admittance = None
        """[m/s per N] The held legs force-controlled in the plant (None: rate servos): :meth:`leg_force_command`."""
        can_admit = self.contact == "scheduled" and actuator is not None and self.leg_rate_hold == "zero"
        if stance_admittance is None:  # the gait's, where the legs can take it (else rate servos)
            stance_admittance = walk["stance_admittance"] if can_admit else 0.0
        stance_admittance = real_number(stance_admittance, "stance_admittance (0: rate servos, or None: the gait's)",
                                        low=0.0, high=ADMITTANCE_RANGE[1], unit="m/s per N")
        if stance_admittance > 0.0:
            if not can_admit:
                raise ValueError("stance_admittance force-controls the legs the contact schedule holds: it needs "
                                 "contact='scheduled', a leg actuator and leg_rate_hold='zero', got "
                                 f"contact={self.contact!r}, actuator={actuator!r}, "
                                 f"leg_rate_hold={self.leg_rate_hold!r}")
            self.stance_admittance = real_number(stance_admittance, "stance_admittance (0: rate servos)",
                                                 low=ADMITTANCE_RANGE[0], high=ADMITTANCE_RANGE[1], unit="m/s per N")
        self.reset()

    @property
    def STAGE_PARAMETERS_IN_INTERVAL(self) -> bool:  # the contact schedule is a parameter of each stage
        return self.contact == "scheduled"

    def reset(self):
        super().reset()
        self.stance = 1  # leg 2 is ahead in the default start
        self._t_touchdown = 0.0
        self._first_step = True  # no touchdown yet: the robot starts from standing in double support
        self._lifted = [False, False]
        self._last_plan = None  # clock_warm_start: (contact flags, solution, multipliers + costate) of the last solve
        self._unpredicted = 0  # solves left whose prediction is dropped after a touchdown (predicted_state)
        self._swap_boundaries = ()  # swap_window_behind: [s] the swap boundaries of the windows under way
        self._leg_force = None  # stance_admittance: the LegForceCommand of the input applied next (leg_force_command)
        self._loaded = np.ones(2, dtype=bool)  # stance_admittance: the feet loaded at the last sample (from standing)

    def _steady(self) -> bool:
        """The steady phase of ``steady_max_iter``: from the first touchdown on (the first step from standing
        keeps ``max_iter``)."""
        return not self._first_step

    STATE_ATTRIBUTES = CollocationNMPC.STATE_ATTRIBUTES + ("stance", "_t_touchdown", "_lifted", "_first_step",
                                                           "_last_plan", "_unpredicted", "_swap_boundaries",
                                                           "_leg_force", "_loaded")  # the gait clock

    def _clock_elapsed(self, t: float) -> float:
        """[s] The gait clock's time into the step under way at ``t``: the time since the last touchdown (by
        :meth:`clock_time`),
        held LATE_LANDING_INTERVALS before the step's end with the scheduled contact (at its end with the
        soft one) while the touchdown is late."""
        latest = self.step_time - (LATE_LANDING_INTERVALS * self.dt if self.contact == "scheduled" else 0.0)
        return min(self.clock_time(t) - self._t_touchdown, max(latest, 0.0))

    PLAN_SHIFTS = (1, 0)
    """The shifts of the last plan (in intervals) that ``clock_warm_start`` chooses from, in order of preference
    on a tie: one interval (the clock ran on), none (the clock was held). (Two as well, after a touchdown an
    interval before the plan's swap, made the solve after each touchdown at 0.5 m/s take 13 IPOPT iterations
    instead of 8.)"""

    def _plan_shift(self, schedule) -> int:
        """The shift of the last plan whose feet (held and landing flags of its stages, rows 0-3 of
        :meth:`contact_schedule`) agree with ``schedule`` on the most stages (the first of PLAN_SHIFTS on a
        tie; 1 without a last plan)."""
        if self._last_plan is None:
            return 1
        previous, n = self._last_plan[0], self.horizon

        def mismatches(shift):
            return int(np.sum(np.any(previous[:, shift:] != schedule[:, : n - shift], axis=0)))

        return min(self.PLAN_SHIFTS, key=lambda shift: (mismatches(shift), self.PLAN_SHIFTS.index(shift)))

    def solve(self, t: float, x) -> SolveResult:
        """:meth:`CollocationNMPC.solve`; with ``clock_warm_start``, from the last plan shifted by as many intervals
        as its contact schedule moved (:meth:`_plan_shift`): none while the gait clock is held (the schedule did
        not move; shifted by one it puts the swap an interval early, its held feet where the new schedule has
        them in the air: 11 IPOPT iterations per step at 0.4 m/s), else one (``benchmarks/bench_rti.py``)."""
        needs_schedule = self.clock_warm_start or self.stance_admittance is not None
        schedule = self.contact_schedule(t)[0:4] if needs_schedule else None
        if self.clock_warm_start and self._last_plan is not None:
            shift = self._plan_shift(schedule)
            _, plan, multipliers = self._last_plan
            guess = plan.copy()
            for _ in range(shift):
                guess = self._shift(guess)
                multipliers = None if multipliers is None else self._shift_multipliers(*multipliers)
            self._guess, self._multipliers = guess, multipliers
        result = super().solve(t, x)
        if self.stance_admittance is not None:  # the held legs' forces of the interval the returned input is for
            self._leg_force = self.held_leg_forces(1 if self.delay and self.horizon > 1 else 0, schedule[0:2])
        if self.clock_warm_start:
            self._last_plan = (schedule, self._last_solution.copy(), self._last_multipliers)
        if self._unpredicted > 0:  # a touchdown's transient: this plan's next state is not the plant's
            self._prediction, self._unpredicted = None, self._unpredicted - 1
        return result

    def held_leg_forces(self, stage: int, held) -> LegForceCommand:
        """The :class:`~bipedlab.continuous.plant.LegForceCommand` of the last plan's interval ``stage``: each
        leg whose foot the plan holds there (``held``, the contact schedule's flags of that interval, (2, N))
        is admitted, at the mean of the plan's leg force (the scheduled predictor's, the one its rows bound)
        at the interval's start and end, within the actuator's limit; a leg in the air is not."""
        flags = np.asarray(held, dtype=float)[:, stage]
        if not flags.any():
            return NO_LEG_FORCE
        N, s = self.horizon, self.stage_size
        stages = self._last_solution[: N * s].reshape(N, s)
        start, w = stages[stage, :NX], stages[stage, NX: NX + NW]
        end = self._last_solution[N * s:] if stage == N - 1 else stages[stage + 1, :NX]
        model = scheduled_dynamics(self.predictor, self.baumgarte_rate)
        legs = [np.asarray(model(xk, w, flags, np.zeros(2))[2], dtype=float).ravel() for xk in (start, end)]
        limit = self.actuator.force_limit
        return LegForceCommand(np.clip((legs[0] + legs[1]) / 2, -limit, limit) * flags, flags)

    @property
    def leg_force_command(self) -> LegForceCommand | None:
        """With ``stance_admittance``: the held legs' forces that go with the input the plant applies over the
        interval starting now (with :attr:`delay` the committed one, decided with it by the previous solve;
        without, the last solve's); None without (the legs are rate servos)."""
        if self.stance_admittance is None:
            return None
        if self._leg_force is None:
            return NO_LEG_FORCE
        # a leg is force-controlled only on a foot that stands (its load cell): a force asked of a leg in the air
        # drives it out at admittance x force (up to 1 m/s) into the floor (without this rule CVODES gave up at
        # 0.6 m/s, 1.7 s)
        loaded = self._loaded.astype(float)
        return LegForceCommand(self._leg_force.force * loaded, self._leg_force.admitted * loaded)

    def gait_clock(self, t: float, stages: int | None = None) -> list:
        """The gait clock at the end of each stage of the horizon starting at ``t`` (``stages``, default the
        horizon): (stance leg index, phase in [0, 1), the step's index, 0 for the step under way) per stage, the phase of the step that began at the last
        touchdown, running on at the nominal step period, with a predicted swap of the labels at each
        nominal step end (a late touchdown holds the clock at the end of the step). The one clock of the
        reference (:meth:`reference`) and of the contact schedule (:meth:`contact_schedule`). With the
        scheduled contact a late touchdown holds the clock LATE_LANDING_INTERVALS before the step's end
        instead: the predicted swap stays where a plan can still land the swing foot (with the delay, the
        first interval's input is committed), and a foot that is still in the air is never held."""
        now = self.clock_time(t)
        elapsed = self._clock_elapsed(t)
        ramped = self.clock_ramp and self._first_step
        clock = []
        for k in range(self.horizon if stages is None else stages):
            ahead = self.clock_time(t + (k + 1) * self.dt) - now if ramped else (k + 1) * self.dt
            swaps, phase = divmod((elapsed + ahead) / self.step_time, 1.0)
            clock.append((self.stance if int(swaps) % 2 == 0 else 1 - self.stance, phase, int(swaps)))
        return clock

    def clock_time(self, t: float) -> float:
        """[s] The gait clock's time at ``t`` [s]: ``t``; with ``clock_ramp``, before the first touchdown,
        :func:`ramped_clock_time` (the clock runs at the pace of the ramped speed reference, min(1, t /
        ramp_time), :meth:`reference`). Why: from rest, a clock at the full walking pace rotates the
        reference's legs as if the hip already moved at v_target; the ramped clock's legs follow the hip that
        the ramped speed reference moves (one step length 2 l sin(step_angle) per step_time of the clock)."""
        if not (self.clock_ramp and self._first_step):
            return t
        return ramped_clock_time(t, self.ramp_time)

    def support_end(self, first: bool) -> float:
        """[s] How far into a step, by the gait clock, its double support ends: ``double_support``, or in the
        first step (``first``), from standing, the clock's time at ``start_support`` (:meth:`clock_time`)."""
        return self.clock_time(self.start_support) if first else self.double_support

    def contact_schedule(self, t: float) -> np.ndarray:
        """The scheduled predictor's per-stage parameters from :meth:`gait_clock`, shape (6, N): rows the
        contact flags of foot 1 and foot 2 over each interval (1: held, 0: in the air), their landing flags
        (1 on the interval before the foot is held again: it ends with the foot at the ground), and the
        least height [m] of each foot at the end of the interval (``swing_clearance`` sin(pi s) for the
        swing foot, s in [0, 1] its phase over the swing, after the double support; 0 for a held one). An interval is labelled by the clock at its end: its stance foot is
        held, and in the first ``double_support`` seconds of a step (after a touchdown, or a predicted swap)
        the other foot is held too (``start_support`` seconds in the first step, from standing)."""
        schedule = np.zeros((6, self.horizon))
        held = np.zeros((2, self.horizon + 1))
        for k, (stance, phase, step) in enumerate(self.gait_clock(t, self.horizon + 1)):
            held[stance, k] = 1.0
            support = self.support_end(self._first_step and step == 0)
            if phase * self.step_time < support - 1e-9:
                held[1 - stance, k] = 1.0
            elif k < self.horizon:  # the swing part of the step, after the double support
                swing = (phase * self.step_time - support) / (self.step_time - support)
                schedule[4 + 1 - stance, k] = self.swing_clearance * math.sin(math.pi * swing)
        schedule[0:2] = held[:, :-1]
        schedule[2:4] = held[:, 1:] > held[:, :-1]  # in the air over this interval, held over the next
        schedule[4:6] *= 1 - schedule[2:4]  # a landing foot ends its interval at the ground
        return schedule

    def reference(self, t: float) -> np.ndarray:
        """The reference per stage of the horizon starting at ``t``: rows q1, q2, L1, L2, v (shape (5, N))."""
        b = self.plant_params.biped
        ref = np.empty((5, self.horizon))
        for k, (stance, phase, step) in enumerate(self.gait_clock(t)):
            q_s = -self.step_angle + 2 * self.step_angle * phase
            swing = phase
            if self.late_retraction:  # the swing leg retracts over the swing, after the double support
                end = self.support_end(self._first_step and step == 0)
                swing = max(0.0, (phase * self.step_time - end) / (self.step_time - end))
            L_w = b.l1 - self.retraction * math.sin(math.pi * swing) ** 2
            q = [0.0, 0.0]
            L = [b.l1, b.l2]
            q[stance], q[1 - stance] = q_s, -q_s
            L[1 - stance] = L_w
            ramp = min(1.0, (t + (k + 1) * self.dt) / self.ramp_time) if self.ramp_time > 0 else 1.0
            ref[:, k] = (q[0], q[1], L[0], L[1], self.v_target * ramp)
        return ref

    WEIGHT_NAMES = ("w_q", "w_l", "w_v", "w_t", "w_u", "w_r")

    def _parameters(self, t, x):
        """The reference (rows 0-4), then the weights and the torso lean (the same in every stage: rows
        5-11); with the scheduled contact, :meth:`contact_schedule` (rows 12-17); with ``w_a`` > 0, w_a
        (row :attr:`_leg_acceleration_row`; 0 until the first touchdown: with the term from the start, w_a >=
        0.01 made the robot fall in its first step at 0.4 m/s); last, with the rows on the held legs' rate drops
        (:attr:`limits_rate_drops`), their bound :meth:`rate_drop_limit` (row :attr:`_rate_drop_row`)."""
        extra = [self.weights[n] for n in self.WEIGHT_NAMES] + [self.torso_lean]
        rows = [self.reference(t), np.tile(np.array(extra)[:, None], (1, self.horizon))]
        if self.contact == "scheduled":
            rows.append(self.contact_schedule(t))
        if self.w_a > 0.0:  # off in the first step: from rest, the legs' rates must change fast to start
            rows.append(np.full((1, self.horizon), 0.0 if self._first_step else self.w_a))
        if self.limits_rate_drops:
            rows.append(self.rate_drop_limits(rows[2], t)[None, :])
        return np.vstack(rows)

    @property
    def _leg_acceleration_row(self) -> int:
        return 18 if self.contact == "scheduled" else 12

    @property
    def _rate_drop_row(self) -> int:
        return self._leg_acceleration_row + (1 if self.w_a > 0.0 else 0)

    @property
    def limits_rate_drops(self) -> bool:
        """Whether the NLP has the rows of :meth:`_input_change_rows`: with the scheduled contact and a solver
        other than fatrop (whose stage structure they do not fit), always, so that every such WalkingNMPC shares
        one NLP and its compiled library; without a limit their bound is MAX_HELD_RATE_DROP, never reached (the
        robot's walks at 0.4 and 0.5 m/s over 15 s: the same steps, flight samples, step changes and IPOPT
        iterations per solve as without the rows)."""
        return self.contact == "scheduled" and self.solver != "fatrop"

    def rate_drop_limit(self) -> float:
        """[m/s] The bound of :meth:`_input_change_rows` in the next solve: ``held_rate_drop`` (inf when None),
        and in the first step from standing the smaller of it and ``start_rate_drop``; MAX_HELD_RATE_DROP for no
        limit (a row that never binds: the rates are within the actuator's +-1 m/s)."""
        limit = math.inf if self.held_rate_drop is None else self.held_rate_drop
        if self._first_step:
            limit = min(limit, self.start_rate_drop)
        return min(limit, MAX_HELD_RATE_DROP)

    def rate_drop_limits(self, schedule: np.ndarray, t: float) -> np.ndarray:
        """[m/s] Per stage k of the solve at ``t`` (shape (N,)), the bound of :meth:`_input_change_rows` on the
        pair (k-1, k): :meth:`rate_drop_limit`, and with ``swap_rate_drop`` the smaller of it and
        ``swap_rate_drop`` at the swap boundaries of ``schedule`` (:meth:`contact_schedule`): a pair where a
        foot held over interval k-1 is in the air over interval k (the old stance foot released), and the
        ``swap_rate_window`` - 1 pairs after it. Stage 0's entry bounds no pair. A swap at stage 0: the
        touchdown observed in the interval that just ended (at or before ``t``, after ``t`` - dt; with
        ``double_support`` 0 the old stance foot, held over that interval, is in the air from stage 0 on): its
        swap pair is behind the solve, and the window's next pairs, from (0, 1) on, are bounded. With
        ``swap_window_behind`` this call also remembers the swap boundaries it finds (``_swap_boundaries``, part
        of the controller's state), for the later solves' bounds: it is meant to be called by :meth:`_parameters` once per solve (and
        once at the build, at t = 0 in the standing start, where no swap is near)."""
        limits = np.full(self.horizon, self.rate_drop_limit())
        if self.swap_rate_drop is None:
            return limits
        held = schedule[0:2]
        released = np.zeros(self.horizon, dtype=bool)
        released[1:] = np.any((held[:, :-1] > 0.5) & (held[:, 1:] < 0.5), axis=0)
        touched_down = not self._first_step and t - self.dt < self._t_touchdown <= t + 1e-9
        released[0] = touched_down and held[1 - self.stance, 0] < 0.5
        for k in np.flatnonzero(released):
            window = slice(k, min(self.horizon, k + self.swap_rate_window))
            limits[window] = np.minimum(limits[window], self.swap_rate_drop)
        if self.swap_window_behind:  # the windows of the swaps this solve has passed (remembered: state)
            behind = [b for b in self._swap_boundaries if t - self.swap_rate_window * self.dt - 1e-9 < b <= t + 1e-9]
            for b in behind:
                for k in range(1, self.horizon):
                    if t + k * self.dt - b <= (self.swap_rate_window - 1) * self.dt + 1e-9:
                        limits[k] = min(limits[k], self.swap_rate_drop)
            if released[0]:  # a touchdown just observed: its swap pair is behind the solve, at t
                behind.append(t)
            if released[1]:  # the plan's returned input begins this swap: remember its boundary
                behind.append(t + self.dt)
            self._swap_boundaries = tuple(behind)
        limits[0] = self.rate_drop_limit()  # bounds no pair (the first pair's is stage 1's)
        return limits

    def _input_change_rows(self, w_previous, w, par):
        """With ``held_rate_drop`` or ``start_rate_drop`` (:meth:`rate_drop_limit`): for each foot held over
        interval k, its leg's rate drops by at most the limit from interval k-1 to k, L_dot_i,k-1 - L_dot_i,k <=
        limit (the bound a parameter of the NLP). A row that does not apply (the foot in the air) is a constant
        strictly inside its bound."""
        if not self.limits_rate_drops:
            return []
        held, limit = par[self.SCHEDULE_ROWS], par[self._rate_drop_row]
        return [(held[i] * (w_previous[2 + i] - w[2 + i] - limit) - (1 - held[i]), -math.inf, 0.0) for i in range(2)]

    def _input_change_cost(self, w_previous, w, par):
        """w_a sum_i c_i |leg_acceleration_i|^2 (the weight a parameter of the NLP, so every w_a > 0 shares one
        compiled NLP), c_i the contact flag of foot i over interval k with the scheduled contact (1 for both
        legs with the soft one); None with w_a = 0. The plant's contact damper turns a jump of a loaded leg's
        rate at an interval boundary into a jump of its foot's force (a held foot in the plan, unloaded at
        once in the plant): this term makes a stance leg's rate change smoothly. The swing leg is left free.
        (With both legs in the term, or with the held legs from the start, w_a >= 0.01 made the robot
        fall in its first step at 0.4 m/s; it acts from the first touchdown on, :meth:`_parameters`.)"""
        if self.w_a == 0.0:
            return None
        a = leg_acceleration(w_previous, w, self.dt)
        held = par[self.SCHEDULE_ROWS] if self.contact == "scheduled" else (1.0, 1.0)
        return par[self._leg_acceleration_row] * (held[0] * a[0] ** 2 + held[1] * a[1] ** 2)

    SCHEDULE_ROWS = slice(12, 14)
    LANDING_ROWS = slice(14, 16)
    CLEARANCE_ROWS = slice(16, 18)

    def _stage_dynamics(self, x, w, par, leg_acceleration=None):
        if self.contact == "soft":
            return super()._stage_dynamics(x, w, par, leg_acceleration)
        return scheduled_dynamics(self.predictor, self.baumgarte_rate)(x, w, par[self.SCHEDULE_ROWS],
                                                                       _rate_change(leg_acceleration))[0]

    def _state_cost(self, x, par):
        w_q, w_l, w_v, w_t = par[5], par[6], par[7], par[8]
        v_hip = self._hip_velocity(x)
        cost = (w_q * ((x[2] - par[0]) ** 2 + (x[3] - par[1]) ** 2)
                + w_l * ((x[10] - par[2]) ** 2 + (x[11] - par[3]) ** 2)
                + w_v * (v_hip[0] - par[4]) ** 2 + w_t * (x[4] - par[11]) ** 2)
        if self.contact == "scheduled" and self.w_land > 0.0:  # the soft landing: the landing foot's height^2
            points = casadi_points(self.predictor)(x)
            landing = par[self.LANDING_ROWS]
            cost = cost + self.w_land * sum(landing[i] * points[row, 1] ** 2 for i, row in enumerate(FEET))
        return cost

    def _input_cost(self, w, par):
        return par[9] * (w[0] ** 2 + w[1] ** 2) + par[10] * (w[2] ** 2 + w[3] ** 2)

    def _state_bounds(self):
        return super()._state_bounds() + [(i, -1.2, 1.2) for i in (2, 3, 4)]

    def _path_constraints(self, x_next, w, par, leg_acceleration=None):
        if self.contact == "scheduled":
            return self._scheduled_rows(x_next, w, par, leg_acceleration)
        normal, leg, tangential = casadi_support_forces(self.predictor, self.smooth_eps)(x_next, w)
        rows = []
        if self.plan_mu is not None:  # the plan's forces inside the cone |f_x| <= plan_mu f_z, per foot
            for i in range(2):
                rows += [(row, -math.inf, 0.0) for row in friction_cone_rows(tangential[i], normal[i], self.plan_mu,
                                                                        self.predictor.friction_smoothing)]
        if self.actuator is not None:
            limit = self.actuator.force_limit
            rows += [(leg[0], -limit, limit), (leg[1], -limit, limit)]
        if self.no_flight:
            rows.append((normal[0] + normal[1], FOOT_DOWN_FRACTION * self.predictor.weight, math.inf))
        return rows

    def _scheduled_rows(self, x_next, w, par, leg_acceleration=None):
        """The rows of the scheduled predictor (:mod:`bipedlab.controllers.scheduled_contact`) at the end of
        a stage. A held foot: the ground pushes (f_z >= 0), inside the plan's cone |f_x| <= plan_mu f_z
        (:func:`~bipedlab.continuous.contact.friction_cone_rows`); a foot in the air: its height at least
        ``swing_clearance`` above the ground in mid-swing (the sin(pi phase) profile of the reference's
        retraction, 0 at its ends) and at the ground (within LANDING_HEIGHT) on its landing interval; every
        foot: its leg force within the actuator's limit; and the no-flight rule: the normal forces sum to at
        least FOOT_DOWN_FRACTION of the weight. Each row of a foot is selected by its flags: where it does
        not apply it is a constant that satisfies its bounds strictly (a row identically at its bound would
        be degenerate for an interior-point solver)."""
        _, forces, leg, heights, velocities = scheduled_dynamics(self.predictor, self.baumgarte_rate)(
            x_next, w, par[self.SCHEDULE_ROWS], _rate_change(leg_acceleration))
        held, landing = par[self.SCHEDULE_ROWS], par[self.LANDING_ROWS]
        down = FOOT_DOWN_FRACTION * self.predictor.weight
        clearance = par[self.CLEARANCE_ROWS]
        rows = []
        for i in range(2):
            f_x, f_z = forces[i, 0], forces[i, 1]
            rows.append((held[i] * (f_z - down) + (1 - held[i]), 0.0, math.inf))
            if self.plan_mu is not None:
                for row in friction_cone_rows(f_x, f_z, self.plan_mu, HELD_CONE_SMOOTHING):
                    rows.append((held[i] * row - (1 - held[i]), -math.inf, 0.0))
            rows.append(((1 - held[i]) * (heights[i] - clearance[i]) + held[i], 0.0, math.inf))
            rows.append((landing[i] * (heights[i] - self.landing_height) - (1 - landing[i]), -math.inf, 0.0))
            if self.landing_speed is not None:  # the landing foot's downward speed at most landing_speed
                rows.append((landing[i] * (velocities[i, 1] + self.landing_speed) + (1 - landing[i]), 0.0, math.inf))
            if self.landing_descent is not None:  # still descending: -v_z >= landing_descent
                rows.append((landing[i] * (velocities[i, 1] + self.landing_descent) - (1 - landing[i]), -math.inf, 0.0))
            if self.landing_slide is not None:  # |v_x| <= landing_slide: a foot that lands sliding slips
                rows.append((landing[i] * (velocities[i, 0] - self.landing_slide) - (1 - landing[i]), -math.inf, 0.0))
                rows.append((landing[i] * (-velocities[i, 0] - self.landing_slide) - (1 - landing[i]), -math.inf, 0.0))
            if self.actuator is not None:
                rows.append((leg[i], -self.actuator.force_limit, self.actuator.force_limit))
        return rows

    def observe(self, t, x_samples, forces):
        """Reset the clock and swap the labels when the swing foot touches down ahead of the stance foot; with
        ``stance_admittance``, note which feet the last sample loads (the legs' load cells:
        :attr:`leg_force_command` admits only those)."""
        weight = self.plant_params.weight
        if self.stance_admittance is not None:
            self._loaded = loaded_feet(np.asarray(forces, dtype=float)[-1], self.plant_params)
        n = len(x_samples)
        # the feet of all the interval's samples in one call (a call per sample was most of observe's time)
        feet_now = feet_of_samples(x_samples, self.plant_params).tolist()
        normal = np.asarray(forces, dtype=float)[:, :, 1].tolist()
        for j in range(n):
            swing = 1 - self.stance
            feet = feet_now[j]
            event = foot_event(self._lifted[swing], feet[swing][1], normal[j][swing], weight)
            self._lifted[swing] = event.lifted
            if event.touchdown and feet[swing][0] > feet[self.stance][0]:
                self.stance = swing
                self._lifted = [False, False]
                self._t_touchdown = t - self.dt + self.dt * (j + 1) / n
                self._first_step = False
                # the plan's clock and impact were not this touchdown's: no prediction for a while
                self._prediction, self._unpredicted = None, UNPREDICTED_AFTER_TOUCHDOWN - 1

    def default_x0(self) -> np.ndarray:
        return standing_state(self.plant_params, q_legs=self.step_angle)


@dataclass(frozen=True)
class DeadlineStats:
    """The solve times of a run against its deadline ``deadline`` = dt [s]: ``median``, ``p90``, ``p99`` [s],
    ``misses`` (solves that took longer than dt: with the delay modelled, their input would be late),
    ``unconverged_applied`` (solves whose input the plant received although the solver had not converged),
    ``solves``, and ``stopped``: solves the controller's ``solve_deadline`` stopped (:attr:`SolveResult.stopped`;
    they count as unconverged)."""

    deadline: float
    median: float
    p90: float
    p99: float
    misses: int
    unconverged_applied: int
    solves: int
    stopped: int = 0

    @classmethod
    def of(cls, solve_times, converged_applied, deadline: float, stopped=()) -> "DeadlineStats":
        times = np.asarray(solve_times, dtype=float)
        if len(times) == 0:
            return cls(deadline, float("nan"), float("nan"), float("nan"), 0, 0, 0)
        return cls(deadline, float(np.median(times)), float(np.percentile(times, 90)),
                   float(np.percentile(times, 99)), int(np.sum(times > deadline)),
                   int(np.sum(~np.asarray(converged_applied, dtype=bool))), len(times),
                   int(np.sum(np.asarray(stopped, dtype=bool))))


@dataclass(frozen=True)
class CostOfTransport:
    """Energy per weight and distance of a run, E / (m g d), dimensionless; E = integral of |P| (the
    convention of :mod:`bipedlab.analysis.energetics`). ``hip``: the two hip motors, P_i = u_i (B^T q_dot)_i;
    ``leg``: the two leg actuators, P_i = F_leg,i L_dot_i (:mod:`bipedlab.continuous.actuator`); ``total``
    their sum; ``distance`` d [m] the hip's advance (inf CoTs when it did not advance)."""

    hip: float
    leg: float
    distance: float

    @property
    def total(self) -> float:
        return self.hip + self.leg


@dataclass(frozen=True)
class ClosedLoopResult:
    """A closed-loop run of an NMPC on the plant (continuous model, report contact law, CVODES).

    ``t`` [s], ``x`` (n, 12) and ``w`` (n, 4) are the plant samples (every ``dt / samples``) and the input
    held over the interval ending at each sample; ``forces`` (n, 2, 2) the ground forces [N].
    ``touchdowns``: :class:`bipedlab.continuous.touchdown.Touchdown` (time [s], foot index 0/1, foot x [m])
    in order; ``steps``: the touchdowns of the other
    foot ahead of the previous touchdown (forward steps); ``fell``: the fall rule fired; ``solve_times`` [s],
    ``iterations``, ``converged``: per solve. Two real-time figures: ``wall_clock_factor``, simulated time /
    wall time of the whole :func:`closed_loop` call from entry to return (building the solver and the plant
    integrator included: what a student waits for), and ``loop_factor``, simulated time / wall time of the
    control loop alone (solves, plant, bookkeeping; the one-time set-up excluded); ``setup_seconds`` is that
    set-up (the controller's build and the plant's integrator) [s]. ``flight_fraction``: fraction of
    samples where no foot carries 5 % of the weight (:func:`bipedlab.continuous.touchdown.flight_samples`); ``mean_speed`` [m/s]: hip advance / duration; ``saturation``: fraction of
    solves with a torque at its limit. ``status`` (one of :data:`CLOSED_LOOP_STATUSES`) says how the run
    ended and ``message`` in words: "completed", "fell", "integrator failed" (CVODES's reason and the state;
    the samples stop before the failed interval) or
    "wall budget"; "slipped" when the run completed but a foot slipped (the slip rule,
    :func:`bipedlab.continuous.plant.slip_time`; a slip does not end the run).

    ``slipped`` / ``slip_time`` [s]: the slip rule fired (and when); ``leg_forces`` (n, 2) [N] the leg
    actuators' forces (:func:`bipedlab.continuous.actuator.leg_forces`); ``peak_leg_force`` [N] the largest
    |F_leg|; ``peak_friction_ratio`` the largest |f_x| / f_z over the samples where the foot is loaded (at
    least 5 % of the weight); ``deadline`` (:class:`DeadlineStats`); ``cost_of_transport``
    (:class:`CostOfTransport`); ``delay``: the computation delay was modelled.

    ``snapshots``: the :class:`~bipedlab.controllers.loop_options.ClosedLoopStart` taken at the requested
    ``snapshot_times`` that the run reached, in time order; ``sensor_noise``: the noise the controller saw
    (None: the true state). A run resumed from a start has ``t[0]`` = its start time; its speed and real-time
    factors are over its own duration ``t[-1] - t[0]``. ``solve_cpu_times`` [s]: per solve, the CPU time of
    the solving thread (:attr:`SolveResult.cpu_seconds`), beside the wall times ``solve_times``.
    ``estimator``: the :class:`~bipedlab.controllers.estimation.StateEstimator` between the noise and the
    controller (None: the reading went to the controller); ``estimation``
    (:class:`~bipedlab.controllers.estimation.EstimationRecord`, with sensor noise): per solve the true
    state, the reading and what the controller was given.
    """

    t: np.ndarray
    x: np.ndarray
    w: np.ndarray
    forces: np.ndarray
    touchdowns: list
    steps: int
    fell: bool
    fall_time: float | None
    solve_times: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray
    wall_clock_factor: float
    loop_factor: float
    setup_seconds: float
    flight_fraction: float
    mean_speed: float
    saturation: float
    params: ContinuousParams = field(repr=False)
    status: str = "completed"
    message: str = "completed"
    slipped: bool = False
    slip_time: float | None = None
    leg_forces: np.ndarray | None = field(default=None, repr=False)
    peak_leg_force: float = float("nan")
    peak_friction_ratio: float = float("nan")
    deadline: DeadlineStats | None = None
    cost_of_transport: CostOfTransport | None = None
    delay: bool = False
    snapshots: tuple = field(default=(), repr=False)
    sensor_noise: SensorNoise | None = None
    solve_cpu_times: np.ndarray | None = field(default=None, repr=False)
    estimator: StateEstimator | None = None
    estimation: EstimationRecord | None = field(default=None, repr=False)

    @property
    def convergence_rate(self) -> float:
        return float(np.mean(self.converged)) if len(self.converged) else float("nan")

    def points(self) -> dict[str, np.ndarray]:
        return ContinuousSolution(self.t, self.x, self.w, self.params).points()


def hip_push(x, impulse: float, params: ContinuousParams | None = None) -> np.ndarray:
    """The state right after a horizontal impulse ``impulse`` [N s] at the hip: dq += M^-1 J_hip^T [P, 0]."""
    p = continuous_params(params)
    x = full_state(x, p).copy()
    impulse = real_number(impulse, "impulse", low=-MAX_IMPULSE, high=MAX_IMPULSE, unit="N s")
    J = point_jacobian("hip", x[:5], p, x[10:12])
    x[5:10] += np.linalg.solve(mass_matrix(x[:5], p), J.T @ np.array([impulse, 0.0]))
    return x


def closed_loop(controller: CollocationNMPC, duration: float, x0=None, samples: int = 10,
                progress: bool = False, push: tuple[float, float] | None = None,
                wall_budget: float = DEFAULT_WALL_BUDGET, plan_first: bool = False,
                sensor_noise: SensorNoise | None = None, start: ClosedLoopStart | None = None,
                snapshot_times=None, estimator: StateEstimator | None = None) -> ClosedLoopResult:
    """Run ``controller`` (a :class:`ReportNMPC` or :class:`WalkingNMPC`) on the plant for ``duration`` [s].

    The plant is the continuous model with the report's contact law (``controller.plant_params``), integrated
    by CVODES over each ``controller.dt`` with the input held; ``samples`` plant samples per interval.
    ``x0`` defaults to the formulation's documented start (``controller.default_x0()``). Stops early at a fall.
    ``push = (time [s], impulse [N s])`` applies a horizontal impulse at the hip (:func:`hip_push`) at the
    first interval boundary at or after ``time``.

    ``plan_first`` (default False: the controllers start cold, as the report's did): before t = 0 the controller solves its first plan to convergence while the robot stands
    (:meth:`CollocationNMPC.plan_before_start`); that time is not in the solve statistics.

    Budgets: the samples must fit in memory, and the loop stops after ``wall_budget`` seconds of wall time
    (status "wall budget"); a CVODES failure of the plant ends it with status "integrator failed".

    ``sensor_noise`` (:class:`~bipedlab.controllers.loop_options.SensorNoise`): every solve sees the plant
    state plus a seeded Gaussian draw, or with ``model="stance kinematics"`` the angles, rates and lengths so
    drawn and the body's position and velocity derived from them through the loaded foot
    (:meth:`~bipedlab.controllers.loop_options.SensorNoise.seen_state`; the plant, the touchdowns the gait
    clock hears and the result's samples are the true state). ``start`` (:class:`~bipedlab.controllers.loop_options.ClosedLoopStart`, instead of
    ``x0``): resume at its time, plant state and controller state (no reset), for ``duration`` more seconds;
    a push at ``start.t`` acts at once. ``snapshot_times`` [s]: take a ClosedLoopStart at the first interval
    boundary at or after each time (before that boundary's push and solve): ``result.snapshots``.
    ``estimator`` (:class:`~bipedlab.controllers.estimation.StateEstimator`, only with ``sensor_noise``, else
    a ValueError): each solve is given its estimate from the reading and :meth:`CollocationNMPC.predicted_state`.
    A controller with ``stance_admittance`` (:class:`WalkingNMPC`) gets a plant whose standing legs take its
    :attr:`WalkingNMPC.leg_force_command` with each input (the result's leg rates are the ones they ran at).
    """
    entered = time.perf_counter()  # the wall-clock factor counts everything from here to the return
    instance(controller, "controller", (ReportNMPC, WalkingNMPC))
    plan_first = boolean(plan_first, "plan_first")
    duration = real_number(duration, "duration", above=0.0, unit="s")
    samples = positive_int(samples, "samples (plant samples per interval)", high=MAX_SAMPLES_PER_INTERVAL)
    progress = boolean(progress, "progress")
    wall_budget = real_number(wall_budget, "wall_budget", above=0.0, unit="s")
    if push is not None:
        if isinstance(push, (str, bytes)) or not hasattr(push, "__len__") or len(push) != 2:
            raise TypeError(f"push must be None or a pair (time [s], impulse [N s]), got {push!r}")
        push = (real_number(push[0], "push[0] (time)", low=0.0, unit="s"),
                real_number(push[1], "push[1] (impulse)", low=-MAX_IMPULSE, high=MAX_IMPULSE, unit="N s"))
    if sensor_noise is not None:
        instance(sensor_noise, "sensor_noise (a SensorNoise, or None)", SensorNoise)
    if estimator is not None:
        instance(estimator, "estimator (a StateEstimator, or None)", StateEstimator)
        if sensor_noise is None:  # (not a no-op: it would blend the true state with the plan's prediction)
            raise ValueError("estimator filters the readings of sensor_noise: give sensor_noise too, or no estimator")
    first_interval = 0
    if start is not None:
        instance(start, "start (a ClosedLoopStart, or None)", ClosedLoopStart)
        if x0 is not None or plan_first:
            raise ValueError("start resumes a run from its own state: give start or x0 / plan_first, not both")
        first_interval = int(round(start.t / controller.dt))
        if abs(first_interval * controller.dt - start.t) > 1e-9:
            raise ValueError(f"start.t must be an interval boundary, a multiple of controller.dt = {controller.dt} s, "
                             f"got {start.t}")
    t_first = first_interval * controller.dt  # every boundary is (first_interval + i) dt: the grid of the run resumed
    snapshot_times = [] if snapshot_times is None else sorted(real_sequence(
        snapshot_times, "snapshot_times", min_size=0, max_size=MAX_SNAPSHOTS, low=t_first, unit="s"))
    p = controller.plant_params
    n = int(round(duration / controller.dt))
    if n < 1:
        raise ValueError(f"duration must be at least one controller.dt ({controller.dt} s), got {duration}")
    memory_budget(n * samples, SAMPLE_BYTES + 4 * 8, f"closed_loop of duration {duration:g} s with {samples} "
                                                      f"samples per interval ({n * samples} samples)")
    if start is not None:
        x = start.x.copy()
        controller.restore(start.controller_state)
    else:
        x = controller.default_x0() if x0 is None else full_state(x0, p, "x0")
        check_start(x, p)
        controller.reset()
    set_up = time.perf_counter()
    controller.build()  # one-time set-up, not counted in the loop factor: the solver, the plant
    if plan_first:  # the robot stands at rest until its first plan has converged (no deadline before t = 0)
        controller.plan_before_start(0.0, x)
    admittance = getattr(controller, "stance_admittance", None)
    plant = Plant(p, interval=controller.dt, samples=samples, actuator=getattr(controller, "actuator", None),
                  leg_rate_hold=controller.leg_rate_hold, stance_admittance=admittance)
    responds = plant.leg_rate_hold != "zero"
    # the leg drives' rates at the start of the next interval: at rest, or the resumed run's
    start_rates = controller.ramp_start[2:4] if start is not None else np.zeros(2)
    # the ground forces of an interval's samples in one call (a Python call per sample cost ~10 % of the loop)
    interval_forces = casadi_ground_forces(p).map(samples)
    setup_seconds = time.perf_counter() - set_up
    ts, xs, ws, fs, rs = [t_first], [x.copy()], [np.zeros(NW)], [ground_forces(x, p)], [np.zeros(2)]
    solve_times, solve_cpu_times, iterations, converged, stopped = [], [], [], [], []
    fell, fall_time = False, None
    status, message = "completed", "completed"
    saturated = 0
    loop_started = time.perf_counter()  # (not `start`: that is the argument, a ClosedLoopStart)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=n, desc="closed loop")
    pushed = push is None
    applied_converged = []  # per solve whose input reached the plant: did it converge
    rate_limit = controller.leg_rate if controller.variable_legs else 0.0
    noise_rng = None if sensor_noise is None else sensor_noise.rng()
    snapshots, pending = [], 0
    truths, readings, givens = [], [], []  # per solve, with sensor noise (the EstimationRecord)
    for i in range(n):
        t0 = (first_interval + i) * controller.dt
        while pending < len(snapshot_times) and t0 >= snapshot_times[pending] - 1e-12:
            snapshots.append(ClosedLoopStart(t0, x.copy(), controller.state()))
            pending += 1
        if time.perf_counter() - loop_started > wall_budget:
            status, message = "wall budget", (f"stopped at t = {t0:.4g} s of {duration:g} s: the wall budget of "
                                              f"{wall_budget:g} s ran out")
            break
        if not pushed and t0 >= push[0] - 1e-12:
            x = hip_push(x, push[1], p)
            pushed = True
        if controller.delay:  # the input decided at t_{i-1} is due now; the solve decides the next one
            w = controller.committed_input
            leg_force = controller.leg_force_command if admittance is not None else None
            if converged:
                applied_converged.append(converged[-1])
        # the foot switch (the true forces at x, the last sample's) tells a leg odometry its anchor
        seen = x if noise_rng is None else sensor_noise.seen_state(x, noise_rng, fs[-1], start_rates, p)
        if noise_rng is not None:
            truths.append(x.copy())
            readings.append(seen)
            seen = seen if estimator is None else estimator.estimate(seen, controller.predicted_state())
            givens.append(seen)
        sol = controller.solve(t0, seen)
        solve_times.append(sol.seconds)
        solve_cpu_times.append(sol.cpu_seconds)
        iterations.append(sol.iterations)
        converged.append(sol.converged)
        stopped.append(sol.stopped)
        saturated += bool(np.any(np.abs(sol.w[:2]) >= p.biped.torque_limit - 1e-6))
        if not controller.delay:
            w = sol.w.copy()
            leg_force = controller.leg_force_command if admittance is not None else None
            applied_converged.append(sol.converged)
        w = w.copy()
        w[:2] = np.clip(w[:2], -p.biped.torque_limit, p.biped.torque_limit)
        w[2:] = np.clip(w[2:], -rate_limit, rate_limit)  # the actuator's rate limit
        if controller.variable_legs:  # keep the plant's leg lengths inside their bounds
            b = p.biped
            lo = controller.r_red * np.array([b.l1, b.l2])
            hi = np.array([b.l1, b.l2])
            w[2:] = np.clip(w[2:], (lo - x[10:12]) / controller.dt, (hi - x[10:12]) / controller.dt)
            if responds:  # (the set-point's bound; the drive's response reaches it within the interval)
                w[2:] = np.clip(w[2:], -rate_limit, rate_limit)
        try:
            seg = plant.step(x, w, start_rates, leg_force=leg_force)
        except IntegratorFailed as exc:
            status, message = "integrator failed", f"at t = {t0:.4g} s, {exc}"
            break
        # the drives' rates, or a yielding leg's, or an admitted one's
        seg_rates = plant.applied_leg_rates(seg, w, start_rates, leg_force=leg_force)
        start_rates = plant.end_rates(w, start_rates) if responds else w[2:4].copy()
        seg_inputs = np.vstack((np.tile(w[:2, None], (1, samples)), np.asarray(seg_rates, dtype=float).T))
        seg_f = np.asarray(interval_forces(seg.T, seg_inputs)).reshape(2, samples, 2)
        seg_f = seg_f.transpose(1, 0, 2)  # (samples, foot, [f_x, f_z]), as ground_forces gives one sample
        seg_t = t0 + controller.dt * np.arange(1, samples + 1) / samples
        controller.observe(t0 + controller.dt, seg, seg_f)
        ts.extend(seg_t)
        xs.extend(seg)
        ws.extend([w] * samples)
        rs.extend(seg_rates)
        fs.extend(seg_f)
        x = seg[-1].copy()
        if bar is not None:
            bar.update(1)
        if not np.all(np.isfinite(x)) or has_fallen(x, p):
            fell, fall_time = True, float(seg_t[-1])
            status, message = "fell", f"fell at t = {fall_time:.4g} s"
            break
    wall = time.perf_counter() - loop_started
    if bar is not None:
        bar.close()
    t = np.array(ts)
    X = np.array(xs)
    F = np.array(fs)
    Wa = np.array(ws)
    footfalls = detect_touchdowns(t, X, F, p)
    hip0 = forward_kinematics(X[0, :5], p).hip[0]
    hip1 = forward_kinematics(X[-1, :5], p).hip[0]
    rates = np.array(rs)  # the leg rates the plant integrated (a yielding leg's below its command)
    Wa = np.hstack((Wa[:, :2], rates))  # the inputs as the plant applied them
    slipped_at = slip_time(t, X, Wa, F, p)
    if slipped_at is not None and status == "completed":
        status, message = "slipped", f"a foot slipped at t = {slipped_at:.4g} s"
    legs = leg_forces_of_samples(X, Wa[:, 2:4], p)
    cone = friction_cone_use(F, p)  # |f_x| / f_z where a foot is loaded (the 5 % rule), NaN elsewhere
    sample = np.diff(t, prepend=t[0])  # each sample's input is held over the interval ending at it
    hip_power = np.abs(Wa[:, :2] * (X[:, 5:10] @ INPUT_MATRIX)).sum(axis=1)
    leg_energy = float(np.sum(leg_power(legs, Wa[:, 2:4]).sum(axis=1) * sample))
    advance = hip1 - hip0
    elapsed = float(t[-1] - t[0])
    mgd = p.weight * advance
    cot = CostOfTransport(hip=float(np.sum(hip_power * sample) / mgd) if advance > 0 else float("inf"),
                          leg=leg_energy / mgd if advance > 0 else float("inf"), distance=float(advance))
    whole = time.perf_counter() - entered
    return ClosedLoopResult(
        t=t, x=X, w=np.array(ws), forces=F, touchdowns=footfalls.touchdowns, steps=footfalls.steps, fell=fell,
        fall_time=fall_time,
        solve_times=np.array(solve_times), iterations=np.array(iterations), converged=np.array(converged),
        wall_clock_factor=elapsed / whole, loop_factor=elapsed / wall if wall > 0 else float("inf"),
        setup_seconds=setup_seconds,
        flight_fraction=footfalls.flight_fraction,
        mean_speed=float(advance / elapsed) if elapsed > 0 else 0.0,
        saturation=saturated / max(len(solve_times), 1), params=p, status=status, message=message,
        slipped=slipped_at is not None, slip_time=slipped_at, leg_forces=legs,
        peak_leg_force=float(np.max(np.abs(legs))) if len(legs) else float("nan"),
        peak_friction_ratio=float(np.nanmax(cone.ratio)) if cone.loaded.any() else float("nan"),
        deadline=DeadlineStats.of(solve_times, applied_converged, controller.dt, stopped),
        cost_of_transport=cot, delay=controller.delay, snapshots=tuple(snapshots), sensor_noise=sensor_noise,
        solve_cpu_times=np.array(solve_cpu_times), estimator=estimator,
        estimation=None if sensor_noise is None else EstimationRecord(
            np.array(truths).reshape(-1, NX), np.array(readings).reshape(-1, NX), np.array(givens).reshape(-1, NX)))


def walking_defaults() -> dict:
    """WalkingNMPC's keyword defaults, read from its signature (the one place they are written): the robot."""
    import inspect

    return {name: par.default for name, par in inspect.signature(WalkingNMPC).parameters.items()}


def defaults_against(options: dict) -> dict:
    """The WalkingNMPC defaults that differ from ``options`` (an option set such as :data:`REAL_ROBOT`), among
    its keys: what the robot changes in it."""
    defaults = walking_defaults()
    unknown = sorted(set(options) - set(defaults))
    if unknown:
        raise ValueError(f"options holds names that are no WalkingNMPC option: {unknown}")
    return {k: defaults[k] for k, v in options.items() if defaults[k] != v}


def velocity_sweep(v_targets, duration: float, **controller_options) -> dict[float, ClosedLoopResult]:
    """Closed-loop runs of :class:`WalkingNMPC` from standing, one per velocity target [m/s] (the slider of
    notebook 07 shows them): ``{v_target: ClosedLoopResult}``. ``controller_options`` go to WalkingNMPC;
    the controllers share one compiled NLP (the target is a parameter of it)."""
    targets = real_sequence(v_targets, "v_targets", max_size=MAX_SWEEP, above=0.0, high=MAX_V_TARGET, unit="m/s")
    duration = real_number(duration, "duration", above=0.0, unit="s")
    return {v: closed_loop(WalkingNMPC(v_target=v, **controller_options), duration) for v in targets}
