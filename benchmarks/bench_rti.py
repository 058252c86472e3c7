"""Where the robot's solve-time tail is (WalkingNMPC's defaults), and the levers that cut it (issue 17: p99 solve time <= dt).

    nice -n 19 python benchmarks/bench_rti.py --replay [--v 0.4] [--duration 6]
    nice -n 19 python benchmarks/bench_rti.py --walk [--targets 0.4 0.5] [--duration 15] [--store]

Solve times are measured twice per solve: the wall time and the CPU time of the solving thread
(``time.thread_time``, :attr:`~bipedlab.controllers.nmpc.SolveResult.cpu_seconds`). This script sets
OMP_NUM_THREADS=1 (unless set) so that MUMPS's BLAS runs in that thread and the thread's CPU time is the
solver's work (without it the solves were single-threaded too here: the process's CPU time over 20 solves
equalled the thread's); on a shared machine the wall time is inflated by the other processes, the CPU time
less but still (an IPOPT iteration of the robot cost 3.1 ms of CPU at load 1.7, 3.7-4.6 ms at load
3.6-4.0, on 2 cores): the load average is printed with every figure; compare levers by ratios in one run.

``--replay``: one closed loop of ``WalkingNMPC(**WITHOUT_TAIL_LEVERS, v_target=v)`` from standing (the
robot before this script's levers) records every solve's NLP (start, parameters, bounds) and its solution;
then each solve is solved again, in the same process, from the same start, by each variant in turn (so all
see the same load; :data:`REPLAY_VARIANTS`: IPOPT's options, the multipliers, the clock's warm start, the
-O3 -march=native library of ``optimised_code``): the CPU time p50/p90/p99 and iterations of each, split
into the solves after a touchdown (the first solve after the clock restarts), the solves while the clock is held (the
touchdown later than the clock's hold) and the others, with the largest solves listed by time, time since
the touchdown, iterations and CPU ms; and the largest change of the applied input against the recorded
solve. The variants with the shifted multipliers take them from the recorded previous solve, and the one
with the clock's warm start takes the previous recorded solution unshifted where
:meth:`~bipedlab.controllers.nmpc.WalkingNMPC._plan_shift` says so (a replay on the same states, not a
closed loop: each variant's own plans would differ a little).

``--walk``: for each target speed, closed loops for ``--duration`` s from standing (the first plan solved
before the start) of the robot without and with the levers of :data:`WALK_LEVERS` added one after
the other, in this process (``--only``: some of them); per run the figures of
``benchmarks/nmpc_closed_loop_runs.py`` (steps, fall, slip, flight, period-1, wall p50/p90/p99 and misses),
the CPU p50/p90/p99/max, the misses by CPU time (CPU > dt), the IPOPT iterations' median, p99 and max, the
CPU time per iteration and the load after the run. ``--store`` writes ``docs/results/nmpc_rti.json`` (date,
machine, command, load: :mod:`bipedlab.course.results`).
"""
from __future__ import annotations

import argparse
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # MUMPS's BLAS in the solving thread: its CPU time is the work

import time  # noqa: E402

import numpy as np  # noqa: E402

from bipedlab.continuous.state import NW, NX  # noqa: E402
from bipedlab.controllers import nmpc  # noqa: E402
from bipedlab.course.results import write_result  # noqa: E402

RTI_OPTIONS = ("tuned_line_search", "warm_multipliers", "clock_warm_start", "optimised_code")
"""The options of this script's levers (all four on in WalkingNMPC's defaults, the robot)."""
WITHOUT_TAIL_LEVERS = {name: False for name in RTI_OPTIONS}
"""The robot (WalkingNMPC's defaults) without the levers, as it was before them."""
WALK_LEVERS = {"as_stored": {}, "line_search": {"tuned_line_search": True},
               "line_search_multipliers": {"tuned_line_search": True, "warm_multipliers": True},
               "line_search_multipliers_clock": {"tuned_line_search": True, "warm_multipliers": True,
                                                 "clock_warm_start": True},
               "scheduled_robot": {name: True for name in RTI_OPTIONS}}
"""The levers added one after the other (``--walk``); the last is all four (the defaults + ``optimised_code``)."""
WARM = {**nmpc.IPOPT_LINE_SEARCH, **nmpc.IPOPT_WARM_MULTIPLIERS}  # IPOPT's options with both levers
REPLAY_VARIANTS = {"as_stored": dict(), "line_search": dict(ipopt=nmpc.IPOPT_LINE_SEARCH),
                   "line_search_multipliers": dict(ipopt=WARM, multipliers=True),
                   "line_search_multipliers_clock": dict(ipopt=WARM, multipliers=True, clock=True),
                   "scheduled_robot": dict(ipopt=WARM, multipliers=True, clock=True, optimised_code=True)}
"""IPOPT's extra options, shifted multipliers, the clock's warm start, the -O3 library (``--replay``)."""


