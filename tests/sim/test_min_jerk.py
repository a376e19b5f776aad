"""The one minimum-jerk profile and its rate."""

from __future__ import annotations

import numpy as np
import pytest

from app.robot.kinesthetic import min_jerk, min_jerk_rate


def test_profile_rests_at_both_ends_and_is_symmetric():
    s = np.linspace(0.0, 1.0, 101)
    a = min_jerk(s)
    assert a[0] == 0.0 and a[-1] == 1.0
    np.testing.assert_allclose(a + a[::-1], 1.0, atol=1e-15)
    assert np.all(np.diff(a) >= 0.0)
    np.testing.assert_array_equal(min_jerk([-0.5, 1.5]), [0.0, 1.0])
    assert min_jerk_rate(0.0) == 0.0 and min_jerk_rate(1.0) == 0.0
    np.testing.assert_array_equal(min_jerk_rate([-0.5, 1.5]), [0.0, 0.0])


def test_rate_is_the_derivative():
    s = np.linspace(0.01, 0.99, 50)
    h = 1e-6
    numeric = (min_jerk(s + h) - min_jerk(s - h)) / (2 * h)
    np.testing.assert_allclose(min_jerk_rate(s), numeric, atol=1e-8)
    assert min_jerk_rate(0.5) == pytest.approx(1.875)  # the peak: 30/16
