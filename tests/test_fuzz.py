"""Fuzz suite (issue 12): every public entry point, driven by hypothesis with hostile input.

Arbitrary floats (NaN, +-inf, 1e+-300, negative, zero), wrong types and wrong shapes go into ``simulate``,
``simulate_many``, the controllers, ``BipedParams``, ``integrate``, ``stability_limit``,
``inverse_kinematics``, ``optimize_gait``, ``analyse``, ``animate`` and the CLI. Each call must end in one of

* a labelled result: a Solution / BatchResult whose status says what happened (and nothing non-finite hides
  behind "completed"), or a finite number / array where one is promised;
* a ValueError or TypeError whose message names the argument at fault,

within a time budget. The budget is enforced by running each call in a forked child process that is
killed when it overruns (``os.fork``: the child shares the parent's warm numba code, so a call costs a
few milliseconds). Anything else (another exception, a hang, a silent NaN) fails the test and shows the
input. Examples are bounded and derandomised (``derandomize=True``): CI runs the same inputs every time.

The simulate / simulate_many / controller tests exercise failures fixed by the redesign of the simulation
core (a budget on integrator steps, the num_steps memory limit, clearer messages in simulate_many and the
controllers); each failed before it.
"""
from __future__ import annotations

import math
import os
import pickle
import select
import signal
import traceback
from contextlib import contextmanager
from unittest import mock

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import HealthCheck, Phase, example, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import bipedlab  # noqa: E402
from bipedlab import (  # noqa: E402
    COURSE_DQ0,
    COURSE_Q0,
    BipedParams,
    GaitObjective,
    Solution,
    StopReason,
    VirtualConstraintPD,
    analyse,
    integrate,
    inverse_kinematics,
    optimize_gait,
    simulate,
    simulate_many,
    stability_limit,
)
from bipedlab.course.integrators import Oscillator  # noqa: E402


CALL_BUDGET = 60.0  # [s] per call in the child process: a hang guard, generous for a loaded 2-core machine
LEAD_BUDGET = 60.0  # [s] for the calls that used to hang (the simulation budget now ends them)
MEMORY_HEADROOM = 2 << 30  # [bytes] a child may allocate beyond what the parent holds, then MemoryError


def fuzz_settings(n: int):
    """Bounded, reproducible, no shrinking (a failing example that hangs must not be re-run many times)."""
    return settings(
        max_examples=n, deadline=None, derandomize=True, database=None, report_multiple_bugs=False,
        phases=[Phase.explicit, Phase.generate],
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
    )


# ----------------------------------------------------------------------------------------- strategies

SPECIAL_FLOATS = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1e300, -1e300, 1e-300, -1e-300, 5e-324, -1.0, 1e-9]
WRONG_TYPES = [None, True, False, "abc", "1.0", b"1", [1.0], (1.0, 2.0), {}, 1j, object()]

floats = st.sampled_from(SPECIAL_FLOATS) | st.floats(allow_nan=True, allow_infinity=True)
wrong = st.sampled_from(WRONG_TYPES)
anything = floats | wrong | st.integers(-(10**20), 10**20)


def vectors(size: int):
    """A size-vector of hostile floats, sometimes of the wrong length or shape, or not a vector at all."""
    return (
        st.lists(floats, min_size=size, max_size=size)
        | st.lists(floats, min_size=0, max_size=size + 2)
        | st.lists(st.lists(floats, min_size=size, max_size=size), min_size=1, max_size=2)
        | wrong
    )


def near(values, spread=0.3):
    """Plausible vectors around ``values`` (most fuzz of a simulation should get past the input checks)."""
    return st.tuples(*[st.floats(v - spread, v + spread) for v in values]).map(list)


# ----------------------------------------------------------------------------------------- the harness

@contextmanager
def _alarm(seconds: float):
    def handler(signum, frame):
        raise TimeoutError(f"over the {seconds:g} s budget")

    old = signal.signal(signal.SIGALRM, handler)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def bounded(call, budget: float = CALL_BUDGET):
    """Run ``call()`` in a forked child, killed after ``budget`` seconds. Returns (kind, detail):

    ("ok", summary) when it returned (summary is what call returned, made small by call itself),
    ("error", (type name, message)) for a ValueError/TypeError, ("crash", traceback) for anything else,
    ("hang", "") when the budget ran out.
    """
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # child: never return into pytest
        try:
            os.close(read_end)
            _limit_memory()
            try:
                outcome = ("ok", call())
            except (ValueError, TypeError) as exc:
                outcome = ("error", (type(exc).__name__, str(exc)))
            except BaseException:  # noqa: BLE001 - exactly what the fuzz looks for
                outcome = ("crash", traceback.format_exc())
            try:
                data = pickle.dumps(outcome)
            except Exception:  # noqa: BLE001
                data = pickle.dumps(("ok", repr(outcome[1])[:200]) if outcome[0] == "ok" else ("crash", repr(outcome)))
            with os.fdopen(write_end, "wb") as pipe:
                pipe.write(data)
        finally:
            os._exit(0)
    os.close(write_end)
    chunks, deadline = [], _now() + budget
    with os.fdopen(read_end, "rb") as pipe:
        while True:
            remaining = deadline - _now()
            ready, _, _ = select.select([pipe], [], [], max(remaining, 0))
            if not ready:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                return ("hang", f"no answer within {budget:g} s")
            chunk = os.read(pipe.fileno(), 1 << 20)
            if not chunk:
                break
            chunks.append(chunk)
    os.waitpid(pid, 0)
    if not chunks:
        return ("crash", "the child died without an answer")
    return pickle.loads(b"".join(chunks))


def _limit_memory() -> None:
    """Cap the child's address space (an unbounded allocation becomes a MemoryError, not a swapped machine)."""
    import resource

    with open("/proc/self/status") as status:
        vm = next(int(line.split()[1]) * 1024 for line in status if line.startswith("VmSize:"))
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = vm + MEMORY_HEADROOM
    if hard != resource.RLIM_INFINITY:
        cap = min(cap, hard)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))


def _now() -> float:
    import time

    return time.monotonic()


