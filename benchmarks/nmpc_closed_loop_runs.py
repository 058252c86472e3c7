"""The full-length closed-loop runs of notebook 07, stored for its fast path.

Notebook 07 runs its NMPCs for a fraction of a second in CI. This script runs them as the full path does
(the report's two formulations for 1 s, the first walking formulation (``FIRST_WALKING``) for 12 s from standing, and its velocity
sweep 0.35-0.55 m/s over 12 s each; the push study is ``benchmarks/nmpc_push_study.py``) and, with ``--store``,
writes their figures with the date, the machine and the command to ``docs/results/nmpc_runs.json``
(:mod:`bipedlab.course.results`), which the notebook loads and shows.

    python benchmarks/nmpc_closed_loop_runs.py [--store] [--real-robot] [--scheduled] [--speed-range] [--force-stance]
        [--rate-servos]

``--real-robot`` runs only issue 17's robot and, with ``--store``, writes it to its own file,
``docs/results/nmpc_real_robot.json`` (so the runs above keep their own provenance): ``real_robot``,
``WalkingNMPC(**REAL_ROBOT, v_target=v)`` for 15 s from standing at 0.3, 0.4 and 0.5 m/s (Coulomb floor, leg
actuator, no-flight constraint, computation delay, the plan's friction cone; the first plan solved before the
start): steps, flight fraction, slip, peak |f_x| / f_z, peak |F_leg|, cost of transport (hip and leg),
solve-time p50 / p90 / p99, deadline misses, unconverged solves applied, and the step regularity
(:func:`bipedlab.continuous.touchdown.gait_regularity`, period-1 or not); and ``robot_levers``, the lever
table: REAL_ROBOT at 0.4 m/s for 6 s with one of the levers tried on it undone or changed
(:func:`robot_lever_options`), with the same figures. ``--levers`` runs the first walking formulation at
0.4 m/s for 15 s with each of the robot's constraints alone, and actuator + delay together (which of them
stops the walk), with the same figures (stored in ``nmpc_runs.json``).

``--scheduled`` runs the contact-scheduled predictor (issue 17's next lever), every run with every leg a rate
servo (:func:`rate_servos`, :data:`~bipedlab.controllers.nmpc.RATE_SERVOS`: the defaults before the fast gait's
legs were force-controlled, as these runs were stored): ``scheduled_robot``,
``WalkingNMPC(**RATE_SERVOS, v_target=v)`` for 15 s from standing at 0.3, 0.4 and 0.5 m/s, and in the same
run (the same load) ``real_robot`` at the same speeds, so that their solve times compare as ratios
(``solve_time_ratios``: REAL_ROBOT's p50 / p99 over the scheduled one's); ``slow_gait``,
``WalkingNMPC(**SLOW_WALK, v_target=v)`` at the same speeds (the slow walk's weighting, made for
0.3 m/s: the defaults' gait there); ``fast_gait_at_0.3``, the defaults without the gait schedule
(``gait="fast"``) at 0.3 m/s; ``sensor_noise``, the robot with the push study's sensor noise
(``SensorNoise(seed=s)``, seeds 0-2) at 0.4 and 0.5 m/s, and ``sensor_noise_stance`` with the noise derived
through the loaded foot (``model="stance kinematics"``); ``gait_scan``, each gait (``gait="slow"``,
``"fast"``) at :data:`GAIT_SCAN_TARGETS`, around the switch :data:`~bipedlab.controllers.nmpc.SLOW_SPEED`;
and ``scheduled_levers``:
the robot at 0.4 m/s for 6 s with fewer IPOPT iterations, a shorter horizon, or one of its levers undone
(:func:`scheduled_lever_options`); ``slow_levers``, the robot at 0.3 m/s (its slow gait) for 6 s with its
first-step lever undone (:func:`slow_lever_options`); ``tail_levers_undone``, the robot without the tail
levers (:data:`TAIL_LEVERS`) at every speed for 15 s. With ``--store`` into
``docs/results/nmpc_scheduled_contact.json``.

``--speed-range`` runs the robot as a student would, ``closed_loop(WalkingNMPC(v_target=v), 15.0)`` (the
defaults, from standing, no plan before the start), at every target of :data:`SPEED_RANGE_TARGETS`, 0.2-0.6
m/s, with the figures above and the gait the defaults chose (``gait_for_speed``); with ``--store`` into
``docs/results/nmpc_speed_range.json`` (about 2 minutes). ``--force-stance``: the same runs with
``FORCE_STANCE`` at every target (the held legs force-controlled, the slow gait's too), into
``docs/results/nmpc_force_stance.json``; ``--rate-servos``: with ``RATE_SERVOS`` at every target (every leg a
rate servo, the fast gait's too), into ``docs/results/nmpc_rate_servos.json``.

About 2-4 minutes on one free core (the walking loop runs near real time; the report's NMPC at about 1/20).
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from bipedlab.continuous.touchdown import alternates_ahead, flight_episodes, gait_regularity
from bipedlab.controllers import nmpc
from bipedlab.controllers.loop_options import SensorNoise
from bipedlab.course.results import write_result

REPORT_DURATION = 1.0
WALK_DURATION = 12.0
SWEEP_TARGETS = (0.35, 0.4, 0.45, 0.5, 0.55)
SETTLED_AFTER = 1.0   # [s] the start-up hop is over by then
REAL_ROBOT_DURATION, REAL_ROBOT_TARGETS = 15.0, (0.3, 0.4, 0.5)
LEVER_TARGET = 0.4
NOISE_TARGETS, NOISE_SEEDS = (0.4, 0.5), (0, 1, 2)
GAIT_SCAN_TARGETS = (0.35, 0.37, 0.38, 0.39, 0.45)
"""[m/s] Where the gait schedule switches (``--scheduled``'s ``gait_scan``: each gait at these speeds, 15 s)."""
"""The robot under the push study's sensor noise (``--scheduled``): these speeds [m/s] and seeds, 15 s each."""
ROBOT_LEVER_DURATION = 6.0
SPEED_RANGE_TARGETS = (0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6)
"""[m/s] ``--speed-range``: the robot (the defaults) at these targets, 15 s each from standing."""


def robot_lever_options() -> dict:
    """REAL_ROBOT with each lever tried on it undone or changed (the keys name the change): the friction cone
    in the predictor's law instead of as constraint rows (the robot before issue 17's first lever), 15 and 30
    IPOPT iterations instead of 60, shorter steps, a shorter horizon."""
    robot = nmpc.REAL_ROBOT
    cone_in_model = {"plan_mu": None, "predictor": robot["params"].replace(**nmpc.PREDICTOR_CONTACT)}
    return {"real_robot": {}, "cone_in_predictor_law": cone_in_model, "max_iter_15": {"max_iter": 15},
            "max_iter_30": {"max_iter": 30}, "step_angle_0.15": {"step_angle": 0.15}, "horizon_12": {"horizon": 12}}


def scheduled_lever_options() -> dict:
    """The robot (WalkingNMPC's defaults, rate servos: ``--scheduled``) with the cheaper-solve levers of issue 17: 8 and 5 IPOPT iterations instead of 60,
    horizons of 14 and 12 intervals instead of 16 (collocation degree 1 already); and each of the levers it
    keeps undone (IPOPT untuned, no cap on the landing foot's horizontal speed, no leg-rate change cost; the
    real-time levers of ``benchmarks/bench_rti.py``: IPOPT's line search, the shifted multipliers, the plan's
    shift with the gait clock, and the three; the -O3 library is measured by ``bench_rti.py``), and the one
    not kept, a cap of 0.1 m/s on the landing foot's downward speed; the first-step levers undone (the first
    step's clock at the nominal pace, the swing leg retracting over the whole step, the 0.15 s double support
    from standing of before with the ramped clock, and the start of before: all three undone); and the two
    opt-in levers of the flight samples at the touchdowns, the leg drives' 2 ms lag and the held legs' rate drop
    limit (:data:`TOUCHDOWN_LEVERS`)."""
    short_support = {"start_support": 0.15}  # [s] the double support from standing before the first-step levers
    first_start = {"clock_ramp": False, "late_retraction": False, **short_support}
    return {"scheduled_robot": {}, "max_iter_8": {"max_iter": 8}, "max_iter_5": {"max_iter": 5},
            "horizon_14": {"horizon": 14}, "horizon_12": {"horizon": 12},
            "untuned_ipopt": {"tuned_ipopt": False}, "no_landing_slide": {"landing_slide": None},
            "no_leg_rate_cost": {"w_a": 0.0}, "landing_speed_0.1": {"landing_speed": 0.1},
            "no_line_search": {"tuned_line_search": False}, "no_warm_multipliers": {"warm_multipliers": False},
            "no_clock_warm_start": {"clock_warm_start": False},
            "no_rti_levers": {"tuned_line_search": False, "warm_multipliers": False, "clock_warm_start": False},
            "nominal_first_clock": {"clock_ramp": False}, "no_late_retraction": {"late_retraction": False},
            "short_start_support": short_support, "start_of_before": first_start, **TOUCHDOWN_LEVERS,
            **TAIL_LEVERS}


TAIL_LEVERS = {"tolerance_1e-4": {"tolerance": 1e-4}, "no_steady_cap": {"steady_max_iter": None},
               "no_tail_bound": {"tolerance": 1e-4, "steady_max_iter": None},
               "steady_max_iter_7": {"steady_max_iter": 7}, "steady_max_iter_6": {"steady_max_iter": 6}}
"""The levers of the iteration tail (WalkingNMPC's ``tolerance`` 1e-3 and ``steady_max_iter`` 8, STEADY_TOLERANCE and
STEADY_MAX_ITER) undone one at a time and together, and caps of 7 (the default before) and 6: rows of :func:`scheduled_lever_options`
(0.4 m/s, 6 s), and with ``--scheduled`` also at every speed for 15 s (``tail_levers_undone``: they act most at
0.3 m/s, where the slow gait's two solves per step took 8-9 iterations)."""


SLOW_LEVER_TARGET = 0.3
"""[m/s] The speed of the slow gait's lever table (``--scheduled``, :func:`slow_lever_options`)."""


def slow_lever_options() -> dict:
    """The robot at SLOW_LEVER_TARGET (its slow gait, SLOW_WALK) with its first-step lever undone: the held
    legs' rate drops not limited in the first step from standing (``start_rate_drop`` inf; the flight samples of
    the slow walk were all in its first step and at its first touchdown)."""
    return {"slow_robot": {}, "no_start_rate_drop": {"start_rate_drop": math.inf}}


TOUCHDOWN_LEVERS = {"leg_rate_lag_2ms": {"leg_rate_hold": "lag"}, "held_rate_drop_0.05": {"held_rate_drop": 0.05},
                    "swap_rate_drop_0.03": {"swap_rate_drop": 0.03, "swap_rate_window": 3}}
"""The levers of issue 17's flight sample at the touchdowns, on the robot (:func:`scheduled_lever_options`), all
opt-in, not in the defaults: the leg drives' velocity loop, a lag of 2 ms (LAGGED_DRIVES; its 1 and 5 ms and the
ramp: unstored runs, in docs/walking_nmpc.md), and a held leg's rate dropping by at most 0.05 m/s from one interval to
the next (``held_rate_drop``; its other values: unstored runs, in docs/walking_nmpc.md); the same limit, 0.03
m/s, at the swap boundaries only, the pair where the old stance foot is released and the two after it
(``swap_rate_drop``, ``swap_rate_window`` 3; its other values: unstored runs, in docs/walking_nmpc.md)."""


def lever_options() -> dict:
    """The first walking formulation with each of REAL_ROBOT's constraints alone, and actuator + delay."""
    robot = nmpc.REAL_ROBOT
    return {"first": {}, "delay": {"delay": True}, "coulomb": {"params": robot["params"]},
            "actuator": {"actuator": robot["actuator"]}, "no_flight": {"no_flight": True},
            "actuator_delay": {"actuator": robot["actuator"], "delay": True}}


def finite_or_none(value):
    """A figure as JSON can hold it: a non-finite float (the CoT of a run that did not advance is inf, the
    friction ratio of a run without a loaded foot nan) becomes None, which the stored file's strict JSON
    (:func:`bipedlab.course.results.write_result`, allow_nan=False) accepts."""
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def summary(r: nmpc.ClosedLoopResult) -> dict:
    """The figures of one closed-loop run that the notebook states (JSON-ready)."""
    points = r.points()
    regularity = gait_regularity(r.touchdowns, skip=3)
    settled = r.t > SETTLED_AFTER
    feet = [points["foot1"][:, 1], points["foot2"][:, 1]]
    episodes = flight_episodes(r.t, r.x, r.forces, r.params)
    figures = {
        "duration_s": float(r.t[-1]), "steps": int(r.steps), "fell": bool(r.fell), "fall_time_s": r.fall_time,
        "mean_speed_m_s": r.mean_speed, "hip_advance_m": r.mean_speed * float(r.t[-1]),
        "flight_fraction": r.flight_fraction, "saturated_percent": 100 * r.saturation,
        "solves": len(r.solve_times), "converged_percent": 100 * r.convergence_rate,
        "median_iterations": float(np.median(r.iterations)),
        "p99_iterations": float(np.percentile(r.iterations, 99)), "max_iterations": int(np.max(r.iterations)),
        "median_solve_ms": 1000 * float(np.median(r.solve_times)),
        "p90_solve_ms": 1000 * float(np.percentile(r.solve_times, 90)),
        "loop_factor": r.loop_factor, "wall_clock_factor": r.wall_clock_factor,
        "highest_foot_mm": 1000 * float(max(f.max() for f in feet)),
        "highest_foot_after_1s_mm": [1000 * float(f[settled].max()) if settled.any() else None for f in feet],
        "touchdowns": [[round(t, 3), int(foot), round(x, 4)] for t, foot, x in r.touchdowns],
        "status": r.status, "slipped": bool(r.slipped), "slip_time_s": r.slip_time, "delay": bool(r.delay),
        "peak_friction_ratio": r.peak_friction_ratio, "peak_leg_force_N": r.peak_leg_force,
        "cost_of_transport_hip": r.cost_of_transport.hip, "cost_of_transport_leg": r.cost_of_transport.leg,
        "p99_solve_ms": 1000 * r.deadline.p99, "deadline_misses": r.deadline.misses,
        "unconverged_applied": r.deadline.unconverged_applied,
        "step_length_change": regularity.length_change, "step_duration_change": regularity.duration_change,
        "period_one": regularity.period_one, "alternates_ahead": alternates_ahead(r.touchdowns),
        "flight_episodes": len(episodes),
        "longest_flight_ms": 1000 * max((e.duration for e in episodes), default=0.0),
        "highest_flight_rise_mm": 1000 * max((e.rise for e in episodes), default=0.0),
    }
    return {name: finite_or_none(value) for name, value in figures.items()}


def lever_runs(base: dict, levers: dict, label: str, target: float = LEVER_TARGET) -> dict:
    """The lever table of a formulation: ``base`` (options of WalkingNMPC) with each of ``levers`` on top, run
    at ``target`` [m/s] (default LEVER_TARGET) for ROBOT_LEVER_DURATION from standing (the first plan solved
    before the start)."""
    table = {}
    for name, options in levers.items():
        s = table[name] = summary(nmpc.closed_loop(
            nmpc.WalkingNMPC(**{**base, **options}, v_target=target), ROBOT_LEVER_DURATION, plan_first=True))
        print(f"{label} {name}: {s['status']} at {s['duration_s']:.2f} s, {s['steps']} steps, flight "
              f"{s['flight_fraction']:.3f}, |F_leg| {s['peak_leg_force_N']:.1f} N, p50/p99 "
              f"{s['median_solve_ms']:.0f}/{s['p99_solve_ms']:.0f} ms, converged {s['converged_percent']:.0f} %",
              flush=True)
    return table


def rate_servos(options: dict) -> dict:
    """``options`` on :data:`~bipedlab.controllers.nmpc.RATE_SERVOS`: the runs of ``--scheduled`` were stored with
    every leg a rate servo (the fast gait's legs before FORCE_STANCE), and are kept so."""
    return {**nmpc.RATE_SERVOS, **options}


def speed_range(options: dict) -> dict:
    """``closed_loop(WalkingNMPC(v_target=v, **options), 15.0)`` from standing (no plan before the start) at every
    target of :data:`SPEED_RANGE_TARGETS`: the :func:`summary` of each with the gait the defaults chose."""
    ranged = {"duration_s": REAL_ROBOT_DURATION, "slow_speed_m_s": nmpc.SLOW_SPEED, "options": dict(options),
              "runs": {}}
    for v in SPEED_RANGE_TARGETS:
        s = ranged["runs"][str(v)] = summary(nmpc.closed_loop(nmpc.WalkingNMPC(v_target=v, **options),
                                                              REAL_ROBOT_DURATION))
        s["gait"] = nmpc.gait_for_speed(v)
        print(f"robot {options} {v} m/s ({s['gait']} gait): {s['status']} at {s['duration_s']:.2f} s, {s['steps']} "
              f"steps, {s['mean_speed_m_s']:.3f} m/s walked, flight {s['flight_fraction']:.4f} in "
              f"{s['flight_episodes']} episodes (longest {s['longest_flight_ms']:.1f} ms), alternating and ahead "
              f"{s['alternates_ahead']}, period-1 {s['period_one']}, p99 {s['p99_solve_ms']:.0f} ms, unconverged "
              f"applied {s['unconverged_applied']}", flush=True)
    return ranged


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--store", action="store_true", help="write docs/results/nmpc_runs.json")
    parser.add_argument("--real-robot", action="store_true",
                        help="run only issue 17's robot (REAL_ROBOT) and its lever table (stored in nmpc_real_robot.json)")
    parser.add_argument("--levers", action="store_true", help="also run each of REAL_ROBOT's constraints alone")
    parser.add_argument("--speed-range", action="store_true",
                        help="run the robot at every target of SPEED_RANGE_TARGETS (nmpc_speed_range.json)")
    parser.add_argument("--force-stance", action="store_true",
                        help="the same with FORCE_STANCE, the held legs force-controlled (nmpc_force_stance.json)")
    parser.add_argument("--rate-servos", action="store_true",
                        help="the same with RATE_SERVOS, every leg a rate servo (nmpc_rate_servos.json)")
    parser.add_argument("--scheduled", action="store_true",
                        help="run the contact-scheduled predictor against REAL_ROBOT (nmpc_scheduled_contact.json)")
    args = parser.parse_args()
    ranges = (  # flag, options on the defaults, stored file: closed_loop(WalkingNMPC(v_target=v, **options), 15.0)
        (args.speed_range, {}, "nmpc_speed_range"),                    # what a student types
        (args.force_stance, nmpc.FORCE_STANCE, "nmpc_force_stance"),   # every held leg force-controlled
        (args.rate_servos, nmpc.RATE_SERVOS, "nmpc_rate_servos"))      # every leg a rate servo
    for chosen, options, name in ranges:
        if chosen:
            ranged = speed_range(options)
            if args.store:
                print("stored:", write_result(name, ranged))
            return
    if args.scheduled:
        stored = {"scheduled_robot": {}, "real_robot": {}, "slow_gait": {}, "solve_time_ratios": {},
                  "levers_at_m_s": LEVER_TARGET, "scheduled_levers": {}}
        for v in REAL_ROBOT_TARGETS:
            for name, options in (("scheduled_robot", {}), ("real_robot", nmpc.REAL_ROBOT),  # {}: rate servos
                                  ("slow_gait", nmpc.SLOW_WALK)):
                s = stored[name][str(v)] = summary(nmpc.closed_loop(
                    nmpc.WalkingNMPC(**rate_servos(options), v_target=v), REAL_ROBOT_DURATION, plan_first=True))
                print(f"{name} {v} m/s: {s['status']} at {s['duration_s']:.2f} s, {s['steps']} steps, flight "
                      f"{s['flight_fraction']:.3f}, slip {s['slip_time_s']}, |F_leg| {s['peak_leg_force_N']:.1f} N, "
                      f"p50/p90/p99 {s['median_solve_ms']:.0f}/{s['p90_solve_ms']:.0f}/{s['p99_solve_ms']:.0f} ms, "
                      f"misses {s['deadline_misses']}/{s['solves']}, converged {s['converged_percent']:.0f} %, "
                      f"step changes {s['step_length_change']} / {s['step_duration_change']}", flush=True)
            fast, slow = stored["scheduled_robot"][str(v)], stored["real_robot"][str(v)]
            stored["solve_time_ratios"][str(v)] = {
                "p50": slow["median_solve_ms"] / fast["median_solve_ms"], "p99": slow["p99_solve_ms"] / fast["p99_solve_ms"]}
            print(f"REAL_ROBOT / scheduled at {v} m/s: {stored['solve_time_ratios'][str(v)]}", flush=True)
        s = stored["fast_gait_at_0.3"] = summary(nmpc.closed_loop(  # the defaults without the gait schedule
            nmpc.WalkingNMPC(**rate_servos({"gait": "fast"}), v_target=0.3), REAL_ROBOT_DURATION, plan_first=True))
        print(f"fast gait at 0.3 m/s: {s['status']} at {s['duration_s']:.2f} s, {s['steps']} steps", flush=True)
        stored["sensor_noise"] = {}  # the robot with the push study's sensor noise (SensorNoise), 3 seeds
        for v in NOISE_TARGETS:
            for seed in NOISE_SEEDS:
                s = stored["sensor_noise"].setdefault(str(v), {})[str(seed)] = summary(nmpc.closed_loop(
                    nmpc.WalkingNMPC(**rate_servos({}), v_target=v), REAL_ROBOT_DURATION, plan_first=True,
                    sensor_noise=SensorNoise(seed=seed)))
                print(f"sensor noise, seed {seed}, {v} m/s: {s['status']} at {s['duration_s']:.2f} s, {s['steps']} "
                      f"steps, flight {s['flight_fraction']:.3f}, slip {s['slip_time_s']}", flush=True)
        for v in NOISE_TARGETS:  # the noise of a robot that derives its base from the loaded foot
            for seed in NOISE_SEEDS:
                s = stored.setdefault("sensor_noise_stance", {}).setdefault(str(v), {})[str(seed)] = summary(
                    nmpc.closed_loop(nmpc.WalkingNMPC(**rate_servos({}), v_target=v), REAL_ROBOT_DURATION,
                                     plan_first=True, sensor_noise=SensorNoise(model="stance kinematics", seed=seed)))
                print(f"stance-kinematics noise, seed {seed}, {v} m/s: {s['status']} at {s['duration_s']:.2f} s, "
                      f"{s['steps']} steps, flight {s['flight_fraction']:.3f}, slip {s['slip_time_s']}", flush=True)
        for v in GAIT_SCAN_TARGETS:  # each gait around the gait schedule's switch, SLOW_SPEED
            for gait in ("slow", "fast"):
                s = stored.setdefault("gait_scan", {}).setdefault(str(v), {})[gait] = summary(nmpc.closed_loop(
                    nmpc.WalkingNMPC(**rate_servos({"gait": gait}), v_target=v), REAL_ROBOT_DURATION, plan_first=True))
                print(f"{gait} gait at {v} m/s: {s['status']} at {s['duration_s']:.2f} s, {s['steps']} steps, "
                      f"period-1 {s['period_one']}, flight {s['flight_fraction']:.4f}", flush=True)
        stored["tail_levers_undone"] = {}  # the robot without its tail levers, at each speed for the whole 15 s
        for v in REAL_ROBOT_TARGETS:
            for name in ("no_tail_bound", "tolerance_1e-4", "no_steady_cap", "steady_max_iter_7"):
                s = stored["tail_levers_undone"].setdefault(str(v), {})[name] = summary(nmpc.closed_loop(
                    nmpc.WalkingNMPC(**rate_servos(TAIL_LEVERS[name]), v_target=v), REAL_ROBOT_DURATION, plan_first=True))
                print(f"{name} {v} m/s: {s['status']} at {s['duration_s']:.2f} s, {s['steps']} steps, flight "
                      f"{s['flight_fraction']:.4f}, period-1 {s['period_one']}, iterations median/p99/max "
                      f"{s['median_iterations']:.0f}/{s['p99_iterations']:.0f}/{s['max_iterations']}, unconverged "
                      f"applied {s['unconverged_applied']}", flush=True)
        stored["scheduled_levers"] = lever_runs(nmpc.RATE_SERVOS, scheduled_lever_options(), "scheduled lever")
        stored["slow_levers_at_m_s"] = SLOW_LEVER_TARGET
        stored["slow_levers"] = lever_runs(nmpc.RATE_SERVOS, slow_lever_options(), "slow lever", SLOW_LEVER_TARGET)
        if args.store:
            print("stored:", write_result("nmpc_scheduled_contact", stored))
        return
    if args.real_robot:  # the robot alone, into its own stored file
        robot = {"real_robot": {}, "robot_levers_at_m_s": LEVER_TARGET, "robot_levers": {}}
        for v in REAL_ROBOT_TARGETS:
            s = robot["real_robot"][str(v)] = summary(nmpc.closed_loop(
                nmpc.WalkingNMPC(**nmpc.REAL_ROBOT, v_target=v), REAL_ROBOT_DURATION, plan_first=True))
            print(f"real robot {v} m/s: {s['status']} at {s['duration_s']:.2f} s, {s['steps']} steps, flight "
                  f"{s['flight_fraction']:.3f}, |fx|/fz {s['peak_friction_ratio']:.2f}, |F_leg| "
                  f"{s['peak_leg_force_N']:.1f} N, CoT hip {s['cost_of_transport_hip']} leg "
                  f"{s['cost_of_transport_leg']}, solves p50/p90/p99 {s['median_solve_ms']:.0f}/"
                  f"{s['p90_solve_ms']:.0f}/{s['p99_solve_ms']:.0f} ms, misses {s['deadline_misses']}/{s['solves']}, "
                  f"converged {s['converged_percent']:.0f} %, period-1 {s['period_one']}", flush=True)
        robot["robot_levers"] = lever_runs(nmpc.REAL_ROBOT, robot_lever_options(), "robot lever")
        if args.store:
            print("stored:", write_result("nmpc_real_robot", robot))
        return
    results = {
        "report_fixed_legs": summary(nmpc.closed_loop(nmpc.ReportNMPC(variable_legs=False), REPORT_DURATION)),
        "report_variable_legs": summary(nmpc.closed_loop(nmpc.ReportNMPC(variable_legs=True), REPORT_DURATION)),
        "walk": summary(nmpc.closed_loop(nmpc.WalkingNMPC(**nmpc.FIRST_WALKING), WALK_DURATION)),
        "sweep": {str(v): summary(r) for v, r in
                  nmpc.velocity_sweep(SWEEP_TARGETS, WALK_DURATION, **nmpc.FIRST_WALKING).items()},
    }
    if args.levers:
        results["levers_at_m_s"] = LEVER_TARGET
        results["levers"] = {name: summary(nmpc.closed_loop(nmpc.WalkingNMPC(**{**nmpc.FIRST_WALKING, **options}, v_target=LEVER_TARGET),
                                                            REAL_ROBOT_DURATION))
                             for name, options in lever_options().items()}
        for key, s in results["levers"].items():
            print(f"lever {key}: {s['status']} at {s['duration_s']:.2f} s, {s['steps']} steps, flight "
                  f"{s['flight_fraction']:.3f}, |fx|/fz {s['peak_friction_ratio']:.2f}, |F_leg| "
                  f"{s['peak_leg_force_N']:.0f} N, converged {s['converged_percent']:.0f} %", flush=True)
    for name in ("report_fixed_legs", "report_variable_legs", "walk"):
        s = results[name]
        print(f"{name}: {s['steps']} steps, fell {s['fell']} at {s['fall_time_s']}, {s['mean_speed_m_s']:.2f} m/s, "
              f"loop {s['loop_factor']:.3f}x real time", flush=True)
    for key, s in results["sweep"].items():
        print(f"target {key} m/s: {s['steps']} steps, {s['mean_speed_m_s']:.2f} m/s, fell {s['fell']}")
    if args.store:
        print("stored:", write_result("nmpc_runs", results))


if __name__ == "__main__":
    main()
