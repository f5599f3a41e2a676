"""The FTC conditions (`design.ftc_conditions`, eqs. 97-105): feasible on
the teaching model, with the bound h on the tracking error."""

import numpy as np

import design
from fuzzyt2.examples import paper_two_rule_system


def test_ftc_conditions_and_h_bound():
    sys = paper_two_rule_system()
    nom = design.nominal_controller(sys, active=0.0)
    F = np.zeros((5, 2))
    F[0, 0] = F[2, 1] = 1
    est = design.augmented_observer(sys, [0, 0, 0, 0, np.pi / 60], F=F,
                                    decay=0.02, lipschitz=0.01)
    res = design.ftc_conditions(sys, nom, est, Gamma3=np.ones((2, 1)) * 0.1,
                                Gamma4=np.ones((1, 5)) * 0.1, d0=0.05,
                                lipschitz=0.01, active=0.0)
    assert all(d > 0 for d in res.info['delta'])
    assert all(s > 0 for s in res.info['varsigma'])
    assert res.info['h'] > 0
