"""The PI observer baseline (`design.pi_observer`): with the bounded-real
block it follows a moving disturbance, within the L2 bound it reports."""

import numpy as np
import pytest

import design
from fuzzyt2.examples import paper_two_rule_system


def test_pi_baseline_with_attenuation_follows_a_moving_disturbance():
    # With the bounded-real block from d-dot to the disturbance error the
    # baseline's gains grow and its L2 bound is reported; without it the
    # smallest gains that meet the decay are returned.
    sys = paper_two_rule_system()
    F = np.zeros((5, 2))
    F[0, 0] = F[2, 1] = 1
    D = [0, 0, 0, 0, np.pi / 60]
    plain = design.pi_observer(sys, D, F=F, decay=0.02, lipschitz=0.01)
    fast = design.pi_observer(sys, D, F=F, decay=0.02, lipschitz=0.01,
                              attenuation=1.0)
    assert 'attenuation' not in plain.info and fast.info['attenuation'] > 0
    assert all(c.ok for c in fast.checks)
    norm = lambda r: max(np.linalg.norm(g) for g in r.gains['GammaI'])
    assert norm(fast) > 5 * norm(plain)
    # The bound holds: the frozen error system's H-infinity norm from
    # d-dot to the disturbance error, on a frequency grid.
    g = fast.gains
    for i in range(2):
        A = np.block([[g['M'][i], g['U'] @ g['D']],
                      [-g['GammaI'][i] @ g['C_au'], np.zeros((1, 1))]])
        B = np.vstack([np.zeros((len(g['M'][i]), 1)), np.ones((1, 1))])
        C = np.hstack([np.zeros((1, len(g['M'][i]))), np.ones((1, 1))])
        peak = max(abs((C @ np.linalg.solve(1j * w * np.eye(len(A)) - A,
                                            B))[0, 0])
                   for w in np.logspace(-3, 3, 400))
        assert peak <= fast.info['attenuation'] * (1 + 1e-3)
    with pytest.raises(ValueError, match="'attenuation' must be positive"):
        design.pi_observer(sys, D, F=F, attenuation=-1.0)
