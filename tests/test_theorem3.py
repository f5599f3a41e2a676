"""The adaptive augmented observer (Theorem 3, `design.augmented_observer`):
its error system is stable at every vertex, the coupled form where the
faulty sensor hides the disturbance, the reduced estimator of the winged
cone, standby gains, gains in model units whatever the solved units (the
last two for the PI baseline too), and verified designs, in both forms, for
a weakly coupled pair whose Lyapunov matrices the solver cannot resolve as
posed."""

import numpy as np
import pytest

import design
import fuzzyt2
from design import StructuralInfeasibilityError
from ftc import hfv
from fuzzyt2.examples import paper_two_rule_system


def test_augmented_observer_error_system_is_stable_at_every_vertex():
    sys = paper_two_rule_system()
    D = np.array([0, 0, 0, 0, np.pi / 60])
    F = np.zeros((5, 2))
    F[0, 0] = F[2, 1] = 1
    res = design.augmented_observer(sys, D, F=F, decay=0.02, lipschitz=0.01,
                                    rate_range=(0.0, 1.0))
    g = res.gains
    U, Cau, G2 = g['U'], g['C_au'], g['Gamma2']
    N = Cau.shape[1]
    E = np.hstack([np.eye(5), np.zeros((5, 2))])
    np.testing.assert_allclose(U @ E + g['V'] @ Cau, np.eye(N), atol=1e-12)
    for M in g['M']:
        for rho in (0.0, 1.0):
            f = 1 + rho
            UD = (U @ D).reshape(-1, 1)
            Ae = np.block([[M, UD],
                           [-f * G2 @ Cau @ (np.eye(N) + M),
                            -f * G2 @ Cau @ UD]])
            assert np.max(np.linalg.eigvals(Ae).real) < 0
    for R, M, Nmat in zip(g['R'], g['M'], g['N']):
        np.testing.assert_allclose(Nmat, R + M @ g['V'])


def test_a_hidden_disturbance_gets_the_coupled_form():
    # A faulty q sensor: d drives q-dot, and its first effect on y_q is
    # indistinguishable from the q fault's (C_au U D = 0).  The paper's
    # block-diagonal form is refused as structural; the coupled form is
    # solved and the law's own error matrix (eq. 78) is Hurwitz.
    sys = paper_two_rule_system()
    D = np.array([0, 0, 0, 0, np.pi / 60])
    F = np.zeros((5, 1))
    F[4, 0] = 1
    with pytest.raises(StructuralInfeasibilityError, match="C_au U D"):
        design.augmented_observer(sys, D, F=F, decay=0.02, lipschitz=0.01,
                                  form='diagonal')
    res = design.augmented_observer(sys, D, F=F, decay=0.02, lipschitz=0.01)
    assert res.info['form'] == 'coupled'
    g = res.gains
    UD, C, G = g['U'] @ g['D'], g['C_au'], g['Gamma2']
    np.testing.assert_allclose(C @ UD, 0, atol=1e-12)
    assert np.linalg.norm(G) <= 10.0 * (1 + 1e-6)
    for M in g['M']:
        Ae = np.block([[M, UD], [-G @ C @ (np.eye(len(M)) + M), -G @ C @ UD]])
        # The whole error decays at the requested rate.
        assert np.linalg.eigvals(Ae).real.max() < -0.02
    assert all(s > 0 for s in res.info['sigma'].values())
    # The FTC conditions hold on the estimator's whole error [e_au; z].
    nom = design.nominal_controller(sys, active=0.0)
    ftc_ = design.ftc_conditions(sys, nom, res, lipschitz=0.01, active=0.0)
    assert ftc_.variables['P_f2'].shape == (7, 7)
    assert all(d > 0 for d in ftc_.info['delta']) and ftc_.info['h'] > 0
    with pytest.raises(ValueError, match="needs rate_range"):
        design.augmented_observer(sys, D, F=F, decay=0.02, lipschitz=0.01,
                                  form='coupled', rate_range=(0.0, 1.0))
    with pytest.raises(ValueError, match="'form' must be one of"):
        design.augmented_observer(sys, D, F=F, form='full')


def test_unstable_unobservable_modes_are_refused():
    # The paper's A_s = I moves the unseen altitude mode to +0.95.
    sys = paper_two_rule_system(structure='paper')
    F = np.zeros((5, 2))
    F[0, 0] = F[2, 1] = 1
    with pytest.raises(ValueError, match="are unstable"):
        design.augmented_observer(sys, [0, 0, 0, 0, 1.0], F=F, decay=0.02)


