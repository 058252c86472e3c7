"""The robot (``WalkingNMPC()``, the defaults) under sensor noise (issue 17, ``closed_loop(..., sensor_noise=...)``).

    nice -n 19 python benchmarks/bench_sensor_noise.py [--model "stance kinematics"] [--options robot ...]
        [--seeds 0 1 2] [--duration 6] [--targets 0.4] [--scale 1.0] [--groups angles rates ...]
        [--estimator 0.35 | --estimator angles=0.2 rates=0.5 ...] [--prediction-error]

``closed_loop(WalkingNMPC(**option, v_target=v), duration, sensor_noise=SensorNoise(seed=s, model=m))`` for
each option row of :func:`noise_options`, target and seed, one after the other in this process, printing
status, end time, forward steps, flight fraction, slip time and the share of converged solves, with the load
after each run (solve times are meaningless on a shared machine and are not printed). ``--model`` the noise
model (:data:`~bipedlab.controllers.loop_options.NOISE_MODELS`); ``--scale`` multiplies every drawn standard
deviation; ``--groups`` keeps only those groups of the drawn noise (the others zero): which noise makes the
robot fall. ``--seeds`` with ``-1``: the noise-free run. (From helper noise's unmerged diagnosis script.)
``--estimator``: a :class:`~bipedlab.controllers.estimation.StateEstimator` between the noise and the
controller: ``default`` (its defaults), one gain for every group or ``group=gain`` pairs (the groups not
named at 1, the reading); each run then prints the RMS error per group of the estimate and of the raw reading
against the true state (docs/state_estimation.md). ``--prediction-error``: instead, the noise-free run (zero deviations) of each
target, and the RMS and median error of the controller's prediction of the next boundary
(``predicted_state()``) against the true state there per group, by the interval since the last touchdown,
the prediction kept for every boundary (the UNPREDICTED_AFTER_TOUCHDOWN window undone): what the estimator's
gains weigh the noise against.
"""
from __future__ import annotations

import argparse
import os

import numpy as np

from bipedlab.controllers import nmpc
from bipedlab.controllers import estimation
from bipedlab.controllers.estimation import StateEstimator
from bipedlab.controllers.loop_options import DERIVED_GROUPS, GROUP_INDICES, NOISE_MODELS, SensorNoise


def noise_options() -> dict:
    """The robot, the robot with :data:`~bipedlab.controllers.nmpc.DESCENT_LANDING`, and the levers tried against
    the stance-kinematics noise and not kept (WalkingNMPC options; their rows in the report of branch est)."""
    def descent(height, cap, least, **more):
        return dict(landing_height=height, landing_speed=cap, landing_descent=least, **more)

    return {
        "robot": {}, "descent_landing": dict(nmpc.DESCENT_LANDING),
        "landing_speed_0.1": {"landing_speed": 0.1}, "landing_speed_0.2": {"landing_speed": 0.2},
        "plan_mu_0.6": {"plan_mu": 0.6}, "plan_mu_0.5": {"plan_mu": 0.5},
        "landing_slide_0.1": {"landing_slide": 0.1}, "landing_slide_0.05": {"landing_slide": 0.05},
        "w_u_0.01": {"w_u": 0.01}, "w_u_0.1": {"w_u": 0.1}, "w_r_200": {"w_r": 200.0}, "w_a_0.3": {"w_a": 0.3},
        "w_v_100": {"w_v": 100.0},
        "soft_landing_1e5": {"w_land": 1e5, "landing_height": 0.006},
        "soft_landing_1e4": {"w_land": 1e4, "landing_height": 0.006},
        "landing_height_6mm": {"landing_height": 0.006}, "landing_height_10mm": {"landing_height": 0.01},
        "landing_height_6mm_speed_0.1": {"landing_height": 0.006, "landing_speed": 0.1},
        "landing_height_10mm_speed_0.1": {"landing_height": 0.01, "landing_speed": 0.1},
        "descent_6mm_0.1_0.03": descent(0.006, 0.1, 0.03), "descent_8mm_0.1_0.03": descent(0.008, 0.1, 0.03),
        "descent_15mm_0.1_0.03": descent(0.015, 0.1, 0.03), "descent_10mm_0.08_0.03": descent(0.01, 0.08, 0.03),
        "descent_10mm_0.1_0.05": descent(0.01, 0.1, 0.05), "descent_10mm_0.15_0.05": descent(0.01, 0.15, 0.05),
        "descent_10mm_slide_0.1": descent(0.01, 0.1, 0.03, landing_slide=0.1),
        "descent_10mm_slide_0.05": descent(0.01, 0.1, 0.03, landing_slide=0.05),
    }