def check(outcome, names, what=""):
    """A labelled result, or ValueError/TypeError naming one of ``names``; else fail with the detail."""
    kind, detail = outcome
    assert kind != "hang", f"{what}: hang ({detail})"
    assert kind != "crash", f"{what}: crashed with an unrelated exception:\n{detail}"
    if kind == "error":
        name, message = detail
        assert any(n in message for n in names), f"{what}: {name} does not name the argument: {message!r}"
    return outcome


def labelled_solution(solution) -> str:
    """Summary of a Solution; fails (AssertionError, a crash) if a non-finite value hides behind it."""
    assert isinstance(solution, Solution), type(solution)
    assert isinstance(solution.status, StopReason) and solution.message
    if solution.status is StopReason.COMPLETED:
        for name in ("t", "q", "dq", "u"):
            values = np.asarray(getattr(solution, name))
            assert np.all(np.isfinite(values)), f"'completed' with non-finite {name}"
    return solution.status.value


@pytest.fixture(scope="module", autouse=True)
def _warm_parent():
    """Load the compiled engine (numba's cache) once in this process, so no forked child pays for it."""
    bipedlab.default_walk(num_steps=1)
    simulate_many(num_steps=1, workers=1, metrics_only=True)
    optimize_gait(GaitObjective(num_steps=1), max_evaluations=2, progress=False)
    for function in MODEL_FUNCTIONS.values():  # the sympy lambdify caches, filled once here
        function(COURSE_Q0, COURSE_DQ0)


# ----------------------------------------------------------------------------------------- BipedParams

PARAM_FIELDS = ["m1", "m2", "m3", "l1", "l2", "l3", "g", "torque_limit"]


@fuzz_settings(150)
@given(field=st.sampled_from(PARAM_FIELDS), value=anything)
@example(field="m1", value=True)
@example(field="g", value=1e300)
@example(field="m3", value=1e-300)
def test_biped_params(field, value):
    # the rule of bipedlab.validation: TypeError exactly when the value is not a real number (a bool is
    # none), ValueError for a number that is non-finite or out of the field's range
    is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
    with _alarm(5):
        try:
            p = BipedParams(**{field: value})
        except TypeError as exc:
            assert not is_number, f"a number {value!r} raised TypeError: {exc}"
            assert f"BipedParams.{field} must be a real number in [" in str(exc)
        except ValueError as exc:
            assert is_number, f"a non-number {value!r} raised ValueError: {exc}"
            assert f"BipedParams.{field} must be a real number in [" in str(exc)
        else:
            number = getattr(p, field)
            assert type(number) is float and math.isfinite(number) and number > 0
            assert is_number and float(value) == number


# ----------------------------------------------------------------------------------------- integrators

OSC = Oscillator()
METHOD_NAMES = ["explicit_euler", "semi_implicit_euler", "rk4"]


@fuzz_settings(60)
@given(
    method=st.sampled_from(METHOD_NAMES) | anything,
    x0=st.just(list(OSC.x0)) | vectors(2),
    dt=st.sampled_from([0.1, 0.01]) | floats | wrong,
    t_end=st.sampled_from([1.0, 5.0]) | floats | wrong,
    t0=st.just(0.0) | floats,
)
@pytest.mark.slow
@example(method="rk4", x0=[-5.0, 0.0], dt=1e-12, t_end=5.0, t0=0.0)  # 7 TiB of states
@example(method="rk4", x0=[-5.0, 0.0], dt=1e6, t_end=5.0, t0=0.0)  # far past the limit: warns
def test_integrate(method, x0, dt, t_end, t0):
    def call():
        res = integrate(method, OSC.rhs, x0, dt, t_end, t0, max_steps=20_000)
        assert np.all(np.isfinite(res.x)) and res.t[-1] == float(t_end)
        return res.x.shape

    check(bounded(call, 10), ["method", "x0", "dt", "t_end", "t0", "steps", "non-finite", "diverged"],
          f"integrate({method!r}, x0={x0!r}, dt={dt!r}, t_end={t_end!r}, t0={t0!r})")


@fuzz_settings(80)
@given(
    method=st.sampled_from(METHOD_NAMES) | anything,
    problem=st.none() | floats | st.complex_numbers(allow_nan=True, allow_infinity=True) | wrong
    | st.lists(st.lists(floats, min_size=2, max_size=2), min_size=2, max_size=2),
    tol=st.just(1e-12) | floats | wrong,
    xtol=st.just(1e-14) | floats | wrong,
    min_dt=st.none() | floats,
    max_dt=st.none() | floats,
)
@pytest.mark.slow
@example(method="rk4", problem=None, tol=1e-12, xtol=0.0, min_dt=None, max_dt=None)  # looped forever
@example(method="rk4", problem=None, tol=1e-12, xtol=math.nan, min_dt=None, max_dt=None)
def test_stability_limit(method, problem, tol, xtol, min_dt, max_dt):
    def call():
        value = stability_limit(method, problem, tol=tol, xtol=xtol, min_dt=min_dt, max_dt=max_dt)
        assert isinstance(value, float) and (value >= 0) and not math.isnan(value)
        return value

    check(bounded(call, 10),
          ["method", "problem", "eigenvalue", "tol", "xtol", "min_dt", "max_dt", "A must", "second-order"],
          f"stability_limit({method!r}, {problem!r}, tol={tol!r}, xtol={xtol!r}, min_dt={min_dt!r}, "
          f"max_dt={max_dt!r})")


# ----------------------------------------------------------------------------------------- kinematics

@fuzz_settings(120)
@given(
    swing_foot=near([0.3, 0.0], 0.6) | vectors(2),
    hip=st.none() | near([0.15, 0.47], 0.2) | vectors(2),
    torso=st.sampled_from(["angle", "tip"]),
    torso_value=floats | vectors(2),
    tol=st.just(1e-9) | floats | wrong,
)
@pytest.mark.slow
@example(swing_foot=[0.3, 0.0], hip=None, torso="angle", torso_value=0.0, tol=math.nan)
def test_inverse_kinematics(swing_foot, hip, torso, torso_value, tol):
    kwargs = {"torso_angle": torso_value} if torso == "angle" else {"torso_tip": torso_value}

    def call():
        q = inverse_kinematics(swing_foot=swing_foot, hip=hip, tol=tol, **kwargs)
        assert q.shape == (3,) and np.all(np.isfinite(q))
        # the pose really puts the swing foot there (no wrong pose for a loose tol)
        pts = bipedlab.forward_kinematics(q)
        assert np.allclose(pts.swing_foot, np.asarray(swing_foot, float), atol=1e-6)
        return q.tolist()

    with _alarm(5):
        outcome = bounded(call, 10)
    check(outcome, ["swing_foot", "swing foot", "hip", "torso", "tol"],
          f"inverse_kinematics(swing_foot={swing_foot!r}, hip={hip!r}, {kwargs}, tol={tol!r})")


