"""Gait metrics of a simulated walk (report eq. 14 and 29; definitions in CONVENTIONS.md).

* hip velocity x_hip_dot = l1 cos(q1) q1_dot [m/s]; the **mean velocity** is its mean over the samples of
  the *last* step (what the report's optimisation targets), and per step for the whole run;
* distance d = global hip x at the end minus at the start [m];
* effort = 1 / (2 T U_max) * sum_i (u1(i)^2 + u2(i)^2), the sum over every stored sample (the 1 ms grid
  plus each step's event point) and T the simulated time [s]. Units: N^2 m^2 / (N m s) = N m / s *per
  sample*, i.e. the number scales with 1/h: with h = 1 ms it is 1000 times the time-average of
  (u1^2 + u2^2) / (2 U_max). This is the normalisation that reproduces the report's Table 1;
* cost of transport CoT = effort / d (infinite when the walker did not move forward).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .simulate import Solution, StopReason


@dataclass(frozen=True)
class GaitMetrics:
    """Metrics of one simulated walk. Velocities [m/s], lengths [m], times [s], frequencies [Hz].

    ``effort`` and ``cost_of_transport`` follow report eq. 14 (see the module docstring for their units);
    ``step_*`` arrays have one entry per step that ended in an impact; ``step_mean_velocities`` one entry
    per simulated step (including the last, possibly unfinished, one).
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

    @property
    def walked_backwards(self) -> bool:
        return self.distance < 0 or self.mean_velocity < 0

    def as_dict(self) -> dict:
        """Scalar metrics as a plain dict (for tables); step length and frequency are the last step's."""
        return {
            "mean velocity [m/s]": self.mean_velocity,
            "min velocity [m/s]": self.min_velocity,
            "max velocity [m/s]": self.max_velocity,
            "distance [m]": self.distance,
            "effort": self.effort,
            "cost of transport": self.cost_of_transport,
            "steps": self.num_steps,
            "duration [s]": self.duration,
            # the last step, like the mean velocity: the first step from the course start is a pseudo-step
            # of a few tens of ms whose "frequency" would swamp an average
            "last step length [m]": float(self.step_lengths[-1]) if len(self.step_lengths) else float("nan"),
            "last step frequency [Hz]": float(self.step_frequencies[-1]) if len(self.step_frequencies) else float("nan"),
            "fell": self.fell,
        }

    def table(self) -> str:
        """The scalar metrics as an aligned text table."""
        rows = []
        for key, value in self.as_dict().items():
            text = f"{value:.4g}" if isinstance(value, float) else str(value)
            rows.append(f"{key:<26} {text:>12}")
        return "\n".join(rows)


def effort(u: np.ndarray, duration: float, torque_limit: float) -> float:
    """Report eq. 14: 1 / (2 T U_max) * sum over samples of (u1^2 + u2^2)."""
    if duration <= 0:
        return 0.0
    u = np.asarray(u, dtype=float)
    return float(np.sum(u**2) / (2.0 * duration * torque_limit))


def analyse(solution: Solution) -> GaitMetrics:
    """Compute :class:`GaitMetrics` for a :class:`~bipedlab.simulate.Solution`."""
    if not isinstance(solution, Solution):
        raise TypeError(f"analyse expects a Solution from simulate(), got {type(solution).__name__}")
    p = solution.params
    hip_v = solution.hip_velocity
    step_means = np.array([
        float(np.mean(p.l1 * np.cos(s.q[:, 0]) * s.dq[:, 0])) for s in solution.steps
    ])
    impacts = [s for s in solution.steps if s.t_impact is not None]
    durations = np.array([s.t_impact - s.t[0] for s in impacts])
    with np.errstate(divide="ignore"):
        frequencies = np.where(durations > 0, 1.0 / np.maximum(durations, 1e-300), np.inf)
    distance = float(solution.hip_x[-1] - solution.hip_x[0])
    duration = solution.duration
    eff = effort(solution.u, duration, p.torque_limit)
    return GaitMetrics(
        mean_velocity=float(step_means[-1]),
        step_mean_velocities=step_means,
        min_velocity=float(np.min(hip_v)),
        max_velocity=float(np.max(hip_v)),
        distance=distance,
        effort=eff,
        cost_of_transport=eff / distance if distance > 0 else float("inf"),
        step_lengths=np.array([s.length for s in impacts]),
        step_durations=durations,
        step_frequencies=frequencies,
        num_steps=len(impacts),
        duration=duration,
        fell=solution.fell,
        status=solution.status,
    )


__all__ = ["GaitMetrics", "analyse", "effort"]
