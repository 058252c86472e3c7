"""Gait metrics of a simulated walk (report eq. 14 and 29; definitions in docs/model.md, "Gait metrics").

One kernel, :func:`metrics_from_arrays`, computes every metric from the sample arrays; :func:`analyse` (a
Solution), :func:`bipedlab.simulation.batch.simulate_many` (the engines' raw arrays) and the optimisers all call it.

* hip velocity x_hip_dot = l1 cos(q1) q1_dot [m/s]; the **mean velocity** is its mean over the samples of
  the *last* step (what the report's section-1 optimisation targets), and per step for the whole run;
* distance d = global hip x at the end minus at the start [m]; **average velocity** d / T, and over a
  window of the last N steps (:meth:`GaitMetrics.window_velocity`): the reading of the report's VMC figures;
* effort = 1 / (2 T U_max) * sum_i (u1(i)^2 + u2(i)^2), the sum over every stored sample (the 1 ms grid
  plus each step's event point) and T the simulated time [s]. Units: N m / s *per sample*: the number
  scales with 1/h (with h = 1 ms it is 1000 times the time-average of (u1^2 + u2^2) / (2 U_max)). This
  is the normalisation that reproduces the report's Table 1;
* cost of transport CoT = effort / d (the report's; not dimensionless, infinite when d <= 0), and beside it
  the usual **dimensionless** cost of transport E / (m g d), with E = integral of |u1 (dq1 - dq3)| +
  |u2 (dq2 - dq3)| dt the absolute mechanical work of the two hip motors [J] (trapezoidal rule within each
  step, never across an impact; braking counts as spent) and m the total mass (:mod:`bipedlab.analysis.energetics`);
* step length: per impact x_swf, their peak, and d / impacts (the report's VMC reading); step frequency:
  impacts / T [Hz] and the mean of 1 / (step duration) [Hz], which short scuff steps dominate;
* strides: each impact classified a stride, a scuff or a backward impact (:attr:`GaitMetrics.strides`, the
  rule in :mod:`bipedlab.analysis.strides`): the report counts impacts as steps, a walk's true step count is
  its number of strides;
* saturation: the fraction of samples at which each torque sits at the limit.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from bipedlab.numba_cache import track_dependencies

track_dependencies(__file__, "three_link/rules.py", "three_link/kernels.py", "simulation/inputs.py")

from bipedlab.three_link.rules import (  # noqa: E402  (after the cache check)
    P_L1, P_TORQUE_LIMIT, hip_velocity_kernel, hip_x, hip_x_kernel, motor_powers_kernel, step_length_kernel,
)
from bipedlab.analysis.strides import StrideReport, classify_impacts  # noqa: E402
from bipedlab.params import BipedParams  # noqa: E402
from bipedlab.simulation.inputs import DQ1, DQ2, DQ3, Q1, Q2  # noqa: E402
from bipedlab.simulation.results import Solution, StopReason  # noqa: E402
from bipedlab.validation import instance, positive_int  # noqa: E402

SATURATION_TOLERANCE = 1e-9
"""|u| >= (1 - this) * U_max counts as saturated."""


@dataclass(frozen=True)
class GaitMetrics:
    """Metrics of one simulated walk. Velocities [m/s], lengths [m], times [s], frequencies [Hz].

    ``effort`` and ``cost_of_transport`` follow report eq. 14 (units in the module docstring);
    ``step_*`` arrays have one entry per step that ended in an impact; ``step_mean_velocities`` one entry
    per simulated step (including the last, possibly unfinished, one). ``strides`` classifies each impact
    (stride, scuff or backward, :mod:`bipedlab.analysis.strides`); ``strides.num_strides`` is the walk's
    step count in the everyday sense, ``num_steps`` the report's (every impact).
    """

    mean_velocity: float
    step_mean_velocities: np.ndarray
    min_velocity: float
    max_velocity: float
    distance: float
    effort: float
    cost_of_transport: float
    step_lengths: np.ndarray
    step_durations: np.ndarray
    step_frequencies: np.ndarray
    num_steps: int
    duration: float
    fell: bool
    status: StopReason
    strides: StrideReport
    average_velocity: float = math.nan
    dimensionless_cost_of_transport: float = math.nan
    mechanical_work: float = math.nan  # absolute motor work E [J]
    positive_work: float = math.nan  # motor work while driving [J]
    negative_work: float = math.nan  # while braking (<= 0) [J]
    saturation_fraction: tuple = (math.nan, math.nan)
    impact_times: np.ndarray = None
    impact_hip_x: np.ndarray = None
    end_time: float = math.nan
    end_hip_x: float = math.nan

    @property
    def peak_hip_velocity(self) -> float:
        """The largest forward hip velocity of any sample [m/s]."""
        return self.max_velocity

    @property
    def peak_step_length(self) -> float:
        return float(np.max(self.step_lengths)) if len(self.step_lengths) else math.nan

    @property
    def distance_per_impact(self) -> float:
        """d / impacts [m]: the report's VMC step length."""
        return self.distance / self.num_steps if self.num_steps else math.nan

    @property
    def impact_rate(self) -> float:
        """Impacts per second over the walk [Hz]."""
        return self.num_steps / self.duration if self.duration > 0 else math.nan

    @property
    def mean_step_frequency(self) -> float:
        """Mean of 1 / (step duration) over the impacts [Hz] (the report's VMC step frequency)."""
        finite = self.step_frequencies[np.isfinite(self.step_frequencies)]
        return float(np.mean(finite)) if len(finite) else math.nan

    def window_velocity(self, last_steps: int) -> float:
        """Hip advance / time from the impact ``last_steps`` impacts before the end to the end [m/s].

        With ``last_steps`` >= the number of impacts this is the whole walk's average velocity.
        """
        last_steps = positive_int(last_steps, "last_steps")
        k = len(self.impact_times)
        if last_steps >= k:
            return self.average_velocity
        t0, x0 = self.impact_times[k - last_steps], self.impact_hip_x[k - last_steps]
        span = self.end_time - t0
        return float((self.end_hip_x - x0) / span) if span > 0 else math.nan

    def as_dict(self) -> dict:
        """Scalar metrics as a plain dict (for tables); step length and frequency are the last step's."""
        return {
            "mean velocity [m/s]": self.mean_velocity,  # over the last step (the report's target)
            "average velocity d/T [m/s]": self.average_velocity,
            "min velocity [m/s]": self.min_velocity,
            "max velocity [m/s]": self.max_velocity,
            "distance [m]": self.distance,
            "effort, eq. 14 [N m/s per sample]": self.effort,
            "cost of transport, effort/d": self.cost_of_transport,
            "cost of transport, E/(m g d) [-]": self.dimensionless_cost_of_transport,
            "steps (impacts)": self.num_steps,
            "strides": self.strides.num_strides,
            "duration [s]": self.duration,
            # the last step, like the mean velocity: the first step from the course start is a pseudo-step
            # of a few tens of ms whose "frequency" would swamp an average
            "last step length [m]": float(self.step_lengths[-1]) if len(self.step_lengths) else math.nan,
            "last step frequency [Hz]": float(self.step_frequencies[-1]) if len(self.step_frequencies) else math.nan,
            "fell": self.fell,
        }

    def table(self) -> str:
        """The scalar metrics as an aligned text table."""
        rows = []
        for key, value in self.as_dict().items():
            text = f"{value:.4g}" if isinstance(value, float) else str(value)
            rows.append(f"{key:<34} {text:>12}")
        return "\n".join(rows)


