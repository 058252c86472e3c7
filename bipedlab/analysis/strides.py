"""Strides, scuffs and backward impacts: what a walk's impacts really are (beyond the report).

The report counts impacts as "steps". An impact is a step only if the swing foot lands well ahead of the
stance foot after a real swing; the VMC gaits also touch down a few centimetres after a step, or behind the
stance foot. Each impact is classified by the step length x_swf at the impact (report eq. 16,
:func:`~bipedlab.three_link.rules.step_length`) and the time since the previous impact (or since the start,
for the first):

* ``BACKWARD``: x_swf <= -min_length (the foot lands behind the stance foot);
* ``SCUFF``: |x_swf| < min_length, or the swing lasted less than min_interval (a touch-down, not a step);
* ``STRIDE``: everything else, a forward step of at least min_length after at least min_interval.

Defaults: :data:`MIN_STRIDE_LENGTH` = 5 cm (a sixth of the course gaits' ~0.3 m steps) and
:data:`MIN_STRIDE_INTERVAL` = 50 ms (an eighth of their ~0.36 s swing).
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from bipedlab.validation import positive_int, real_number

MIN_STRIDE_LENGTH = 0.05
"""Shortest forward step that counts as a stride [m]."""
MIN_STRIDE_INTERVAL = 0.05
"""Shortest swing that counts as a stride [s]."""


class ImpactKind(str, enum.Enum):
    """What an impact is (module docstring)."""

    STRIDE = "stride"
    SCUFF = "scuff"
    BACKWARD = "backward"


def classify_impact(length: float, interval: float, min_length: float = MIN_STRIDE_LENGTH,
                    min_interval: float = MIN_STRIDE_INTERVAL) -> ImpactKind:
    """The kind of one impact from its step length [m] and the time since the previous impact [s]."""
    if length <= -min_length:
        return ImpactKind.BACKWARD
    if abs(length) < min_length or interval < min_interval:
        return ImpactKind.SCUFF
    return ImpactKind.STRIDE


@dataclass(frozen=True)
class StrideReport:
    """The impacts of a walk, classified (:func:`classify_impacts`): ``GaitMetrics.strides``.

    Attributes
    ----------
    kinds : (k,) ImpactKind of each impact
    lengths : (k,) step length x_swf at each impact [m]
    intervals : (k,) time since the previous impact (the first: since the start) [s]
    times : (k,) impact times [s]
    hip_x : (k,) global hip x at each impact [m]
    """

    kinds: tuple[ImpactKind, ...]
    lengths: np.ndarray
    intervals: np.ndarray
    times: np.ndarray
    hip_x: np.ndarray

    def last(self, impacts: int) -> "StrideReport":
        """The report of the last ``impacts`` impacts only (all of them when there are fewer): the steady
        part of a walk, after its start."""
        impacts = positive_int(impacts, "impacts")
        return StrideReport(kinds=self.kinds[-impacts:], lengths=self.lengths[-impacts:],
                            intervals=self.intervals[-impacts:], times=self.times[-impacts:],
                            hip_x=self.hip_x[-impacts:])

    @property
    def shuffles_in_place(self) -> bool:
        """True when the walk has impacts but not one stride among them: it scuffs or steps back and forth
        on the spot (the ends of the VMC ranges at tens of Hz and a millimetre per impact, notebook 06), a
        gait only in the report's impact count."""
        return bool(self.kinds) and self.num_strides == 0

    def count(self, kind: ImpactKind) -> int:
        return sum(k is kind for k in self.kinds)

    @property
    def num_strides(self) -> int:
        return self.count(ImpactKind.STRIDE)

    @property
    def num_scuffs(self) -> int:
        return self.count(ImpactKind.SCUFF)

    @property
    def num_backward(self) -> int:
        return self.count(ImpactKind.BACKWARD)

    @property
    def is_stride(self) -> np.ndarray:
        return np.array([k is ImpactKind.STRIDE for k in self.kinds], dtype=bool)

    @property
    def stride_length(self) -> float:
        """Mean step length of the strides [m] (NaN without a stride)."""
        return float(np.mean(self.lengths[self.is_stride])) if self.num_strides else math.nan

    @property
    def stride_period(self) -> float:
        """Mean time from one stride to the next [s] (NaN with fewer than two strides)."""
        times = self.times[self.is_stride]
        return float(np.mean(np.diff(times))) if len(times) >= 2 else math.nan

    @property
    def stride_speed(self) -> float:
        """Hip advance / time from the first stride to the last [m/s], backward impacts and scuffs included
        in between (NaN with fewer than two strides)."""
        times, hip = self.times[self.is_stride], self.hip_x[self.is_stride]
        return float((hip[-1] - hip[0]) / (times[-1] - times[0])) if len(times) >= 2 else math.nan

    @property
    def stride_fraction(self) -> float:
        """Strides / impacts [-]: 1 for a walk, about 1/3 for the report's VMC gait (NaN without impacts)."""
        return self.num_strides / len(self.kinds) if self.kinds else math.nan


def classify_impacts(lengths, intervals, times, hip_x, min_length: float = MIN_STRIDE_LENGTH,
                     min_interval: float = MIN_STRIDE_INTERVAL) -> StrideReport:
    """Classify every impact of a walk as stride, scuff or backward (module docstring), from its step
    lengths x_swf [m], the time since the previous impact [s], the impact times [s] and the global hip x at
    each impact [m], all (k,). :func:`bipedlab.analysis.metrics.metrics_from_arrays` calls it with the
    default thresholds, so every walk's :class:`~bipedlab.analysis.metrics.GaitMetrics` carries its
    ``strides``; call it with other thresholds to reclassify."""
    min_length = real_number(min_length, "min_length", low=0.0, unit="m")
    min_interval = real_number(min_interval, "min_interval", low=0.0, unit="s")
    lengths, intervals, times, hip_x = (np.asarray(a, dtype=float) for a in (lengths, intervals, times, hip_x))
    if not len(lengths) == len(intervals) == len(times) == len(hip_x):
        raise ValueError(f"lengths, intervals, times and hip_x must have one entry per impact each, got "
                         f"{len(lengths)}, {len(intervals)}, {len(times)} and {len(hip_x)}")
    return StrideReport(
        kinds=tuple(classify_impact(length, interval, min_length, min_interval)
                    for length, interval in zip(lengths, intervals)),
        lengths=lengths, intervals=intervals, times=times, hip_x=hip_x,
    )


__all__ = ["ImpactKind", "MIN_STRIDE_INTERVAL", "MIN_STRIDE_LENGTH", "StrideReport", "classify_impact",
           "classify_impacts"]
