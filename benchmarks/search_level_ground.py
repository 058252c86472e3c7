"""The searches behind ``bipedlab.optimization.level_ground``: the default PD gait and the report's VMC set,
re-optimised on level ground (``LEVEL_GROUND_RULES``), stored in docs/results/level_ground.json (not a speed
benchmark).

For each gait it records, on the course rules and on level ground: mean velocity, effort, cost of transport,
distance, impacts and the stop reason, for the course's controller and for the re-optimised one. Then the
rows of the report's Table 1 (``level_ground.search_table1``), searched by Nelder-Mead and by differential
evolution, each on the course rules and on level ground with one budget and seed, each row with its figures (velocity, effort, CoT, distance, t_f, impacts,
strides) and its parameters. Plus the date, the machine (``uname -a``, nproc, load), the command and the
budgets.

    python benchmarks/search_level_ground.py
"""
from __future__ import annotations

import json
import os
import time

from bipedlab.analysis.metrics import analyse
from bipedlab.controllers.vmc import VMCOscillators
from bipedlab.course.results import write_result
from bipedlab.optimization import level_ground
from bipedlab.optimization.pd_objective import GaitParameters
from bipedlab.simulation.hybrid import COURSE_DQ0, COURSE_Q0, simulate
from bipedlab.three_link.rules import COURSE_RULES, LEVEL_GROUND_RULES

RULES = {"course": COURSE_RULES, "level ground": LEVEL_GROUND_RULES}


def walk_figures(solution) -> dict:
    m = analyse(solution)
    return {"velocity [m/s]": m.mean_velocity, "effort": m.effort, "cost of transport": m.cost_of_transport,
            "distance [m]": m.distance, "impacts": m.num_steps, "status": solution.status.name,
            "step lengths [m]": [round(float(x), 4) for x in m.step_lengths]}


def pd_walks(gait: GaitParameters) -> dict:
    q0, dq0 = gait.initial_state()
    return {name: walk_figures(simulate(q0, dq0, gait.controller(), level_ground.SEARCH_STEPS, rules=rules))
            for name, rules in RULES.items()}


def vmc_walks(controller: VMCOscillators) -> dict:
    return {name: walk_figures(simulate(COURSE_Q0, COURSE_DQ0, controller, level_ground.SEARCH_STEPS, rules=rules))
            for name, rules in RULES.items()}


def table1_rows(rules, method: str) -> list[dict]:
    rows = []
    for target, found in zip(level_ground.TABLE1_TARGETS, level_ground.search_table1(rules, method, workers=2)):
        m = found.metrics
        rows.append({"target [m/s]": target, "velocity [m/s]": m.mean_velocity, "effort": m.effort,
                     "cost of transport": m.cost_of_transport, "distance [m]": m.distance,
                     "t_f [s]": m.duration, "impacts": m.num_steps, "strides": m.strides.num_strides,
                     "backward impacts": m.strides.num_backward, "status": m.status.name,
                     "evaluations": found.evaluations, "stop reason": found.stop_reason,
                     "best value": found.best_value, "parameters": found.best.as_dict()})
    return rows


def main() -> None:
    load_start = os.getloadavg()
    start = time.perf_counter()
    found = level_ground.search_level_ground()
    wall = time.perf_counter() - start
    result = {
        "wall time [s]": wall,
        "load average at the start (1, 5, 15 min)": [round(x, 2) for x in load_start],
        "rules": {"clearance_cos": LEVEL_GROUND_RULES.clearance_cos,
                  "clearance_const": LEVEL_GROUND_RULES.clearance_const,
                  "min_step_length [m]": LEVEL_GROUND_RULES.min_step_length},
        "steps per walk": level_ground.SEARCH_STEPS,
        "pd": {
            "objective": "GaitObjective(w1=1, target_velocity=0.87, num_steps=20, rules=LEVEL_GROUND_RULES)",
            "method": found.pd.method, "seed": level_ground.SEED, "evaluations": found.pd.evaluations,
            "stop reason": found.pd.stop_reason, "start value": found.pd.start_value,
            "best value": found.pd.best_value,
            "parameters": dict(zip(("q0", "dq0", "alpha", "kp1", "kd1", "kp2", "kd2"),
                                   (list(found.pd.best.q0), list(found.pd.best.dq0), found.pd.best.alpha,
                                    found.pd.best.kp1, found.pd.best.kd1, found.pd.best.kp2, found.pd.best.kd2))),
            "course gait": pd_walks(GaitParameters()),
            "re-optimised gait": pd_walks(found.pd.best),
        },
        "vmc": {
            "objective": "VMCObjective(num_steps=20, rules=LEVEL_GROUND_RULES) (maximise distance)",
            "method": found.vmc.method, "seed": level_ground.SEED, "evaluations": found.vmc.evaluations,
            "stop reason": found.vmc.stop_reason, "start value": found.vmc.start_value,
            "best value": found.vmc.best_value,
            "parameters": dict(zip(VMCOscillators.parameter_names(), found.vmc.best.parameter_vector().tolist())),
            "report set": vmc_walks(VMCOscillators()),
            "re-optimised set": vmc_walks(found.vmc.best),
        },
    }
    start = time.perf_counter()
    result["table 1"] = {
        "objective": f"GaitObjective(w1=1, target_velocity=target, num_steps={level_ground.TABLE1_STEPS}, rules=...)",
        "start": "the course gait GaitParameters()", "seed": level_ground.SEED,
        **{method: {"budget per row": budget, "course": table1_rows(COURSE_RULES, method),
                    "level ground": table1_rows(LEVEL_GROUND_RULES, method)}
           for method, budget in level_ground.TABLE1_EVALUATIONS.items()},
    }
    result["table 1"]["wall time [s]"] = time.perf_counter() - start
    path = write_result("level_ground", result)
    print(json.dumps(result, indent=1))
    print("written:", path)


if __name__ == "__main__":
    main()
