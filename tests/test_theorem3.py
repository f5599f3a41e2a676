"""The adaptive augmented observer (Theorem 3, `design.augmented_observer`):
its error system is stable at every vertex, the coupled form where the
faulty sensor hides the disturbance, the reduced estimator of the winged
cone, standby gains, and gains in model units whatever the solved units
(the last two for the PI baseline too)."""

import numpy as np
import pytest

import design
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
    # Faults on V and gamma leave h, alpha and q: every mode is observable
    # (scaled, the PBH margin at 0 is 1e-2 of the largest singular value),
    # but in m/s, m and rad the margin falls under the relative tolerance.
    model, _ = hfv.hfv_fuzzy_model(structure='derived', premise='speed')
    scale = hfv.casestudy.SIGNAL_SCALE
    D = [0, 0, 0, 0, np.pi / 60]
    F = np.zeros((5, 2))
    F[0, 0] = F[1, 1] = 1
    kw = dict(F=F, decay=0.1, active=[0.0, 1.0], output_scale=scale)
    with pytest.raises(ValueError, match="not detectable"):
        design.augmented_observer(model, D, **kw)
    res = design.augmented_observer(model, D, state_scale=scale, **kw)
    assert res.info['unobservable']['dimension'] == 0
    assert all(np.max(np.linalg.eigvals(m).real) < -0.1 + 1e-6
               for m in res.gains['M'])
    with pytest.raises(ValueError, match="'state_scale' must be 5 positive"):
        design.augmented_observer(model, D, state_scale=[1.0, -1.0, 1, 1, 1],
                                  **kw)


def test_max_modulus_refuses_gains_whose_block_has_a_faster_mode():
    # The block's modes with its innovation filter (tau = 0.05 s): on the
    # paper's model the fastest is the filter's own pole, 1/tau = 20.
    sys, D, F = _paper_vh()
    res = design.augmented_observer(sys, D, F=F, decay=0.02, lipschitz=0.01,
                                    max_modulus=25.0, standby=True)
    bound = [c for c in res.checks if c.condition.startswith('|s| <= 25')]
    # One check per rule, for the gains and for the standby gains.
    assert sorted(c.rule for c in bound) == [
        'R1@0', 'R2@0', 'standby: R1@0', 'standby: R2@0']
    assert all(c.ok for c in bound)
    assert 19.9 < res.info['fastest_mode'] < 20.1
    fastest = max(np.abs(m).max() for m in
                  design.estimator_modes(res, sys).values())
    assert res.info['fastest_mode'] == pytest.approx(fastest)
    with pytest.raises(design.InfeasibleDesignError) as err:
        design.augmented_observer(sys, D, F=F, decay=0.02, lipschitz=0.01,
                                  max_modulus=15.0)
    assert err.value.status == 'mode bound'
    assert err.value.rule in ('R1@0', 'R2@0')
    assert 4.9 < err.value.margin < 5.1
    assert 'gamma_bound' in str(err.value)
    # A slower filter slows that pole: 1/tau = 10 fits in 15.
    slow = design.augmented_observer(sys, D, F=F, decay=0.02,
                                     lipschitz=0.01, max_modulus=15.0,
                                     filter_tau=0.1)
    assert slow.info['fastest_mode'] < 15.0


@pytest.mark.parametrize('opts, match', [
    (dict(max_modulus=0.01), r"'max_modulus' must exceed 'decay' \(0.02\)"),
    (dict(max_modulus=np.inf), r"'max_modulus' must be finite"),
    (dict(max_modulus='fast'), r"'max_modulus'"),
    (dict(max_modulus=25.0, filter_tau=0.0), r"'filter_tau' must be a "
                                              r"positive number"),
    (dict(filter_tau=np.nan), r"'filter_tau'"),
])
def test_max_modulus_names_bad_values(opts, match):
    sys, D, F = _paper_vh()
    with pytest.raises((ValueError, TypeError), match=match):
        design.augmented_observer(sys, D, F=F, decay=0.02, lipschitz=0.01,
                                  **opts)


_KALMAN = dict(noise_std=[0.1, 1e-4, 0.3, 1e-4, 1e-4], noise_sample=0.05,
               intensity=1e-3)
_PITCH = [0, 0, 0, 0, np.pi / 60]