MODEL_FUNCTIONS = {
    "forward_kinematics": lambda q, dq: bipedlab.forward_kinematics(q).as_array(),
    "point_velocities": lambda q, dq: bipedlab.point_velocities(q, dq).as_array(),
    "point_jacobian": lambda q, dq: bipedlab.point_jacobian("swing_foot", q),
    "task_space_jacobian": lambda q, dq: bipedlab.task_space_jacobian(q),
    "mass_matrix": lambda q, dq: bipedlab.mass_matrix(q),
    "coriolis_matrix": lambda q, dq: bipedlab.coriolis_matrix(q, dq),
    "gravity_vector": lambda q, dq: bipedlab.gravity_vector(q),
    "forward_dynamics": lambda q, dq: bipedlab.forward_dynamics(q, dq, [1.0, -1.0]),
    "total_energy": lambda q, dq: bipedlab.total_energy(q, dq),
    "impact_map": lambda q, dq: np.concatenate(bipedlab.impact_map(q, dq)),
    "impulsive_impact": lambda q, dq: bipedlab.impulsive_impact(q, dq).dq_plus,
    "kinetic_energy_loss": lambda q, dq: bipedlab.kinetic_energy_loss(q, dq),
}


@pytest.mark.slow
@fuzz_settings(150)
@given(name=st.sampled_from(sorted(MODEL_FUNCTIONS)), q=vectors(3) | near(COURSE_Q0), dq=vectors(3) | near(COURSE_DQ0))
@example(name="kinetic_energy_loss", q=[1e300, 0.0, 0.0], dq=[1e300, 0.0, 0.0])  # returned NaN
@example(name="forward_dynamics", q=[1e300, 0.0, 0.0], dq=[1e300, 0.0, 0.0])  # returned +-inf
@example(name="forward_kinematics", q=[True, False, True], dq=[0.0, 0.0, 0.0])  # booleans became radians
@example(name="mass_matrix", q=["0.1", "0.2", "0.3"], dq=[0.0, 0.0, 0.0])  # strings became radians
def test_model_functions(name, q, dq):
    def call():
        value = np.asarray(MODEL_FUNCTIONS[name](q, dq), dtype=float)
        assert np.all(np.isfinite(value)), f"silent non-finite result {value}"
        return value.shape

    with _alarm(10):
        outcome = bounded(call, 10)
    check(outcome, ["q", "dq", "u", "overflow"], f"{name}({q!r}, {dq!r})")


# ----------------------------------------------------------------------------------------- controllers

GAIN_FIELDS = ["kp1", "kp2", "kd1", "kd2", "alpha", "torque_limit"]


@fuzz_settings(40)
@given(field=st.sampled_from(GAIN_FIELDS), value=anything)
@example(field="kp1", value="abc")
@example(field="kp1", value=None)
def test_controller_fields(field, value):
    def call():
        c = VirtualConstraintPD(**{field: value})
        number = getattr(c, field)
        assert math.isfinite(number) and not isinstance(value, (bool, str))
        return number

    check(bounded(call, LEAD_BUDGET), [f"VirtualConstraintPD.{field}"], f"VirtualConstraintPD({field}={value!r})")


@fuzz_settings(40)
@given(q=vectors(3), dq=vectors(3))
def test_controller_call(q, dq):
    def call():
        u = VirtualConstraintPD()(q, dq)
        u = np.asarray(u)
        assert u.shape == (2,) and np.all(np.isfinite(u)), u
        return u.tolist()

    check(bounded(call, LEAD_BUDGET), ["q", "dq"], f"VirtualConstraintPD()({q!r}, {dq!r})")


# ----------------------------------------------------------------------------------------- simulate

SIM_NAMES = ["q0", "dq0", "num_steps", "controller", "params", "engine", "budget", "memory"]


@fuzz_settings(40)
@given(q0=vectors(3), dq0=vectors(3), num_steps=st.sampled_from([1, 2]) | anything)
def test_simulate_wrong_input(q0, dq0, num_steps):
    check(bounded(lambda: labelled_solution(simulate(q0, dq0, VirtualConstraintPD(), num_steps))), SIM_NAMES,
          f"simulate({q0!r}, {dq0!r}, num_steps={num_steps!r})")


@fuzz_settings(12)
@given(
    q0=near(COURSE_Q0, 0.4),
    dq0=st.lists(floats, min_size=3, max_size=3) | near(COURSE_DQ0, 5.0),
    engine=st.sampled_from(["compiled", "scipy"]),
)
@example(q0=list(COURSE_Q0), dq0=[0.0, 0.0, 1e300], engine="compiled")  # ZeroDivisionError in the engine
@example(q0=[0.35, -0.1, 0.0], dq0=list(COURSE_DQ0), engine="compiled")  # swing foot 2.8 cm under ground
@example(q0=list(COURSE_Q0), dq0=[0.0, 1e10, 8.0], engine="scipy")  # reported "completed"
def test_simulate_hostile_states(q0, dq0, engine):
    def call():
        return labelled_solution(simulate(q0, dq0, VirtualConstraintPD(), 3, engine=engine))

    check(bounded(call, LEAD_BUDGET), SIM_NAMES, f"simulate({q0!r}, {dq0!r}, engine={engine!r})")


@fuzz_settings(8)
@given(field=st.sampled_from(PARAM_FIELDS[:7]), scale=st.sampled_from([0.01, 0.1, 10.0, 100.0]),
       engine=st.sampled_from(["compiled", "scipy"]))
