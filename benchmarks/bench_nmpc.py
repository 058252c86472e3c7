"""Speed of the NMPC controllers in closed loop on the continuous plant.

Reports, per formulation: median and p90 solve time, median IPOPT iterations, convergence rate and the
real-time factor (simulated time / wall time of the whole loop, solves plus plant). The baseline in the same
run is the plant alone (CVODES over the same simulated time with the input held at zero), so the ratio
"loop / plant" says how much of the time the optimiser takes.

    python benchmarks/bench_nmpc.py [--duration 1.0] [--walking-only] [--jit]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from bipedlab import nmpc
from bipedlab.models import continuous as cm


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=1.0, help="simulated seconds per formulation")
    parser.add_argument("--walking-only", action="store_true", help="skip the (slow) report formulations")
    parser.add_argument("--jit", action="store_true", help="also run the walking NMPC with jit-compiled NLP "
                        "functions (gcc; the compile time is counted in the wall time of that run)")
    args = parser.parse_args()
    controllers = {}
    if not args.walking_only:
        controllers["report, fixed legs"] = nmpc.ReportNMPC()
        controllers["report, variable legs"] = nmpc.ReportNMPC(variable_legs=True)
    controllers["walking"] = nmpc.WalkingNMPC()
    if args.jit:
        controllers["walking, jit"] = nmpc.WalkingNMPC(jit=True)
    plant = cm.Plant(cm.DEFAULT_CONTINUOUS_PARAMS, interval=0.02, samples=10)
    x = cm.standing_state()
    plant.step(x, np.zeros(cm.NW))  # warm-up
    start = time.perf_counter()
    for _ in range(int(round(args.duration / 0.02))):
        x = plant.step(x, np.zeros(cm.NW))[-1]
    plant_rtf = args.duration / (time.perf_counter() - start)
    print(f"baseline: plant alone (CVODES, passive, 20 ms intervals): real-time factor {plant_rtf:.1f}")
    print(f"{'formulation':24s} {'solves':>6s} {'median ms':>10s} {'p90 ms':>8s} {'iters':>6s} {'conv %':>7s} "
          f"{'RTF':>7s} {'steps':>6s} {'fell':>5s}")
    for name, controller in controllers.items():
        r = nmpc.closed_loop(controller, args.duration)
        print(f"{name:24s} {len(r.solve_times):6d} {1000 * np.median(r.solve_times):10.0f} "
              f"{1000 * np.percentile(r.solve_times, 90):8.0f} {np.median(r.iterations):6.0f} "
              f"{100 * r.convergence_rate:7.0f} {r.real_time_factor:7.3f} {r.steps:6d} {str(r.fell):>5s}")


if __name__ == "__main__":
    main()
