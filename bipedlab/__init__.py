"""bipedlab: a teaching collection from the kinematics of a three-link planar biped to controllers that
make it walk. See the notebooks in ``notebooks/``; the public API is listed in ``__all__``."""

# The public names are imported on first use (PEP 562), so a script that only walks never imports the
# optimisers, the NMPC, sympy or matplotlib.
import importlib

_EXPORTS = {
    "params": ["BipedParams"],
    "three_link.kinematics": ["BipedPoints", "UnreachableError", "forward_kinematics", "inverse_kinematics",
                              "point_jacobian", "point_velocities", "task_space_jacobian"],
    "three_link.dynamics": ["coriolis_matrix", "forward_dynamics", "gravity_vector", "input_matrix",
                            "kinetic_energy", "mass_matrix", "potential_energy", "symbolic_model",
                            "total_energy"],
    "three_link.impact": ["ImpactResult", "impact_map", "impulsive_impact", "kinetic_energy_loss"],
    "three_link.rules": ["COURSE_RULES", "GROUND_FALL_RULES", "HybridRules", "LEVEL_GROUND_RULES"],
    "continuous.params": ["ContinuousParams"],
    "continuous.plant": ["ContinuousSolution", "simulate_continuous"],
    "controllers": ["Controller", "VMCOscillators", "VirtualConstraintPD", "compiled_law"],
    "controllers.nmpc": ["ClosedLoopResult", "ReportNMPC", "WalkingNMPC", "closed_loop"],
    "simulation.hybrid": ["COURSE_DQ0", "COURSE_Q0", "default_walk", "simulate"],
    "simulation.results": ["Solution", "Step", "StopReason"],
    "simulation.inputs": ["Push", "SampledControl"],
    "simulation.batch": ["BatchResult", "simulate_many"],
    "analysis.metrics": ["GaitMetrics", "analyse"],
    "analysis.energetics": ["EnergyBalance", "energy_balance"],
    "analysis.contact": ["ContactReport", "ImpactContact", "contact_feasibility"],
    "analysis.strides": ["ImpactKind", "StrideReport"],
    "optimization.pd_objective": ["GaitObjective", "GaitParameters"],
    "optimization.driver": ["OptimizationResult", "optimize_gait", "optimize_vmc"],
    "optimization.level_ground": ["LEVEL_GROUND_PD_GAIT", "LEVEL_GROUND_VMC"],
    "course.integrators": ["Oscillator", "integrate", "stability_limit"],
    "viz": ["BipedAnimation", "animate", "plot_angles", "plot_torques", "plot_velocities", "visualize"],
}
"""module (relative to bipedlab) -> the public names it provides."""

_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}

__version__ = "0.1.0"

__all__ = sorted(_MODULE_OF)


def __getattr__(name: str):
    module = _MODULE_OF.get(name)
    if module is not None:
        value = getattr(importlib.import_module(f".{module}", __name__), name)
        globals()[name] = value
        return value
    try:  # a subpackage, e.g. bipedlab.three_link, reached as an attribute
        return importlib.import_module(f".{name}", __name__)
    except ModuleNotFoundError as error:
        if error.name != f"{__name__}.{name}":
            raise
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_MODULE_OF))
