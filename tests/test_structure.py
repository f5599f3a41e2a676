"""Variable-structure terms (`fuzzyt2.VariableStructure`): the activation
from a switch time or a scheduling signal, B_s for the rules' inputs, and
every bad specification refused."""

import numpy as np
import pytest

import fuzzyt2


def test_activation_from_a_switch_time_and_its_override():
    vs = fuzzyt2.VariableStructure(np.eye(2), switch_time=20.0)
    assert [vs.activation(t) for t in (0.0, 19.999, 20.0, 50.0)] == \
        [0.0, 0.0, 1.0, 1.0]
    assert vs.activation(15.0, switch_time=10.0) == 1.0
    assert vs.signal is None and vs.switch_time == 20.0
    assert repr(vs) == '<VariableStructure active when t >= 20.0>'


def test_activation_from_a_scheduling_signal():
    vs = fuzzyt2.VariableStructure(np.eye(2), signal='area')
    assert vs.activation(0.0, 0.25) == 0.25
    assert vs.activation(100.0, 1) == 1.0
    assert "signal 'area'" in repr(vs)


def test_terms_and_their_defaults():
    vs = fuzzyt2.VariableStructure([[0.0, 1.0], [0.0, 0.0]], switch_time=1.0)
    np.testing.assert_array_equal(vs.a_s, [0.0, 0.0])
    np.testing.assert_array_equal(vs.B_for(3), np.zeros((2, 3)))
    vs = fuzzyt2.VariableStructure(np.eye(2), [[0.5], [0.0]],
                                   switch_time=1.0, a_s=[0.1, -0.1])
    np.testing.assert_array_equal(vs.B_for(1), [[0.5], [0.0]])
    np.testing.assert_array_equal(vs.a_s, [0.1, -0.1])
    with pytest.raises(ValueError, match="'B_s' has 1 columns, the rules "
                                         "have 2 inputs"):
        vs.B_for(2)


@pytest.mark.parametrize("kwargs, message", [
    (dict(A_s=np.ones((2, 3)), switch_time=1.0), "'A_s' must be square"),
    (dict(A_s=np.eye(2), B_s=np.ones((3, 1)), switch_time=1.0),
     r"'B_s' has shape \(3, 1\), expected \(2, \*\)"),
    (dict(A_s=np.eye(2), a_s=[1.0], switch_time=1.0),
     r"'a_s' has shape \(1,\), expected \(2,\)"),
    (dict(A_s=np.eye(2)), "give exactly one of 'switch_time' and 'signal'"),
    (dict(A_s=np.eye(2), switch_time=1.0, signal='s'),
     "give exactly one of 'switch_time' and 'signal'"),
    (dict(A_s=np.eye(2), signal='plant.area'),
     "'signal' must be a signal name without '.'"),
    (dict(A_s=np.eye(2), switch_time=np.nan), "'switch_time' must be finite"),
    (dict(A_s=[[np.inf, 0.0], [0.0, 1.0]], switch_time=1.0),
     "'A_s' contains NaN or Inf"),
])
def test_bad_structures_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        fuzzyt2.VariableStructure(**kwargs)