def noise_of(seed: int, scale: float, groups, model: str) -> SensorNoise | None:
    """The default SensorNoise of ``model`` and ``seed``, its drawn deviations times ``scale``, only the
    ``groups`` kept (None: all); None for seed -1."""
    if seed < 0:
        return None
    base = SensorNoise(seed=seed, model=model)
    kept = GROUP_INDICES if groups is None else groups
    drawn = [g for g in GROUP_INDICES if not (model == "stance kinematics" and g in DERIVED_GROUPS)]
    return SensorNoise(**{g: getattr(base, g) * scale if g in kept else 0.0 for g in drawn}, seed=seed, model=model)


def estimator_of(words) -> StateEstimator | None:
    """``--estimator``'s words: None (none given), ``default`` (StateEstimator()), one gain for every group, or
    ``group=gain`` pairs (the others 1)."""
    if not words:
        return None
    if words == ["default"]:
        return StateEstimator()
    if len(words) == 1 and "=" not in words[0]:
        return StateEstimator.uniform(float(words[0]))
    gains = {name: 1.0 for name in GROUP_INDICES}
    for word in words:
        name, _, value = word.partition("=")
        if name not in GROUP_INDICES:
            raise SystemExit(f"--estimator: {name!r} is no group of {list(GROUP_INDICES)}")
        gains[name] = float(value)
    return StateEstimator(**gains)


def estimator_text(estimator: StateEstimator | None) -> str:
    if estimator is None:
        return "none"
    gains = {getattr(estimator, name) for name in GROUP_INDICES}
    if len(gains) == 1:
        return f"K={gains.pop():g}"
    return ",".join(f"{name[:3]}={getattr(estimator, name):g}" for name in GROUP_INDICES if getattr(estimator, name) != 1)


def rms_text(r) -> str:
    """The RMS error per group of what the controller was given / of the raw reading (after the first 0.5 s)."""
    if r.estimation is None:
        return ""
    solves = len(r.estimation.true)
    skip = int(round(0.5 * solves / (r.t[-1] - r.t[0])))  # (the solves are dt apart)
    given, raw = r.estimation.rms("given", skip), r.estimation.rms("reading", skip)
    scale = {"position": 1e3, "angles": 1e3, "velocity": 1e3, "rates": 1e3, "lengths": 1e3}
    return "  rms est/raw [mm, mrad, mm/s, mrad/s, mm]: " + " ".join(
        f"{name[:3]} {scale[name] * given[name]:.2f}/{scale[name] * raw[name]:.2f}" for name in GROUP_INDICES)


def summary(r) -> str:
    slip = "-" if r.slip_time is None else f"{r.slip_time:.2f} s"
    return (f"{r.status:17s} t {r.t[-1]:5.2f} s, {r.steps:2d} steps, flight {100 * r.flight_fraction:5.2f} %, "
            f"slip {slip}, converged {100 * r.convergence_rate:5.1f} %")