def test_a_kalman_first_stage_follows_the_disturbance_the_lmi_one_lags():
    # alpha and q faulty on the teaching model: q is rebuilt from the
    # other sensors, and the LMI first stage's gains (their norm in the
    # objective) follow the 1.05 rad/s disturbance too slowly.  The
    # stationary Kalman gains of the same coupled pair, noise-capped, are
    # verified like any design (eq. 70 at a common P, the error matrix and
    # the block with its filter Hurwitz) and predict errors 8 times
    # smaller (D47).
    model = paper_two_rule_system()
    F = design.fault_matrix((3, 4), 5)
    kal = design.augmented_observer(model, _PITCH, F=F, decay=0.02,
                                    kalman=_KALMAN)
    lmi = design.augmented_observer(model, _PITCH, F=F, decay=0.02,
                                    form='coupled')
    assert kal.info['first_stage'] == 'kalman' and kal.info['form'] == \
        'coupled' and lmi.info['first_stage'] == 'lmi'
    assert kal.info['intensity'] == 1e-3
    assert all(c.ok for c in kal.checks)
    conditions = {c.condition for c in kal.checks}
    assert any(c.startswith('Re(s) <= 0') for c in conditions)
    assert 'eq. (70), coupled Lyapunov function' in conditions
    noise = [0.1, 0, 0.3, 0, 0]
    ek = design.estimator_error(kal, model, 1.05, 0.04, noise, 0.05)
    el = design.estimator_error(lmi, model, 1.05, 0.04, noise, 0.05)
    assert np.all(ek['faults'] * 5 < el['faults'])


def test_every_design_checks_the_block_it_runs(monkeypatch):
    # The block low-passes the innovation for the PD law's derivative, a
    # loop eq. (70) does not contain: every design, LMI first stage too,
    # has its frozen modes with that filter checked, one row per rule and
    # activation, and gains whose block would be unstable are refused,
    # naming the rule.
    sys, D, F = _paper_vh()
    est = design.augmented_observer(sys, D, F=F, decay=0.02, lipschitz=0.01)
    rows = [c for c in est.checks if c.condition.startswith('Re(s) <= 0')]
    modes = design.estimator_modes(est, sys)
    assert sorted(c.rule for c in rows) == sorted(modes)
    for c in rows:
        lam = modes[c.rule]
        assert c.ok and c.margin == pytest.approx(lam.real.max())
        assert c.scale == pytest.approx(np.abs(lam).max())
    from design import theorem3

    def unstable(res, model, tau=0.05):
        return {k: np.append(v, 0.3) for k, v in modes.items()}
    monkeypatch.setattr(theorem3, 'estimator_modes', unstable)
    with pytest.raises(design.InfeasibleDesignError,
                       match=r"Re\(s\) = 0\.3 1/s.*'gamma_bound'") as err:
        design.augmented_observer(sys, D, F=F, decay=0.02, lipschitz=0.01)
    assert err.value.rule in modes and err.value.status == 'verification'


@pytest.mark.parametrize('kalman, extra, match', [
    (dict(_KALMAN, noise_std=[0.1, 0.0, 0.3, 1e-4, 1e-4]), {},
     'positive finite'),
    (dict(_KALMAN, intensity=-1.0), {}, r"'intensity'\] must be positive"),
    ({k: v for k, v in _KALMAN.items() if k != 'noise_sample'}, {},
     "needs 'noise_sample'"),
    (dict(_KALMAN, gain=1.0), {}, "unknown key 'gain'"),
    (_KALMAN, dict(form='diagonal'), "form='diagonal' has none"),
    (_KALMAN, dict(standby=True), 'no standby gains'),
])
def test_a_kalman_first_stage_names_bad_options(kalman, extra, match):
    with pytest.raises(ValueError, match=match):
        design.augmented_observer(paper_two_rule_system(), _PITCH,
                                  F=design.fault_matrix((3, 4), 5),
                                  decay=0.02, kalman=kalman, **extra)


def test_a_kalman_first_stage_is_refused_with_a_lipschitz_block():
    with pytest.raises(StructuralInfeasibilityError, match='no Lipschitz'):
        design.augmented_observer(paper_two_rule_system(), _PITCH,
                                  F=design.fault_matrix((3, 4), 5),
                                  decay=0.02, lipschitz=0.01,
                                  kalman=_KALMAN)