@example(field="m3", scale=0.01 / 17.0, engine="compiled")  # the lightest torso: stiff
def test_simulate_extreme_params(field, scale, engine):
    default = getattr(BipedParams(), field)
    low, high = {"g": (0.1, 100.0)}.get(field, (0.01, 1000.0 if field.startswith("m") else 10.0))
    params = BipedParams(**{field: min(max(default * scale, low), high)})

    def call():
        return labelled_solution(simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 3, params, engine=engine))

    check(bounded(call), SIM_NAMES, f"simulate(..., params={params}, engine={engine!r})")


@pytest.mark.slow
@fuzz_settings(2)
@given(engine=st.sampled_from(["compiled", "scipy"]))
def test_simulate_stiff_but_valid_params(engine):
    # the lightest, shortest torso the ranges allow: valid, and so stiff under the course gains that the run
    # takes minutes without a budget on integrator steps
    params = BipedParams(m3=0.01, l3=0.01)

    def call():
        return labelled_solution(simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 3, params, engine=engine))

    check(bounded(call, LEAD_BUDGET), SIM_NAMES, f"simulate(..., params={params}, engine={engine!r})")


@fuzz_settings(3)
@given(num_steps=st.sampled_from([10**6, 2**63, 10**9]))
def test_simulate_huge_num_steps(num_steps):
    check(bounded(lambda: labelled_solution(simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), num_steps)),
                  LEAD_BUDGET),
          ["num_steps"], f"simulate(num_steps={num_steps})")


@fuzz_settings(20)
@given(
    q0s=st.none() | st.sampled_from([np.empty((0, 3)), np.zeros((2, 2)), np.full((2, 3), np.nan)])
    | st.lists(near(COURSE_Q0, 0.2), min_size=1, max_size=3) | wrong,
    controllers=st.none() | st.just(VirtualConstraintPD()) | wrong
    | st.lists(st.just(VirtualConstraintPD()), min_size=1, max_size=3),
    workers=st.none() | st.sampled_from([1, 2, 0, -1, 2.5, "two", True]),
)
@example(q0s=np.empty((0, 3)), controllers=None, workers=None)  # said "(each must be 1 or 1)"
@example(q0s=None, controllers=None, workers="two")
@example(q0s=None, controllers=None, workers=2.5)  # became 2
def test_simulate_many(q0s, controllers, workers):
    def call():
        result = simulate_many(q0s, None, controllers, 2, workers=workers, metrics_only=True)
        assert all(isinstance(s, StopReason) for s in result.statuses)
        return [s.value for s in result.statuses]

    check(bounded(call, LEAD_BUDGET), ["q0s", "dq0s", "controllers", "workers", "num_steps", "params", "initial state",
                          "no simulations"],
          f"simulate_many({q0s!r}, controllers={controllers!r}, workers={workers!r})")


@fuzz_settings(6)
@given(returned=st.sampled_from([["a", "b"], "ab", [1.0], None, [np.nan, 0.0], [1e300, 1e300]]))
def test_a_controller_that_returns_garbage(returned):
    def call():
        return labelled_solution(simulate(COURSE_Q0, COURSE_DQ0, lambda q, dq: returned, 1))

    check(bounded(call, LEAD_BUDGET), ["controller"], f"simulate with a controller returning {returned!r}")


# ----------------------------------------------------------------------------------------- analyse

@fuzz_settings(20)
@given(thing=anything | st.just(np.zeros(3)))
def test_analyse_refuses_non_solutions(thing):
    check(bounded(lambda: analyse(thing).status.value, 10), ["Solution", "solution"], f"analyse({thing!r})")


@fuzz_settings(8)
@given(q0=near(COURSE_Q0, 0.2), dq0=near(COURSE_DQ0, 2.0))
def test_analyse_of_any_run_is_labelled(q0, dq0):
    def call():
        try:
            solution = simulate(q0, dq0, VirtualConstraintPD(), 1)
        except ValueError:
            return "refused"  # e.g. a start that has already fallen
        metrics = analyse(solution)
        assert isinstance(metrics.status, StopReason)
        if metrics.status is StopReason.COMPLETED:
            assert math.isfinite(metrics.mean_velocity) and math.isfinite(metrics.effort)
        return metrics.status.value

    check(bounded(call), SIM_NAMES, f"analyse(simulate({q0!r}, {dq0!r}))")


# ----------------------------------------------------------------------------------------- optimize

@fuzz_settings(30)
@given(
    method=st.sampled_from(["nelder-mead", "differential-evolution"]) | anything,
    x0=st.none() | st.lists(floats, min_size=11, max_size=11) | vectors(11),
    max_evaluations=st.just(3) | anything,
    workers=st.just(1) | anything,
    free=st.none() | st.just([]) | st.lists(st.sampled_from(["kp1", "alpha", "nope", 3]), max_size=2) | wrong,
)
@example(method=None, x0=None, max_evaluations=3, workers=1, free=None)
@example(method="nelder-mead", x0=[math.nan] * 11, max_evaluations=3, workers=1, free=None)
@example(method="nelder-mead", x0=None, max_evaluations=2.7, workers=1, free=None)
@example(method="nelder-mead", x0=None, max_evaluations=3, workers=2.5, free=None)
@example(method="nelder-mead", x0=None, max_evaluations=3, workers=1, free=[])
def test_optimize_gait(method, x0, max_evaluations, workers, free):
    def call():
        result = optimize_gait(GaitObjective(num_steps=1), method, x0, free=free,
                               max_evaluations=max_evaluations, workers=workers, progress=False, popsize=1)
        assert math.isfinite(result.best_value) and np.all(np.isfinite(result.x))
        assert result.stop_reason in ("converged", "budget exhausted")
        return result.best_value

    check(bounded(call), ["method", "x0", "max_evaluations", "workers", "free", "objective", "GaitParameters"],
          f"optimize_gait({method!r}, x0={x0!r}, max_evaluations={max_evaluations!r}, workers={workers!r}, "
          f"free={free!r})")


@fuzz_settings(60)
@given(field=st.sampled_from(["w1", "w2", "w3", "target_velocity", "num_steps", "penalty", "on_ground"]),
       value=anything)
