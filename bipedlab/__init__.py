"""bipedlab: a teaching collection from the kinematics of a three-link planar biped to controllers that
make it walk. See the notebooks in ``notebooks/``; the public API is listed in ``__all__``."""
from .analysis import GaitMetrics, analyse
from .batch import BatchResult, simulate_many
from .controllers import Controller, VMCOscillators, VirtualConstraintPD, compiled_law
from .dynamics import (
    coriolis_matrix,
    forward_dynamics,
    gravity_vector,
    input_matrix,
    kinetic_energy,
    mass_matrix,
    potential_energy,
    symbolic_model,
    total_energy,
)
from .impact import ImpactResult, impact_map, impulsive_impact, kinetic_energy_loss
from .kinematics import (
    BipedPoints,
    UnreachableError,
    forward_kinematics,
    inverse_kinematics,
    point_jacobian,
    point_velocities,
    task_space_jacobian,
)
from .integrators import Oscillator, integrate, stability_limit
from .optimize import GaitObjective, GaitParameters, OptimizationResult, optimize_gait
from .params import BipedParams
from .models.continuous import ContinuousParams, ContinuousSolution, simulate_continuous
from .models.three_link import COURSE_RULES, GROUND_FALL_RULES, HybridRules
from .nmpc import ClosedLoopResult, ReportNMPC, WalkingNMPC, closed_loop
from .simulate import COURSE_DQ0, COURSE_Q0, Solution, Step, StopReason, default_walk, simulate
from .simulation.inputs import Push, SampledControl
from .viz import BipedAnimation, animate, plot_angles, plot_torques, plot_velocities, visualize

__version__ = "0.1.0"

__all__ = [
    "BatchResult",
    "BipedAnimation",
    "BipedParams",
    "BipedPoints",
    "COURSE_DQ0",
    "ClosedLoopResult",
    "ContinuousParams",
    "ContinuousSolution",
    "ReportNMPC",
    "WalkingNMPC",
    "closed_loop",
    "simulate_continuous",
    "COURSE_Q0",
    "COURSE_RULES",
    "Controller",
    "GROUND_FALL_RULES",
    "HybridRules",
    "Push",
    "SampledControl",
    "GaitMetrics",
    "GaitObjective",
    "GaitParameters",
    "ImpactResult",
    "OptimizationResult",
    "Oscillator",
    "Solution",
    "Step",
    "StopReason",
    "UnreachableError",
    "VMCOscillators",
    "VirtualConstraintPD",
    "analyse",
    "compiled_law",
    "animate",
    "coriolis_matrix",
    "default_walk",
    "forward_dynamics",
    "forward_kinematics",
    "gravity_vector",
    "impact_map",
    "impulsive_impact",
    "input_matrix",
    "integrate",
    "inverse_kinematics",
    "kinetic_energy",
    "kinetic_energy_loss",
    "mass_matrix",
    "optimize_gait",
    "plot_angles",
    "plot_torques",
    "plot_velocities",
    "point_jacobian",
    "point_velocities",
    "potential_energy",
    "simulate",
    "simulate_many",
    "stability_limit",
    "symbolic_model",
    "task_space_jacobian",
    "total_energy",
    "visualize",
]
