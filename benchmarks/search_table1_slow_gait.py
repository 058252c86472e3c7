"""The search that found ``bipedlab.optimization.table1.TABLE1_SLOW_GAIT`` (Table 1 at 0.05 m/s; not a speed benchmark).

Differential evolution (scipy, seed 51, population 20 x 11, 50000 evaluations, about 3 minutes on one core)
over ``default_bounds()``, initial state included, on ``ConstrainedGaitObjective(**TABLE1_RULES)`` plus a
steering term 0.02 (|t_f - 5.71 s| + |d - 1.1047 m|) for the walks that obey the rules: many gaits meet the
target (f ~ 0), and the term picks the one closest to the report's row. The result is judged on the rules and
the velocity alone (tests/test_slow_gait.py).

    PYTHONPATH=. python benchmarks/search_table1_slow_gait.py
"""
from __future__ import annotations

import time

import numpy as np
from scipy.optimize import differential_evolution

from bipedlab.optimization.pd_objective import default_bounds
from bipedlab.optimization.table1 import TABLE1_RULES, ConstrainedGaitObjective

REPORT_DISTANCE, REPORT_DURATION = 1.1047, 5.71  # [m], [s]: the report's Table 1 row at 0.05 m/s
STEERING = 0.02
SEED, EVALUATIONS, POPULATION = 51, 50000, 20


def main() -> None:
    objective = ConstrainedGaitObjective(**TABLE1_RULES)
    best = {"f": np.inf}

    def batch(X):
        X = np.atleast_2d(X)
        if X.shape[1] != 11:  # scipy passes (n_parameters, n_candidates)
            X = X.T
        out = []
        for x, e in zip(X, objective.evaluate_many(list(X))):
            if e.reason != "ok":
                out.append(e.value)
                continue
            m = e.metrics
            f = e.value + STEERING * (abs(m.duration - REPORT_DURATION) + abs(m.distance - REPORT_DISTANCE))
            out.append(f)
            if f < best["f"]:
                best.update(f=f, x=x.copy(), v=m.mean_velocity, d=m.distance, t=m.duration)
        return np.array(out)

    start = time.perf_counter()
    differential_evolution(batch, default_bounds(), vectorized=True, popsize=POPULATION,
                           maxiter=EVALUATIONS // (POPULATION * 11), seed=SEED, polish=False, tol=0, atol=-1,
                           updating="deferred")
    print(f"{time.perf_counter() - start:.0f} s; last step {best['v']:.4f} m/s, d = {best['d']:.4f} m, "
          f"t_f = {best['t']:.3f} s")
    print(repr(best["x"].tolist()))


if __name__ == "__main__":
    main()