@example(field="num_steps", value=0)
@example(field="target_velocity", value=math.nan)
def test_gait_objective(field, value):
    with _alarm(5):
        try:
            GaitObjective(**{field: value})
        except (ValueError, TypeError) as exc:
            assert f"GaitObjective.{field}" in str(exc)


@fuzz_settings(10)
@given(i=st.integers(0, 10), low=floats, high=floats)
@example(i=7, low=0.0, high=math.nan)
def test_optimize_gait_bounds(i, low, high):
    bounds = bipedlab.optimization.pd_objective.default_bounds()
    bounds[i] = (low, high)

    def call():
        result = optimize_gait(GaitObjective(num_steps=1), bounds=bounds, max_evaluations=2, progress=False)
        assert np.all(np.isfinite(result.x))
        return result.best_value

    check(bounded(call), ["bounds", "x0"], f"optimize_gait(bounds[{i}] = ({low!r}, {high!r}))")


# ----------------------------------------------------------------------------------------- animate

@pytest.fixture(scope="module")
def short_walk():
    return bipedlab.default_walk(num_steps=1)


@fuzz_settings(40)
@given(
    what=st.sampled_from(["solution"]) | anything,
    skip=st.just(20) | anything,
    speed=st.just(1.0) | floats | wrong,
    dpi=st.just(40) | floats | wrong,
)
@example(what="x", skip=20, speed=1.0, dpi=40)  # AttributeError before
def test_animate(short_walk, what, skip, speed, dpi):
    target = short_walk if what == "solution" else what

    def call():
        anim = bipedlab.animate(target, skip=skip, speed=speed, dpi=dpi)
        assert anim.num_frames >= 1 and math.isfinite(anim.real_time_factor)
        return anim.num_frames

    check(bounded(call, 10), ["Solution", "skip", "speed", "dpi", "interval_ms"],
          f"animate({what!r}, skip={skip!r}, speed={speed!r}, dpi={dpi!r})")


# ----------------------------------------------------------------------------------------- CLI

class _Started(Exception):
    pass


@fuzz_settings(40)
@given(
    option=st.sampled_from(["--steps", "--skip", "--speed", "--dpi", "--out", "--camera"]),
    value=st.sampled_from(["inf", "-inf", "nan", "1e-300", "1e300", "1e6", "0", "-1", "2.5", "1000000", "",
                           "abc", "/nonexistent/x.gif", "walk.jpg", "/", "walk"])
    | st.text(max_size=12) | st.floats(allow_nan=True, allow_infinity=True).map(repr),
)
@pytest.mark.slow
@example(option="--speed", value="inf")
@example(option="--dpi", value="1e6")
@example(option="--steps", value="1000000")
def test_cli(tmp_path_factory, option, value):
    from bipedlab.__main__ import main

    here = tmp_path_factory.mktemp("cli")
    if value.startswith("-") and not value.lstrip("-")[:1].isdigit() and value.lstrip("-")[:3] != "inf":
        value = "x" + value  # argparse would read it as another option
    argv = ["walk", option, value] + ([] if option == "--out" else ["--out", str(here / "w.gif")])

    def call():
        import io
        import sys

        err = io.StringIO()
        sim = __import__("importlib").import_module("bipedlab.simulation.hybrid")
        with mock.patch.object(sim, "default_walk", side_effect=_Started), mock.patch.object(sys, "stderr", err), \
                mock.patch.object(sys, "stdout", io.StringIO()):
            try:
                main(argv)
            except _Started:
                return "accepted"
            except SystemExit as exc:
                message = err.getvalue().strip()
                assert exc.code == 2 and len(message.splitlines()) == 1, (exc.code, message)
                assert "Traceback" not in message
                raise ValueError(message) from None
        return "finished"

    kind, detail = check(bounded(call, 10), [option, "--out", "argument"], f"python -m bipedlab {' '.join(argv)}")
    if kind == "error":
        assert option in detail[1] or (option != "--out" and "--skip" in detail[1]), detail


# ================================================================ the newer stages (issue 20)
# VMC, pushes and sampled control, the limit cycle and its basin, the push and noise studies, optimize_vmc,
# the exercises, the continuous model and the NMPC. The values a study would run on are small (a valid draw
# costs a few walks); everything else is hostile.

from bipedlab.analysis import limit_cycle as lc  # noqa: E402
from bipedlab.analysis import robustness as rb  # noqa: E402
from bipedlab.controllers import nmpc  # noqa: E402
from bipedlab.controllers.vmc import VMCOscillators  # noqa: E402
from bipedlab.course import exercises as course_exercises  # noqa: E402
from bipedlab.optimization.driver import optimize_vmc  # noqa: E402
from bipedlab.optimization.vmc_objective import VMCObjective  # noqa: E402
from bipedlab.simulation.inputs import Push, SampledControl  # noqa: E402

VMC_FIELDS = list(VMCOscillators.parameter_names())
PD_CYCLE_X0 = [0.2, 0.0, -1.0, 0.0, 0.0]
counts = st.sampled_from([0, -1, 2.5, 10**9, 2**63, math.nan, "3", None, True, np.int64(2)])


def finite_summary(value):
    """The returned numbers, asserted finite (a non-finite result is a silent wrong answer)."""
    array = np.asarray(value, dtype=float)
    assert np.all(np.isfinite(array)), f"non-finite result {array.tolist()}"
    return array.round(6).tolist()


@fuzz_settings(20)
@given(field=st.sampled_from(VMC_FIELDS), value=anything)
@example(field="sigma_swf", value=1e-300)  # ZeroDivisionError in the compiled engine
@example(field="b_h", value=1e300)  # stiffnesses() was inf
def test_vmc_fields(field, value):
    def call():
        c = VMCOscillators(**{field: value})
        finite_summary(c.stiffnesses())
        return finite_summary(c.task_forces(COURSE_Q0, COURSE_DQ0))

    check(bounded(call), [f"VMCOscillators.{field}"], f"VMCOscillators({field}={value!r})")


@fuzz_settings(15)
@given(q=vectors(3) | near(COURSE_Q0, 1e3), dq=vectors(3) | near(COURSE_DQ0, 1e3),
       method=st.sampled_from(["task_forces", "unclipped_torques", "__call__"]))
