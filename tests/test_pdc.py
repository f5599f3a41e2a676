"""PDC designs (`design.pdc`, `design.quadratic_stability`,
`design.pdc_hinf`): verdicts against an independent modeller, the decay
rate and the H-infinity bound of the closed loop, and the rule an
infeasible design names."""

import numpy as np
import pytest

import design
from design import InfeasibleDesignError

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
