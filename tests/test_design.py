"""Design routines: verdicts against an independent modeller, recovered
values against the original conditions, and bad input."""

import control as ct
import numpy as np
import pytest

import design
from ftc import hfv
import fuzzyt2
from design import InfeasibleDesignError, StructuralInfeasibilityError
from fuzzyt2.examples import paper_two_rule_system

cp = pytest.importorskip("cvxpy")


def textbook(a, b):
    """Tanaka and Wang's two-rule example (section 3.2)."""
    return [(np.array([[2.0, -10.0], [1.0, 0.0]]), np.array([[1.0], [0.0]])),
            (np.array([[a, -10.0], [1.0, 0.0]]), np.array([[b], [0.0]]))]


def cvxpy_verdict(model, method):
    (A1, B1), (A2, B2) = model
    X = cp.Variable((2, 2), symmetric=True)
    M1, M2 = cp.Variable((1, 2)), cp.Variable((1, 2))
    Y = cp.Variable((2, 2), symmetric=True)

    def he(Z):
        return Z + Z.T
    G11, G22 = he(A1 @ X - B1 @ M1), he(A2 @ X - B2 @ M2)
    G12 = he(A1 @ X - B1 @ M2) + he(A2 @ X - B2 @ M1)
    eps = 1e-7 * np.eye(2)
    if method == 'basic':
        cons = [X >> np.eye(2), G11 << -eps, G22 << -eps, G12 << 0]
    else:
        cons = [X >> np.eye(2), Y >> 0, G11 + Y << -eps, G22 + Y << -eps,
                0.5 * G12 - Y << 0]
    prob = cp.Problem(cp.Minimize(0), cons)
    prob.solve(solver='CLARABEL')
    return prob.status == 'optimal'


def verdict(model, method):
    try:
        design.pdc(model, method=method, diagnose=False)
        return True
    except InfeasibleDesignError:
        return False


@pytest.mark.parametrize("a, b", [(2.5, 25.0), (2.0, 1.0), (10.0, 0.5),
                                  (-5.0, -2.0), (-20.0, -5.0), (5.0, -1.0),
                                  (2.0, -10.0), (0.0, -0.5)])
@pytest.mark.parametrize("method", ['basic', 'relaxed'])
def test_textbook_verdicts_match_an_independent_modeller(a, b, method):
    model = textbook(a, b)
    assert verdict(model, method) == cvxpy_verdict(model, method)


def test_textbook_point_of_the_book_is_feasible_both_ways():
    # a = 2.5, b = 25 is the book's design example for both conditions.
    for method in ('basic', 'relaxed'):
        res = design.pdc(textbook(2.5, 25.0), method=method)
        for i, (A, B) in enumerate(textbook(2.5, 25.0)):
            eig = np.linalg.eigvals(A - B @ res.gains['K'][i])
            assert np.all(eig.real < 0)


def test_relaxed_region_contains_the_basic_region():
    for a in (-20.0, -5.0, 0.0, 5.0):
        for b in (-10.0, -3.0, -1.0, 0.5, 5.0):
            if verdict(textbook(a, b), 'basic'):
                assert verdict(textbook(a, b), 'relaxed')


def test_unactuated_unstable_rule_is_named_in_the_error():
    with pytest.raises(InfeasibleDesignError,
                       match="condition G_ii < 0 of rule R2") as info:
        design.pdc(textbook(2.0, 0.0))
    assert info.value.rule == 'R2'
    assert 'Infeasible' in info.value.status


def test_decay_rate_is_achieved_by_the_blended_loop():
    model = textbook(2.5, 25.0)
    alpha = 0.5
    res = design.pdc(model, decay_rate=alpha)
    P, K = res.variables['P'], res.gains['K']
    rng = np.random.default_rng(1)
    for _ in range(50):
        h = rng.dirichlet([1, 1])
        Acl = sum(h[i] * h[j] * (model[i][0] - model[i][1] @ K[j])
                  for i in range(2) for j in range(2))
        lyap = Acl.T @ P + P @ Acl + 2 * alpha * P
        assert np.linalg.eigvalsh(lyap)[-1] <= 1e-7


def test_discrete_textbook_pair_has_no_common_lyapunov_function():
    A1 = np.array([[1.0, -0.5], [1.0, 0.0]])
    A2 = np.array([[-1.0, -0.5], [1.0, 0.0]])
    assert np.all(np.abs(np.linalg.eigvals(A1)) < 1)
    assert np.all(np.abs(np.linalg.eigvals(A2)) < 1)
    assert np.max(np.abs(np.linalg.eigvals(A1 @ A2))) > 1
    B = np.zeros((2, 1))
    with pytest.raises(InfeasibleDesignError):
        design.quadratic_stability([(A1, B), (A2, B)], discrete=True)
    res = design.quadratic_stability([(A1, B), (0.5 * A2, B)], discrete=True)
    assert res.margin < 0