@example(q=[0.1, 0.0, 0.0], dq=[1e308] * 3, method="unclipped_torques")  # returned NaN
def test_vmc_state_functions(q, dq, method):
    check(bounded(lambda: finite_summary(getattr(VMCOscillators(), method)(q, dq))), ["q", "dq", "overflowed"],
          f"VMCOscillators().{method}({q!r}, {dq!r})")


@fuzz_settings(15)
@given(force=st.just((10.0, 0.0)) | vectors(2) | floats, start=st.just(0.1) | anything,
       duration=st.just(0.2) | anything, point=st.just("hip") | anything)
@example(force=5.0, start=1.0, duration=0.2, point="hip")
def test_push(force, start, duration, point):
    def call():
        push = Push(force, start, duration, point)
        return labelled_solution(simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 2, push=push))

    check(bounded(call), ["Push.force", "Push.start", "Push.duration", "Push.point"], f"Push({force!r}, {start!r}, "
          f"{duration!r}, {point!r})")


@fuzz_settings(15)
@given(period=st.just(1e-3) | anything, noise=st.just([0.0] * 6) | vectors(6), seed=st.just(0) | anything)
@example(period=1e-3, noise=[1e300] * 6, seed=0)  # hung
def test_sampled_control(period, noise, seed):
    def call():
        sampling = SampledControl(period, noise, seed)
        return labelled_solution(simulate(COURSE_Q0, COURSE_DQ0, VirtualConstraintPD(), 2, sampling=sampling))

    check(bounded(call), ["SampledControl.period", "SampledControl.noise_std", "SampledControl.seed"],
          f"SampledControl({period!r}, {noise!r}, {seed!r})")


def limit_cycle_calls():
    """(name, call) pairs of the limit-cycle module's public functions with hostile arguments."""
    x5 = st.just(PD_CYCLE_X0) | vectors(5)
    return st.one_of(
        st.tuples(st.just("section_q2"), st.tuples(floats | wrong, floats | wrong)),
        st.tuples(st.just("lift"), st.tuples(x5)),
        st.tuples(st.just("project"), st.tuples(vectors(3), vectors(3))),
        st.tuples(st.just("jacobian"), st.tuples(vectors(2), floats | wrong)),
        st.tuples(st.just("find_fixed_point"), st.tuples(vectors(2), floats | wrong, counts)),
        st.tuples(st.just("ReturnMap"), st.tuples(x5, counts, counts)),
        st.tuples(st.just("gait_start"), st.tuples(counts, counts)),
        st.tuples(st.just("limit_cycle"), st.tuples(x5 | st.none(), counts, floats | wrong,
                                                    st.sampled_from(["newton", "iteration", "x", 1]))),
    )


LIMIT_CYCLE_CALLS = {
    "section_q2": lambda q1, q3: lc.section_q2(q1, q3),
    "lift": lambda x: [a.tolist() for a in lc.lift(x)],
    "project": lambda q, dq: lc.project(q, dq),
    "jacobian": lambda x, step: lc.jacobian(lambda y: np.sin(y), x, step),
    "find_fixed_point": lambda x0, tol, n: lc.find_fixed_point(lambda y: 0.5 * np.cos(y), x0, tol=tol,
                                                               max_iterations=n).fixed_point,
    "ReturnMap": lambda x, impacts, workers: lc.ReturnMap(impacts=impacts, workers=workers)(x),
    "gait_start": lambda warmup, impacts: lc.gait_start(warmup_steps=warmup, impacts=impacts),
    "limit_cycle": lambda x0, n, tol, method: lc.limit_cycle(x0=x0, max_iterations=n, tol=tol,
                                                             method=method).fixed_point,
}


@pytest.mark.slow
@fuzz_settings(40)
@given(call=limit_cycle_calls())
@example(call=("limit_cycle", ([0.3, 0.0, -5.0, 5.0, 5.0], 20, 1e-6, "newton")))  # named the Newton iterate
@example(call=("find_fixed_point", ([0.1, 0.2], 1e-6, 20)))
@example(call=("gait_start", (-1, 1)))  # "max() arg is an empty sequence"
def test_limit_cycle_functions(call):
    name, args = call

    def run():
        return finite_summary(LIMIT_CYCLE_CALLS[name](*args))

    check(bounded(run), ["x0", "x ", "q1", "q3", "q", "dq", "step", "tol", "max_iterations", "impacts", "workers",
                         "warmup_steps", "method", "x (", "section point", "map"], f"{name}{args!r}")


def fake_cycle():
    """A LimitCycle of the course gait's size (basin_of_attraction reads its state, step and controller)."""
    return lc.LimitCycle(fixed_point=np.zeros(5), eigenvalues=np.zeros(5), jacobian=np.zeros((5, 5)), stable=True,
                         spectral_radius=0.0, iterations=0, residual=0.0, converged=True,
                         q=np.array([0.2, 0.2, 0.0]), dq=np.array([-1.0, 0.0, 0.0]), step_duration=0.5,
                         step_length=0.4, controller=VirtualConstraintPD())


@fuzz_settings(30)
@given(resolution=st.sampled_from([2, (2, 3), 0, 2.5, 10**6, "ab", (2,), None, np.int64(2), (2, "a")]),
       coordinates=st.sampled_from([("dq1", "dq3"), ("q1", "q3"), "dq1", ("dq1",), ("dq1", "dq1"), None, 5]),
       ranges=st.sampled_from([None, [(0.0, 0.1), (0.0, 0.1)], [(0, 1)], "ab", [(math.nan, 1), (0, 1)],
                               [(0.0, math.inf), (0.0, 1.0)], [(1.0, 0.0), (0.0, 1.0)]]),
       num_steps=st.sampled_from([1, 2, 0, 10**9, 2.5]), tolerance=st.sampled_from([0.01, 0.0, math.nan, "x"]),
       cycle=st.sampled_from(["cycle", "controller", None]))
