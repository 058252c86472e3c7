"""Speed of the NMPC controllers in closed loop on the continuous plant.

Reports, per run: median and p90 solve time, median solver iterations, convergence rate, the real-time
factor (simulated time / wall time of the whole loop, solves plus plant), forward steps and falls. The
baseline in the same run is the plant alone (CVODES over the same simulated time with the input held at
zero), so "RTF plant / RTF loop" says how much of the time the optimiser takes. Each controller is built
(and, when compiled, its NLP loaded from the cache or compiled) before the clock starts; the build time is
printed separately, with the cold compile time when the cache missed.

Runs (the levers of the speed-up, each against the others in the same run):

* ``walking, VM``: the walking NMPC with CasADi's virtual machine (``compiled=False``, SX expanded), IPOPT;
* ``walking, compiled``: the default, its NLP compiled to C once and loaded from the cache
  (:mod:`bipedlab.controllers.casadi_compile`), IPOPT;
* ``walking, compiled, fatrop``: the same with the structure-exploiting solver fatrop;
* ``walking, fatrop, VM``: fatrop uncompiled;
* ``report, ...``: the report's formulations (``--report``; about 1 s per solve uncompiled).

    python benchmarks/bench_nmpc.py [--duration 3.0] [--report] [--only compiled,fatrop]

The cache directory is ``$BIPEDLAB_CASADI_CACHE`` (default ``~/.cache/bipedlab/casadi``); point it at an
empty directory to measure the cold compile.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from bipedlab.controllers import nmpc
from bipedlab import continuous as cm

RUNS = {
    "walking, VM": lambda: nmpc.WalkingNMPC(compiled=False),
    "walking, compiled": lambda: nmpc.WalkingNMPC(),
    "walking, compiled, fatrop": lambda: nmpc.WalkingNMPC(solver="fatrop"),
    "walking, fatrop, VM": lambda: nmpc.WalkingNMPC(solver="fatrop", compiled=False),
}
REPORT_RUNS = {
    "report, fixed legs": lambda: nmpc.ReportNMPC(),
    "report, variable legs": lambda: nmpc.ReportNMPC(variable_legs=True),
}


def plant_rtf(duration: float) -> float:
    plant = cm.Plant(cm.DEFAULT_CONTINUOUS_PARAMS, interval=0.025, samples=10)
    x = cm.standing_state()
    plant.step(x, np.zeros(cm.NW))  # warm-up
    start = time.perf_counter()
    for _ in range(int(round(duration / 0.025))):
        x = plant.step(x, np.zeros(cm.NW))[-1]
    return duration / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds per run")
    parser.add_argument("--report", action="store_true", help="also run the (slow) report formulations")
    parser.add_argument("--only", default="", help="comma-separated substrings: run only the matching runs")
    args = parser.parse_args()
    runs = dict(RUNS, **(REPORT_RUNS if args.report else {}))
    if args.only:
        keys = [s.strip() for s in args.only.split(",")]
        runs = {k: v for k, v in runs.items() if any(s in k for s in keys)}
    rtf0 = plant_rtf(args.duration)
    print(f"baseline: plant alone (CVODES, passive, 25 ms intervals): real-time factor {rtf0:.1f}")
    print(f"{'run':27s} {'build s':>8s} {'compile s':>9s} {'solves':>6s} {'median ms':>9s} {'p90 ms':>7s} "
          f"{'iters':>5s} {'conv %':>6s} {'RTF':>6s} {'steps':>5s} {'fell':>5s}")
    for name, make in runs.items():
        start = time.perf_counter()
        controller = make()
        controller.build()
        build = time.perf_counter() - start
        info = controller.compile_info
        compile_s = "-" if info is None else ("cached" if info.cached else f"{info.seconds:.1f}")
        r = nmpc.closed_loop(controller, args.duration)
        print(f"{name:27s} {build:8.1f} {compile_s:>9s} {len(r.solve_times):6d} {1000 * np.median(r.solve_times):9.1f} "
              f"{1000 * np.percentile(r.solve_times, 90):7.1f} {np.median(r.iterations):5.0f} "
              f"{100 * r.convergence_rate:6.0f} {r.real_time_factor:6.3f} {r.steps:5d} {str(r.fell):>5s}", flush=True)


if __name__ == "__main__":
    main()
