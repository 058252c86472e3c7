import math

import pytest

from bipedlab import BipedParams


def test_course_defaults():
    p = BipedParams()
    assert (p.m1, p.m2, p.m3, p.l1, p.l2, p.l3, p.g, p.torque_limit) == (7, 7, 17, 0.5, 0.5, 0.35, 9.81, 30)


def test_frozen():
    with pytest.raises(AttributeError):
        BipedParams().m1 = 3.0


@pytest.mark.parametrize("field", ["m1", "m2", "m3", "l1", "l2", "l3", "g", "torque_limit"])
@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, "heavy", None])
def test_bad_values_name_the_field(field, bad):
    with pytest.raises(ValueError, match=field):
        BipedParams(**{field: bad})
