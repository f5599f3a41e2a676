"""Rules of an IT2 T-S model (`fuzzyt2.Rule`): the local model's matrices
and their defaults, the nonlinear term with its Lipschitz constant and
structure, and every bad rule refused with the rule's name."""

import numpy as np
import pytest

import fuzzyt2

NEAR = fuzzyt2.GaussianUncertainStd(0.0, 0.3, 0.5, name='near')


def test_defaults_fill_the_local_model():
    rule = fuzzyt2.Rule({'x1': NEAR}, -np.eye(2), [[1.0], [0.0]],
                        [[1.0, 0.0]], name='R1')
    assert (rule.nstates, rule.ninputs, rule.noutputs) == (2, 1, 1)
    np.testing.assert_array_equal(rule.D, [[0.0]])
    np.testing.assert_array_equal(rule.a, [0.0, 0.0])
    np.testing.assert_array_equal(rule.c, [0.0])
    assert rule.g is None and rule.lipschitz == 0.0
    assert rule.lipschitz_map is None
    assert rule.premise == [('x1', NEAR)]
    assert repr(rule) == ("<Rule 'R1': IF x1 is near THEN (2 states, 1 "
                          "inputs, 1 outputs)>")
    assert 'always' in repr(fuzzyt2.Rule({}, [[-1.0]], [[1.0]], [[1.0]]))


def test_a_nonlinear_term_keeps_its_constant_and_structure():
    g = lambda x, t: np.stack([np.sin(x[..., 1]), 0 * x[..., 1]],  # noqa
                              axis=-1)
    rule = fuzzyt2.Rule([(1, NEAR)], -np.eye(2), np.ones((2, 1)), np.eye(2),
                        g=g, lipschitz=1.0,
                        lipschitz_map=([[1.0], [0.0]], [[0.0, 1.0]]))
    E, G = rule.lipschitz_map
    assert E.shape == (2, 1) and G.tolist() == [[0.0, 1.0]]
    assert rule.lipschitz == 1.0 and rule.g is g


@pytest.mark.parametrize("kwargs, error, message", [
    (dict(A=np.ones((2, 3))), ValueError, "rule 'R': 'A' must be square"),
    (dict(B=np.ones((3, 1))), ValueError,
     r"rule 'R': 'B' has shape \(3, 1\), expected \(2, \*\)"),
    (dict(C=np.ones((1, 3))), ValueError,
     r"'C' has shape \(1, 3\), expected \(\*, 2\)"),
    (dict(D=np.ones((2, 2))), ValueError,
     r"'D' has shape \(2, 2\), expected \(1, 1\)"),
    (dict(a=[1.0]), ValueError, r"'a' has shape \(1,\)"),
    (dict(g=3.0), TypeError, "'g' must be callable g"),
    (dict(g=lambda x, t: x), ValueError,
     "'lipschitz' must be declared when 'g' is given"),
    (dict(lipschitz=-1.0), ValueError, "'lipschitz' must be nonnegative"),
    (dict(premise=[('x1',)]), TypeError,
     "'premise' entries must be \\(variable, set\\) pairs"),
    (dict(premise={'x1': 0.5}), TypeError,
     "premise set for 'x1' must be an IT2Set, got float"),
    (dict(premise={1.5: NEAR}), TypeError,
     "premise variable 1.5 must be a state name, a state index"),
])
def test_bad_rules_are_refused_with_the_rules_name(kwargs, error, message):
    spec = dict(premise={'x1': NEAR}, A=-np.eye(2), B=np.ones((2, 1)),
                C=np.ones((1, 2)), name='R')
    spec.update(kwargs)
    with pytest.raises(error, match=message):
        fuzzyt2.Rule(**spec)


def test_a_lipschitz_map_must_fit_the_rule():
    A, B, C = -np.eye(2), np.ones((2, 1)), np.eye(2)
    g = lambda x, t: np.zeros_like(x)          # noqa: E731
    with pytest.raises(ValueError, match="'lipschitz_map' describes 'g'"):
        fuzzyt2.Rule({}, A, B, C, lipschitz_map=(np.eye(2), np.eye(2)))
    with pytest.raises(TypeError, match="must be a pair"):
        fuzzyt2.Rule({}, A, B, C, g=g, lipschitz=1.0, lipschitz_map=np.eye(3))
    with pytest.raises(ValueError, match="lipschitz_map E"):
        fuzzyt2.Rule({}, A, B, C, g=g, lipschitz=1.0,
                     lipschitz_map=(np.ones((3, 1)), np.eye(2)))
    with pytest.raises(ValueError, match="lipschitz_map G"):
        fuzzyt2.Rule({}, A, B, C, g=g, lipschitz=1.0,
                     lipschitz_map=(np.ones((2, 1)), [[1.0, np.nan]]))
