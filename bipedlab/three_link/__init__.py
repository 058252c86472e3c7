"""The three-link pinned-stance biped of the course: its sympy derivation (kinematics, dynamics, impact),
the simulation rules (event, fall, tolerances) and the numba kernels generated from the derivation."""
