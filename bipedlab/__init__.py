"""bipedlab: a teaching collection from the kinematics of a three-link planar biped to controllers that
make it walk. See the notebooks in ``notebooks/``; the public API is listed in ``__all__``."""

# The public names are imported on first use (PEP 562), so a script that only walks never imports the
# optimisers, the NMPC, sympy or matplotlib.
from bipedlab.lazy_exports import lazy_exports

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

__version__ = "0.1.0"

__getattr__, __dir__, __all__ = lazy_exports(__name__, _EXPORTS, globals(), subpackages=True)
