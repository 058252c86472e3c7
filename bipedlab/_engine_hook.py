"""Where :func:`bipedlab.simulate.simulate` asks for a compiled engine (none yet: scipy is used)."""
from __future__ import annotations


def try_compiled(q0, dq0, controller, num_steps, params, required: bool):
    if required:
        raise NotImplementedError("no compiled engine is available yet; use engine='scipy'")
    return None
