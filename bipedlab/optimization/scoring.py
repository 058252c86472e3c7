"""How a walk is scored by the optimisers: the penalty, its corner cases, and the named result of a score.

Both objectives, the reward of report eq. 14 (:mod:`bipedlab.optimization.pd_objective`) and the cost of
eq. 29 (:mod:`bipedlab.optimization.vmc_objective`), score the report's large constant :data:`PENALTY`
instead of their formula for the same corner cases, decided here once (:func:`corner_case`): a walk that
did not complete (a fall, no impact within 2 s, a diverged integration, an exhausted integrator budget),
did not survive a required push, or walked backwards; and a formula that is not finite (:func:`scored`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from bipedlab.analysis.metrics import GaitMetrics
from bipedlab.analysis.robustness import push_survived
from bipedlab.simulation.results import StopReason

PENALTY = 10000.0
"""The report's large constant for a gait that falls, walks backwards or does not step."""

STOP_REASONS = {
    StopReason.FELL: "fell",
    StopReason.STOOD_STILL: "no impact",
    StopReason.DIVERGED: "diverged",
    StopReason.BUDGET: "integrator budget ran out",
}
"""The reason an :class:`Evaluation` gives for a walk that did not complete, per stop reason."""


@dataclass(frozen=True)
class Evaluation:
    """One evaluation of an objective: its value, why it is what it is, and the metrics (None if no run)."""

    value: float
    reason: str  # "ok", or the corner case that gave the penalty
    metrics: GaitMetrics | None


def corner_case(metrics: GaitMetrics, velocity: float, push_end: float | None = None) -> str | None:
    """Why a walk scores the penalty instead of the formula, or None when the formula applies.

    In this order: the walk did not complete (:data:`STOP_REASONS`); with a push that ended at
    ``push_end`` [s], fewer impacts after it than the survival rule asks
    (:func:`bipedlab.analysis.robustness.push_survived`); or it "walked backwards": a distance or a
    ``velocity`` (the one the objective's formula uses) that is not positive. Zero counts as backwards:
    d <= 0 makes the cost of transport infinite, and standing still is not walking.
    """
    if metrics.status is not StopReason.COMPLETED:
        return STOP_REASONS[metrics.status]
    if push_end is not None and not push_survived(metrics, push_end):
        return "did not survive the push"
    if not (metrics.distance > 0 and velocity > 0):
        return "walked backwards"
    return None


def scored(value: float, metrics: GaitMetrics, penalty: float) -> Evaluation:
    """The formula's ``value`` as an :class:`Evaluation`, or ``penalty`` ("not finite") when it is NaN or
    infinite: an optimiser must never see a NaN."""
    if not math.isfinite(value):
        return Evaluation(penalty, "not finite", metrics)
    return Evaluation(float(value), "ok", metrics)


__all__ = ["PENALTY", "STOP_REASONS", "Evaluation", "corner_case", "scored"]