def percentiles_ms(seconds) -> str:
    a = 1000 * np.asarray(seconds, dtype=float)
    return "/".join(f"{np.percentile(a, q):.1f}" for q in (50, 90, 99)) + f" max {a.max():.1f}"


class RecordingSolver:
    """Wraps a controller's solver: records each call's arguments and results (the replay's NLPs)."""

    def __init__(self, solver, controller, calls):
        self.solver, self.controller, self.calls = solver, controller, calls

    def __call__(self, **arguments):
        out = self.solver(**arguments)
        c = self.controller
        self.calls.append(dict(arguments={k: np.asarray(v, dtype=float).ravel().copy() for k, v in arguments.items()},
                               out={k: np.asarray(out[k], dtype=float).ravel().copy() for k in ("x", "lam_x", "lam_g")},
                               iterations=int(self.solver.stats().get("iter_count", -1)), t=c._t_now,
                               since_touchdown=c._t_now - c._t_touchdown, first_step=c._first_step))
        return out

    def stats(self):
        return self.solver.stats()


def replay(v: float, duration: float) -> None:
    calls = []

    class Recorded(nmpc.WalkingNMPC):
        _t_now = 0.0

        def _build(self):
            super()._build()
            self._solver = RecordingSolver(self._solver, self, calls)

        def _solve_nlp(self, t, x, solver=None):
            self._t_now = t
            return super()._solve_nlp(t, x, solver)

    controller = Recorded(**WITHOUT_TAIL_LEVERS, v_target=v)
    r = nmpc.closed_loop(controller, duration, plan_first=True)
    print(f"recorded: {r.status} at {r.t[-1]:.2f} s, {r.steps} steps, {len(calls)} solves (the first plan's "
          f"included), load {os.getloadavg()}", flush=True)
    import casadi as ca

    library = str(controller.compile_info.library)
    npar = controller._parameters(0.0, np.zeros(NX)).shape[0]
    stage = controller.stage_size
    solves = calls[1:]  # after the first plan
    held_rows = slice(12, 16)  # the contact flags among a stage's parameters
    schedules = [c["arguments"]["p"][NX:].reshape(controller.horizon, npar).T[held_rows] for c in calls]
    latest = controller.step_time - nmpc.LATE_LANDING_INTERVALS * controller.dt
    kinds = np.array(["touchdown" if c["since_touchdown"] < controller.dt - 1e-9 and not c["first_step"] else
                      "held" if c["since_touchdown"] > latest + 1e-9 else "other" for c in solves])
    print(f"solves: {np.sum(kinds == 'touchdown')} after a touchdown, {np.sum(kinds == 'held')} with the clock held, "
          f"{np.sum(kinds == 'other')} others", flush=True)
    libraries = {False: library}
    if any(variant.get("optimised_code") for variant in REPLAY_VARIANTS.values()):
        optimised = nmpc.WalkingNMPC(**{**WITHOUT_TAIL_LEVERS, "optimised_code": True}, v_target=v).build()
        libraries[True] = str(optimised.compile_info.library)
        print(f"the optimised_code library: {optimised.compile_info}", flush=True)
    solvers = {name: ca.nlpsol(name, "ipopt", libraries[bool(variant.get("optimised_code"))],
                               {"ipopt": dict(controller.solver_options()["ipopt"], **variant.get("ipopt", {})),
                                "print_time": False, "error_on_fail": False})
               for name, variant in REPLAY_VARIANTS.items()}
    cpu = {name: [] for name in REPLAY_VARIANTS}
    evaluations = {name: [] for name in REPLAY_VARIANTS}
    iterations = {name: [] for name in REPLAY_VARIANTS}
    change = {name: [] for name in REPLAY_VARIANTS}
    applied = slice(NX + stage, NX + stage + NW)  # the second interval's input: the one applied
    for i, call in enumerate(solves):  # every variant on each solve in turn: they see the same load
        previous = calls[i]
        controller._last_plan = (schedules[i], None, None)
        held = controller._plan_shift(schedules[i + 1]) == 0
        for name, variant in REPLAY_VARIANTS.items():
            arguments = dict(call["arguments"])
            unshifted = variant.get("clock") and held
            if unshifted:  # the previous solution as it was, from the plant state and the committed input
                z = previous["out"]["x"].copy()
                z[:NX] = arguments["p"][:NX]
                z[NX: NX + NW] = arguments["lbx"][NX: NX + NW]
                arguments["x0"] = z
            if variant.get("multipliers"):
                before = previous["out"]
                costate = controller._stage0_costate(before["x"], previous["arguments"]["p"], before["lam_g"])
                lam = ((before["lam_x"], before["lam_g"]) if unshifted else
                       controller._shift_multipliers(before["lam_x"], before["lam_g"], costate))
                arguments["lam_x0"], arguments["lam_g0"] = lam
            solver = solvers[name]
            start = time.thread_time()
            out = solver(**arguments)
            cpu[name].append(time.thread_time() - start)
            stats = solver.stats()
            iterations[name].append(int(stats.get("iter_count", -1)))
            evaluations[name].append(stats.get("t_proc_nlp_hess_l", 0.0) + stats.get("t_proc_nlp_jac_g", 0.0))
            solution = np.asarray(out["x"]).ravel()
            change[name].append(float(np.max(np.abs(solution[applied] - call["out"]["x"][applied]))))
    base = np.sum(cpu["as_stored"])
    for name in REPLAY_VARIANTS:
        c, it = np.array(cpu[name]), np.array(iterations[name])
        parts = " | ".join(f"{kind} CPU {percentiles_ms(c[kinds == kind])} ms, iters median "
                           f"{np.median(it[kinds == kind]):.0f} max {it[kinds == kind].max()}"
                           for kind in ("touchdown", "held", "other") if np.any(kinds == kind))
        top = np.argsort(c)[::-1][:6]
        largest = ", ".join(f"t {solves[j]['t']:.3f} s ({1000 * solves[j]['since_touchdown']:.0f} ms after the "
                            f"touchdown) {it[j]} it {1000 * c[j]:.1f} ms" for j in top)
        print(f"{name}: CPU {percentiles_ms(c)} ms, > dt {int(np.sum(c > controller.dt))}, total {c.sum() / base:.2f} "
              f"of as_stored's, Hessian + Jacobian {np.sum(evaluations[name]):.2f} s, iterations {it.sum()} (median "
              f"{np.median(it):.0f}); {parts}; largest change of the applied input {max(change[name]):.2g}\n"
              f"    largest: {largest}", flush=True)
    print(f"load {os.getloadavg()}")


