"""The compiled loop's own arithmetic against the scalar code it restates (the loop as a
whole is held to the scalar episodes in `test_batch.py`)."""

from __future__ import annotations

import math

from hypothesis import example, given
from hypothesis import strategies as st

from localmotion.geometry import wrap_angle
from localmotion.run.kernel import _wrap


@given(st.floats(allow_nan=False, allow_infinity=False, min_value=-1e6, max_value=1e6))
@example(0.0)
@example(-0.0)
@example(math.pi)
@example(-math.pi)
@example(3 * math.pi)
@example(-3 * math.pi)
@example(math.nextafter(-math.pi, 0.0))
@example(1e300)
def test_wrap_is_python_s_float_remainder_bit_for_bit(angle: float) -> None:
    wrapped, expected = _wrap(angle), wrap_angle(angle)
    assert wrapped == expected
    assert math.copysign(1.0, wrapped) == math.copysign(1.0, expected)