def test_quadratic_stability_of_the_pdc_loop():
    model = textbook(2.5, 25.0)
    K = design.pdc(model).gains['K']
    res = design.quadratic_stability(model, gains=K)
    assert all(c.ok for c in res.checks)
    with pytest.raises(InfeasibleDesignError):
        design.quadratic_stability(model)          # open loop is unstable


def hinf_norm(A, B, C):
    """Peak gain over frequency: dense sweep, then a local refinement."""
    from scipy.optimize import minimize_scalar

    def gain(logw):
        G = C @ np.linalg.solve(1j * 10 ** logw * np.eye(len(A)) - A, B)
        return np.linalg.svd(G, compute_uv=False)[0]
    grid = np.linspace(-4, 4, 8001)
    k = int(np.argmax([gain(w) for w in grid]))
    best = minimize_scalar(lambda w: -gain(w), bounds=(grid[max(k - 1, 0)],
                           grid[min(k + 1, len(grid) - 1)]), method='bounded')
    return max(gain(grid[k]), -best.fun, gain(-12.0))


def test_hinf_gamma_bounds_the_closed_loop_norm():
    A = np.array([[0.0, 1.0], [-1.0, -0.2]])
    B = np.array([[0.0], [1.0]])
    # z = [x1; 0.1 u]: no gain can null it (with z = x1 + 0.1 u, K = [10 0]
    # would, and the infimum of gamma would be 0).
    Bw = np.array([[0.0], [1.0]])
    Cz, Dz = np.array([[1.0, 0.0], [0.0, 0.0]]), [[0.0], [0.1]]
    res = design.pdc_hinf([(A, B)], Bw, Cz, Dz)
    K = res.gains['K'][0]
    norm = hinf_norm(A - B @ K, Bw, Cz - np.array(Dz) @ K)
    gamma = res.info['gamma']
    assert norm <= gamma * (1 + 1e-5)
    assert gamma <= norm * 1.01          # gamma is (nearly) attained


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


def test_literal_paper_augmentation_cannot_beat_open_loop_decay():
    sys = paper_two_rule_system()
    with pytest.raises(ValueError, match="unobservable mode -0.05"):
        design.augmented_observer(sys, [0, 0, 0, 0, 1.0], decay=0.1,
                                  reduce=False)
    # Reduced: with C_au = [C I] every state mode is unobservable; the
    # disturbance then acts on unobservable states only: the paper's
    # block-diagonal form fails in step 2, the coupled form in its first
    # stage (no gain of any structure estimates d).
    with pytest.raises(InfeasibleDesignError, match="step 2"):
        design.augmented_observer(sys, [0, 0, 0, 0, 1.0], decay=0.1,
                                  form='diagonal')
    with pytest.raises(InfeasibleDesignError, match="coupled form.*stage 1"):
        design.augmented_observer(sys, [0, 0, 0, 0, 1.0], decay=0.1)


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


def test_thresholds():
    sys = paper_two_rule_system()
    obs = design.lipschitz_observer(sys, decay=0.2, active=0.0)
    J = design.threshold(obs, epsilon=0.5, beta=2.0, r0=1.0)
    t = np.array([0.0, 1.0, 5.0])
    expected = 2.0 * np.sqrt(obs.info['cond_P']) * np.exp(
        -obs.info['lambda'] * t / 2) + 0.5
    np.testing.assert_allclose(J(t), expected)
    assert design.threshold(obs, epsilon=0.5)(3.0) == 0.5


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


# -- bad input ------------------------------------------------------------