def effort(u: np.ndarray, duration: float, torque_limit: float) -> float:
    """Report eq. 14: 1 / (2 T U_max) * sum over samples of (u1^2 + u2^2)."""
    return _effort_from_sum(float(np.sum(np.asarray(u, dtype=float) ** 2)), duration, torque_limit)


def _effort_from_sum(sum_u_squared: float, duration: float, torque_limit: float) -> float:
    return 0.0 if duration <= 0 else float(sum_u_squared / (2.0 * duration * torque_limit))


class SampleSums(NamedTuple):
    """What :func:`sample_sums` accumulates over a walk's samples."""

    step_means: np.ndarray  # mean hip velocity of each step [m/s]
    min_velocity: float  # smallest hip velocity of any sample [m/s]
    max_velocity: float
    end_hip_x: np.ndarray  # global hip x at the last sample of each step [m]
    sum_u_squared: float  # sum over samples of u1^2 + u2^2 [N^2 m^2]
    positive_work: float  # motor work while driving [J] (trapezoidal within each step)
    negative_work: float  # while braking (<= 0) [J]
    saturated_u1: int  # samples with |u1| at the torque limit
    saturated_u2: int


@njit(cache=True, nogil=True)
def sample_sums(T, X, U, bounds, r0s, model) -> SampleSums:
    """The sums over the samples behind every metric, in one pass (machine code, no GIL): see
    :class:`SampleSums`."""
    l1 = model[P_L1]
    limit = model[P_TORQUE_LIMIT] * (1.0 - SATURATION_TOLERANCE)
    k = bounds.shape[0] - 1
    step_means = np.empty(k)
    end_hip_x = np.empty(k)
    v_min = np.inf
    v_max = -np.inf
    usq = 0.0
    positive = 0.0
    negative = 0.0
    sat1 = 0
    sat2 = 0
    for s in range(k):
        acc = 0.0
        for i in range(bounds[s], bounds[s + 1]):
            v = hip_velocity_kernel(X[i, Q1], X[i, DQ1], l1)
            acc += v
            if v < v_min:
                v_min = v
            if v > v_max:
                v_max = v
            usq += U[i, 0] ** 2 + U[i, 1] ** 2
            if abs(U[i, 0]) >= limit:
                sat1 += 1
            if abs(U[i, 1]) >= limit:
                sat2 += 1
            if i + 1 < bounds[s + 1]:
                half_dt = 0.5 * (T[i + 1] - T[i])
                a1, a2 = motor_powers_kernel(U[i, 0], U[i, 1], X[i, DQ1], X[i, DQ2], X[i, DQ3])
                b1, b2 = motor_powers_kernel(U[i + 1, 0], U[i + 1, 1], X[i + 1, DQ1], X[i + 1, DQ2], X[i + 1, DQ3])
                positive += half_dt * (max(a1, 0.0) + max(b1, 0.0) + max(a2, 0.0) + max(b2, 0.0))
                negative += half_dt * (min(a1, 0.0) + min(b1, 0.0) + min(a2, 0.0) + min(b2, 0.0))
        last = bounds[s + 1] - 1
        step_means[s] = acc / (bounds[s + 1] - bounds[s])
        end_hip_x[s] = hip_x_kernel(r0s[s], X[last, Q1], l1)
    return SampleSums(step_means, v_min, v_max, end_hip_x, usq, positive, negative, sat1, sat2)


