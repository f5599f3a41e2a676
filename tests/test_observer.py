"""Observer designs (`design.lipschitz_observer`, `design.isolation_bank`):
the error decays at the requested rate and no faster than asked, scaling
leaves the verdict alone, and the bank reduces to the observable part where
the kept sensors leave a mode unseen."""

import numpy as np
import pytest

import design
from ftc.examples import four_sensor_example
from fuzzyt2.examples import paper_two_rule_system


def test_lipschitz_observer_error_decays_at_the_requested_rate():
    sys = paper_two_rule_system(structure='paper')
    alpha = 0.3
    res = design.lipschitz_observer(sys, decay=alpha, lipschitz=0.1)
    v = design.vertices(sys, active=1.0)
    for A, C, H in zip(v.A, v.C, res.gains['H']):
        assert np.max(np.linalg.eigvals(A + H @ C).real) < -alpha + 1e-6
    assert res.info['lambda'] == pytest.approx(
        2 * alpha / res.info['cond_P'])


def test_max_rate_keeps_every_mode_in_the_strip():
    sys = paper_two_rule_system(structure='paper')
    free = design.lipschitz_observer(sys, decay=0.3, lipschitz=0.1)
    res = design.lipschitz_observer(sys, decay=0.3, lipschitz=0.1,
                                    max_rate=1.0)
    v = design.vertices(sys, active=1.0)
    fastest = []
    for A, C, H, Hf in zip(v.A, v.C, res.gains['H'], free.gains['H']):
        lam = np.linalg.eigvals(A + H @ C).real
        assert -1.0 - 1e-6 <= lam.min() and lam.max() < -0.3 + 1e-6
        fastest.append(np.linalg.eigvals(A + Hf @ C).real.min())
    assert min(fastest) < -1.0          # the bound is active here
    assert any('modes no faster than r' in c.condition and c.ok
               for c in res.checks)
    with pytest.raises(ValueError, match="'max_rate' must exceed"):
        design.lipschitz_observer(sys, decay=0.3, max_rate=0.2)


def test_scaling_does_not_change_the_verdict_and_returns_original_units():
    sys = paper_two_rule_system()
    res = design.lipschitz_observer(
        sys, decay=0.2, active=0.0, state_scale=[100, 1, 1000, 1, 1],
        output_scale=[100, 1, 1000, 1, 1])
    v = design.vertices(sys)
    for A, C, H in zip(v.A, v.C, res.gains['H']):
        assert np.max(np.linalg.eigvals(A + H @ C).real) < 0


def test_isolation_bank_covers_every_pair_and_reduces_where_needed():
    sys = paper_two_rule_system()
    bank = design.isolation_bank(sys, faults=2, decay=0.02, lipschitz=0.01,
                                 active=0.0)
    assert len(bank) == 10
    S = bank.structure_matrix()
    assert S.shape == (10, 5) and np.all(S.sum(axis=1) == 3)
    by_set = {obs.faulty: obs for obs in bank}
    # Without V and h no sensor sees the altitude: reduced observer.
    vh = by_set[(0, 2)]
    assert vh.method == 'observable part' and vh.isolable
    assert vh.projection.shape == (4, 5)
    full = by_set[(3, 4)]
    assert full.method == 'full'
    print(bank.summary())


def test_unobservable_integrator_is_removed_and_the_subset_stays_isolable():
    # x3 is an undamped integrator seen by y2 only (departure D23's case).
    A = np.diag([-1.0, -2.0, 0.0])
    B, C = np.eye(3), np.eye(3)
    bank = design.isolation_bank([(A, B, C), (A, B, C)], faults=1,
                                 decay=0.1)
    status = {obs.faulty: obs for obs in bank}
    assert status[(2,)].method == 'observable part'
    assert 'modes [0.0' in status[(2,)].reason
    np.testing.assert_allclose(status[(2,)].projection @ [0, 0, 1], 0,
                               atol=1e-12)
    # Each state is seen by its own sensor only: every subset is reduced.
    assert all(obs.isolable for obs in bank)


def test_rules_with_different_unobservable_subspaces_are_not_isolable():
    # Without y2, x3 is seen through x1 in rule 1 but not at all in rule 2:
    # no common invariant unobservable subspace, and rule 2 is undetectable.
    A1 = np.array([[-1.0, 0.0, 1.0], [0.0, -2.0, 0.0], [0.0, 0.0, 0.0]])
    A2 = np.diag([-1.0, -2.0, 0.0])
    B, C = np.eye(3), np.eye(3)
    bank = design.isolation_bank([(A1, B, C), (A2, B, C)], faults=1,
                                 decay=0.1)
    status = {obs.faulty: obs for obs in bank}
    assert not status[(2,)].isolable
    assert 'coupling' in status[(2,)].reason
    assert (2,) not in bank.isolable


@pytest.fixture(scope='module')
def example():
    return four_sensor_example(ftc=True)


def test_m_not_below_p_is_rejected(example):
    with pytest.raises(ValueError, match="'faults' must satisfy 1 <= m < p"):
        design.isolation_bank(example.model, faults=4)
