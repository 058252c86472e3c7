"""Laws the compiled engine calls by name, so that numba can inline them into the integrator.

Any law compiled with :func:`~bipedlab.controllers.compiled_law` runs on the compiled engine without being
listed here: the engine then calls it through a first-class function pointer. A law listed here is
instead called by name, which lets numba optimise it into the integrator; a walk of the course gait then
takes about 1.1 ms instead of 2.5 ms (measured: a function-pointer call anywhere in the integrator's code
stops that optimisation, so the engine is compiled in two variants, one per kind of ``law`` argument).
Only light laws that run often gain: the VMC law (a Jacobian and three oscillators per call) runs as fast
through its pointer (20 steps: 4.5 ms, against 4.7 ms for an engine compiled for that law alone, measured),
and every listed law adds to the one-time compile of every walk, so it is not listed; nor is the passive
law (zero torque, for demonstrations of the passive swing: listing it cost about 4 % of that compile).

The engine takes the by-name branch only when the controller's law *is* the listed function (by
identity), so a patched or subclassed law still runs as written.

Registering a law: one entry in :data:`INLINED_LAWS` and one branch in ``apply_law``'s by-name variant
(``if law == 2: other_law(x, model, gains, u) else: ...``).
"""
from __future__ import annotations

from numba import types
from numba.extending import overload

from bipedlab.numba_cache import track_dependencies

track_dependencies(__file__, "controllers/virtual_constraints.py", "controllers/base.py", "three_link/rules.py")

from bipedlab.controllers.virtual_constraints import virtual_constraint_law  # noqa: E402  (after the cache check)

INLINED_LAWS = {virtual_constraint_law: 1}
"""law -> its number in the by-name variant of apply_law."""


def inlined_law_number(law) -> int | None:
    """The law's number in :data:`INLINED_LAWS`, or None (call it through the pointer)."""
    return INLINED_LAWS.get(law)


def apply_law(law, x, model, gains, u):
    """u = law(x, model, gains, u); ``law`` is a registered law's number, or a compiled law (pointer)."""
    raise NotImplementedError("apply_law is for compiled code")


@overload(apply_law, jit_options={"cache": True, "nogil": True})
def _apply_law(law, x, model, gains, u):
    if isinstance(law, types.Integer):
        def by_name(law, x, model, gains, u):  # law == 1, the only listed law
            virtual_constraint_law(x, model, gains, u)
        return by_name

    def through_pointer(law, x, model, gains, u):
        law(x, model, gains, u)
    return through_pointer
