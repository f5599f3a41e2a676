"""Membership-function-dependent design (`design.mfd_pdc`,
`design.grade_bounds`): stabilises a model that rule-wise PDC cannot, for
every admissible grade of the domain."""

import numpy as np
import pytest

import design
import fuzzyt2
from design import InfeasibleDesignError


def test_membership_function_dependent_design_beats_rule_wise():
    far = fuzzyt2.GaussianUncertainStd(3.0, 0.5, 1.0)
    near = fuzzyt2.GaussianUncertainStd(0.0, 2.0, 3.0)
    A1, A2 = np.array([[0.0, 1.0], [1.0, 0.0]]), np.eye(2)
    B1, B2 = np.array([[0.0], [1.0]]), np.zeros((2, 1))
    sys = fuzzyt2.it2ts([fuzzyt2.Rule({0: near}, A1, B1, np.eye(2)),
                         fuzzyt2.Rule({0: far}, A2, B2, np.eye(2))])
    with pytest.raises(InfeasibleDesignError):
        design.pdc(sys, method='relaxed')
    res = design.mfd_pdc(sys, {0: (-1.0, 1.0)}, cells=4)
    K = res.gains['K']
    # The blended loop is stable for every admissible grade in the domain.
    lo, hi = design.grade_bounds(sys, {0: (-1.0, 1.0)}, cells=40)
    for h2 in np.linspace(hi[:, 1].min() * 0, hi[:, 1].max(), 15):
        h = np.array([1 - h2, h2])
        Acl = sum(h[i] * h[j] * (sys.rules[i].A - sys.rules[i].B @ K[j])
                  for i in range(2) for j in range(2))
        assert np.max(np.linalg.eigvals(Acl).real) < 0
