"""The one home of input checks: every public function and dataclass checks its arguments here.

The rule, the same everywhere:

* a **TypeError** for a wrong type: a bool, a string, None or a complex number where a real number is
  wanted, a float with a fraction where a count is wanted, another class where an instance is wanted;
* a **ValueError** for a wrong value: non-finite, out of the accepted range, wrong shape, not among the
  options;
* the message names the argument as its caller knows it (``BipedParams.m1``, ``num_steps``) and states
  the accepted type or range, then what it got::

      BipedParams.m1 must be a real number in [0.01, 1000] kg, got 1e+300
      BipedParams.m1 must be a real number in [0.01, 1000] kg, got bool True
      num_steps must be an integer in [1, 1000], got 0
      engine must be one of ('auto', 'compiled', 'scipy'), got 'fast'

NumPy scalars are accepted wherever Python numbers are (``np.int64(16)``, ``np.float32(0.5)``); bools are
refused even though Python counts them as integers (``True`` would silently become 1 kg). Intervals are
written ``[a, b]`` with an edge included and ``(a, b)`` with it excluded. Never a silent NaN: a check
returns a plain finite ``float`` / ``int`` / array or raises, and :func:`finite_result` refuses a
computation whose inputs were valid but too large for floating point.
"""
from __future__ import annotations

import math
import numbers

import numpy as np


def interval_text(low=None, high=None, *, above=None, below=None) -> str:
    """The accepted range as text: ``[low, high]`` for included edges, ``(above, below)`` for excluded ones."""
    left = f"[{low:g}" if low is not None else f"({above:g}" if above is not None else "(-inf"
    right = f"{high:g}]" if high is not None else f"{below:g})" if below is not None else "inf)"
    return f"{left}, {right}"


def _got(value, type_error: bool) -> str:
    """What was given: the value, and for a TypeError its type too (``bool True``, ``str '7'``)."""
    shown = value.item() if isinstance(value, np.generic) else value  # -1, not np.int64(-1)
    return f"got {type(value).__name__} {shown!r}" if type_error else f"got {shown!r}"


def real_number(value, name: str, *, low: float | None = None, high: float | None = None,
                above: float | None = None, below: float | None = None, unit: str = "",
                finite: bool = True) -> float:
    """``value`` as a float in the accepted range.

    ``low`` / ``high`` are included edges, ``above`` / ``below`` excluded ones (``above=0.0``: positive);
    ``unit`` is appended to the range in the message. ``finite=False`` lets +-inf through (never NaN), for
    an argument where infinity means something (an open side of the optimiser's bounds).

    TypeError for anything but a real number (bool, str, bytes, None, complex, a sequence); ValueError for
    NaN, an infinity (unless ``finite=False``) or a value outside the range.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be {_wanted_number(low, high, above, below, unit)}, {_got(value, True)}")
    number = float(value)
    if math.isnan(number) or (finite and math.isinf(number)) or (
            (low is not None and number < low) or (high is not None and number > high)
            or (above is not None and number <= above) or (below is not None and number >= below)):
        wanted = _wanted_number(low, high, above, below, unit)
        raise ValueError(f"{name} must be {'a finite real number' if wanted == 'a real number' else wanted}, "
                         f"{_got(value, False)}")
    return number


def _wanted_number(low, high, above, below, unit: str) -> str:
    """'a real number', with its range and unit when it has one (built only for a message)."""
    if all(edge is None for edge in (low, high, above, below)):
        return "a real number"
    return f"a real number in {interval_text(low, high, above=above, below=below)}" + (f" {unit}" if unit else "")


def integer(value, name: str, *, low: int, high: int | None = None) -> int:
    """``value`` as an int in [low, high] (``high=None``: no upper limit).

    An integral float (``1e3``, ``np.float64(3.0)``) is accepted as that integer. TypeError for a bool, a
    string, None or a float with a fraction (2.7 is no count); ValueError outside the range.
    """
    wanted = f"an integer in [{low}, {'inf)' if high is None else f'{high}]'}"
    integral_float = isinstance(value, numbers.Real) and not isinstance(value, numbers.Integral) and (
        math.isfinite(value) and float(value).is_integer())
    if isinstance(value, (bool, np.bool_)) or not (isinstance(value, numbers.Integral) or integral_float):
        raise TypeError(f"{name} must be {wanted}, {_got(value, True)}")
    number = int(value)
    if number < low or (high is not None and number > high):
        raise ValueError(f"{name} must be {wanted}, {_got(value, False)}")
    return number


def positive_int(value, name: str, *, high: int | None = None) -> int:
    """``value`` as an int >= 1 (and <= ``high``): a count of steps, evaluations, seeds ... (see :func:`integer`)."""
    return integer(value, name, low=1, high=high)


def boolean(value, name: str) -> bool:
    """``value`` as a bool: True or False (``np.bool_`` too); a TypeError for 1, "yes" or None."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, {_got(value, True)}")
    return bool(value)


def as_vector(value, size: int, name: str) -> np.ndarray:
    """``value`` as a finite float array of shape (size,).

    TypeError for entries that are not real numbers (bools: True would become 1 rad; strings: "0.3" would
    become 0.3 rad; None, complex numbers, objects); ValueError for a wrong shape or a non-finite entry.
    """
    wanted = f"{name} must be a sequence of {size} real numbers"
    if not (isinstance(value, np.ndarray) and value.dtype.kind in "iuf"):  # (the engines' arrays skip this)
        if _holds_bool_or_text(value):  # np.asarray([True, 0.5]) would be [1.0, 0.5] without a trace
            raise TypeError(f"{wanted}, got {value!r}")
        try:
            raw = np.asarray(value)
        except ValueError:  # a ragged nesting such as [[1, 2], [3]]
            raise ValueError(f"{wanted}, got the ragged {value!r}") from None
        exact_numbers = raw.dtype.kind == "O" and all(  # Fraction, Decimal; not None, which would become NaN
            isinstance(entry, numbers.Real) and not isinstance(entry, (bool, np.bool_)) for entry in raw.ravel())
        if raw.dtype.kind not in "iuf" and not exact_numbers:
            raise TypeError(f"{wanted}, got {value!r} ({raw.dtype.name} entries)")
        value = raw
    array = np.asarray(value, dtype=float)
    if array.shape != (size,):
        raise ValueError(f"{wanted}, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{wanted} (all finite), got {array.tolist()}")
    return array


