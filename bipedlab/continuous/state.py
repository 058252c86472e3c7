"""The state and input layout of the continuous model (report eq. 30 and section 3.3).

x = [q (5), q_dot (5), L1, L2] with q = [x_g, z_g, q1, q2, q3] (eq. 30), the leg lengths L1, L2 of the
massless extensions of section 3.3; w = [u1, u2, L1_dot, L2_dot], the two hip torques and the leg rates.
"""
from __future__ import annotations

import numpy as np

from bipedlab.continuous.params import ContinuousParams
from bipedlab.validation import as_vector

NQ = 5
NX = 12  # [q (5), q_dot (5), L1, L2]
NW = 4  # [u1, u2, L1_dot, L2_dot]


def full_state(x, params: ContinuousParams, name: str = "x") -> np.ndarray:
    """``x`` of length 12, or of length 10 ([q, q_dot]) completed with the rest leg lengths l1, l2 (``name``:
    the argument's name in a message)."""
    without_legs = x.shape == (NX - 2,) if isinstance(x, np.ndarray) else isinstance(x, (list, tuple)) and len(x) == NX - 2
    if without_legs:  # the state without L1, L2: the nominal leg lengths
        return np.concatenate((as_vector(x, NX - 2, f"{name} (without the leg lengths)"),
                               [params.biped.l1, params.biped.l2]))
    return as_vector(x, NX, f"{name} (12 entries [q, q_dot, L1, L2], or 10 without the leg lengths)")


def full_input(w) -> np.ndarray:
    """``w`` of length 4, or the two torques only (leg rates zero), or None (all zero)."""
    if w is None:
        return np.zeros(NW)
    w = np.asarray(w, dtype=float)
    if w.shape == (2,):
        w = np.concatenate((w, [0.0, 0.0]))
    return as_vector(w, NW, "w")