def test_winged_cone_v_h_faults_get_a_reduced_estimator():
    model, _ = hfv.hfv_fuzzy_model(structure='derived')
    F = np.zeros((5, 2))
    F[0, 0] = F[2, 1] = 1
    res = design.augmented_observer(model, [0, 0, 0, 0, np.pi / 60], F=F,
                                    decay=0.01, active=[0.0, 1.0])
    unobs = res.info['unobservable']
    # The V-h zero mode of each rule: two slightly different directions.
    assert unobs['dimension'] == 2
    assert all(np.real(m) <= 1e-9 for m in unobs['modes'])
    assert all(s > 0 for s in res.info['sigma'].values())
    assert res.info['projection'].shape == (5, 7)


def _weak_chain(eps=1e-4):
    # dx1 = u, dx2 = eps x1 - x2, dx3 = x2 - x3: every state is measured
    # and sensor 1 is faulty, so x1 and its fault are told apart only
    # through eps (the winged cone's V through gamma once V and alpha are
    # faulty, 1e-4 relative in its scaled observability matrix).
    A = np.array([[0.0, 0.0, 0.0], [eps, -1.0, 0.0], [0.0, 1.0, -1.0]])
    return fuzzyt2.it2ts([fuzzyt2.Rule({}, A, np.array([[1.0], [0.0],
                                                         [0.0]]),
                                       np.eye(3))])


def _law_error(g):
    """The PD law's error matrices of eq. (78) (rho = 0), from the gains."""
    UD, G, C = g['U'] @ g['D'], g['Gamma2'], g['C_au']
    return [np.block([[M, UD], [-G @ C @ (np.eye(len(M)) + M),
                                -G @ C @ UD]]) for M in g['M']]


def test_weakly_coupled_pairs_get_verified_designs_in_both_forms():
    # The mode of x1 at 0 is moved only through eps = 1e-4: the Lyapunov
    # matrices are too ill-conditioned for the solver as posed, and both
    # designs used to fail (stage 1 of the coupled form PrimalInfeasible).
    # Solved in better coordinates, each is verified; the decay is checked
    # here on the gains alone.
    model, F = _weak_chain(), np.eye(3)[:, [0]]
    # d drives x3, seen by sensor 3: the paper's diagonal form, with
    # step 1 (the e_au gains) solved in the Riccati observer's coordinates.
    res = design.augmented_observer(model, [0, 0, 1.0], F=F, decay=0.3)
    assert res.info['form'] == 'diagonal'
    assert list(res.info['preconditioned']) == [
        'Theorem 3 step 1 (e_au dynamics, Z_i = P_1 R_i)']
    assert all(c.ok for c in res.checks)
    assert np.max(np.linalg.eigvals(res.gains['M'][0]).real) < -0.3 + 1e-6
    assert np.max(np.linalg.eigvals(_law_error(res.gains)[0]).real) < 0
    # d drives x1 itself: the coupled form (D32).  Stage 1 (with the
    # bounded-real block) is solved in the Riccati coordinates, stage 2
    # congruent by stage 1's P; the whole error decays at 0.1.  The PD
    # structure needs ||Gamma_2|| of about 300.
    res = design.augmented_observer(model, [1.0, 0, 0], F=F, decay=0.1,
                                    gamma_bound=1e3)
    assert res.info['form'] == 'coupled'
    assert len(res.info['preconditioned']) == 2
    assert all(c.ok for c in res.checks)
    assert np.max(np.linalg.eigvals(_law_error(res.gains)[0]).real) < \
        -0.1 + 1e-6
    assert 100 < np.linalg.norm(res.gains['Gamma2']) <= 1e3 * (1 + 1e-6)
    # FTC's eq. (99) on the law's error has the same ill-conditioned
    # Lyapunov matrix: solved congruent by the estimator's own P.
    ftc_ = design.ftc_conditions(model, design.nominal_controller(model),
                                 res)
    assert 'preconditioned' in ftc_.info
    assert all(d > 0 for d in ftc_.info['delta']) and ftc_.info['h'] > 0


def _paper_vh():
    """The paper's two-rule model, its D and the V, h fault directions."""
    F = np.zeros((5, 2))
    F[0, 0] = F[2, 1] = 1
    return paper_two_rule_system(), np.array([0, 0, 0, 0, np.pi / 60]), F


@pytest.mark.parametrize('maker', [design.augmented_observer,
                                   design.pi_observer])