def walk(targets, duration: float, store: bool, only=None) -> None:
    from nmpc_closed_loop_runs import summary

    stored = {"duration_s": duration, "omp_num_threads": os.environ.get("OMP_NUM_THREADS"), "runs": {}}
    for v in targets:
        for name, options in WALK_LEVERS.items():
            if only and name not in only:
                continue
            controller = nmpc.WalkingNMPC(**{**WITHOUT_TAIL_LEVERS, **options}, v_target=v)
            r = nmpc.closed_loop(controller, duration, plan_first=True)
            s = summary(r)
            cpu = r.solve_cpu_times
            s.update(options=options, cpu_median_ms=1000 * float(np.median(cpu)),
                     cpu_p90_ms=1000 * float(np.percentile(cpu, 90)), cpu_p99_ms=1000 * float(np.percentile(cpu, 99)),
                     cpu_max_ms=1000 * float(cpu.max()), cpu_misses=int(np.sum(cpu > controller.dt)),
                     max_solve_ms=1000 * float(r.solve_times.max()), load_after=list(os.getloadavg()),
                     iterations_p99=float(np.percentile(r.iterations, 99)), iterations_max=int(r.iterations.max()),
                     cpu_ms_per_iteration=1000 * float(np.sum(cpu) / max(np.sum(r.iterations), 1)))
            stored["runs"].setdefault(str(v), {})[name] = s
            print(f"{v} m/s {name}: {s['status']} at {s['duration_s']:.2f} s, {s['steps']} steps, slipped "
                  f"{s['slipped']}, flight {s['flight_fraction']:.4f}, period-1 {s['period_one']}, iterations median "
                  f"{s['median_iterations']:.0f} p99 {s['iterations_p99']:.0f} max {s['iterations_max']}, CPU per "
                  f"iteration {s['cpu_ms_per_iteration']:.2f} ms; CPU p50/p90/p99 {s['cpu_median_ms']:.1f}/"
                  f"{s['cpu_p90_ms']:.1f}/"
                  f"{s['cpu_p99_ms']:.1f} max {s['cpu_max_ms']:.1f} ms, CPU > dt {s['cpu_misses']}/{s['solves']}; wall "
                  f"p50/p90/p99 {s['median_solve_ms']:.1f}/{s['p90_solve_ms']:.1f}/{s['p99_solve_ms']:.1f} ms, misses "
                  f"{s['deadline_misses']}; load {s['load_after']}", flush=True)
    if store:
        print("stored:", write_result("nmpc_rti", stored))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replay", action="store_true", help="record one closed loop, replay its NLPs per variant")
    parser.add_argument("--walk", action="store_true", help="closed loops with the levers added one after the other")
    parser.add_argument("--v", type=float, default=0.4, help="[m/s] the replay's target speed")
    parser.add_argument("--targets", type=float, nargs="+", default=[0.4, 0.5], help="[m/s] the walks' targets")
    parser.add_argument("--duration", type=float, default=None, help="[s] each run (replay 6, walk 15)")
    parser.add_argument("--store", action="store_true", help="with --walk: write docs/results/nmpc_rti.json")
    parser.add_argument("--only", nargs="+", choices=list(WALK_LEVERS), help="with --walk: only these levers")
    args = parser.parse_args()
    if args.walk:
        walk(args.targets, args.duration or 15.0, args.store, args.only)
    else:
        replay(args.v, args.duration or 6.0)


if __name__ == "__main__":
    main()