@example(resolution=10**6, coordinates=("dq1", "dq3"), ranges=None, num_steps=20, tolerance=0.01, cycle="cycle")
@example(resolution=2, coordinates=("dq1", "dq3"), ranges=None, num_steps=20, tolerance=0.01, cycle="controller")
def test_basin_of_attraction(resolution, coordinates, ranges, num_steps, tolerance, cycle):
    target = {"cycle": fake_cycle(), "controller": VirtualConstraintPD(), None: None}[cycle]

    def call():
        basin = lc.basin_of_attraction(target, coordinates, ranges, resolution, num_steps=num_steps,
                                       tolerance=tolerance)
        assert basin.outcome.min() >= 0 and basin.outcome.max() < len(lc.BASIN_OUTCOMES)
        return basin.counts()

    check(bounded(call), ["cycle", "coordinates", "ranges", "resolution", "num_steps", "tolerance", "memory"],
          f"basin_of_attraction({cycle}, {coordinates!r}, {ranges!r}, {resolution!r}, {num_steps!r}, {tolerance!r})")


@pytest.mark.slow
@fuzz_settings(16)
@given(direction=st.sampled_from([1, -1, 0, np.int64(1), "up"]),
       onset=st.sampled_from([1.0, 0.0, -1.0, 1e300, math.nan, 500.0]),
       grid=st.sampled_from([3, 1, 10**9, 2.5]), tol=st.sampled_from([50.0, 1e-15, 0.0, math.nan]),
       max_force=st.sampled_from([100.0, 1e300, -1.0]), point=st.sampled_from(["hip", "torso_tip", "knee"]))
@example(direction=1, onset=1.0, grid=3, tol=1e-15, max_force=100.0, point="hip")  # hung
@example(direction=1, onset=1.0, grid=10**9, tol=50.0, max_force=100.0, point="hip")  # 7 GiB
@example(direction=1, onset=1e300, grid=3, tol=50.0, max_force=100.0, point="hip")
def test_push_threshold(direction, onset, grid, tol, max_force, point):
    def call():
        result = rb.push_threshold(VirtualConstraintPD(), direction, onset=onset, grid=grid, tol=tol,
                                   max_force=max_force, point=point)
        return finite_summary([result.threshold, *result.bracket])

    check(bounded(call), ["direction", "onset", "grid", "tol", "max_force", "point"],
          f"push_threshold({direction!r}, onset={onset!r}, grid={grid!r}, tol={tol!r}, max_force={max_force!r})")


@fuzz_settings(20)
@given(phases=counts, cycle=st.sampled_from([None, "abc", 5]), max_push=st.sampled_from([-1.0, math.nan, "x", 0.0]),
       after_time=floats)
def test_push_phase_sweep_refuses_bad_input(phases, cycle, max_push, after_time):
    # max_push is always bad here: a valid sweep is minutes of walks (notebook 05 runs one)
    def call():
        return rb.push_phase_sweep(VirtualConstraintPD(), phases=phases, cycle=cycle, max_push=max_push,
                                   after_time=after_time).push.tolist()

    kind, _ = check(bounded(call), ["phases", "cycle", "max_push", "after_time"], f"push_phase_sweep({phases!r}, "
                    f"{cycle!r}, {max_push!r}, {after_time!r})")
    assert kind == "error"


@fuzz_settings(25)
@given(coordinates=st.sampled_from(["q3", ("q1",), (), "q7", None, ("q1", 5)]),
       sigma_max=st.sampled_from([1e3, 0.01, 1e300, 0.0, math.nan, [0.01] * 5, "x"]),
       grid=st.sampled_from([2, 1, 10**9, 2.5]), refine=st.sampled_from([0, 1, -1, 10**9]),
       seeds=st.sampled_from([1, 0, 10**9]), period=st.sampled_from([1e-3, 0.0, math.nan, 1.0]))
@example(coordinates=("q1",), sigma_max=1e300, grid=4, refine=1, seeds=1, period=1e-3)  # reported 0 with no flag
def test_noise_tolerance(coordinates, sigma_max, grid, refine, seeds, period):
    def call():
        result = rb.noise_tolerance(VirtualConstraintPD(), coordinates=coordinates, sigma_max=sigma_max, grid=grid,
                                    refine=refine, seeds=seeds, required=1, num_steps=2, period=period)
        finite_summary(result.sigma)
        assert result.nothing_passed.tolist() == (result.sigma == 0).tolist()
        return sorted(result.messages)

    check(bounded(call), ["coordinates", "sigma_max", "grid", "refine", "seeds", "period", "memory"],
          f"noise_tolerance({coordinates!r}, {sigma_max!r}, grid={grid!r}, refine={refine!r}, seeds={seeds!r})")


@fuzz_settings(20)
@given(thing=anything, step=counts, tol=floats | wrong)
def test_gait_cycle_and_step_midpoint(short_walk, thing, step, tol):
    def call():
        target = short_walk if thing is None else thing
        return [rb.step_midpoint(target, step), rb.gait_cycle(target, tol=tol).impacts]

    check(bounded(call), ["solution", "step", "tol", "the walk has no", "no period"], f"({thing!r}, {step!r}, {tol!r})")


@fuzz_settings(20)
@given(x0=st.none() | vectors(9) | st.lists(floats, min_size=10, max_size=10), objective=st.sampled_from(["vmc", "abc"]),
       free=st.sampled_from([None, ["b_h"], ["nope"], []]))
@example(x0=[50.0] * 10, objective="vmc", free=None)  # "takes from 1 to 10 positional arguments"
def test_optimize_vmc(x0, objective, free):
    target = VMCObjective(num_steps=2) if objective == "vmc" else objective

    def call():
        return finite_summary(optimize_vmc(target, "nelder-mead", x0=x0, free=free, max_evaluations=2,
                                           progress=False).best_value)

    check(bounded(call), ["x0", "objective", "free", "VMCOscillators."], f"optimize_vmc(x0={x0!r}, free={free!r})")


@fuzz_settings(30)
@given(notebook=anything | st.sampled_from(["01", "07", "99", 1, 7, np.int64(3)]), key=anything)
@example(notebook=1, key="01.jacobian_entry")  # exercises(1) was []
def test_exercises(notebook, key):
    with _alarm(5):
        try:
            found = course_exercises.exercises(notebook)
        except (TypeError, ValueError) as exc:
            assert "notebook" in str(exc)
        else:
            assert found, f"exercises({notebook!r}) found none"
        try:
            feedback = course_exercises.evaluate(key, ...)
        except (TypeError, ValueError) as exc:
            assert "exercise" in str(exc) or "key" in str(exc)
        else:
            assert feedback.status == course_exercises.NOT_ATTEMPTED


