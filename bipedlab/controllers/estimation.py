"""A fixed-gain state estimator for an NMPC closed loop under sensor noise (issue 17).

* :class:`StateEstimator`: the predictor-corrector law x_hat_k = x_pred_k + K (y_k - x_pred_k), one gain per
  state group (:data:`~bipedlab.controllers.loop_options.GROUP_INDICES`); the prediction x_pred_k is the
  controller's own (:meth:`~bipedlab.controllers.nmpc.CollocationNMPC.predicted_state`: the last plan's state
  at this boundary), y_k the noisy reading (:class:`~bipedlab.controllers.loop_options.SensorNoise`).
* :class:`EstimationRecord`: per solve of a run, the true state, the reading and what the controller was given;
  :meth:`EstimationRecord.rms` the error of each against the truth per group (the estimator's own check).

The measurements (gain scan, walks, push study, with dates and loads) are in ``docs/state_estimation.md``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bipedlab.continuous.state import NX
from bipedlab.controllers.loop_options import GROUP_INDICES
from bipedlab.validation import as_vector, real_number

ESTIMATOR_GAINS = {"position": 0.15, "angles": 0.6, "velocity": 0.6, "rates": 0.8, "lengths": 0.15}
"""The default :class:`StateEstimator`'s gain per group [dimensionless], near a scalar steady-state Kalman gain
of each group's noise-free prediction error against its noise. Measured (docs/state_estimation.md): at 0.4 m/s,
6 s, seeds 0-5, 1 fall in 12 runs (10 without an estimator); 15 s at 0.3-0.5 m/s it trades falls for slips."""
UNPREDICTED_AFTER_TOUCHDOWN = 4
"""[control intervals] The interval boundaries after a touchdown (the first after it included) at which
:class:`~bipedlab.controllers.nmpc.WalkingNMPC` has no prediction (its ``predicted_state()`` is None, the
estimate is the reading): the plant's foot settles into its soft floor over them while the plan's foot is held
at once (noise-free at 0.4 m/s the rates' prediction error there is 3-16 times the noise,
docs/state_estimation.md)."""


@dataclass(frozen=True)
class StateEstimator:
    """A steady-state-Kalman-like predictor-corrector: at each solve the controller is given

        x_hat_k = x_pred_k + K (y_k - x_pred_k),   computed as   y_k + (1 - K) (x_pred_k - y_k),

    with y_k the reading (the true state plus :class:`~bipedlab.controllers.loop_options.SensorNoise`), x_pred_k
    the controller's prediction of the state at t_k (:meth:`~bipedlab.controllers.nmpc.CollocationNMPC.
    predicted_state`: the plan solved at t_{k-1} from x_hat_{k-1}, integrated by the plan's own model through
    the input the plant applies over [t_{k-1}, t_k]) and K diagonal, one gain per group of
    :data:`~bipedlab.controllers.loop_options.GROUP_INDICES` (dimensionless, in (0, 1]): ``position`` (x_g,
    z_g), ``angles`` (q1..q3), ``velocity`` (x_g_dot, z_g_dot), ``rates`` (q1_dot..q3_dot), ``lengths`` (L1,
    L2). K = 1 trusts the reading alone (the second form makes it exactly y_k, bit for bit); a smaller K
    averages the white noise over about (2 - K) / K solves (the variance of a first-order filter with a
    perfect model: K / (2 - K) of the reading's) but lets the model's error (the plan's held feet against the
    plant's soft floor) in. Where there is no prediction (before the first solve, after a solve that did not
    converge, at the :data:`UNPREDICTED_AFTER_TOUCHDOWN` boundaries from a touchdown on) the estimate is the
    reading.

    Defaults :data:`ESTIMATOR_GAINS` (docs/state_estimation.md has the scan that chose them)."""

    position: float = ESTIMATOR_GAINS["position"]
    angles: float = ESTIMATOR_GAINS["angles"]
    velocity: float = ESTIMATOR_GAINS["velocity"]
    rates: float = ESTIMATOR_GAINS["rates"]
    lengths: float = ESTIMATOR_GAINS["lengths"]

    def __post_init__(self):
        for name in GROUP_INDICES:
            value = real_number(getattr(self, name), f"StateEstimator {name} (a gain)", above=0.0, high=1.0)
            object.__setattr__(self, name, value)

    @classmethod
    def uniform(cls, gain: float) -> "StateEstimator":
        """The same ``gain`` in every group."""
        return cls(**{name: gain for name in GROUP_INDICES})

    def gains(self) -> np.ndarray:
        """(12,) the gain of each state entry."""
        gains = np.empty(NX)
        for name, indices in GROUP_INDICES.items():
            gains[list(indices)] = getattr(self, name)
        return gains

    def estimate(self, reading, prediction) -> np.ndarray:
        """x_hat = reading + (1 - K) (prediction - reading) for the ``reading`` (12) and the controller's
        ``prediction`` (12, or None: no prediction, the reading is returned)."""
        reading = as_vector(reading, NX, "reading (the noisy state)")
        if prediction is None:
            return reading.copy()
        prediction = as_vector(prediction, NX, "prediction (the controller's predicted state)")
        return reading + (1.0 - self.gains()) * (prediction - reading)


@dataclass(frozen=True)
class EstimationRecord:
    """Per solve of a noisy closed loop (rows in solve order): ``true`` (n, 12) the plant state at the solve's
    boundary (after a push), ``reading`` (n, 12) what the sensors gave, ``given`` (n, 12) what the controller
    was given (the estimate with an estimator, else the reading)."""

    true: np.ndarray = field(repr=False)
    reading: np.ndarray = field(repr=False)
    given: np.ndarray = field(repr=False)

    def rms(self, which: str = "given", skip: int = 0) -> dict[str, float]:
        """The root-mean-square error of ``which`` ("given" or "reading") against ``true`` per group of
        :data:`~bipedlab.controllers.loop_options.GROUP_INDICES` (over the solves from ``skip`` on and the
        group's entries), in the group's unit (:data:`~bipedlab.controllers.loop_options.UNITS`)."""
        if which not in ("given", "reading"):
            raise ValueError(f"which must be 'given' or 'reading', got {which!r}")
        error = (getattr(self, which) - self.true)[skip:]
        return {name: float(np.sqrt(np.mean(error[:, list(indices)] ** 2))) for name, indices in GROUP_INDICES.items()}


__all__ = ["ESTIMATOR_GAINS", "UNPREDICTED_AFTER_TOUCHDOWN", "EstimationRecord", "StateEstimator"]
