"""The teaching models (`fuzzyt2.examples`): the paper's sets by hand, its
literal structure terms, and the two-rule system with its defaults and
options."""

import numpy as np
import pytest

import fuzzyt2
from fuzzyt2.examples import (INPUTS, OUTPUTS, STATES, paper_sets,
                              paper_structure, paper_two_rule_system)


def test_paper_sets_by_hand():
    # Rule 1: exp(-((z + 0.5) / w)^2), narrow width 0.36 below, wide 0.44
    # above; rule 2 is its complement.
    near, far = paper_sets()
    assert near(-0.5) == (1.0, 1.0)
    lo, up = near(-0.5 + 0.36)
    assert lo == pytest.approx(np.exp(-1.0), rel=1e-12)
    assert up == pytest.approx(np.exp(-(0.36 / 0.44) ** 2), rel=1e-12)
    flo, fup = far(-0.5 + 0.36)
    assert (flo, fup) == pytest.approx((1 - up, 1 - lo), rel=1e-12)
    assert (near.name, far.name) == ('near', 'far')
    wide, _ = paper_sets(centre=0.0, narrow=0.1, wide=1.0)
    assert wide.upper(1.0) == pytest.approx(np.exp(-1.0), rel=1e-12)


def test_paper_structure_is_the_literal_one():
    vs = paper_structure(switch_time=12.5)
    np.testing.assert_array_equal(vs.A_s, np.eye(5))
    B_s = np.zeros((5, 2))
    B_s[0, 0] = B_s[2, 1] = 0.5
    np.testing.assert_array_equal(vs.B_s, B_s)
    assert (vs.activation(12.4), vs.activation(12.5)) == (0.0, 1.0)
    assert paper_structure().switch_time == 20.0


def test_the_two_rule_system_and_its_defaults():
    sys = paper_two_rule_system()
    assert list(sys.state_labels) == STATES == ['V', 'gamma', 'h', 'alpha',
                                                'q']
    assert list(sys.input_labels) == INPUTS
    assert list(sys.output_labels) == OUTPUTS
    assert [r.name for r in sys.rules] == ['R1', 'R2']
    assert sys.structure is None and sys.name == 'paper'
    R1, R2 = sys.rules
    np.testing.assert_array_equal(R1.C, np.eye(5))
    # Rule 2 is rule 1's airframe with weaker damping.
    assert (R1.A[3, 3], R1.A[4, 4], R1.A[0, 0]) == (-1.2, -1.5, -0.5)
    assert (R2.A[3, 3], R2.A[4, 4], R2.A[0, 0]) == (-0.8, -0.9, -0.3)
    np.testing.assert_array_equal(R1.B, R2.B)
    # The premise is gamma, with the paper's sets.
    assert [(v, s.name) for v, s in R1.premise] == [('gamma', 'near')]
    assert [(v, s.name) for v, s in R2.premise] == [('gamma', 'far')]


def test_options_of_the_two_rule_system():
    A = (-np.eye(5), -2 * np.eye(5))
    B = (np.ones((5, 2)), np.ones((5, 2)))
    C = 2 * np.eye(5)
    sys = paper_two_rule_system(A=A, B=B, C=C, structure='paper',
                                name='mine', reduction='nie-tan')
    np.testing.assert_array_equal(sys.rules[1].A, -2 * np.eye(5))
    np.testing.assert_array_equal(sys.rules[0].C, C)
    assert sys.name == 'mine'
    assert sys.reduction == 'nie-tan'
    assert sys.structure.switch_time == 20.0
    with pytest.raises(ValueError, match="'structure' must be a "
                                         "VariableStructure or 'paper'"):
        paper_two_rule_system(structure='literal')
    custom = fuzzyt2.VariableStructure(np.zeros((5, 5)), switch_time=3.0)
    assert paper_two_rule_system(structure=custom).structure is custom
