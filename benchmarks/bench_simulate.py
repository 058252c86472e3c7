"""Benchmark of the hybrid simulation (issue 4): the straightforward port vs the compiled engine.

In one process:

1. **baseline**, written out below as a fixed reference: sympy-lambdified M, C, G (numpy), scipy
   ``solve_ivp`` RK45 step by step with the course's events, a Python controller and the impact map;
2. ``simulate()`` (the default engine, compiled) on the default 10-step gait;
3. ``simulate_many`` on 200 perturbed gaits (2 workers, with Solutions + analysed metrics, and the
   metrics-only mode) against the serial compiled path ``[analyse(simulate(...)) for ...]``;
4. the first-call time in fresh processes (``--no-first-call`` skips it): a cold numba cache (compiles
   everything) and then a warm one (loads the machine code); ``--first-call-against CHECKOUT`` times
   another checkout the same way, interleaved, and prints the CPU-time ratio.

``--steady-against CHECKOUT`` only compares the steady-state CPU time of walks and batches with another
checkout, interleaved in fresh processes. ``--instructions`` makes that comparison count machine
instructions instead (valgrind's callgrind, instrumenting only the timed walks and batches): the count is the
same whatever else the machine is doing, so a shared or loaded machine gives the same ratio as a quiet one.

Prints medians and ratios. Run:  python benchmarks/bench_simulate.py [--repeats N] [--no-first-call | --first-call-only]
      [--first-call-against CHECKOUT] [--steady-against CHECKOUT [--instructions]]
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import sympy as sp
from scipy.integrate import solve_ivp

import bipedlab
from bipedlab import VirtualConstraintPD, analyse, simulate
from bipedlab.config import default_workers
from bipedlab.simulation.batch import simulate_many
from bipedlab.three_link.dynamics import symbolic_model
from bipedlab.three_link.impact import impact_map
from bipedlab.params import BipedParams
from bipedlab.simulation.hybrid import COURSE_DQ0, COURSE_Q0

N_BATCH = 200


# ------------------------------------------------------------------ the straightforward port (baseline)

def make_baseline(params: BipedParams):
    """The port the issue describes, kept here verbatim so it stays a fixed reference."""
    s = symbolic_model()
    M_f = sp.lambdify((s.q, s.params), s.M, "numpy")
    C_f = sp.lambdify((s.q, s.dq, s.params), s.C, "numpy")
    G_f = sp.lambdify((s.q, s.params), s.G, "numpy")
    B = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]])
    par = params.as_tuple()
    l1, l2 = params.l1, params.l2
    limit = params.torque_limit

    def run(q0, dq0, controller, num_steps=10):
        def rhs(t, x):
            q, dq = x[:3], x[3:]
            u = np.clip(controller(q, dq), -limit, limit)
            M = np.array(M_f(q, par), dtype=float)
            C = np.array(C_f(q, dq, par), dtype=float)
            G = np.array(G_f(q, par), dtype=float).reshape(3)
            return np.concatenate((dq, np.linalg.solve(M, B @ u - C @ dq - G)))

        def impact(t, x):
            return l1 * np.cos(x[0]) - l2 * np.cos(x[1]) + 0.01 * np.cos(x[0]) + 1e-4

        def hip_down(t, x):
            return l1 * np.cos(x[0])

        def torso_down(t, x):
            return np.pi / 2 - abs(x[2])

        for e in (impact, hip_down, torso_down):
            e.terminal, e.direction = True, -1
        t0, q, dq, r0 = 0.0, np.asarray(q0, float), np.asarray(dq0, float), 0.0
        times = []
        for _ in range(num_steps):
            grid = t0 + 1e-3 * np.arange(2001)
            sol = solve_ivp(rhs, (t0, grid[-1]), np.concatenate((q, dq)), method="RK45", t_eval=grid,
                            events=(impact, hip_down, torso_down), rtol=1e-5, atol=1e-6)
            if not len(sol.t_events[0]):
                break
            t0 = float(sol.t_events[0][0])
            x = sol.y_events[0][0]
            times.append(t0)
            r0 += l1 * np.sin(x[0]) - l2 * np.sin(x[1])
            q, dq = impact_map(x[:3], x[3:], params)
        return np.array(times)

    return run


# ----------------------------------------------------------------------------------------- helpers

def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), times


def perturbed(n, seed=0):
    rng = np.random.default_rng(seed)
    q0s = np.asarray(COURSE_Q0) + rng.normal(0, 0.01, (n, 3))
    dq0s = np.asarray(COURSE_DQ0) + rng.normal(0, 0.2, (n, 3))
    return q0s, dq0s


FIRST_CALL = (
    "import time; c = time.process_time(); t = time.perf_counter(); import bipedlab; t1 = time.perf_counter(); "
    "bipedlab.default_walk(); t2 = time.perf_counter(); c2 = time.process_time(); bipedlab.default_walk(); "
    "t3 = time.perf_counter(); print(t1 - t, t2 - t1, t3 - t2, c2 - c, bipedlab.__file__)"
)


def first_call_times(checkout=None):
    """(import, first default_walk, second default_walk, CPU of import + first walk) [s] in fresh processes:
    cold then warm numba cache. ``checkout``: run another copy of the package (its root directory) instead."""
    root = os.path.abspath(checkout) if checkout else os.path.dirname(os.path.dirname(bipedlab.__file__))
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=root)
        for label in ("cold cache", "warm cache"):
            # cwd = the checkout too: ``python -c`` puts the working directory first on sys.path
            text = subprocess.run([sys.executable, "-c", FIRST_CALL], env=env, cwd=root, check=True,
                                  capture_output=True, text=True).stdout
            *times, package = text.split()
            if not package.startswith(root):
                raise RuntimeError(f"the timed process imported {package}, not the package under {root}")
            out[label] = tuple(float(v) for v in times)
    return out


def print_first_calls(against=None, repeats=3):
    """Fresh-process timings of this package, and of ``against`` (another checkout) interleaved in the same
    run, with the ratio of the CPU time (import + first walk; wall time is at the mercy of other jobs)."""
    print("\nfirst call in a fresh process (import bipedlab / first default_walk / second; CPU of import + first):")
    runs = {"this": []} if against is None else {"this": [], "against": []}
    for _ in range(repeats if against is not None else 1):
        for name in runs:
            runs[name].append(first_call_times(None if name == "this" else against))
    for name, results in runs.items():
        for label in ("cold cache", "warm cache"):
            for imp, first, second, cpu in (r[label] for r in results):
                tag = "" if against is None else f"{name:8s}"
                print(f"  {tag}{label}: {imp:.2f} s / {first:.2f} s / {second * 1e3:.1f} ms; CPU {cpu:.2f} s")
    if against is not None:
        for label in ("cold cache", "warm cache"):
            this = statistics.median(r[label][3] for r in runs["this"])
            other = statistics.median(r[label][3] for r in runs["against"])
            print(f"  {label}: median CPU {this:.2f} s vs {other:.2f} s ({against}): ratio {this / other:.2f}")


def steady_child(walks: int, batches: int, mark_start: str, mark_between: str, mark_end: str) -> str:
    """The program of one fresh benchmark process: warm up (one untimed batch and 20 walks: a first call
    loads code and allocates, it is not the steady state), then ``walks`` default walks and ``batches``
    ``simulate_many`` batches of 200 perturbed gaits (1 worker), with ``mark_*`` statements around them."""
    return (
        "import sys, time, numpy as np; import bipedlab; from bipedlab import VirtualConstraintPD, simulate, "
        "simulate_many; q0, dq0 = bipedlab.COURSE_Q0, bipedlab.COURSE_DQ0; pd = VirtualConstraintPD(); "
        "simulate(q0, dq0, pd, 10); rng = np.random.default_rng(0); "
        "q0s = np.asarray(q0) + rng.normal(0, 0.01, (200, 3)); dq0s = np.asarray(dq0) + rng.normal(0, 0.2, (200, 3)); "
        "simulate_many(q0s, dq0s, pd, 10, workers=1); [simulate(q0, dq0, pd, 10) for _ in range(20)]; "
        f"{mark_start}; [simulate(q0, dq0, pd, 10) for _ in range({walks})]; {mark_between}; "
        f"[simulate_many(q0s, dq0s, pd, 10, workers=1) for _ in range({batches})]; {mark_end}; "
        "print(bipedlab.__file__)"
    )


STEADY = steady_child(600, 3, "c = time.process_time()", "c1 = time.process_time()",
                      "c2 = time.process_time(); print((c1 - c) / 3, (c2 - c1) / 3)")
"""CPU seconds of 200 walks (averaged over 600) and of one batch (averaged over 3)."""

CALLGRIND_MARKS = r"""
#include <valgrind/callgrind.h>
void bench_start(void) { CALLGRIND_ZERO_STATS; CALLGRIND_START_INSTRUMENTATION; }
void bench_dump(void) { CALLGRIND_DUMP_STATS; }
"""
"""valgrind's client requests, compiled into a small library the child calls through ctypes: counting starts
at the first timed walk, and each dump writes the count since the last one."""
INSTRUCTION_WALKS, INSTRUCTION_BATCHES = 100, 1


def callgrind_marks(workdir: str) -> str:
    """Compile :data:`CALLGRIND_MARKS` (gcc and valgrind's headers) and return the library's path."""
    source = os.path.join(workdir, "marks.c")
    library = os.path.join(workdir, "libmarks.so")
    with open(source, "w") as f:
        f.write(CALLGRIND_MARKS)
    subprocess.run(["gcc", "-shared", "-fPIC", "-O1", "-o", library, source], check=True)
    return library


def callgrind_total(path: str) -> int:
    """The instruction count (Ir) a callgrind dump file states."""
    with open(path) as f:
        for line in f:
            if line.startswith(("summary:", "totals:")):
                return int(line.split()[1])
    raise RuntimeError(f"no instruction total in {path}")


def count_instructions(root: str, workdir: str, library: str) -> tuple[float, float]:
    """Instructions of 200 walks and of one batch in a fresh process of ``root``, under callgrind."""
    marks = f"import ctypes; m = ctypes.CDLL({library!r}); m.bench_start()"
    program = steady_child(INSTRUCTION_WALKS, INSTRUCTION_BATCHES, marks, "m.bench_dump()", "m.bench_dump()")
    out = os.path.join(workdir, f"cg-{os.path.basename(root)}-{time.time_ns()}")
    text = subprocess.run(["valgrind", "--tool=callgrind", "--instr-atstart=no", f"--callgrind-out-file={out}",
                           sys.executable, "-c", program], env=dict(os.environ, PYTHONPATH=root), cwd=root,
                          check=True, capture_output=True, text=True).stdout
    if not text.split()[-1].startswith(root):
        raise RuntimeError(f"the counted process imported {text.split()[-1]}, not the package under {root}")
    walks, batch = (callgrind_total(f"{out}.{i}") for i in (1, 2))
    return walks * 200 / INSTRUCTION_WALKS, batch / INSTRUCTION_BATCHES


def print_steady_against(against, repeats=5, instructions=False):
    """CPU time of 200 default walks and of ``simulate_many`` on 200 perturbed gaits (1 worker), this
    checkout against ``against``, each in a fresh process with a warm numba cache (:func:`steady_child`),
    averaged over 600 walks and 3 batches, interleaved ``repeats`` times; prints the medians and the ratios
    (this / against). With ``instructions``, counts instructions under callgrind instead (100 walks and one
    batch per process; the count barely varies, so ``repeats`` can be 1)."""
    roots = {"this": os.path.dirname(os.path.dirname(bipedlab.__file__)), "against": os.path.abspath(against)}
    runs = {name: [] for name in roots}
    with tempfile.TemporaryDirectory() as workdir:
        library = callgrind_marks(workdir) if instructions else None
        for round_ in range(repeats + 1):  # the first round warms both numba caches
            for name, root in roots.items():
                if instructions and round_ > 0:
                    runs[name].append(count_instructions(root, workdir, library))
                    continue
                text = subprocess.run([sys.executable, "-c", STEADY], env=dict(os.environ, PYTHONPATH=root),
                                      cwd=root, check=True, capture_output=True, text=True).stdout
                walks, batch, package = text.split()
                if not package.startswith(root):
                    raise RuntimeError(f"the timed process imported {package}, not the package under {root}")
                runs[name].append((float(walks), float(batch)))
    unit = "instructions (callgrind)" if instructions else "CPU seconds"
    print(f"\nsteady state, {unit} (median of {repeats} interleaved fresh processes, warm caches):")
    for i, what in enumerate(("200 x simulate(10 steps)", "simulate_many(200 gaits, 1 worker)")):
        this = [r[i] for r in runs["this"][1:]]
        other = [r[i] for r in runs["against"][1:]]
        spread = (f" (this {min(this):.4g}-{max(this):.4g}, against {min(other):.4g}-{max(other):.4g})"
                  if repeats > 1 else "")
        print(f"  {what:38s}: {statistics.median(this):.4g} vs {statistics.median(other):.4g} ({against}): "
              f"ratio {statistics.median(this) / statistics.median(other):.3f}{spread}")


def machine():
    cpu = "unknown"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import numba
    import scipy

    return {
        "nproc": os.cpu_count(),
        "usable cores": default_workers(),
        "cpu": cpu,
        "python": platform.python_version(),
        "numba": numba.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "load average (1 min) at start": os.getloadavg()[0],
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7, help="repetitions of the slow timings (median)")
    ap.add_argument("--no-first-call", action="store_true", help="skip the fresh-process compile timings")
    ap.add_argument("--first-call-against", metavar="CHECKOUT", help="also time the first call of another "
                    "checkout of bipedlab (its root directory, e.g. a git worktree of an older commit), "
                    "interleaved with this one")
    ap.add_argument("--first-call-only", action="store_true", help="only the fresh-process timings")
    ap.add_argument("--steady-against", metavar="CHECKOUT", help="only the steady-state CPU time of walks and "
                    "batches, this checkout against another, interleaved in fresh processes")
    ap.add_argument("--instructions", action="store_true", help="with --steady-against: count instructions "
                    "under valgrind's callgrind instead of CPU time (independent of the machine's load)")
    args = ap.parse_args(argv)

    info = machine()
    print("machine:", ", ".join(f"{k} {v}" for k, v in info.items()))
    if args.steady_against:
        print_steady_against(args.steady_against, repeats=args.repeats, instructions=args.instructions)
        return 0
    if args.first_call_only:
        print_first_calls(args.first_call_against, repeats=args.repeats if args.first_call_against else 1)
        return 0
    params = BipedParams()
    pd = VirtualConstraintPD()

    # warm everything up (compiled cache load, sympy derivations)
    simulate(COURSE_Q0, COURSE_DQ0, pd, 10)
    simulate_many(*perturbed(4), pd, metrics_only=True)
    baseline = make_baseline(params)
    ref_times = baseline(COURSE_Q0, COURSE_DQ0, pd)
    sol = simulate(COURSE_Q0, COURSE_DQ0, pd, 10)
    print(f"baseline vs compiled impact times: max |dt| = {np.max(np.abs(ref_times - sol.impact_times)):.2e} s")

    t_base, _ = median_time(lambda: baseline(COURSE_Q0, COURSE_DQ0, pd), args.repeats)
    t_scipy, _ = median_time(lambda: simulate(COURSE_Q0, COURSE_DQ0, pd, 10, engine="scipy"), args.repeats)
    t_comp, _ = median_time(lambda: simulate(COURSE_Q0, COURSE_DQ0, pd, 10), max(50, 10 * args.repeats))
    print("\nsingle simulation, default 10-step gait (median):")
    print(f"  baseline (lambdify M, C, G + solve_ivp + Python controller): {t_base * 1e3:8.1f} ms")
    print(f"  simulate(engine='scipy')                                    : {t_scipy * 1e3:8.1f} ms")
    print(f"  simulate() (compiled)                                       : {t_comp * 1e3:8.2f} ms")
    print(f"  ratio baseline / compiled: {t_base / t_comp:6.0f}x   (scipy path / compiled: {t_scipy / t_comp:.0f}x)")

    q0s, dq0s = perturbed(N_BATCH)
    workers = default_workers()

    def serial():
        return [analyse(simulate(a, b, pd, 10)) for a, b in zip(q0s, dq0s)]

    # Interleaved (round-robin) repetitions, so that load from other processes hits every variant alike.
    variants = {
        "serial_sim": lambda: [simulate(a, b, pd, 10) for a, b in zip(q0s, dq0s)],
        "serial": serial,
        "many1": lambda: simulate_many(q0s, dq0s, pd, 10, workers=1),
        "many": lambda: simulate_many(q0s, dq0s, pd, 10, workers=workers),
        "light": lambda: simulate_many(q0s, dq0s, pd, 10, workers=workers, metrics_only=True),
    }
    samples = {k: [] for k in variants}
    for _ in range(max(5, args.repeats)):
        for key, fn in variants.items():
            samples[key].append(median_time(fn, 1)[0])
    med = {k: statistics.median(v) for k, v in samples.items()}
    t_serial_sim, t_serial, t_many1, t_many, t_light = (med[k] for k in ("serial_sim", "serial", "many1", "many", "light"))
    walked = simulate_many(q0s, dq0s, pd, 10, metrics_only=True).completed.sum()
    print(f"\nbatch of {N_BATCH} perturbed gaits ({walked} complete 10 steps), {workers} workers (median):")
    print(f"  serial compiled, simulate() only              : {t_serial_sim * 1e3:8.1f} ms")
    print(f"  serial compiled, analyse(simulate())          : {t_serial * 1e3:8.1f} ms")
    print(f"  simulate_many(workers=1)                      : {t_many1 * 1e3:8.1f} ms")
    print(f"  simulate_many(workers={workers})                      : {t_many * 1e3:8.1f} ms"
          f"   throughput ratio vs serial: {t_serial / t_many:.2f}x")
    print(f"  simulate_many(workers={workers}, metrics_only=True)   : {t_light * 1e3:8.1f} ms"
          f"   throughput ratio vs serial: {t_serial / t_light:.2f}x")
    print(f"  parallel speed-up of the same work, simulate_many workers=1 / workers={workers}: {t_many1 / t_many:.2f}x")
    print(f"  per simulation: serial {t_serial / N_BATCH * 1e3:.2f} ms, batch {t_many / N_BATCH * 1e3:.2f} ms, "
          f"metrics-only {t_light / N_BATCH * 1e3:.2f} ms")

    if not args.no_first_call:
        print_first_calls(args.first_call_against, repeats=args.repeats if args.first_call_against else 1)
    print(f"\nload average (1 min) at the end: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
