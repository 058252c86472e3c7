"""The scheduled robot with a deadline on its solver (``WalkingNMPC(solve_deadline=...)``, issue 17).

    nice -n 19 python benchmarks/bench_solve_deadline.py [--deadline 0.010 0.025] [--duration 2]
    nice -n 19 python benchmarks/bench_solve_deadline.py --walk [--deadline 0.025] [--store]

Default: the margin (DEADLINE_MARGIN). ``WalkingNMPC(v_target=0.4, solve_deadline=d)`` (the robot) from
standing for ``--duration`` s per deadline d, and over the solves IPOPT stopped (``SolveResult.stopped``) the
overrun of the measured solve time (CasADi's call, as :func:`~bipedlab.controllers.nmpc.closed_loop` times it)
past ``max_wall_time`` = d - DEADLINE_MARGIN: IPOPT looks at its clock once per iteration, after the iteration,
so the overrun is up to about one iteration, plus CasADi's own time around the call.

``--walk``: the robot (the defaults) without a deadline and with each deadline for 15 s from standing at 0.4 and 0.5 m/s,
one after the other in this process (the run without gives the solve times at the same load), with the
figures of ``benchmarks/nmpc_closed_loop_runs.py`` (steps, fall, slip, flight, period-1, solve p50/p99,
misses, unconverged applied), the count of stopped solves and the load after each run; with ``--store`` into
``docs/results/nmpc_solve_deadline.json``. Solve times are wall times on a shared machine: the load is printed
(and stored) with them, and with a deadline the walk itself depends on the load (a slower iteration is
stopped sooner).
"""
from __future__ import annotations

import argparse
import os

import numpy as np

from bipedlab.controllers import nmpc
from bipedlab.course.results import write_result

WALK_TARGETS = (0.4, 0.5)


def walk(deadlines, store: bool) -> None:
    from nmpc_closed_loop_runs import REAL_ROBOT_DURATION, summary

    stored = {"duration_s": REAL_ROBOT_DURATION, "deadline_margin_s": nmpc.DEADLINE_MARGIN, "runs": {}}
    for v in WALK_TARGETS:
        for deadline in (None, *deadlines):  # without one first: its solve times at the same load
            r = nmpc.closed_loop(nmpc.WalkingNMPC(v_target=v, solve_deadline=deadline),
                                 REAL_ROBOT_DURATION, plan_first=True)
            s = summary(r)
            s.update(solve_deadline_s=deadline, stopped=r.deadline.stopped,
                     max_solve_ms=1000 * float(r.solve_times.max()), load_after=list(os.getloadavg()))
            name = "none" if deadline is None else f"{1000 * deadline:g}_ms"
            stored["runs"].setdefault(str(v), {})[name] = s
            print(f"deadline {name}, {v} m/s: {s['status']} at {s['duration_s']:.2f} s, {s['steps']} steps, fell "
                  f"{s['fell']}, slipped {s['slipped']}, flight {s['flight_fraction']:.4f}, period-1 {s['period_one']}, "
                  f"|F_leg| {s['peak_leg_force_N']:.1f} N, p50/p90/p99 {s['median_solve_ms']:.1f}/"
                  f"{s['p90_solve_ms']:.1f}/{s['p99_solve_ms']:.1f} ms, max {s['max_solve_ms']:.1f} ms, misses "
                  f"{s['deadline_misses']}/{s['solves']}, stopped {s['stopped']}, unconverged applied "
                  f"{s['unconverged_applied']}, load {s['load_after']}", flush=True)
    if store:
        print("stored:", write_result("nmpc_solve_deadline", stored))


def margin(deadlines, duration: float, v: float) -> None:
    for deadline in deadlines:
        stopped_seconds, all_seconds = [], []

        class Recorded(nmpc.WalkingNMPC):
            def solve(self, t, x):
                r = super().solve(t, x)
                all_seconds.append(r.seconds)
                if r.stopped:
                    stopped_seconds.append(r.seconds)
                return r

        r = nmpc.closed_loop(Recorded(v_target=v, solve_deadline=deadline), duration,
                             plan_first=True)
        limit = deadline - nmpc.DEADLINE_MARGIN
        over = 1000 * (np.asarray(stopped_seconds) - limit)
        figures = (f"{np.median(over):.2f}/{np.percentile(over, 99):.2f}/{over.max():.2f}" if len(over) else "-")
        print(f"deadline {1000 * deadline:.1f} ms (max_wall_time {1000 * limit:.1f} ms), {r.status} at "
              f"{r.t[-1]:.2f} s: {len(stopped_seconds)} of {len(all_seconds)} solves stopped; overrun past "
              f"max_wall_time p50/p99/max {figures} ms; largest solve {1000 * max(all_seconds):.2f} ms, solves > "
              f"deadline {int(np.sum(np.asarray(all_seconds) > deadline))}; load {os.getloadavg()}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--deadline", type=float, nargs="+", default=None,
                        help="[s] deadlines (default 0.010 0.025; with --walk 0.025)")
    parser.add_argument("--duration", type=float, default=2.0, help="[s] each run of the margin measurement")
    parser.add_argument("--v", type=float, default=0.4, help="[m/s] the margin measurement's target speed")
    parser.add_argument("--walk", action="store_true", help="15 s walks at 0.4 and 0.5 m/s with and without")
    parser.add_argument("--store", action="store_true", help="with --walk: write docs/results/nmpc_solve_deadline.json")
    args = parser.parse_args()
    if args.walk:
        walk(args.deadline or [0.025], args.store)
    else:
        margin(args.deadline or [0.010, 0.025], args.duration, args.v)


if __name__ == "__main__":
    main()
