"""bipedlab: a teaching collection from the kinematics of a three-link planar biped to controllers that
make it walk. See the notebooks in ``notebooks/``; the public API is listed in ``__all__``."""

# The public names are imported on first use (PEP 562), so a script that only walks never imports the
# optimisers, the NMPC, sympy or matplotlib.
import importlib

_EXPORTS = {
    "analysis": ["GaitMetrics", "analyse"],
    "batch": ["BatchResult", "simulate_many"],
    "controllers": ["Controller", "VMCOscillators", "VirtualConstraintPD", "compiled_law"],
    "dynamics": ["coriolis_matrix", "forward_dynamics", "gravity_vector", "input_matrix", "kinetic_energy",
                 "mass_matrix", "potential_energy", "symbolic_model", "total_energy"],
    "impact": ["ImpactResult", "impact_map", "impulsive_impact", "kinetic_energy_loss"],
    "kinematics": ["BipedPoints", "UnreachableError", "forward_kinematics", "inverse_kinematics",
                   "point_jacobian", "point_velocities", "task_space_jacobian"],
    "integrators": ["Oscillator", "integrate", "stability_limit"],
    "optimize": ["GaitObjective", "GaitParameters", "OptimizationResult", "optimize_gait"],
    "params": ["BipedParams"],
    "models.continuous": ["ContinuousParams", "ContinuousSolution", "simulate_continuous"],
    "models.three_link": ["COURSE_RULES", "GROUND_FALL_RULES", "HybridRules"],
    "nmpc": ["ClosedLoopResult", "ReportNMPC", "WalkingNMPC", "closed_loop"],
    "simulate": ["COURSE_DQ0", "COURSE_Q0", "Solution", "Step", "StopReason", "default_walk", "simulate"],
    "simulation.inputs": ["Push", "SampledControl"],
    "viz": ["BipedAnimation", "animate", "plot_angles", "plot_torques", "plot_velocities", "visualize"],
}
"""module (relative to bipedlab) -> the public names it provides."""

_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}

# The walk's names are imported now: the function ``simulate`` must be what ``bipedlab.simulate`` is, and
# importing the submodule of the same name later would otherwise leave the module there.
_simulate_module = importlib.import_module(".simulate", __name__)
for _name in _EXPORTS["simulate"]:
    globals()[_name] = getattr(_simulate_module, _name)
del _simulate_module, _name

__version__ = "0.1.0"

__all__ = sorted(_MODULE_OF)


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is not None:
        value = getattr(importlib.import_module(f".{module}", __name__), name)
        globals()[name] = value
        return value
    try:  # a submodule, e.g. bipedlab.kinematics, reached as an attribute
        return importlib.import_module(f".{name}", __name__)
    except ModuleNotFoundError as error:
        if error.name != f"{__name__}.{name}":
            raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_MODULE_OF))
