"""What every controller of the package is: parameters in a frozen dataclass, and one compiled law.

A *law* is a numba function with the signature :data:`LAW_SIGNATURE`::

    law(x, model, gains, u) -> None        x = [q1, q2, q3, dq1, dq2, dq3] (the measured state)
                                           model = BipedParams.as_array() (m1, m2, m3, l1, l2, l3, g, u_max)
                                           gains = controller.parameter_vector()
                                           u (2,) <- the hip torques [N m]

written once, in the controller's module, and decorated with :func:`compiled_law`. Both engines call that
same function: the compiled engine through a function pointer inside machine code, the scipy engine from
Python (``Controller.__call__`` and the scipy right-hand side). So an edit to the law is seen by both.

A controller class subclasses :class:`Controller` as a frozen dataclass whose fields are the parameters
(units in its docstring, in the order of ``parameter_vector()``), and names its law::

    @compiled_law
    def my_law(x, model, gains, u):
        u[0] = -gains[0] * x[2]
        u[1] = 0.0

    @dataclass(frozen=True)
    class MyController(Controller):
        '''kp [N m/rad].'''
        kp: float = 10.0
        law = my_law          # the one-line registration: simulate() now runs it compiled

What runs where (:func:`compiled_law_of`, a :class:`LawLookup`):

* ``None`` (passive) and a :class:`Controller` whose class keeps the base ``__call__`` and whose ``law`` is
  compiled with the law signature run on the compiled engine;
* a ``Controller`` subclass that overrides ``__call__``, or whose ``law`` is a plain Python function, and
  any other callable ``controller(q, dq) -> u``, run on the scipy engine *as written*;
  ``engine="compiled"`` refuses them with a message that says why. Nothing is ever silently replaced.

The torque limit is applied once, by the simulation (:func:`bipedlab.three_link.rules.saturate`).
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Callable, ClassVar

import numpy as np
from numba import njit, types
from numba.core.registry import CPUDispatcher

from bipedlab.params import BipedParams, params_or_default
from bipedlab.three_link.rules import saturate
from bipedlab.validation import as_vector, real_number

_VECTOR = types.float64[::1]
LAW_SIGNATURE = types.void(_VECTOR, _VECTOR, _VECTOR, _VECTOR)
"""law(x, model, gains, u): numba signature every compiled law has."""
LAW_TYPE = types.FunctionType(LAW_SIGNATURE)
"""The first-class function type the compiled engine takes a law as (one machine code for all laws)."""


def compiled_law(function):
    """Compile ``function(x, model, gains, u)`` as a controller law (numba, cached on disk, nogil).

    Compilation is lazy (paid on first use, then cached): a law the engine inlines by name
    (:mod:`bipedlab.controllers.registry`) is compiled into the engine, any other one for
    :data:`LAW_SIGNATURE` the first time the engine calls it through its pointer.
    """
    return njit(cache=True, nogil=True)(function)


def is_compiled_law(law) -> bool:
    """True when ``law`` is a numba function that compiles for :data:`LAW_SIGNATURE` (compiling it if needed)."""
    if not isinstance(law, CPUDispatcher):
        return False
    if LAW_SIGNATURE.args in law.signatures:
        return True
    try:
        law.compile(LAW_SIGNATURE)
    except Exception:  # noqa: BLE001 - any typing error means: not a law(x, model, gains, u)
        return False
    return True


@compiled_law
def passive_law(x, model, gains, u):
    """No torque: the passive walker (``controller=None``)."""
    u[0] = 0.0
    u[1] = 0.0


def _as_parameter(owner: str, name: str, value) -> float:
    """A controller parameter as a finite float, or a clear error naming it (no silent coercion)."""
    return real_number(value, f"{owner}.{name}")


@dataclass(frozen=True)
class Controller:
    """Base of the package's controllers: a frozen dataclass of float parameters plus a compiled ``law``.

    ``controller(q, dq)`` returns the law's torques [N m] (before the model's torque limit), for the
    default :class:`~bipedlab.BipedParams` or the ``params`` given.
    """

    law: ClassVar = None

    def __post_init__(self) -> None:
        owner = type(self).__name__
        for f in fields(self):
            object.__setattr__(self, f.name, _as_parameter(owner, f.name, getattr(self, f.name)))
        self.validate()

    def validate(self) -> None:
        """Subclasses check parameter ranges here (raise ValueError naming the field)."""

    @classmethod
    def parameter_names(cls) -> tuple[str, ...]:
        """Names of the entries of :meth:`parameter_vector`, in order."""
        return tuple(f.name for f in fields(cls))

    def parameter_vector(self) -> np.ndarray:
        """The parameters as the law's ``gains`` array, in the order of the dataclass fields."""
        return np.array([getattr(self, name) for name in self.parameter_names()], dtype=np.float64)

    def __call__(self, q, dq, params: BipedParams | None = None) -> np.ndarray:
        x = np.ascontiguousarray(np.concatenate((as_vector(q, 3, "q"), as_vector(dq, 3, "dq"))))
        model = params_or_default(params).as_array()
        u = np.zeros(2)
        type(self).law(x, model, self.parameter_vector(), u)
        return u


