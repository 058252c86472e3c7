"""The NMPC's push recovery as a distribution (issue 17), stored for notebook 07.

Runs :func:`bipedlab.analysis.push_distribution.push_distribution` on a walking NMPC: the reference gait once
from standing (6 s), then each hip impulse level at 8 phases of a stride x 3 sensor-noise seeds = 24 runs
per level, each 3 s after the push (survived: no fall and >= 4 forward steps). With ``--store`` it writes
the levels, the survival counts, every run's outcome, the threshold (the largest level survived in >= 90 %
of its runs, every smaller level too), the body momentum and the VMC's threshold per momentum (notebook 06's
functions, computed in the same run) with the date, the machine and the command to
``docs/results/nmpc_push.json`` (:mod:`bipedlab.course.results`). The file is rewritten after every level,
so a run stopped early leaves the levels it finished (``"complete": false`` until the last).

    python benchmarks/nmpc_push_study.py --coarse                      # 1 seed per phase: where to put the levels
    nice -n 10 python benchmarks/nmpc_push_study.py --store --levels 0 10 20 25 30 35 40 50 --workers 2

``--gait`` names the configuration (``first``: ``WalkingNMPC(**FIRST_WALKING)``, the first walking formulation;
``real-robot``: ``WalkingNMPC(**REAL_ROBOT)``, whose reference also plans before it starts; ``robot``: the
defaults, ``WalkingNMPC()``, the robot with the scheduled contact; ``robot-descent``: the robot with the
landing levers against sensor noise, ``WalkingNMPC(**DESCENT_LANDING)``; ``robot-rate-servos``: the robot with every
leg a rate servo, ``WalkingNMPC(**RATE_SERVOS)``, the fast gait's legs before FORCE_STANCE), ``--v-target``
sets its velocity target, ``--noise-model`` the :class:`~bipedlab.controllers.loop_options.SensorNoise` model
(default "independent", as the stored first formulation's study; "stance kinematics" derives the body's
position and velocity from the noisy joints through the loaded foot; stored with the noise), ``--output`` the stored file's name (``nmpc_push_robot`` for the robot's study). A push run costs about its simulated time / the loop's real-time factor (3 s of
closed loop, about 4-5 s on one free core): 24 runs per level, about a minute per level on two free cores.
"""
from __future__ import annotations

import argparse
import os
import time

from bipedlab.analysis import push_distribution as study
from bipedlab.controllers import nmpc
from bipedlab.controllers.loop_options import NOISE_MODELS, SensorNoise
from bipedlab.course.results import write_result
from bench_sensor_noise import estimator_of  # (this folder is the script's path; --estimator's words, one parser)

GAITS = {"first": nmpc.FIRST_WALKING, "real-robot": nmpc.REAL_ROBOT, "robot": {},
         "robot-descent": nmpc.DESCENT_LANDING, "robot-rate-servos": nmpc.RATE_SERVOS}
"""The configurations this script can push: name -> WalkingNMPC keyword arguments."""
COARSE_LEVELS = (0.0, 10.0, 20.0, 30.0, 40.0, 60.0)
"""[N s] The coarse scan's levels (one seed per phase)."""


def table(result: study.PushDistribution) -> str:
    rows = [f"  {v:6.1f} N s (= {f:5.0f} N for 0.2 s): {s:2d}/{n:2d} survived ({100 * p:3.0f} %)"
            for v, f, s, n, p in zip(result.levels, result.equivalent_forces, result.survived, result.runs,
                                     result.probability)]
    th = result.threshold
    rows.append(f"  threshold {th.threshold} N s (largest at >= 90 % anywhere: {th.largest_passing}, monotone "
                f"{th.monotone}, capped {th.capped}); per unit momentum {result.threshold_per_momentum}")
    return "\n".join(rows)


