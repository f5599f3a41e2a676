"""`design.estimation_bound`: the Cramer-Rao bound of a bias-fault
estimate, checked against closed forms, a brute-force least-squares
computation built without the module's Schur split and square-root
accumulation, and a Monte Carlo run of the efficient estimator on data
simulated by an ODE solver."""

import numpy as np
import pytest
import scipy.linalg as la
from scipy.integrate import solve_ivp

import design


def _two_sensors(A=0.0):
    """One state seen by two sensors."""
    return [(np.array([[A]]), np.zeros((1, 1)), np.ones((2, 1)))]


def _brute(A, C, faulty, sigma, Ts, K, D=None, modes=(0.0,), onset=0.0):
    """Explicit regressors from expm of the augmented matrix at each
    sample; the bound from the inverse of the whole information matrix
    (pseudo-inverse by least squares on the whitened regressors)."""
    n, p = A.shape[0], C.shape[0]
    blocks = []
    if D is not None:
        D = np.asarray(D, float).reshape(n, -1)
        for w in modes:
            if w == 0:
                blocks.append((np.zeros((1, 1)), np.ones((1, 1))))
            else:
                blocks.append((np.array([[0.0, w], [-w, 0.0]]),
                               np.array([[1.0, 0.0]])))
        S = la.block_diag(*[b[0] for b in blocks])
        L = np.hstack([b[1] for b in blocks])
        Aa = np.block([[A, D @ L], [np.zeros((S.shape[0], n)), S]])
    else:
        Aa = A
    m = Aa.shape[0]
    Ca = np.hstack([C, np.zeros((p, m - n))])
    rows = []
    for k in range(K + 1):
        t = k * Ts
        E = np.zeros((p, len(faulty)))
        if t >= onset - 1e-12:
            E[list(faulty), range(len(faulty))] = 1.0
        rows.append(np.hstack([Ca @ la.expm(Aa * t), E]) /
                    np.asarray(sigma)[:, None])
    H = np.vstack(rows)
    # Covariance of the parameters: (H'H)^-1 through the SVD of H.
    _, s, Vt = np.linalg.svd(H, full_matrices=False)
    cov = (Vt.T / s ** 2) @ Vt
    return np.sqrt(np.diag(cov)[m:]), H, m


def test_two_sensors_on_a_constant_state_closed_form():
    b = design.estimation_bound(_two_sensors(), [0], noise_std=[0.1, 0.2],
                                sample_time=0.1, window=9.9)
    assert b.estimable
    assert b.bound['y0'] == pytest.approx(np.sqrt(0.05 / 100), rel=1e-10)
    # For one sensor: sigma / (sqrt(N) conditioning).
    assert b.bound['y0'] == pytest.approx(
        0.1 / (10 * b.conditioning), rel=1e-10)


def test_first_order_state_closed_form():
    # y = x0 e^{-a t} + f + n on one sensor: the 2 x 2 information matrix
    # of (x0, f) in closed form.
    a, Ts, K, sig = 0.7, 0.05, 199, 0.3
    sys = [(np.array([[-a]]), np.zeros((1, 1)), np.ones((1, 1)))]
    b = design.estimation_bound(sys, [0], noise_std=sig, sample_time=Ts,
                                window=K * Ts)
    e = np.exp(-a * Ts * np.arange(K + 1))
    J = np.array([[e @ e, e.sum()], [e.sum(), K + 1.0]]) / sig ** 2
    assert b.bound['y0'] == pytest.approx(
        np.sqrt(np.linalg.inv(J)[1, 1]), rel=1e-9)


def test_fault_free_samples_before_the_onset_inform_the_state():
    b = design.estimation_bound(_two_sensors(), ['y0'], noise_std=0.1,
                                sample_time=0.1, window=9.95, onset=5.0)
    # 50 faulty samples of 200: information (50 - 50^2 / 200) / sigma^2.
    assert b.bound['y0'] == pytest.approx(0.1 / np.sqrt(37.5), rel=1e-10)
    # A single sensor on an integrator: the bias is the state, unless the
    # samples before the onset pin the state down.
    one = [(np.zeros((1, 1)), np.zeros((1, 1)), np.ones((1, 1)))]
    late = design.estimation_bound(one, [0], noise_std=0.1,
                                   sample_time=0.1, window=9.95, onset=5.0)
    assert late.estimable
    assert late.bound['y0'] == pytest.approx(0.1 * np.sqrt(2 / 50),
                                             rel=1e-10)
    never = design.estimation_bound(one, [0], noise_std=0.1,
                                    sample_time=0.1, window=9.95)
    assert not never.estimable and never.conditioning < 1e-12
    assert never.bound['y0'] == np.inf
    assert never.to_dict()['bound'] == {'y0': None}


