"""Benchmark of the virtual-oscillator controller (issue 9), all measured in one process:

1. a 20-step VMC walk from the course start (the report's optimised set) on the compiled path against
   the scipy path (``simulate(..., engine="scipy")``, the same law called from Python): median times and
   their ratio (target >= 50x);
2. the push sweep over 8 phases of the gait cycle (push and pull thresholds, :func:`push_phase_sweep`);
3. the noise survival matrix (6 coordinates, 6 seeds, 1 kHz sampled control, :func:`noise_tolerance`),
   from the course start and from the gait cycle.

Targets for 2 and 3: <= 30 s each on the 2-core machine. Run:  python benchmarks/bench_vmc.py [--repeats N]
"""
from __future__ import annotations

import argparse
import os
import statistics
import time

from bipedlab import COURSE_DQ0, COURSE_Q0, simulate
from bipedlab.config import default_workers
from bipedlab.controllers.vmc import VMCOscillators
from bipedlab.analysis.robustness import gait_cycle, noise_tolerance, push_phase_sweep


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="repetitions of the scipy walk (median)")
    args = ap.parse_args(argv)
    workers = default_workers()
    print(f"machine: {os.cpu_count()} cpus, {workers} usable, load average {os.getloadavg()[0]:.2f}")
    c = VMCOscillators()
    simulate(COURSE_Q0, COURSE_DQ0, c, 20)  # warm-up: load the compiled law and engine
    simulate(COURSE_Q0, COURSE_DQ0, c, 2, engine="scipy")

    # interleaved so that load from other processes hits both alike
    compiled, scipy = [], []
    for _ in range(max(3, args.repeats)):
        scipy.append(median_time(lambda: simulate(COURSE_Q0, COURSE_DQ0, c, 20, engine="scipy"), 1))
        compiled.append(median_time(lambda: simulate(COURSE_Q0, COURSE_DQ0, c, 20, engine="compiled"), 20))
    t_s, t_c = statistics.median(scipy), statistics.median(compiled)
    a = simulate(COURSE_Q0, COURSE_DQ0, c, 20, engine="compiled")
    b = simulate(COURSE_Q0, COURSE_DQ0, c, 20, engine="scipy")
    drift = abs(a.impact_times[-1] - b.impact_times[-1])
    print("\n20-step VMC walk from the course start (median):")
    print(f"  scipy path   : {t_s * 1e3:9.1f} ms")
    print(f"  compiled path: {t_c * 1e3:9.2f} ms")
    print(f"  ratio scipy / compiled: {t_s / t_c:.0f}x   (last impact time differs by {drift:.1e} s)")

    t = time.perf_counter()
    sweep = push_phase_sweep(c, workers=workers)
    t_sweep = time.perf_counter() - t
    sims = sum(r.simulations for r in sweep.thresholds)
    print(f"\npush sweep, 8 phases x (push, pull): {t_sweep:.1f} s ({sims} simulations, {workers} threads)")

    t = time.perf_counter()
    start = noise_tolerance(c, workers=workers)
    t_start = time.perf_counter() - t
    cycle = gait_cycle(simulate(COURSE_Q0, COURSE_DQ0, c, 60), after_time=3.0)
    t = time.perf_counter()
    on_cycle = noise_tolerance(c, q0=cycle.q, dq0=cycle.dq, workers=workers)
    t_cycle = time.perf_counter() - t
    print(f"noise matrix from the course start: {t_start:.1f} s ({start.simulations} simulations)")
    print(f"noise matrix from the gait cycle  : {t_cycle:.1f} s ({on_cycle.simulations} simulations)")


if __name__ == "__main__":
    main()
