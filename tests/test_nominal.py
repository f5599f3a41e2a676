"""The nominal controller (Theorem 1, `design.nominal_controller`): the
recovered values satisfy the original, bilinear condition."""

import numpy as np

import design
from fuzzyt2.examples import paper_two_rule_system


def test_theorem1_recovered_values_satisfy_the_original_condition():
    sys = paper_two_rule_system(structure='paper')
    res = design.nominal_controller(sys, g1=0.05)
    v = design.vertices(sys, active=1.0)
    P, G = res.variables['P_c'], res.variables['G']
    for i, K in enumerate(res.gains['K']):
        T = v.A[i] - v.B[i] @ K
        Pi = np.block([[T.T @ P + P @ T, -T.T @ P], [-P @ T, G - 2 * P]])
        assert np.linalg.eigvalsh(Pi)[-1] < 0
    assert np.all(np.linalg.eigvalsh(G) > 0)
    assert res.info['eta1'] > 0 and len(res.info['bound']) == 2
