"""The grade engine (`fuzzyt2.GradeEngine`): grades at one state by hand,
the same at many rows, the general path where the weights depend on the
state, and the error where no rule fires."""

import numpy as np
import pytest

import fuzzyt2
from fuzzyt2.examples import paper_two_rule_system


def _engine(sys, weights=(0.5, 0.5)):
    return fuzzyt2.GradeEngine(sys.premises, 'weighted', list(weights), 0.5,
                               sys.normalized)


def test_grades_of_a_set_and_its_complement_by_hand():
    # Rule 1: the paper's near set on gamma (widths 0.36, 0.44 about
    # -0.5); rule 2 its complement (1 - upper, 1 - lower).  With v = 1/2
    # the grades already sum to one: h_1 = (lower + upper) / 2.
    sys = paper_two_rule_system()
    engine = _engine(sys)
    x = np.zeros(5)
    x[1] = -0.5 + 0.36                      # one narrow width off centre
    lower, upper = np.exp(-1.0), np.exp(-(0.36 / 0.44) ** 2)
    h1 = (lower + upper) / 2
    np.testing.assert_allclose(engine.at_state(x), [h1, 1 - h1], rtol=1e-14)
    x[1] = -0.5                             # the centre: rule 1 alone
    np.testing.assert_allclose(engine.at_state(x), [1.0, 0.0], atol=1e-15)


def test_weights_other_than_one_half_are_normalised():
    sys = paper_two_rule_system()
    x = np.zeros(5)
    x[1] = -0.5 + 0.36
    lower, upper = np.exp(-1.0), np.exp(-(0.36 / 0.44) ** 2)
    v = 0.2
    w1 = v * lower + (1 - v) * upper
    w2 = v * (1 - upper) + (1 - v) * (1 - lower)
    np.testing.assert_allclose(_engine(sys, (v, v)).at_state(x),
                               [w1 / (w1 + w2), w2 / (w1 + w2)], rtol=1e-14)


def test_rows_give_the_grades_of_each_state():
    sys = paper_two_rule_system()
    engine = _engine(sys)
    X = np.zeros((7, 5))
    X[:, 1] = np.linspace(-1.5, 0.5, 7)
    H = engine.at_rows(X)
    assert engine.takes_rows and H.shape == (7, 2)
    np.testing.assert_allclose(H, [engine.at_state(x) for x in X],
                               rtol=1e-14)
    # One row goes through the one-state path: the same bits.
    assert np.array_equal(engine.at_rows(X[2:3])[0], engine.at_state(X[2]))
    np.testing.assert_allclose(H.sum(axis=1), 1.0, rtol=1e-14)


def test_state_dependent_weights_use_the_systems_general_path():
    sys = paper_two_rule_system(weights=[lambda x: 0.0 * x[..., 0] + 0.2,
                                         0.2])
    engine = fuzzyt2.GradeEngine(sys.premises, 'weighted', None, 0.5,
                                 sys.normalized)
    assert not engine.takes_rows
    x = np.zeros(5)
    x[1] = -0.2
    np.testing.assert_allclose(engine.at_state(x), sys.grades(x),
                               rtol=1e-14)
    np.testing.assert_allclose(
        engine.at_state(x), _engine(paper_two_rule_system(), (0.2, 0.2))
        .at_state(x), rtol=1e-14)


def test_no_firing_rule_raises_the_systems_error():
    box = fuzzyt2.Trapezoidal(lower=(0.5, 1.0, 2.0, 2.5),
                              upper=(0.0, 1.0, 2.0, 3.0), name='box')
    rule = fuzzyt2.Rule({0: box}, [[-1.0]], [[1.0]], [[1.0]], name='R1')
    sys = fuzzyt2.it2ts([rule])
    engine = _engine(sys, (0.5,))
    np.testing.assert_allclose(engine.at_state(np.array([1.5])), [1.0])
    with pytest.raises(ValueError, match="no rule fires"):
        engine.at_state(np.array([10.0]))