@dataclass(frozen=True)
class LawLookup:
    """What :func:`compiled_law_of` finds: the compiled ``law`` and its ``gains`` when the compiled engine
    can run the controller, else ``law`` None and the ``reason`` it cannot (``gains`` None)."""

    law: Callable | None
    gains: np.ndarray | None
    reason: str = ""

    @property
    def runs_compiled(self) -> bool:
        return self.law is not None


def compiled_law_of(controller) -> LawLookup:
    """The controller's compiled law and gains, or the reason the compiled engine cannot run it."""
    if controller is None:
        return LawLookup(law=passive_law, gains=np.zeros(1))
    cls = type(controller)
    name = cls.__name__
    if not isinstance(controller, Controller):
        return LawLookup(law=None, gains=None, reason=f"{name} is a Python callable, not a bipedlab Controller")
    if cls.__call__ is not Controller.__call__:
        return LawLookup(law=None, gains=None, reason=f"{name} overrides __call__, so its torques come from Python code")
    if not is_compiled_law(cls.law):
        return LawLookup(law=None, gains=None, reason=(
            f"{name}.law is not compiled with bipedlab.controllers.compiled_law "
            "(law(x, model, gains, u) with float64 arrays)"))
    return LawLookup(law=cls.law, gains=np.ascontiguousarray(controller.parameter_vector(), dtype=np.float64))


class ControllerError(ValueError):
    """A Python controller returned something that is not two finite torques."""


def torque_function(controller, params: BipedParams) -> Callable[[np.ndarray], np.ndarray]:
    """torques(x) -> u (2,) [N m], saturated at ``params.torque_limit``, for a controller run from Python
    (x = [q, dq]): the passive walker for None, a Controller's law (compiled or a plain Python law, run as
    written), or any callable ``controller(q, dq) -> u``. Non-finite torques raise ControllerError."""
    limit = params.torque_limit
    model = params.as_array()
    if controller is None:
        return lambda x: np.zeros(2)
    lookup = compiled_law_of(controller)
    law, gains = lookup.law, lookup.gains
    if law is None and isinstance(controller, Controller) and type(controller).__call__ is Controller.__call__:
        law, gains = type(controller).law, controller.parameter_vector()  # a Python law, run as written
    if law is not None:
        def torques(x):
            u = np.zeros(2)
            law(np.ascontiguousarray(x, dtype=np.float64), model, gains, u)
            return _finite(_saturated(u, limit), x)
        return torques

    def torques(x):
        try:
            u = np.asarray(controller(x[:3].copy(), x[3:].copy()), dtype=float)
        except (TypeError, ValueError) as err:
            raise ControllerError(f"controller must return 2 real torques, got an error: {err}") from None
        if u.shape != (2,):
            raise ControllerError(f"controller must return 2 torques, got shape {u.shape}")
        return _finite(_saturated(u, limit), x)
    return torques


def _saturated(u, limit):
    return np.array([saturate(float(u[0]), limit), saturate(float(u[1]), limit)])


def _finite(u, x):
    if not np.all(np.isfinite(u)):
        raise ControllerError(f"controller returned non-finite torques {u.tolist()} at state {np.asarray(x).tolist()}")
    return u


__all__ = ["Controller", "ControllerError", "LAW_SIGNATURE", "LawLookup", "compiled_law", "compiled_law_of",
           "is_compiled_law", "passive_law", "torque_function"]
