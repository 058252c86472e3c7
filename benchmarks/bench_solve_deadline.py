"""How far past IPOPT's ``max_wall_time`` a solve stopped by ``solve_deadline`` returns (DEADLINE_MARGIN).

    nice -n 19 python benchmarks/bench_solve_deadline.py [--deadline 0.010 0.025] [--duration 2]
    nice -n 19 python benchmarks/bench_solve_deadline.py --walk [--deadline 0.025]

``--walk``: instead, the scheduled robot with each deadline for 15 s from standing at 0.4 and 0.5 m/s, one after
the other in this process, with the figures of ``benchmarks/nmpc_closed_loop_runs.py`` (steps, fall, slip,
flight, period-1, solve p50/p99, misses, unconverged applied) and the count of stopped solves.

Runs ``WalkingNMPC(**SCHEDULED_ROBOT, v_target=0.4, solve_deadline=d)`` from standing for ``--duration`` s per
deadline d and prints, over the solves IPOPT stopped (``SolveResult.stopped``), the overrun of the measured solve
time (CasADi's call, as :func:`~bipedlab.controllers.nmpc.closed_loop` times it) past ``max_wall_time`` = d -
DEADLINE_MARGIN: IPOPT looks at its clock once per iteration, after the iteration, so the overrun is up to about
one iteration, plus CasADi's own time around the call. Also the largest solve time against d itself. Solve
times are wall times: the machine's load is printed with them.
"""
from __future__ import annotations

import argparse
import os

import numpy as np

from bipedlab.controllers import nmpc


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--deadline", type=float, nargs="+", default=[0.010, 0.025])
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--v", type=float, default=0.4)
    parser.add_argument("--walk", action="store_true")
    args = parser.parse_args()
    if args.walk:
        from nmpc_closed_loop_runs import REAL_ROBOT_DURATION, summary

        for deadline in args.deadline:
            for v in (0.4, 0.5):
                r = nmpc.closed_loop(nmpc.WalkingNMPC(**nmpc.SCHEDULED_ROBOT, v_target=v, solve_deadline=deadline),
                                     REAL_ROBOT_DURATION, plan_first=True)
                s = summary(r)
                print(f"deadline {1000 * deadline:.1f} ms, {v} m/s: {s['status']} at {s['duration_s']:.2f} s, "
                      f"{s['steps']} steps, fell {s['fell']}, slipped {s['slipped']}, flight "
                      f"{s['flight_fraction']:.4f}, period-1 {s['period_one']}, |F_leg| {s['peak_leg_force_N']:.1f} N, "
                      f"p50/p90/p99 {s['median_solve_ms']:.1f}/{s['p90_solve_ms']:.1f}/{s['p99_solve_ms']:.1f} ms, "
                      f"max {1000 * r.solve_times.max():.1f} ms, misses {s['deadline_misses']}/{s['solves']}, "
                      f"stopped {r.deadline.stopped}, unconverged applied {s['unconverged_applied']}, "
                      f"load {os.getloadavg()}", flush=True)
        return
    for deadline in args.deadline:
        stopped_seconds, all_seconds = [], []

        class Recorded(nmpc.WalkingNMPC):
            def solve(self, t, x):
                r = super().solve(t, x)
                all_seconds.append(r.seconds)
                if r.stopped:
                    stopped_seconds.append(r.seconds)
                return r

        c = Recorded(**nmpc.SCHEDULED_ROBOT, v_target=args.v, solve_deadline=deadline)
        r = nmpc.closed_loop(c, args.duration, plan_first=True)
        limit = deadline - nmpc.DEADLINE_MARGIN
        over = np.asarray(stopped_seconds) - limit
        print(f"deadline {1000 * deadline:.1f} ms (max_wall_time {1000 * limit:.1f} ms), {r.status} at "
              f"{r.t[-1]:.2f} s: {len(stopped_seconds)} of {len(all_seconds)} solves stopped; overrun past "
              f"max_wall_time p50/p99/max {1000 * np.median(over) if len(over) else float('nan'):.2f}/"
              f"{1000 * np.percentile(over, 99) if len(over) else float('nan'):.2f}/"
              f"{1000 * over.max() if len(over) else float('nan'):.2f} ms; largest solve "
              f"{1000 * max(all_seconds):.2f} ms, solves > deadline {int(np.sum(np.asarray(all_seconds) > deadline))}; "
              f"load {os.getloadavg()}", flush=True)


if __name__ == "__main__":
    main()
