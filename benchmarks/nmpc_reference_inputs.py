"""The walking NMPC's first inputs from standing, stored as the reference of ``tests/test_closed_loop_shortcuts.py``.

``closed_loop(WalkingNMPC(**FIRST_WALKING, v_target=0.4), 0.6)`` (24 solves, three touchdowns heard by the gait clock) with
the default IPOPT options (``tuned_ipopt=False``; on code older than that option, its only options). Run it on the code whose numbers the test must keep and store the result:

    PYTHONPATH=<checkout of that code> python benchmarks/nmpc_reference_inputs.py --label <commit> --store

The stored file (``docs/results/nmpc_reference_inputs.json``) was written by the code of 0cad00c, before the
closed loop's shortcuts (the samples' kinematics in one call, the standing depth kept on disk): the test
holds the present code to the inputs, iterations and touchdowns of that code.
"""
from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import numpy as np

V_TARGET = 0.4
"""[m/s]"""
DURATION = 0.6
"""[s] 24 solves; the gait clock hears touchdowns at 0.03, 0.17 and 0.46 s."""


def reference_run() -> dict:
    from bipedlab.controllers import nmpc

    controller = nmpc.WalkingNMPC(**nmpc.FIRST_WALKING, v_target=V_TARGET)
    run = nmpc.closed_loop(controller, DURATION)
    samples = int(round(len(run.t[1:]) / len(run.solve_times)))
    return {"v_target_m_s": V_TARGET, "duration_s": DURATION, "dt_s": controller.dt,
            "inputs": run.w[1::samples].tolist(), "iterations": [int(i) for i in run.iterations],
            "touchdowns": [[float(td.time), int(td.foot), float(td.x)] for td in run.touchdowns],
            "final_state": run.x[-1].tolist()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--label", default="", help="the code that made the numbers (a commit)")
    parser.add_argument("--store", action="store_true", help="write docs/results/nmpc_reference_inputs.json "
                                                             "(of the checkout imported) and copy it here")
    args = parser.parse_args()
    table = dict(reference_run(), code=args.label)
    print(f"{len(table['inputs'])} inputs, iterations {table['iterations']}, touchdowns {table['touchdowns']}")
    print("first input", np.round(table["inputs"][0], 6).tolist(), "last", np.round(table["inputs"][-1], 6).tolist())
    if args.store:
        from bipedlab.course.results import write_result

        written = Path(write_result("nmpc_reference_inputs", table))
        here = Path(__file__).resolve().parents[1] / "docs" / "results" / written.name
        if written.resolve() != here.resolve():  # the imported checkout is another tree: keep a copy here
            shutil.copyfile(written, here)
        print("stored:", here)


if __name__ == "__main__":
    main()