def stored(result: study.PushDistribution, vmc: study.VMCPushReference | None, args, complete: bool,
           wall: float, estimator=None) -> dict:
    ref = result.reference
    th = result.threshold
    noise = result.sensor_noise
    return {
        "complete": complete, "gait": args.gait, "v_target": args.v_target,
        "controller_options": {k: repr(v) for k, v in ref.controller_options.items()},
        "walking_defaults": {k: repr(v) for k, v in nmpc.walking_defaults().items()},  # what {} meant that day
        "levels_N_s": result.levels.tolist(), "runs": result.runs.tolist(), "survived": result.survived.tolist(),
        "probability": result.probability.tolist(), "equivalent_force_N": result.equivalent_forces.tolist(),
        "equivalent_force_duration_s": study.PUSH_DURATION,
        "threshold_N_s": th.threshold, "largest_passing_N_s": th.largest_passing, "monotone": th.monotone,
        "capped": th.capped, "below_smallest": th.below_smallest, "required": th.required,
        "horizon_s": result.horizon, "steps_after": result.steps_after, "phases": len(ref.snapshots),
        "seeds": args.seeds, "seed": args.seed,
        "sensor_noise": None if noise is None else {k: getattr(noise, k) for k in
                                                    ("angles", "rates", "lengths", "position", "velocity", "model")},
        "reference": {"duration_s": ref.duration, "settle_s": ref.settle, "stride_s": list(ref.stride),
                      "phases": ref.phases.tolist(), "push_times_s": [s.t for s in ref.snapshots],
                      "mean_speed_m_s": ref.mean_speed, "mass_kg": ref.mass, "steps": ref.steps,
                      "plan_first": ref.plan_first},
        "body_momentum_N_s": result.body_momentum, "threshold_per_momentum": result.threshold_per_momentum,
        "outcomes": [o.as_dict() for o in result.outcomes],
        "vmc": None if vmc is None else {
            "force_N": vmc.force, "onset_s": vmc.onset, "duration_s": vmc.duration, "impulse_N_s": vmc.impulse,
            "phase_min_force_N": vmc.phase_min_force, "mass_kg": vmc.mass, "mean_speed_m_s": vmc.mean_speed,
            "cycle_impacts": vmc.cycle_impacts, "body_momentum_N_s": vmc.body_momentum,
            "per_momentum": vmc.per_momentum, "phase_min_per_momentum": vmc.phase_min_per_momentum},
        "wall_s": wall, "workers": args.workers,
        "estimator": None if estimator is None else {k: getattr(estimator, k) for k in
                                                     ("position", "angles", "velocity", "rates", "lengths")},
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--store", action="store_true", help="write docs/results/nmpc_push.json")
    parser.add_argument("--coarse", action="store_true", help="one seed per phase, no store: where to put the levels")
    parser.add_argument("--levels", type=float, nargs="+", default=None, help="impulse levels [N s], increasing")
    parser.add_argument("--gait", choices=sorted(GAITS), default="first")
    parser.add_argument("--v-target", type=float, default=None, help="[m/s] the gait's velocity target")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seeds", type=int, default=study.SEEDS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--horizon", type=float, default=study.PUSH_HORIZON)
    parser.add_argument("--no-vmc", action="store_true", help="skip the VMC comparison")
    parser.add_argument("--noise-model", choices=NOISE_MODELS, default="independent",
                        help="the SensorNoise model (default independent, the stored first formulation's study; "
                             "'stance kinematics': position and velocity derived through the loaded foot)")
    parser.add_argument("--output", default="nmpc_push",
                        help="the stored result's name in docs/results (default nmpc_push: the first formulation's)")
    parser.add_argument("--estimator", nargs="+", default=None,
                        help="a StateEstimator in every push run: 'default' (its defaults), one gain for all "
                             "groups, or group=gain pairs (the others 1); docs/state_estimation.md")
    args = parser.parse_args()
    if args.coarse:
        args.seeds, args.store = 1, False
    levels = args.levels or list(COARSE_LEVELS)
    options = dict(GAITS[args.gait])
    if args.v_target is not None:
        options["v_target"] = args.v_target
    began = time.perf_counter()
    vmc = None
    if not args.no_vmc and not args.coarse:
        vmc = study.vmc_push_reference(workers=args.workers)
        print(f"VMC: {vmc.force:.1f} N for {vmc.duration} s at t = {vmc.onset:.3f} s = {vmc.impulse:.1f} N s; smallest "
              f"over 8 onsets {vmc.phase_min_force} N; m v = {vmc.mass:.0f} kg x {vmc.mean_speed:.3f} m/s = "
              f"{vmc.body_momentum:.1f} N s; per momentum {vmc.per_momentum:.3f} "
              f"({time.perf_counter() - began:.0f} s)", flush=True)
    ref = study.push_reference(options, plan_first=args.gait == "real-robot")
    print(f"reference: {ref.steps} steps in {ref.duration:.1f} s, stride {ref.stride[0]:.3f}-{ref.stride[1]:.3f} s, "
          f"phases {[round(float(p), 3) for p in ref.phases]}, v {ref.mean_speed:.3f} m/s, m v {ref.body_momentum:.1f} N s "
          f"({time.perf_counter() - began:.0f} s)", flush=True)
    noise = SensorNoise(model=args.noise_model)
    estimator = estimator_of(args.estimator)
    outcomes = []
    result = None
    for k, level in enumerate(levels):
        t0 = time.perf_counter()
        part = study.push_distribution([level], reference=ref, seeds=args.seeds, seed=args.seed,
                                       horizon=args.horizon, sensor_noise=noise, workers=args.workers,
                                       estimator=estimator)
        outcomes.extend(part.outcomes)
        result = study.PushDistribution.from_outcomes(outcomes, ref, args.horizon, study.STEPS_AFTER_PUSH, noise)
        print(f"level {level:g} N s: {part.survived[0]}/{part.runs[0]} survived, falls at phases "
              f"{sorted({round(float(o.phase), 2) for o in part.outcomes if not o.survived})} "
              f"({time.perf_counter() - t0:.0f} s, load {os.getloadavg()[0]:.2f})", flush=True)
        if args.store:
            path = write_result(args.output, stored(result, vmc, args, k == len(levels) - 1,
                                                    time.perf_counter() - began, estimator))
    print(table(result))
    if vmc is not None:
        print(f"per unit momentum: NMPC {result.threshold_per_momentum}, VMC {vmc.per_momentum:.3f} "
              f"(smallest over its cycle {vmc.phase_min_per_momentum})")
    if args.store:
        print("stored:", path)


if __name__ == "__main__":
    main()
