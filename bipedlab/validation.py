"""Input checks shared by the public functions: bad input gets a clear error, never a silent NaN."""
from __future__ import annotations

import numpy as np

from bipedlab.params import BipedParams, DEFAULT_PARAMS


def as_vector(value, size: int, name: str) -> np.ndarray:
    """``value`` as a finite float array of shape (size,), or a ValueError naming ``name``."""
    raw = value if isinstance(value, np.ndarray) else None
    if raw is None:
        try:
            raw = np.asarray(value)
        except (TypeError, ValueError):
            raw = None
    if raw is not None and raw.dtype.kind in "bUSV":  # True -> 1 rad and "0.3" -> 0.3 rad would be silent
        raise ValueError(f"{name} must be a sequence of {size} real numbers, got {value!r}")
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of {size} real numbers, got {value!r}") from None
    if array.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite, got {array.tolist()}")
    return array


def params_or_default(params: BipedParams | None) -> BipedParams:
    if params is None:
        return DEFAULT_PARAMS
    if not isinstance(params, BipedParams):
        raise TypeError(f"params must be a BipedParams, got {type(params).__name__}")
    return params


def real_number(value, name: str, *, finite: bool = True) -> float:
    """``value`` as a float, refusing bools, strings and other non-numbers (no silent coercion)."""
    import numbers

    if isinstance(value, (bool, np.bool_, str, bytes)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    number = float(value)
    if finite and not np.isfinite(number):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return number


def positive_int(value, name: str) -> int:
    """``value`` as an int >= 1; an integral float (1e3) is accepted, 2.7, True and '3' are not."""
    import numbers

    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a positive integer, got {value!r}")
    if isinstance(value, numbers.Integral):
        number = int(value)
    else:
        if not (np.isfinite(value) and float(value).is_integer()):
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
        number = int(value)
    if number < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return number


def finite_result(value, what: str, **inputs):
    """``value`` if every entry is finite, else a ValueError saying the inputs overflowed ``what``."""
    if not np.all(np.isfinite(value)):
        given = ", ".join(f"{k}={np.asarray(v).tolist()}" for k, v in inputs.items())
        raise ValueError(f"{what} overflowed (non-finite result) for {given}: the inputs are too large")
    return value