def run_rows(names, targets, seeds, duration, scale, groups, model, estimator=None):
    options = noise_options()
    for name in names:
        for v in targets:
            for seed in seeds:
                controller = nmpc.WalkingNMPC(**options[name], v_target=v)
                noise = noise_of(seed, scale, groups, model)
                r = nmpc.closed_loop(controller, duration, sensor_noise=noise,
                                     estimator=None if noise is None else estimator)
                print(f"{name:22s} {model:17s} est {estimator_text(estimator):14s} v {v:.2f} seed {seed:2d}: "
                      f"{summary(r)}  (load {os.getloadavg()[0]:.2f}){rms_text(r)}", flush=True)


def prediction_errors(v: float, duration: float, groups_after: int = 6):
    """Print the noise-free run's one-interval prediction error per group (RMS / median of |error|), by the
    control intervals since the last touchdown (0: the boundary right after it), then over the rest."""
    controller = nmpc.WalkingNMPC(v_target=v)
    records, solve = [], controller.solve

    def recording_solve(t, x):
        records.append((t, controller.predicted_state(), np.array(x)))
        return solve(t, x)

    controller.solve = recording_solve
    # the window undone for this run (nmpc reads the name at each touchdown): 1 keeps only the touchdown's own
    # boundary without a prediction, so the boundaries 1, 2, ... after it show what the window hides
    nmpc.UNPREDICTED_AFTER_TOUCHDOWN = 1
    try:
        r = nmpc.closed_loop(controller, duration, sensor_noise=SensorNoise(0.0, 0.0, 0.0, 0.0, 0.0))
    finally:
        nmpc.UNPREDICTED_AFTER_TOUCHDOWN = estimation.UNPREDICTED_AFTER_TOUCHDOWN
    touchdowns = np.array([td.time for td in r.touchdowns])
    kept = [(t, p - x) for t, p, x in records if p is not None]
    since = np.array([int(np.floor((t - touchdowns[touchdowns <= t + 1e-9].max()) / controller.dt + 1e-9))
                      if np.any(touchdowns <= t + 1e-9) else 10**6 for t, _ in kept])
    error = np.array([e for _, e in kept])
    print(f"v {v:.2f}: {r.status}, {r.steps} steps, {len(records)} solves, {len(kept)} with a prediction "
          f"(load {os.getloadavg()[0]:.2f}); RMS / median |error| [mm, mrad, mm/s, mrad/s, mm]")

    def row(mask):
        return " ".join(f"{g[:3]} {1e3 * np.sqrt(np.mean(error[mask][:, list(i)] ** 2)):.3g}/"
                        f"{1e3 * np.median(np.abs(error[mask][:, list(i)])):.3g}" for g, i in GROUP_INDICES.items())

    for k in range(1, groups_after):
        if np.any(since == k):
            print(f"  boundary {k} after a touchdown (n {np.sum(since == k):3d}): {row(since == k)}")
    rest = since >= groups_after
    print(f"  later boundaries           (n {np.sum(rest):3d}): {row(rest)}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--options", nargs="+", default=["robot"], choices=list(noise_options()))
    parser.add_argument("--model", default="stance kinematics", choices=NOISE_MODELS)
    parser.add_argument("--targets", nargs="+", type=float, default=[0.4])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--duration", type=float, default=6.0)
    parser.add_argument("--scale", type=float, default=1.0)
    parser.add_argument("--groups", nargs="+", choices=list(GROUP_INDICES), default=None)
    parser.add_argument("--estimator", nargs="+", default=None,
                        help="a StateEstimator: one gain for all groups, or group=gain pairs (the others 1)")
    parser.add_argument("--prediction-error", action="store_true",
                        help="the noise-free prediction error per group instead (what the gains weigh)")
    args = parser.parse_args()
    if args.prediction_error:
        for v in args.targets:
            prediction_errors(v, args.duration)
        return
    run_rows(args.options, args.targets, args.seeds, args.duration, args.scale, args.groups, args.model,
             estimator_of(args.estimator))


if __name__ == "__main__":
    main()
