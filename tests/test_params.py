import math

import numpy as np
import pytest

from bipedlab import BipedParams


def test_course_defaults():
    p = BipedParams()
    assert (p.m1, p.m2, p.m3, p.l1, p.l2, p.l3, p.g, p.torque_limit) == (7, 7, 17, 0.5, 0.5, 0.35, 9.81, 30)


def test_frozen():
    with pytest.raises(AttributeError):
        BipedParams().m1 = 3.0


@pytest.mark.parametrize("field", ["m1", "m2", "m3", "l1", "l2", "l3", "g", "torque_limit"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, -math.inf])
def test_bad_values_name_the_field(field, bad):
    with pytest.raises(ValueError, match=rf"BipedParams.{field} must be a real number in \["):
        BipedParams(**{field: bad})


@pytest.mark.parametrize("field", ["m1", "m2", "m3", "l1", "l2", "l3", "g", "torque_limit"])
@pytest.mark.parametrize("bad", [True, False, np.bool_(True), "7", "heavy", b"7", None, [7.0], 1j])
def test_no_silent_coercion(field, bad):
    # m1=True used to become 1 kg and m1="7" 7 kg: a mistyped value is a TypeError (as in HybridRules and
    # every other dataclass), not a conversion
    with pytest.raises(TypeError, match=rf"BipedParams.{field} must be a real number in \[.*, got {type(bad).__name__} "):
        BipedParams(**{field: bad})


def test_numpy_and_int_numbers_are_accepted():
    p = BipedParams(m1=np.float64(6.5), m2=np.int64(6), l3=np.float32(0.25), g=10)
    assert (p.m1, p.m2, p.g) == (6.5, 6.0, 10.0) and type(p.m2) is float and type(p.l3) is float


@pytest.mark.parametrize("field, low, high", [
    ("m1", 0.01, 1000.0), ("m2", 0.01, 1000.0), ("m3", 0.01, 1000.0),
    ("l1", 0.01, 10.0), ("l2", 0.01, 10.0), ("l3", 0.01, 10.0),
    ("g", 0.1, 100.0), ("torque_limit", 1e-3, 1e5),
])
def test_physical_ranges(field, low, high):
    # the edges are accepted, anything beyond (e.g. the 1e-300 and 1e300 that broke the engines) is not
    assert getattr(BipedParams(**{field: low}), field) == low
    assert getattr(BipedParams(**{field: high}), field) == high
    for bad in (low / 1.01, high * 1.01, 1e-300, 1e300, 1e-9):
        with pytest.raises(ValueError, match=rf"BipedParams.{field} must be .*\[{low:g}, {high:g}\]"):
            BipedParams(**{field: bad})


def test_ranges_are_in_the_docstring():
    doc = BipedParams.__doc__
    for text in ("[0.01, 1000] kg", "[0.01, 10] m", "[0.1, 100] m/s^2", "[0.001, 1e+05] N m"):
        assert text in doc
