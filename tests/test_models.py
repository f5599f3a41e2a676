"""Rule matrices of a model (`design.vertices`): from an IT2 T-S model, from
plain matrices and state-space systems, with the variable structure's
activation and Lipschitz overrides, and the error for each bad model."""

import control as ct
import numpy as np
import pytest

import design
import fuzzyt2
from fuzzyt2.examples import paper_two_rule_system


def test_plain_matrices_are_named_and_keep_their_values():
    A1, A2 = -np.eye(2), np.array([[0.0, 1.0], [-2.0, -3.0]])
    B, C = np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]])
    v = design.vertices([(A1, B, C), ct.ss(A2, B, C, 0)])
    assert v.names == ['R1', 'R2'] and v.nrules == 2
    assert (v.nstates, v.ninputs, v.noutputs) == (2, 1, 1)
    np.testing.assert_array_equal(v.A[1], A2)
    np.testing.assert_array_equal(v.lipschitz, [0.0, 0.0])
    assert not v.affine and v.output_labels == []
    assert design.vertices([(A1, B)]).noutputs is None


def test_the_activation_adds_the_structure_terms():
    sys = paper_two_rule_system(structure='paper')
    half = design.vertices(sys, active=0.5)
    for rule, A, B in zip(sys.rules, half.A, half.B):
        np.testing.assert_allclose(A, rule.A + 0.5 * sys.structure.A_s)
        np.testing.assert_allclose(
            B, rule.B + 0.5 * sys.structure.B_for(rule.ninputs))
    assert half.names == [r.name for r in sys.rules]
    assert half.output_labels == list(sys.output_labels)


def test_lipschitz_constants_are_overridden_and_broadcast():
    sys = paper_two_rule_system()
    np.testing.assert_array_equal(
        design.vertices(sys, lipschitz=0.25).lipschitz, [0.25, 0.25])
    np.testing.assert_array_equal(
        design.vertices(sys, lipschitz=[0.1, 0.2]).lipschitz, [0.1, 0.2])
    with pytest.raises(ValueError, match="'lipschitz' must be finite and "
                                         "nonnegative"):
        design.vertices(sys, lipschitz=-1.0)


def test_without_a_declared_map_the_lipschitz_terms_are_the_identity():
    rule = fuzzyt2.Rule({}, -np.eye(2), np.ones((2, 1)), np.eye(2))
    v = design.vertices(fuzzyt2.it2ts([rule]))
    into, arg = np.diag([2.0, 3.0]), np.diag([5.0, 7.0])
    E, G = v.lipschitz_terms(0, into, arg)
    np.testing.assert_array_equal(E, into)
    np.testing.assert_array_equal(G, arg)


@pytest.mark.parametrize("model, error, message", [
    (3.0, TypeError, "must be an IT2TSSystem or a sequence"),
    ([], ValueError, "'model' has no rules"),
    ([3.0], TypeError, r"'model'\[0\] must be a StateSpace"),
    ([(np.eye(2), np.ones((2, 1)), np.eye(2)), (np.eye(2), np.ones((2, 1)))],
     ct.ControlDimension, "rule 'R2': 'C' does not match the first rule's"),
    ([(np.eye(2), np.ones((2, 1))), (np.eye(2), np.ones((2, 2)))],
     ct.ControlDimension, r"rule 'R2': 'B' has shape \(2, 2\), expected "
     r"\(2, 1\)"),
    ([(np.eye(2), [[np.inf], [0.0]])], ValueError,
     "rule 1: 'B' contains NaN or Inf"),
])
def test_bad_models_are_named(model, error, message):
    with pytest.raises(error, match=message):
        design.vertices(model)
