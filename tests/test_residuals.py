"""Residual evaluation (`ftc.Evaluation`) and the blocks' memo of their
residuals (`ftc.residuals`): the filters by hand, and the memo keyed on
what the residuals read."""

import numpy as np
import pytest

import ftc
import fuzzyt2
from ftc.residuals import LastCall, residual_memo


def test_evaluations():
    with pytest.raises(ValueError, match="residual evaluation must be one"):
        ftc.Evaluation('boxcar')
    low = ftc.Evaluation('lowpass', tau=2.0)
    np.testing.assert_allclose(low.derivative(np.array([1.0]),
                                              np.array([3.0])), [1.0])
    assert ftc.Evaluation('raw').nstates(5) == 0


def test_filters_by_hand():
    s, r = np.array([4.0, -1.0]), np.array([1.0, 3.0])
    rms = ftc.Evaluation('rms', tau=2.0)
    # tau ds/dt = r^2 - s; the value is sqrt(s), a negative s read as 0.
    np.testing.assert_allclose(rms.derivative(s, r), [-1.5, 5.0])
    np.testing.assert_allclose(rms.value(s, r), [2.0, 0.0])
    low = ftc.Evaluation('lowpass', tau=0.5)
    np.testing.assert_allclose(low.derivative(s, r), [-6.0, 8.0])
    np.testing.assert_array_equal(low.value(s, r), s)
    raw = ftc.Evaluation('raw')
    assert raw.derivative(s, r).size == 0
    np.testing.assert_array_equal(raw.value(s, r), r)
    assert rms.nstates(3) == 3
    with pytest.raises(ValueError, match="evaluation 'tau' must be "
                                         "positive"):
        ftc.Evaluation('rms', tau=0.0)


def test_the_memo_recomputes_only_for_new_arguments():
    calls = []
    memo = LastCall(lambda t, x: calls.append(t) or 2 * x)
    memo(0.0, np.ones(2))
    memo(0.0, np.ones(2))
    memo(1.0, np.ones(2))
    memo(1.0, np.array([1.0, 2.0]))
    assert calls == [0.0, 1.0, 1.0]


def test_with_feedthrough_the_residual_memo_keys_on_the_control_too():
    # A rule with D_i: the residuals read the control, which then belongs
    # to the key (without D_i it is left out, see the doctest).
    rule = ftc.examples.four_sensor_model().rules[0]
    with_d = fuzzyt2.it2ts([fuzzyt2.Rule({}, rule.A, rule.B, rule.C,
                                         D=np.ones((4, 2)))])
    calls = []
    memo = residual_memo(lambda t, x, u: calls.append(t) or u.sum(),
                         with_d, 2)
    a = memo(0.0, np.ones(4), np.array([1.0, 2.0, 3.0, 4.0]))
    b = memo(0.0, np.ones(4), np.array([9.0, 9.0, 3.0, 4.0]))
    assert (len(calls), a, b) == (2, 10.0, 25.0)