@pytest.mark.parametrize('window', [3.0, 12.0, 30.0])
def test_unstable_mode_with_a_sinusoidal_disturbance_matches_brute_force(
        window):
    # Modes at +0.5 (grows 3e6 times over 30 s), -0.8 and -1e-4 +- 0.3j,
    # a disturbance that is a constant plus a sinusoid of 1.1 rad/s.
    rng = np.random.default_rng(4)
    V = rng.normal(size=(4, 4))
    Lam = np.array([[0.5, 0, 0, 0], [0, -0.8, 0, 0],
                    [0, 0, -1e-4, 0.3], [0, 0, -0.3, -1e-4]])
    A = V @ Lam @ np.linalg.inv(V)
    C = np.array([[1.0, 0, 0, 0], [0, 1, 0, 1], [0, 0, 1, 0]])
    D = np.array([0.0, 0.0, 0.0, 1.0])
    sig = np.array([0.1, 0.05, 0.2])
    Ts = 0.05
    K = int(round(window / Ts))
    sets = [(0,), (1,), (0, 2), (1, 2)]
    out = design.estimation_bounds([(A, np.zeros((4, 1)), C)], sets,
                                   noise_std=sig, sample_time=Ts,
                                   window=window, disturbance=D,
                                   disturbance_modes=(0.0, 1.1))
    for c in sets:
        ref, _, _ = _brute(A, C, c, sig, Ts, K, D, (0.0, 1.1))
        got = [out[c].bound[f"y{j}"] for j in c]
        assert np.allclose(got, ref, rtol=1e-6), (c, got, ref)


def test_monte_carlo_least_squares_variance_matches_the_bound():
    # Data from an ODE solver (not from the regressors), the efficient
    # estimator (least squares on the brute-force regressors): the error
    # variance of its fault estimates equals the bound.
    A = np.array([[-0.4, 1.0], [-1.0, -0.2]])
    C = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, -1.0]])
    D = np.array([0.0, 1.0])
    sig = np.array([0.2, 0.1, 0.15])
    Ts, K = 0.1, 80
    faulty = (0, 1)
    bound = design.estimation_bound([(A, np.zeros((2, 1)), C)], faulty,
                                    noise_std=sig, sample_time=Ts,
                                    window=K * Ts, disturbance=D)
    assert bound.estimable
    _, H, m = _brute(A, C, faulty, sig, Ts, K, D, (0.0,))
    rng = np.random.default_rng(12345)
    t = Ts * np.arange(K + 1)
    x0, d, f = np.array([0.5, -0.3]), 0.2, np.array([1.0, -0.5])
    sol = solve_ivp(lambda _, x: A @ x + D * d, (0, t[-1]), x0, t_eval=t,
                    rtol=1e-11, atol=1e-12)
    clean = (C @ sol.y).T + np.array([f[0], f[1], 0.0])
    trials = 4000
    noise = rng.normal(size=(trials, K + 1, 3)) * sig
    Y = ((clean + noise) / sig).reshape(trials, -1)
    theta = np.linalg.lstsq(H, Y.T, rcond=None)[0].T
    err = theta[:, m:] - f
    assert np.allclose(err.mean(axis=0), 0, atol=4 * np.array(
        [bound.bound['y0'], bound.bound['y1']]) / np.sqrt(trials))
    ratio = err.std(axis=0) / np.array([bound.bound['y0'],
                                        bound.bound['y1']])
    # 4000 trials: the sample std is within 1.1 % (1 sigma) of the truth.
    assert np.all(np.abs(ratio - 1) < 0.04), ratio


def test_zero_noise_needs_a_floor_and_the_floor_share_is_its_elasticity():
    with pytest.raises(ValueError, match="y1 have no noise.*noise_floor"):
        design.estimation_bound(_two_sensors(), [0], noise_std=[0.1, 0.0],
                                sample_time=0.1, window=9.9)
    kw = dict(sample_time=0.1, window=9.9)
    b = design.estimation_bound(_two_sensors(), [0], noise_std=[0.1, 0.0],
                                noise_floor={'y1': 0.1}, **kw)
    assert b.floored == ['y1'] and b.noise == [0.1, 0.1]
    # f0 = mean(y0) - mean(y1): half the variance comes from y1.
    assert b.floor_share['y0'] == pytest.approx(0.5, rel=1e-9)
    # On a system where it is not a closed form: the finite-difference
    # elasticity of the bound to the floor.
    A = np.array([[-0.3, 1.0], [0.0, -0.1]])
    sys = [(A, np.zeros((2, 1)), np.array([[1.0, 0], [0, 1], [1, 1]]))]
    kw = dict(noise_std=[0.2, 0.0, 0.0], sample_time=0.1, window=5.0)
    b1 = design.estimation_bound(sys, [0, 1], noise_floor=0.05, **kw)
    b2 = design.estimation_bound(sys, [0, 1], noise_floor=0.05 * 1.001,
                                 **kw)
    for s in ('y0', 'y1'):
        fd = np.log(b2.bound[s] / b1.bound[s]) / np.log(1.001)
        assert b1.floor_share[s] == pytest.approx(fd, abs=1e-3)