def metrics_from_arrays(T, X, U, bounds, r0s, num_impacts: int, status: StopReason,
                        params: BipedParams) -> GaitMetrics:
    """Every metric of a walk from its sample arrays (the one metrics kernel; see the module docstring).

    T (n,), X (n, 6) = [q, dq], U (n, 2) over all samples; bounds (k + 1,) the first sample of each step
    and the end; r0s (k,) each step's stance-foot x; the first ``num_impacts`` steps ended in an impact.
    """
    sums = sample_sums(T, X, U, bounds, r0s, params.as_array())
    step_means, end_hip_x = sums.step_means, sums.end_hip_x
    work = sums.positive_work - sums.negative_work
    ends = bounds[1:num_impacts + 1] - 1
    starts = bounds[:num_impacts]
    lengths = np.array([step_length_kernel(X[i, Q1], X[i, Q2], params.l1, params.l2) for i in ends], dtype=float)
    durations = T[ends] - T[starts]
    with np.errstate(divide="ignore"):
        frequencies = np.where(durations > 0, 1.0 / np.maximum(durations, 1e-300), np.inf)
    duration = float(T[-1] - T[0])
    start_hip_x = float(hip_x(r0s[0], X[0, Q1], params.l1))
    distance = float(end_hip_x[-1] - start_hip_x)
    eff = _effort_from_sum(sums.sum_u_squared, duration, params.torque_limit)
    total_mass = params.m1 + params.m2 + params.m3
    n = len(T)
    return GaitMetrics(
        mean_velocity=float(step_means[-1]),
        step_mean_velocities=step_means,
        min_velocity=float(sums.min_velocity),
        max_velocity=float(sums.max_velocity),
        distance=distance,
        effort=eff,
        cost_of_transport=eff / distance if distance > 0 else math.inf,
        step_lengths=lengths,
        step_durations=durations,
        step_frequencies=frequencies,
        num_steps=int(num_impacts),
        duration=duration,
        fell=status is StopReason.FELL,
        status=status,
        strides=classify_impacts(lengths, durations, T[ends], end_hip_x[:num_impacts]),
        average_velocity=distance / duration if duration > 0 else math.nan,
        dimensionless_cost_of_transport=work / (total_mass * params.g * distance) if distance > 0 else math.inf,
        mechanical_work=float(work),
        positive_work=float(sums.positive_work),
        negative_work=float(sums.negative_work),
        saturation_fraction=(sums.saturated_u1 / n, sums.saturated_u2 / n),
        impact_times=T[ends].copy(),
        impact_hip_x=end_hip_x[:num_impacts].copy(),
        end_time=float(T[-1]),
        end_hip_x=float(end_hip_x[-1]),
    )


def analyse(solution: Solution) -> GaitMetrics:
    """Compute :class:`GaitMetrics` for a :class:`~bipedlab.simulation.results.Solution`."""
    instance(solution, "analyse's solution", Solution)
    X = np.ascontiguousarray(np.hstack((solution.q, solution.dq)))
    return metrics_from_arrays(np.ascontiguousarray(solution.t), X, np.ascontiguousarray(solution.u),
                               solution.step_bounds, solution.step_r0, solution.num_impacts, solution.status,
                               solution.params)


__all__ = ["GaitMetrics", "analyse", "effort", "metrics_from_arrays"]
