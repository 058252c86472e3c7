"""bipedlab.viz.animate: bad input gets an error naming the argument (issue 12)."""
import math

import matplotlib

matplotlib.use("Agg")

import pytest  # noqa: E402

import bipedlab  # noqa: E402
from bipedlab import viz  # noqa: E402


@pytest.fixture(scope="module")
def walk():
    return bipedlab.default_walk(num_steps=1)


@pytest.mark.parametrize("bad", ["x", None, 3.0, [0.1, 0.2]])
def test_animate_needs_a_solution(bad):
    # animate('x') raised AttributeError: 'str' object has no attribute 'params'
    with pytest.raises(TypeError, match="animate's solution must be a Solution, got"):
        viz.animate(bad)


@pytest.mark.parametrize("kwargs, name", [
    (dict(speed=math.inf), "speed"), (dict(speed=math.nan), "speed"), (dict(speed=0), "speed"),
    (dict(speed="fast"), "speed"), (dict(speed=1e-300), "speed"),
    (dict(interval_ms=math.inf), "interval_ms"), (dict(interval_ms="10"), "interval_ms"),
    (dict(dpi=0), "dpi"), (dict(dpi=math.nan), "dpi"), (dict(dpi=1e6), "dpi"), (dict(dpi="high"), "dpi"),
    (dict(window=-1.0), "window"), (dict(window=math.nan), "window"),
])
def test_animate_names_the_bad_argument(walk, kwargs, name):
    with pytest.raises((ValueError, TypeError), match=name):
        viz.animate(walk, **kwargs)