def test_the_bound_does_not_depend_on_the_scaling():
    A = np.array([[-0.3, 1.0], [0.2, 0.1]])
    sys = [(A, np.zeros((2, 1)), np.array([[1.0, 0], [0, 1], [1, 1]]))]
    kw = dict(noise_std=[0.2, 0.01, 0.5], sample_time=0.05, window=8.0,
              disturbance=[0.0, 1.0], scored_from=2.0)
    plain = design.estimation_bound(sys, [0, 2], **kw)
    scaled = design.estimation_bound(sys, [0, 2], state_scale=[100, 0.01],
                                     output_scale=[100, 0.01, 10], **kw)
    for s in ('y0', 'y2'):
        assert scaled.bound[s] == pytest.approx(plain.bound[s], rel=1e-8)
        assert scaled.scored[s] == pytest.approx(plain.scored[s], rel=1e-8)
    assert scaled.conditioning == pytest.approx(plain.conditioning,
                                                rel=1e-8)


def test_scored_is_the_time_rms_of_the_causal_bound():
    # Two sensors on a constant state: var(t) = (s0^2 + s1^2) / N(t).
    Ts, T, t0 = 0.05, 20.0, 5.0
    b = design.estimation_bound(_two_sensors(), [0], noise_std=[0.1, 0.2],
                                sample_time=Ts, window=T, scored_from=t0,
                                points=80, amplitude={'y0': 2.0})
    t = np.linspace(t0, T, 20001)
    var = 0.05 / (np.floor(t / Ts + 1e-9) + 1)
    ref = np.sqrt(np.trapezoid(var, t) / (T - t0))
    assert b.scored['y0'] == pytest.approx(ref, rel=5e-3)
    assert b.relative_scored['y0'] == pytest.approx(b.scored['y0'] / 2.0)
    assert b.bound['y0'] < b.scored['y0']


def test_least_favourable_rule_and_several_sets_at_once():
    fast = (np.array([[-2.0]]), np.zeros((1, 1)), np.ones((2, 1)))
    slow = (np.array([[-0.01]]), np.zeros((1, 1)), np.array([[1.0], [0.1]]))
    kw = dict(noise_std=0.1, sample_time=0.1, window=5.0)
    both = design.estimation_bounds([fast, slow], [[0], ['y1']], **kw)
    alone = [design.estimation_bounds([r], [[0], ['y1']], **kw)
             for r in (fast, slow)]
    for key in ((0,), (1,)):
        s = f"y{key[0]}"
        each = [a[key].bound[s] for a in alone]
        assert both[key].bound[s] == pytest.approx(max(each), rel=1e-12)
        assert both[key].vertex[s] == \
            f"R{int(np.argmax(each)) + 1}, active 0"
        assert both[key].conditioning == pytest.approx(
            min(a[key].conditioning for a in alone), rel=1e-12)
    single = design.estimation_bound([fast, slow], ['y1'], **kw)
    assert single.bound == both[(1,)].bound


def test_bad_arguments_name_themselves():
    sys = _two_sensors()
    kw = dict(noise_std=0.1, sample_time=0.1, window=5.0)
    with pytest.raises(ValueError, match="names 'z'"):
        design.estimation_bound(sys, ['z'], **kw)
    with pytest.raises(ValueError, match="distinct"):
        design.estimation_bound(sys, [0, 0], **kw)
    with pytest.raises(ValueError, match="'window'"):
        design.estimation_bound(sys, [0], noise_std=0.1, sample_time=0.1,
                                window=0.01)
    with pytest.raises(ValueError, match="'onset'"):
        design.estimation_bound(sys, [0], onset=7.0, **kw)
    with pytest.raises(ValueError, match="'disturbance_modes'"):
        design.estimation_bound(sys, [0], disturbance=[1.0],
                                disturbance_modes=(-1.0,), **kw)


def test_nuisance_that_does_not_reach_the_outputs_is_dropped():
    kw = dict(noise_std=[0.1, 0.2], sample_time=0.1, window=9.9)
    plain = design.estimation_bound(_two_sensors(), [0], **kw)
    idle = design.estimation_bound(_two_sensors(), [0], disturbance=[0.0],
                                   disturbance_modes=(0.0, 0.0, 2.0), **kw)
    assert idle.bound['y0'] == pytest.approx(plain.bound['y0'], rel=1e-10)
