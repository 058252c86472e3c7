"""Real time of the walking NMPC as a student meets it, against the old implementation in the same run.

Two modes.

**Real time** (the default). Every measurement runs in a fresh Python process, as a notebook kernel or a
script starts, with a warm cache (an untimed first process per implementation fills it):

* *ready*: ``import bipedlab`` (timed on its own), then ``WalkingNMPC()`` and ``build()``: the seconds until
  the controller is ready to solve (importing the NMPC module included);
* *call*: ``closed_loop(WalkingNMPC(v_target=v), duration)`` (the defaults: the robot of issue 17) for
  v = 0.3, 0.4, 0.5 m/s, timed from before
  the constructor to the return. Per run: the **wall-clock factor** (simulated time / that wall time: what a
  student waits, the set-up included) and the **loop factor** (simulated time / wall time of the control
  loop alone, as the result reports it), and the CPU seconds of the call (less sensitive to the load of a
  shared machine than its wall time); the solve time median, p90 and p99; the **deadline misses**
  (solves longer than the control interval dt) and the **unconverged solves applied** (every solve's
  input is applied); the IPOPT iterations of the call (``iters``: the same on a loaded machine, so a
  comparison of two implementations that a busy machine blurs still shows in them); forward steps and falls.

``--old DIR`` is a checkout of the previous implementation (e.g. a detached worktree of main,
``git worktree add --detach DIR main``) whose defaults were the first walking formulation; the first
formulation in this code (``first``, :data:`~bipedlab.controllers.nmpc.FIRST_WALKING`) then runs too, so
``first / old`` compares like with like; the processes run interleaved (robot, first, old, robot, ...), so all
see the same machine state. The machine (cores, Python, CasADi) and the load average
before each process are printed. ``--store`` writes the table to ``docs/results/nmpc_benchmark.json``
(:mod:`bipedlab.course.results`: date, machine, command, load), which notebook 07 loads.

**Levers** (``--levers``): the solve time against dt for the levers of the speed-up, in this process, each
run from standing for ``--duration`` seconds, on the first walking formulation (FIRST_WALKING): CasADi's virtual machine against the compiled NLP, IPOPT
with the options tuned for the warm start (``tuned_ipopt=True``), one SQP iteration per
interval (``sqpmethod`` with ``qrqp``: a real-time iteration), fatrop, a horizon of 12 instead of 16, collocation degree 2 and 3 instead of 1.
A lever's first build compiles its NLP (minutes, once per machine; printed). ``--report`` adds the
report's formulations. ``--store`` writes ``docs/results/nmpc_speed.json``.

**Solvers** (``--solvers``): REAL_ROBOT's NLP solved by IPOPT and by fatrop on the same states, in one
process: a closed loop driven by IPOPT in which fatrop solves each state too (the same gait clock and
committed input, its own warm start), then fatrop's own closed loop. ``--store`` writes ``docs/results/nmpc_solvers.json``
after every state, so a solver that never returns leaves the states before it stored (``complete`` False,
``last_state_s`` the last state both solved).

    python benchmarks/bench_nmpc.py --solvers [--duration 6] [--target 0.4] [--store]
    python benchmarks/bench_nmpc.py [--duration 12] [--targets 0.3,0.4,0.5] [--old DIR] [--plain-code] [--tuned]
                                    [--repeats 1] [--store]
    python benchmarks/bench_nmpc.py --levers [--duration 3] [--only ...] [--report] [--store]

The cache directory is ``$BIPEDLAB_CASADI_CACHE`` (default ``~/.cache/bipedlab/casadi``); point it at an
empty directory to measure the cold compile.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from bipedlab.course.results import write_result

ROOT = Path(__file__).resolve().parents[1]
TARGETS = (0.3, 0.4, 0.5)
"""[m/s] The velocity targets of the real-time runs."""

CHILD = r"""
import json, sys, time
started = time.perf_counter()
import bipedlab
imported = time.perf_counter()
mode, root, v, duration = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
options = json.loads(sys.argv[5]) if len(sys.argv) > 5 else {}   # WalkingNMPC's options (the new code only)
assert bipedlab.__file__.startswith(root), (bipedlab.__file__, root)
from bipedlab.controllers import nmpc
nmpc_imported, cpu_imported = time.perf_counter(), time.process_time()
out = {"import_bipedlab_s": imported - started, "import_nmpc_s": nmpc_imported - imported}
if mode == "ready":
    controller = nmpc.WalkingNMPC(v_target=v, **options)
    controller.build()
    out["ready_s"] = time.perf_counter() - imported
    out["ready_after_nmpc_import_cpu_s"] = time.process_time() - cpu_imported
    out["compiled_cached"] = None if controller.compile_info is None else controller.compile_info.cached