def test_standby_gains_use_every_sensor_and_keep_the_state_layout(maker):
    sys, D, F = _paper_vh()
    plain = maker(sys, D, F=F, decay=0.02, lipschitz=0.01)
    res = maker(sys, D, F=F, decay=0.02, lipschitz=0.01, standby=True)
    g, sb = res.gains, res.gains['standby']
    # Same U, V (the state carries over at the switch), pair gains as
    # without standby, and every standby condition verified and tagged.
    np.testing.assert_allclose(g['V'], plain.gains['V'])
    for a, b in zip(g['M'], plain.gains['M']):
        np.testing.assert_allclose(a, b, atol=1e-6)
    tagged = [c for c in res.checks if c.condition.startswith('standby: ')]
    assert tagged and all(c.ok for c in tagged)
    N, p = g['C_au'].shape[1], 5
    Pf = np.hstack([np.zeros((2, 5)), np.eye(2)])
    Cf = np.vstack([g['C_au'], Pf])
    UA = [g['U'] @ np.hstack([r.A, np.zeros((5, 2))]) for r in sys.rules]
    for i, (M0, N0, R0) in enumerate(zip(sb['M'], sb['N'], sb['R'])):
        # M0 = U A_au - R0 [C_au; P_f], N0 = R0[:, :p] + M0 V: eq. (65)
        # with the pseudo-measurement fbar = 0 added to the outputs.
        np.testing.assert_allclose(M0, UA[i] - R0 @ Cf, atol=1e-9)
        np.testing.assert_allclose(N0, R0[:, :p] + M0 @ g['V'], atol=1e-9)
        if maker is design.augmented_observer:
            # No unobservable mode is left: the augmented error decays at
            # the design rate (the pair's own M keeps the altitude mode).
            assert np.max(np.linalg.eigvals(M0).real) < -0.02 + 1e-6
    assert R0.shape == (N, p + 2)


@pytest.mark.parametrize('maker', [design.augmented_observer,
                                   design.pi_observer])
def test_scaled_design_returns_consistent_gains_in_model_units(maker):
    sys, D, F = _paper_vh()
    scale = [100.0, 0.01, 1000.0, 0.01, 0.01]
    res = maker(sys, D, F=F, decay=0.02, lipschitz=0.01, state_scale=scale,
                output_scale=scale, standby=True)
    g = res.gains
    U, V, Cau = g['U'], g['V'], g['C_au']
    E = np.hstack([np.eye(5), np.zeros((5, 2))])
    np.testing.assert_allclose(Cau, np.hstack([sys.rules[0].C, F]),
                               atol=1e-12)
    np.testing.assert_allclose(U @ E + V @ Cau, np.eye(7), atol=1e-9)
    np.testing.assert_allclose(g['D'], D.reshape(-1, 1))
    for rule, M, R, Nm in zip(sys.rules, g['M'], g['R'], g['N']):
        UA = U @ np.hstack([rule.A, np.zeros((5, 2))])
        # eq. (65) holds in the model's units, whatever the solved units.
        np.testing.assert_allclose(M, UA - R @ Cau, atol=1e-9)
        np.testing.assert_allclose(Nm, R + M @ V, atol=1e-9)
    Cf = np.vstack([Cau, np.hstack([np.zeros((2, 5)), np.eye(2)])])
    for rule, M0, R0 in zip(sys.rules, g['standby']['M'], g['standby']['R']):
        UA = U @ np.hstack([rule.A, np.zeros((5, 2))])
        np.testing.assert_allclose(M0, UA - R0 @ Cf, atol=1e-9)


def test_scaled_design_verdicts_do_not_depend_on_units():
    # Faults on V and gamma leave h, alpha and q: every mode is observable.
    # Relative to the largest singular value, the PBH margin of the modes
    # at 0 is 9e-3 scaled but 8e-10 in m/s, m and rad, under the 1e-9
    # tolerance.  The structural verdicts are taken on the balanced pair
    # (9e-4 in the model's units), so the units no longer refuse the set.
    model, _ = hfv.hfv_fuzzy_model(structure='derived', premise='speed')
    scale = hfv.casestudy.SIGNAL_SCALE
    D = [0, 0, 0, 0, np.pi / 60]
    F = np.zeros((5, 2))
    F[0, 0] = F[1, 1] = 1
    kw = dict(F=F, decay=0.1, active=[0.0, 1.0], output_scale=scale)
    res = design.augmented_observer(model, D, state_scale=scale, **kw)
    assert res.info['unobservable']['dimension'] == 0
    assert all(np.max(np.linalg.eigvals(m).real) < -0.1 + 1e-6
               for m in res.gains['M'])
    U, _, Cau = design.augmented_matrices(model.rules[0].C, F)
    A = U @ np.hstack([model.rules[0].A, np.zeros((5, 2))])
    assert design.observability(A, Cau)['modes'].size == 3
    assert design.observability(A, Cau, balance=True)['modes'].size == 0
    design.check_decay([('R1', A, Cau)], 0.1, 'model units')
    with pytest.raises(ValueError, match="'state_scale' must be 5 positive"):
        design.augmented_observer(model, D, state_scale=[1.0, -1.0, 1, 1, 1],
                                  **kw)