def as_rows(value, width: int, name: str) -> np.ndarray:
    """``value`` as a finite float array of shape (n, width), n >= 0 (samples of a run, one per row).

    TypeError for entries that are not real numbers (a bool or a string array); ValueError for a wrong shape
    or a non-finite entry.
    """
    wanted = f"{name} must be an array of shape (n, {width}) of real numbers"
    array = np.asarray(value)
    if array.dtype.kind not in "iuf":
        raise TypeError(f"{wanted}, got {array.dtype.name} entries")
    array = np.asarray(array, dtype=float)
    if array.ndim != 2 or array.shape[1] != width:
        raise ValueError(f"{wanted}, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{wanted} (all finite), got a non-finite entry in row "
                         f"{int(np.argwhere(~np.isfinite(array))[0, 0])}")
    return array


def _holds_bool_or_text(value) -> bool:
    """True for a bool or a string anywhere in a (nested) list or tuple."""
    if isinstance(value, (list, tuple)):
        return any(_holds_bool_or_text(entry) for entry in value)
    return isinstance(value, (bool, np.bool_, str, bytes))


def choice(value, name: str, options: tuple):
    """``value`` if it is one of ``options``.

    TypeError when the type cannot be one of them (not a str where the options are names; a bool where
    they are numbers); ValueError for a value of the right type that is not among them.
    """
    wanted = f"{name} must be one of {tuple(options)}"
    wants_names = all(isinstance(option, str) for option in options)
    bool_option = any(isinstance(option, (bool, np.bool_)) for option in options)
    if (wants_names and not isinstance(value, str)) or (isinstance(value, (bool, np.bool_)) and not bool_option):
        raise TypeError(f"{wanted}, {_got(value, True)}")
    try:
        found = any(value == option for option in options)
    except (TypeError, ValueError):  # an array compares element-wise
        raise TypeError(f"{wanted}, {_got(value, True)}") from None
    if not found:
        raise ValueError(f"{wanted}, {_got(value, False)}")
    return value


def instance(value, name: str, cls: type | tuple[type, ...]):
    """``value`` if it is an instance of ``cls`` (a class or a tuple of classes), else a TypeError."""
    if not isinstance(value, cls):
        classes = cls if isinstance(cls, tuple) else (cls,)
        wanted = " or ".join(c.__name__ for c in classes)
        raise TypeError(f"{name} must be a {wanted}, {_got(value, True)}")
    return value


def finite_result(value, what: str, **inputs):
    """``value`` if every entry is finite, else a ValueError saying the inputs overflowed ``what``."""
    if not np.all(np.isfinite(value)):
        given = ", ".join(f"{k}={np.asarray(v).tolist()}" for k, v in inputs.items())
        raise ValueError(f"{what} overflowed (non-finite result) for {given}: the inputs are too large")
    return value


MEMORY_LIMIT = 2 << 30
"""[bytes] The most an entry point may allocate for one request (its grid, its samples): 2 GiB."""
BISECTION_MAX_ROUNDS = 200
"""A bisection stops after this many rounds whatever its tolerance (each round at least halves the bracket)."""


def byte_text(size: float) -> str:
    """A byte count in binary units: ``44 TiB``, ``1.5 GiB``, ``96 KiB``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if size < 1024 or unit == "PiB":
            return f"{size:.3g} {unit}"
        size /= 1024
    return f"{size:.3g} PiB"  # pragma: no cover - the loop returns


def memory_budget(count, bytes_each: int, what: str, *, limit: int = MEMORY_LIMIT) -> None:
    """Refuse, before anything is allocated, a request of ``count`` items of ``bytes_each`` bytes that needs
    more than ``limit`` bytes: a ValueError naming ``what`` (the argument and its size), the need and the limit."""
    need = float(count) * float(bytes_each)
    if need > limit:
        raise ValueError(f"{what} would need {byte_text(need)} of memory, over the limit of {byte_text(limit)}: "
                         "ask for fewer points")


def bisection_tolerance(tol: float, low: float, high: float) -> float:
    """The tolerance a bisection of [low, high] can reach: ``tol``, but no finer than four float spacings of
    the bracket's larger end (below that the midpoint equals an end and the bisection would never stop)."""
    return max(float(tol), 4.0 * float(np.spacing(max(abs(low), abs(high)))))


def real_sequence(value, name: str, *, min_size: int = 1, max_size: int, **limits) -> list[float]:
    """``value`` as a list of floats, each checked by :func:`real_number` with ``limits`` (named
    ``name[i]``): a TypeError for a single number, a string or a non-sequence, a ValueError for a length
    outside [min_size, max_size]."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or not hasattr(value, "__iter__") or (
            isinstance(value, np.ndarray) and value.ndim != 1):
        raise TypeError(f"{name} must be a sequence of {min_size} to {max_size} real numbers, {_got(value, True)}")
    if not min_size <= len(value) <= max_size:
        raise ValueError(f"{name} must hold {min_size} to {max_size} numbers, got {len(value)}")
    return [real_number(v, f"{name}[{i}]", **limits) for i, v in enumerate(value)]
