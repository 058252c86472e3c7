"""How a walk ended, as the integer code both engines write (the compiled engine reads these as
compile-time constants, so they live apart from the Python result types of
:mod:`bipedlab.simulation.results`, which turn them into a :class:`~bipedlab.simulation.results.StopReason`)."""

STATUS_COMPLETED = 0
"""All requested steps were taken."""
STATUS_FELL_EVENT = 1
"""A fall event ended the swing phase (which one: EngineRun.which, an EVENT_* of three_link.rules)."""
STATUS_NO_IMPACT = 2
"""No impact within the step's time (HybridRules.max_step_duration)."""
STATUS_FAILED = 3
"""The integrator failed: step size underflow or a non-finite state."""
STATUS_BUDGET = 4
"""The swing phase used up its integrator-step budget (HybridRules.max_integrator_steps)."""