# ----------------------------------------------------------------------------------------- continuous, NMPC

@pytest.fixture(scope="module")
def continuous_model():
    """The continuous model's functions, built in this process once (test_continuous usually did it already)."""
    from bipedlab import continuous as cm

    cm.simulate_continuous(cm.standing_state(), None, 0.002)
    return cm


CONTINUOUS_FIELDS = ["k", "d_x", "d_z", "alpha", "beta", "gamma", "force_limit"]


@fuzz_settings(30)
@given(field=st.sampled_from(CONTINUOUS_FIELDS), value=anything)
@example(field="k", value=1e12)  # CV_FIRST_RHSFUNC_ERR
@example(field="force_limit", value=1e-300)  # sank through the ground
def test_continuous_params(field, value):
    from bipedlab.continuous import ContinuousParams

    with _alarm(5):
        try:
            number = getattr(ContinuousParams(**{field: value}), field)
        except (TypeError, ValueError) as exc:
            assert f"ContinuousParams.{field} must" in str(exc)
        else:
            assert math.isfinite(number) and number > 0


@pytest.mark.slow
@fuzz_settings(25)
@given(lift=st.sampled_from([0.0, 1.0, -0.1, 0.02]), x0=st.sampled_from(["rest", "7", "nan", "strings"]),
       duration=st.sampled_from([0.01, 0.0, 1e9, math.nan, np.int64(1)]),
       control_period=st.sampled_from([1e-3, 0.0, 1e-300, "x"]), rtol=st.sampled_from([1e-6, -1.0, math.nan]),
       controller=st.sampled_from([None, "zero", "nan", "text", "abc"]))
@example(lift=0.0, x0="rest", duration=1e9, control_period=1e-3, rtol=1e-6, controller=None)  # 7 TiB
@example(lift=1.0, x0="rest", duration=np.int64(1), control_period=1e-3, rtol=1e-6, controller=None)  # CVODES
def test_simulate_continuous(continuous_model, lift, x0, duration, control_period, rtol, controller):
    from bipedlab.continuous.plant import STATUSES

    cm = continuous_model
    start = {"rest": cm.standing_state(), "7": [0.0] * 7, "nan": [math.nan] * 12, "strings": ["a"] * 12}[x0]
    if x0 == "rest":
        start[1] += lift
    law = {None: None, "zero": lambda t, x: [0.0, 0.0], "nan": lambda t, x: [math.nan, 0.0],
           "text": lambda t, x: "ab", "abc": "abc"}[controller]

    def call():
        run = cm.simulate_continuous(start, law, duration, control_period=control_period, rtol=rtol)
        assert run.status in STATUSES
        assert np.all(np.isfinite(run.x)) and (run.status != "completed" or len(run.t) > 1)
        return run.status

    check(bounded(call), ["x0", "duration", "control_period", "rtol", "controller", "memory"],
          f"simulate_continuous({x0}, lift={lift}, {controller}, {duration!r}, {control_period!r}, {rtol!r})")


@fuzz_settings(20)
@given(x=vectors(12) | st.just("rest"), impulse=floats | wrong, q_legs=floats | wrong)
def test_continuous_state_functions(continuous_model, x, impulse, q_legs):
    cm = continuous_model

    def call():
        state = cm.standing_state() if isinstance(x, str) else x
        return [cm.has_fallen(state), finite_summary(nmpc.hip_push(state, impulse)),
                finite_summary(cm.standing_state(q_legs=q_legs))]

    check(bounded(call), ["x (", "impulse", "q_legs"], f"({x!r}, {impulse!r}, {q_legs!r})")


NMPC_OPTIONS = ["horizon", "degree", "dt", "v_target", "step_angle", "step_time", "retraction", "torso_lean",
                "ramp_time", "w_q", "w_u", "smooth_eps", "max_iter", "predictor", "solver"]


@fuzz_settings(25)
@given(option=st.sampled_from(NMPC_OPTIONS), value=anything | st.sampled_from([np.int64(16), 10**6]),
       report=st.booleans())
@example(option="horizon", value=10**6, report=False)  # built for minutes
@example(option="step_time", value=0.0, report=False)  # ZeroDivisionError
def test_nmpc_options(option, value, report):
    cls = nmpc.ReportNMPC if report and option in ("horizon", "degree", "dt", "max_iter", "solver") else nmpc.WalkingNMPC

    def call():
        controller = cls(**{option: value})
        return finite_summary(controller.reference(0.0)) if cls is nmpc.WalkingNMPC else controller.horizon

    check(bounded(call), [option], f"{cls.__name__}({option}={value!r})")


@pytest.mark.slow
@fuzz_settings(10)
@given(duration=st.sampled_from([1e9, 0.0, math.nan, "x", 0.025]), samples=st.sampled_from([0, 10**6, 2.5, 4]),
       push=st.sampled_from([None, 5.0, (0.0, math.nan), "ab", (0.0, 1.0)]),
       x0=st.sampled_from([None, "5", "underground"]), v_targets=st.sampled_from([0.4, ["a"], [], [0.4] * 1000]))
@example(duration=1e9, samples=4, push=None, x0=None, v_targets=[])
def test_closed_loop_and_velocity_sweep(continuous_model, duration, samples, push, x0, v_targets):
    walker = nmpc.WalkingNMPC(**nmpc.FIRST_WALKING)
    start = {None: None, "5": [0.0] * 5, "underground": walker.default_x0() - np.r_[0.0, 0.1, np.zeros(10)]}[x0]

    def call():
        result = nmpc.closed_loop(walker, duration, x0=start, samples=samples, push=push)
        assert result.status in nmpc.CLOSED_LOOP_STATUSES and np.all(np.isfinite(result.x))
        return result.status

    check(bounded(call), ["duration", "samples", "push", "x0", "memory"], f"closed_loop({duration!r}, {samples!r}, "
          f"{push!r}, {x0!r})")
    kind, _ = check(bounded(lambda: nmpc.velocity_sweep(v_targets, 0.025)), ["v_targets"], f"velocity_sweep({v_targets!r})")
    assert kind == "error"