@pytest.mark.parametrize("call, error, message", [
    (lambda: design.pdc(textbook(2, 1), method='fancy'), ValueError,
     "'method' must be one of"),
    (lambda: design.pdc(textbook(2, 1), decay_rate=-1), ValueError,
     "'decay_rate' must be a nonnegative number"),
    (lambda: design.pdc(textbook(2, 1), method='relaxed', overlap=5),
     ValueError, r"'overlap' must lie in \[1, 2\]"),
    (lambda: design.pdc(textbook(2, 1), solver='nosuch'), ValueError,
     "unknown solver 'nosuch'"),
    (lambda: design.pdc(textbook(2, 1), strict_margin=0), ValueError,
     "'strict_margin' must be positive"),
    (lambda: design.pdc([(np.eye(2), np.ones((2, 1))),
                         (np.eye(3), np.ones((3, 1)))]),
     ct.ControlDimension, "rule 'R2': 'A' has shape"),
    (lambda: design.pdc([(np.eye(2), [[np.nan], [0]])]), ValueError,
     "rule 1: 'B' contains NaN"),
    (lambda: design.pdc([]), ValueError, "'model' has no rules"),
    (lambda: design.quadratic_stability(textbook(2, 1),
                                        gains=[np.ones((1, 3))] * 2),
     ValueError, "gain of rule 'R1' has shape"),
    (lambda: design.lipschitz_observer(paper_two_rule_system(), decay=0),
     ValueError, "'decay' must be positive"),
    (lambda: design.lipschitz_observer(paper_two_rule_system(),
                                       outputs=[0, 7]),
     ValueError, "'outputs' must be distinct indices of the 5 outputs"),
    (lambda: design.lipschitz_observer(textbook(2, 1)), ValueError,
     "'model' has no output matrices"),
    (lambda: design.isolation_bank(paper_two_rule_system(), faults=5),
     ValueError, r"'faults' must satisfy 1 <= m < p = 5"),
    (lambda: design.pdc_hinf(textbook(2, 1), Bw=np.ones((3, 1)),
                             Cz=np.ones((1, 2))),
     ValueError, "'Bw' has 3 rows, the model has 2 states"),
    (lambda: design.augmented_observer(paper_two_rule_system(), np.ones(4)),
     ValueError, "'D' must be finite with 5 rows"),
    (lambda: design.augmented_observer(paper_two_rule_system(), np.ones(5),
                                       rate_range=(-2, 0)),
     ValueError, "'rate_range' must satisfy"),
    (lambda: design.augmented_observer(paper_two_rule_system(), np.ones(5),
                                       output_scale=[1, 1, 0, 1, 1]),
     ValueError, "'output_scale' must be 5 positive numbers"),
    (lambda: design.threshold(design.lipschitz_observer(
        paper_two_rule_system(), active=0.0), epsilon=0.0),
     ValueError, "'epsilon' must be positive"),
    (lambda: design.threshold(design.lipschitz_observer(
        paper_two_rule_system(), active=0.0), epsilon=0.5, beta=0.5),
     ValueError, "'beta' must be >= 1"),
    (lambda: design.mfd_pdc(paper_two_rule_system(), {'h': (0, 1)}),
     ValueError, "'region' must give a range for the premise variables"),
])
def test_bad_input_fails_before_solving(call, error, message):
    with pytest.raises(error, match=message):
        call()


def test_result_serialises_for_reports():
    res = design.pdc(textbook(2.5, 25.0))
    d = res.to_dict()
    assert d['feasible'] and d['margin'] < 0 and d['solve_time_s'] >= 0
    assert {c['condition'] for c in d['checks']} >= {'G_ii < 0'}
    assert 'PDC (basic conditions)' in res.summary()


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


def _without_maps(model):
    rules = [fuzzyt2.Rule(r.premise, r.A, r.B, r.C, r.D, a=r.a, c=r.c,
                          g=r.g, lipschitz=r.lipschitz, name=r.name)
             for r in model.rules]
    return fuzzyt2.it2ts(rules, structure=model.structure,
                         states=list(model.state_labels),
                         inputs=list(model.input_labels),
                         outputs=list(model.output_labels))


def test_structured_lipschitz_bound_survives_state_scaling():
    # The winged cone's curvature term: mu ~ 30 (m/s^2 per rad) on
    # (e_V, e_alpha').  Structured, it costs little in any units; as a
    # plain ||g~|| <= mu ||e|| it would couple every state at gain 30.
    model, _ = hfv.hfv_fuzzy_model(structure='derived', premise='speed',
                                   curvature=0.1)
    scale = hfv.casestudy.SIGNAL_SCALE
    kw = dict(decay=0.2, active=1.0, max_rate=10.0, state_scale=scale,
              output_scale=hfv.casestudy.RESIDUAL_SCALE)
    res = design.lipschitz_observer(model, **kw)
    assert all(c.ok for c in res.checks)
    with pytest.raises(InfeasibleDesignError, match="Lipschitz block"):
        design.lipschitz_observer(_without_maps(model), **kw)

    # Sampled S-procedure: for any e and any phi~ with |phi~| <= mu
    # |G e|, dV/dt = 2 e' P (A + H C) e + 2 e' P E phi~ < 0 in the solved
    # coordinates xs = S^-1 x (an independent check of the block's math).
    P, S = res.variables['P'], np.diag(scale)
    rng = np.random.default_rng(3)
    for i, rule in enumerate(model.rules):
        E, G = rule.lipschitz_map
        As = np.linalg.inv(S) @ (rule.A + model.structure.A_s) @ S
        Cs = np.diag(1 / hfv.casestudy.RESIDUAL_SCALE) @ rule.C @ S
        Acl = As + res.gains['H_solved'][i] @ Cs
        for _ in range(200):
            e = rng.normal(size=5)
            phi = rule.lipschitz * abs(G @ S @ e)[0] * rng.uniform(-1, 1)
            dV = 2 * e @ P @ Acl @ e + 2 * e @ P @ (np.linalg.inv(S) @ E
                                                    )[:, 0] * phi
            assert dV < 0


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
