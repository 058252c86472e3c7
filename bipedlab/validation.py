"""Input checks shared by the public functions: bad input gets a clear error, never a silent NaN."""
from __future__ import annotations

import numpy as np

from .params import BipedParams, DEFAULT_PARAMS


def as_vector(value, size: int, name: str) -> np.ndarray:
    """``value`` as a finite float array of shape (size,), or a ValueError naming ``name``."""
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