else:
    controller = nmpc.WalkingNMPC(v_target=v, **options)
    r = nmpc.closed_loop(controller, duration)
    call, call_cpu = time.perf_counter() - nmpc_imported, time.process_time() - cpu_imported
    st = 1000 * r.solve_times
    out.update(
        simulated_s=float(r.t[-1]), call_s=call, call_cpu_s=call_cpu, wall_clock_factor=float(r.t[-1]) / call,
        loop_factor=float(getattr(r, "loop_factor", None) or r.real_time_factor),
        reported_wall_clock_factor=getattr(r, "wall_clock_factor", None), dt_ms=1000 * controller.dt,
        solves=len(st), median_solve_ms=float(np.median(st)), p90_solve_ms=float(np.percentile(st, 90)),
        p99_solve_ms=float(np.percentile(st, 99)), max_solve_ms=float(st.max()),
        deadline_misses=int(np.sum(st > 1000 * controller.dt)),
        unconverged_applied=int(np.sum(~np.asarray(r.converged, dtype=bool))), steps=int(r.steps),
        fell=bool(r.fell), status=r.status, iterations=int(np.sum(r.iterations)))
print("RESULT " + json.dumps(out))
""".replace("import json, sys, time", "import json, sys, time\nimport numpy as np", 1)


def machine_line() -> str:
    import casadi

    return (f"machine: {os.cpu_count()} cores (nproc), Python {platform.python_version()}, CasADi "
            f"{casadi.__version__}, {platform.platform()}")


def load_now() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def child(root: Path, mode: str, v: float, duration: float, options: dict | None = None) -> dict:
    """One fresh process on the implementation at ``root`` (WalkingNMPC with ``options``); its figures, with
    the load before it started."""
    env = dict(os.environ, PYTHONPATH=str(root))
    load = load_now()
    run = subprocess.run([sys.executable, "-c", CHILD, mode, str(root), str(v), str(duration),
                          json.dumps(options or {})], cwd=str(root),
                         env=env, capture_output=True, text=True)
    lines = [line for line in run.stdout.splitlines() if line.startswith("RESULT ")]
    if run.returncode != 0 or not lines:
        raise RuntimeError(f"the {mode} process on {root} failed:\n{run.stderr[-3000:]}")
    return dict(json.loads(lines[-1][len("RESULT "):]), load_before=load)


def real_time(args) -> dict:
    from bipedlab.controllers.nmpc import FIRST_WALKING

    # name: (checkout, WalkingNMPC's options); "robot": the defaults, WalkingNMPC(v_target=v), issue 17's figure
    implementations = {"robot": (ROOT, {})}
    if args.old:  # the first formulation in this code and in the old checkout (whose defaults it was): like with like
        implementations["first"] = (ROOT, dict(FIRST_WALKING))
    if args.plain_code:  # the robot's NLP compiled with -O1, as the other formulations' (the defaults: -O3)
        implementations["robot -O1"] = (ROOT, {"optimised_code": False})
    if args.tuned:  # the first formulation with IPOPT's options for the warm start
        implementations["tune"] = (ROOT, dict(FIRST_WALKING, tuned_ipopt=True))
    if args.old:
        implementations["old"] = (Path(args.old).resolve(), {})
    targets = [float(v) for v in args.targets.split(",")]
    print(machine_line())
    print(f"load average before: {load_now()}; simulated {args.duration:g} s per call, {args.repeats} repeat(s)")
    for name, (root, options) in implementations.items():  # untimed: fills the caches (compiles the NLP when
        warm = child(root, "ready", targets[0], args.duration, options)  # cold, derives the loop's functions)
        child(root, "call", targets[0], 0.05, options)
        print(f"warm-up {name} ({root}): ready in {warm['ready_s']:.2f} s, library was cached: "
              f"{warm['compiled_cached']}", flush=True)
    table = {"duration_s": args.duration, "targets_m_s": targets, "repeats": args.repeats,
             "implementations": {k: str(root) + (f" {options}" if options else "")
                                 for k, (root, options) in implementations.items()}, "ready": {}, "calls": {}}
    # "outside s": the call's seconds outside the control loop (set-up and wrap-up): call s - simulated / loop x
    print(f"{'impl':9s} {'v':>4s} {'load 1m':>7s} {'call s':>7s} {'cpu s':>6s} {'outside s':>9s} {'wall x':>6s} "
          f"{'loop x':>6s} {'med ms':>6s} {'p90 ms':>6s} {'p99 ms':>6s} {'miss':>5s} {'unconv':>6s} {'iters':>5s} "
          f"{'steps':>5s} {'fell':>5s}")
    for repeat in range(args.repeats):
        for name, (root, options) in implementations.items():
            r = child(root, "ready", targets[0], args.duration, options)
            table["ready"].setdefault(name, []).append(r)
            print(f"{name:9s} ready: import bipedlab {r['import_bipedlab_s']:.3f} s, then import nmpc + WalkingNMPC() "
                  f"+ build() {r['ready_s']:.2f} s (nmpc import {r['import_nmpc_s']:.2f} s), load {r['load_before']}",
                  flush=True)
        for v in targets:
            for name, (root, options) in implementations.items():
                r = child(root, "call", v, args.duration, options)
                table["calls"].setdefault(name, {}).setdefault(str(v), []).append(r)
                outside = r["call_s"] - r["simulated_s"] / r["loop_factor"]
                print(f"{name:9s} {v:4.2f} {r['load_before'][0]:7.2f} {r['call_s']:7.1f} {r['call_cpu_s']:6.1f} "
                      f"{outside:9.1f} {r['wall_clock_factor']:6.3f} {r['loop_factor']:6.3f} "
                      f"{r['median_solve_ms']:6.1f} {r['p90_solve_ms']:6.1f} {r['p99_solve_ms']:6.1f} "
                      f"{r['deadline_misses']:5d} {r['unconverged_applied']:6d} {r.get('iterations', -1):5d} "
                      f"{r['steps']:5d} {str(r['fell']):>5s}",
                      flush=True)
    for name in [n for n in ("first", "tune") if n in implementations and "old" in implementations]:
        print(f"{name} / old, same run (ratios of medians over the calls; > 1: {name} is faster):")
        ratios = table.setdefault(f"ratios_{name}_over_old", {})
        for key in ("wall_clock_factor", "loop_factor"):
            this = np.median([r[key] for runs in table["calls"][name].values() for r in runs])
            old = np.median([r[key] for runs in table["calls"]["old"].values() for r in runs])
            ratios[key] = float(this / old)
            print(f"  {key}: {this:.3f} / {old:.3f} = {this / old:.2f}")
        this = np.median([r["ready_s"] for r in table["ready"][name]])
        old = np.median([r["ready_s"] for r in table["ready"]["old"]])
        ratios["ready_s_old_over_new"] = float(old / this)
        print(f"  ready: old {old:.2f} s / {name} {this:.2f} s = {old / this:.1f}x sooner")
    print(f"load average after: {load_now()}")
    return table


LEVERS = {
    "walking, VM": dict(compiled=False),
    "walking, compiled": dict(),  # the first formulation as it is: IPOPT, compiled
    "walking, tuned IPOPT (IPOPT_WARM_START, IPOPT_LINEAR_ALGEBRA)": dict(tuned_ipopt=True),
    "walking, sqpmethod + qrqp (RTI)": dict(solver="sqpmethod", max_iter=1),
    "walking, compiled, fatrop": dict(solver="fatrop"),
    "walking, horizon 12": dict(horizon=12),
    "walking, degree 2": dict(degree=2),
    "walking, degree 3": dict(degree=3),
}


def levers(args) -> dict:
    from bipedlab import continuous as cm
    from bipedlab.controllers import nmpc

    print(machine_line())
    print(f"load average before: {load_now()}; simulated {args.duration:g} s per run")
    runs = dict(LEVERS)
    if args.report:
        runs.update({"report, fixed legs": "report", "report, variable legs": "report_variable"})
    if args.only:
        keys = [s.strip() for s in args.only.split(",")]
        runs = {k: v for k, v in runs.items() if any(s in k for s in keys)}
    plant = cm.Plant(cm.DEFAULT_CONTINUOUS_PARAMS, interval=0.025, samples=10)
    x = cm.standing_state()
    plant.step(x, np.zeros(cm.NW))  # warm-up
    start = time.perf_counter()
    for _ in range(int(round(args.duration / 0.025))):
        x = plant.step(x, np.zeros(cm.NW))[-1]
    plant_factor = args.duration / (time.perf_counter() - start)
    table = {"duration": args.duration, "plant_real_time_factor": plant_factor, "runs": {}}
    print(f"baseline: plant alone (CVODES, passive, 25 ms intervals): {plant_factor:.1f}x real time")
    print(f"{'run':32s} {'build s':>7s} {'compile':>7s} {'med ms':>6s} {'p90 ms':>6s} {'p99 ms':>6s} {'miss':>4s} "
          f"{'unconv':>6s} {'iters':>5s} {'loop x':>6s} {'steps':>5s} {'fell':>5s} {'load':>5s}")
    for name, options in runs.items():
        if options == "report":
            controller = nmpc.ReportNMPC()
        elif options == "report_variable":
            controller = nmpc.ReportNMPC(variable_legs=True)
        else:
            controller = nmpc.WalkingNMPC(**{**nmpc.FIRST_WALKING, **options})
        start = time.perf_counter()
        controller.build()
        build = time.perf_counter() - start
        info = controller.compile_info
        compile_s = "-" if info is None else ("cached" if info.cached else f"{info.seconds:.0f}")
        r = nmpc.closed_loop(controller, args.duration)
        st = 1000 * r.solve_times
        row = {
            "build_s": build, "compile_s": None if info is None or info.cached else info.seconds,
            "solves": len(st), "median_solve_ms": float(np.median(st)), "p90_solve_ms": float(np.percentile(st, 90)),
            "p99_solve_ms": float(np.percentile(st, 99)), "deadline_misses": int(np.sum(st > 1000 * controller.dt)),
            "unconverged_applied": int(np.sum(~r.converged)), "median_iterations": float(np.median(r.iterations)),
            "converged_percent": 100 * r.convergence_rate, "loop_factor": r.loop_factor,
            "wall_clock_factor": r.wall_clock_factor, "steps": r.steps, "fell": r.fell, "fall_time": r.fall_time,
            "load_after": load_now()}
        table["runs"][name] = row
        print(f"{name:32s} {build:7.1f} {compile_s:>7s} {row['median_solve_ms']:6.1f} {row['p90_solve_ms']:6.1f} "
              f"{row['p99_solve_ms']:6.1f} {row['deadline_misses']:4d} {row['unconverged_applied']:6d} "
              f"{row['median_iterations']:5.0f} {r.loop_factor:6.3f} {r.steps:5d} {str(r.fell):>5s} "
              f"{row['load_after'][0]:5.2f}", flush=True)
    print(f"load average after: {load_now()}")
    return table


SOLVER_RUNS = {
    "IPOPT": {},  # REAL_ROBOT as it is
    "fatrop": {"solver": "fatrop"},
}
"""The solvers compared on the same states (``--solvers``): REAL_ROBOT with these options changed."""
def _percentiles(seconds) -> dict:
    ms = 1000 * np.asarray(seconds, dtype=float)
    return {"median_solve_ms": float(np.median(ms)), "p90_solve_ms": float(np.percentile(ms, 90)),
            "p99_solve_ms": float(np.percentile(ms, 99)), "max_solve_ms": float(ms.max())}


def _solver_row(times, iterations, converged, dt) -> dict:
    times = np.asarray(times, dtype=float)
    return {**_percentiles(times), "solves": len(times), "deadline_misses": int(np.sum(times > dt)),
            "converged_percent": 100 * float(np.mean(converged)), "median_iterations": float(np.median(iterations)),
            "max_iterations": int(np.max(iterations))}


def solvers(args) -> dict:
    """REAL_ROBOT's solvers on the same states: a closed loop driven by the first of ``runs`` (IPOPT), in
    which every other one solves the NLP of the same state at each interval (the same gait clock and
    committed input, its own warm start: as it would run on that robot); then a closed loop driven by each
    non-IPOPT run alone. One process, compiled NLPs (compiled before the timing)."""
    from bipedlab.controllers import nmpc

    runs = dict(SOLVER_RUNS)
    v, duration = args.target, args.duration
    print(machine_line())
    print(f"load average before: {load_now()}; REAL_ROBOT at {v} m/s, {duration:g} s from standing (plan_first)")
    controllers = {}
    for name, options in runs.items():
        start = time.perf_counter()
        c = nmpc.WalkingNMPC(**{**nmpc.REAL_ROBOT, **options}, v_target=v).build()
        info = c.compile_info
        print(f"  {name}: built in {time.perf_counter() - start:.1f} s "
              f"({'uncompiled' if info is None else 'cached' if info.cached else f'compiled in {info.seconds:.0f} s'})",
              flush=True)
        controllers[name] = c
    driver_name, *shadow_names = runs
    records = {name: ([], [], []) for name in runs}
    dt = controllers[driver_name].dt
    table = {"v_target_m_s": v, "duration_s": duration, "dt_ms": 1000 * dt, "driver": driver_name,
             "complete": False, "last_state_s": None, "same_states": {}, "median_ratio_to_driver": {},
             "closed_loops": {}}

    def snapshot(t):
        """The same-state table so far (stored after every state: a solver that never returns leaves the
        states before it in the file, and ``complete`` False)."""
        n = len(records[driver_name][0])
        table["last_state_s"], table["load_now"] = t, load_now()
        table["same_states"] = {name: _solver_row(*[r[:n] for r in records[name]], dt) for name in runs}
        table["median_ratio_to_driver"] = {
            name: float(np.median(np.asarray(records[name][0][:n]) / np.asarray(records[driver_name][0])))
            for name in shadow_names}
        if args.store:
            write_result("nmpc_solvers", table)

    class Shadowed(type(controllers[driver_name])):
        """The driver; before each of its solves, every shadow solves the same state."""

        def solve(self, t, x):
            for name in shadow_names:
                s = controllers[name]
                s.stance, s._t_touchdown, s._lifted = self.stance, self._t_touchdown, list(self._lifted)
                s._committed = self.committed_input
                r = s.solve(t, x)
                for store, value in zip(records[name], (r.seconds, r.iterations, r.converged)):
                    store.append(value)
                print(f"  t = {t:.3f} s, {name}: {1000 * r.seconds:.1f} ms, {r.iterations} iterations, converged "
                      f"{r.converged}", file=sys.stderr, flush=True)  # a solver that never returns: up to here
            own = super().solve(t, x)
            for store, value in zip(records[driver_name], (own.seconds, own.iterations, own.converged)):
                store.append(value)
            print(f"  t = {t:.3f} s, {driver_name}: {1000 * own.seconds:.1f} ms, {own.iterations} iterations, "
                  f"converged {own.converged}", file=sys.stderr, flush=True)
            snapshot(t)
            return own

    driver = controllers[driver_name]
    driver.__class__ = Shadowed
    for name in shadow_names:
        controllers[name].reset()
        controllers[name].plan_before_start(0.0, driver.default_x0())
    loop = nmpc.closed_loop(driver, duration, plan_first=True)
    table["driver_run"] = {"status": loop.status, "duration_s": float(loop.t[-1]), "steps": int(loop.steps)}
    snapshot(float(loop.t[-1]))
    same, ratio = table["same_states"], table["median_ratio_to_driver"]
    table["load_after_same_states"] = load_now()
    print(f"\nthe same {len(loop.solve_times)} states ({driver_name} drives: {loop.status} at {loop.t[-1]:.2f} s, "
          f"{loop.steps} steps), load after {table['load_after_same_states']}:")
    header = (f"{'solver':30s} {'p50 ms':>6s} {'p90 ms':>6s} {'p99 ms':>6s} {'max ms':>6s} {'miss':>9s} "
              f"{'conv %':>6s} {'iters':>5s} {'x IPOPT':>7s}")
    print(header)
    for name, r in same.items():
        print(f"{name:30s} {r['median_solve_ms']:6.1f} {r['p90_solve_ms']:6.1f} {r['p99_solve_ms']:6.1f} "
              f"{r['max_solve_ms']:6.1f} {r['deadline_misses']:4d}/{r['solves']:<4d} {r['converged_percent']:6.1f} "
              f"{r['median_iterations']:5.0f} {ratio.get(name, 1.0):7.3f}", flush=True)
    print(f"\neach alone in the closed loop ({duration:g} s at {v} m/s):")
    for name in shadow_names:
        c = controllers[name]
        r = nmpc.closed_loop(c, duration, plan_first=True)
        row = {**_solver_row(r.solve_times, r.iterations, r.converged, dt), "status": r.status,
               "duration_s": float(r.t[-1]), "steps": int(r.steps), "fell": bool(r.fell),
               "slipped": bool(r.slipped), "flight_fraction": r.flight_fraction,
               "peak_leg_force_N": r.peak_leg_force, "peak_friction_ratio": r.peak_friction_ratio,
               "unconverged_applied": r.deadline.unconverged_applied, "load_after": load_now()}
        table["closed_loops"][name] = row
        print(f"{name:30s} {r.status} at {r.t[-1]:.2f} s, {r.steps} steps, flight {r.flight_fraction:.3f}, "
              f"p50/p90/p99 {row['median_solve_ms']:.1f}/{row['p90_solve_ms']:.1f}/{row['p99_solve_ms']:.1f} ms, "
              f"misses {row['deadline_misses']}/{row['solves']}, converged {row['converged_percent']:.0f} %, "
              f"load {row['load_after']}", flush=True)
    table["complete"] = True
    print(f"load average after: {load_now()}")
    return table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--levers", action="store_true", help="the solve-time levers, in this process")
    parser.add_argument("--solvers", action="store_true", help="REAL_ROBOT: fatrop against IPOPT on the same "
                                                               "states, then fatrop's closed loop")
    parser.add_argument("--target", type=float, default=0.4, help="solvers: the velocity target [m/s]")
    parser.add_argument("--duration", type=float, default=None, help="simulated seconds per run (12; levers: 3)")
    parser.add_argument("--targets", default=",".join(map(str, TARGETS)), help="velocity targets [m/s]")
    parser.add_argument("--old", default="", help="a checkout of the old implementation, run interleaved")
    parser.add_argument("--repeats", type=int, default=1, help="calls per target and implementation")
    parser.add_argument("--report", action="store_true", help="levers: also the (slow) report formulations")
    parser.add_argument("--only", default="", help="levers: comma-separated substrings of the runs to run")
    parser.add_argument("--tuned", action="store_true", help="also the first formulation with tuned_ipopt=True")
    parser.add_argument("--plain-code", action="store_true",
                        help="also the robot with optimised_code=False (-O1; the defaults: -O3 -march=native)")
    parser.add_argument("--store", action="store_true", help="write docs/results/nmpc_benchmark.json "
                                                             "(levers: nmpc_speed.json)")
    args = parser.parse_args()
    from bipedlab.course.results import write_result

    if args.solvers:
        args.duration = 6.0 if args.duration is None else args.duration
        table = solvers(args)
        if args.store:
            print("stored:", write_result("nmpc_solvers", table))
        return
    if args.levers:
        args.duration = 3.0 if args.duration is None else args.duration
        table = levers(args)
        if args.store:
            print("stored:", write_result("nmpc_speed", table))
    else:
        args.duration = 12.0 if args.duration is None else args.duration
        table = real_time(args)
        if args.store:
            print("stored:", write_result("nmpc_benchmark", table))


if __name__ == "__main__":
    main()
