"""`design.estimator_error`, the predicted error of a designed estimator,
against simulations of the frozen error dynamics it is computed from: a
sinusoidal disturbance run to its steady state, and the exact stationary
covariance of noise held over its samples.  Then its bad input, and the ranking of
alternatives it drives in `design.method_designs`."""

import numpy as np
import pytest
import scipy.linalg as la

import design
import fuzzyt2
from design.method import SCORE_TIE, _recorded

D = [0, 0, 0, 0, np.pi / 60]
NOISE = np.array([0.1, 1e-4, 0.3, 1e-4, 1e-4])


@pytest.fixture(scope='module')
def estimator():
    model = fuzzyt2.examples.paper_two_rule_system()
    F = np.zeros((5, 2))
    F[1, 0] = F[3, 1] = 1                       # gamma and alpha faulty
    est = design.augmented_observer(model, D, F=F, decay=0.02,
                                    lipschitz=0.01)
    return model, est


def _frozen(est, model):
    for s in est.info['activations']:
        for rule in range(len(est.gains['M'])):
            yield design.innovation_error_system(est, model, rule, s)


def test_the_disturbance_share_is_the_sinusoids_steady_state(estimator):
    model, est = estimator
    omega, amp = 1.0, 0.04
    err = design.estimator_error(est, model, omega, amp)
    n, N = 5, est.gains['M'][0].shape[0]
    # d = amp sin(omega t) drives the error through d' = amp omega cos.
    # The exact zero-order hold of each frozen error system, at 100
    # samples a period, run for 400 s; the RMS over the last 50 periods.
    dt = 2 * np.pi / omega / 100
    t = np.arange(0.0, 400.0, dt)
    worst = np.zeros(N - n + 1)
    for A, B, _, _ in _frozen(est, model):
        k = A.shape[0]
        Phi = la.expm(np.block([[A, B['rate']], [np.zeros((1, k + 1))]]) * dt)
        Ad, Bd = Phi[:k, :k], Phi[:k, k:]
        x = np.zeros(k)
        rows = np.r_[n:N, N]
        keep = []
        for tk in t:
            x = Ad @ x + Bd[:, 0] * amp * omega * np.cos(omega * (tk + dt / 2))
            if tk > t[-1] - 50 * 2 * np.pi / omega:
                keep.append(x[rows])
        worst = np.maximum(worst, np.sqrt(np.mean(np.square(keep), axis=0)))
    predicted = np.r_[err['faults_from_disturbance'],
                      err['disturbance_from_disturbance']]
    np.testing.assert_allclose(predicted, worst, rtol=0.02)
    assert np.all(err['faults_from_noise'] == 0)


def test_the_noise_share_matches_held_noise(estimator):
    # White-noise power sigma^2 T_s is the held noise's power at low
    # frequency; at T_s = 1 ms every mode of this design is far below 1/T_s.
    model, est = estimator
    ts = 0.001
    err = design.estimator_error(est, model, 1.0, 0.0, NOISE, ts)
    n, N = 5, est.gains['M'][0].shape[0]
    V = est.gains['V']
    worst = np.zeros(N - n + 1)
    for A, B, _, _ in _frozen(est, model):
        k = A.shape[0]
        Phi = la.expm(np.block([[A, B['noise']],
                                [np.zeros((5, k + 5))]]) * ts)
        Ad, Bd = Phi[:k, :k], Phi[:k, k:]
        # Stationary covariance of the sampled system (held noise), then
        # the estimate's error eps - V n at a sample.
        X = la.solve_discrete_lyapunov(Ad, Bd @ np.diag(NOISE ** 2) @ Bd.T)
        var = np.r_[np.diag(X)[n:N] + (V[n:N] ** 2) @ NOISE ** 2,
                    np.diag(X)[N]]
        worst = np.maximum(worst, np.sqrt(var))
    predicted = np.r_[err['faults_from_noise'], err['disturbance_from_noise']]
    np.testing.assert_allclose(predicted, worst, rtol=0.1)
    # The faults' noise is mostly the sensors' own, passed through V.
    assert np.all(err['faults_from_noise'] >= np.sqrt(
        (V[n:N] ** 2) @ NOISE ** 2) * (1 - 1e-12))


def test_the_faster_law_follows_the_disturbance_and_lets_in_noise():
    model = fuzzyt2.examples.paper_two_rule_system()
    F = np.zeros((5, 2))
    F[0, 0] = F[2, 1] = 1
    errs = [design.estimator_error(design.augmented_observer(
        model, D, F=F, decay=0.02, lipschitz=0.01, gamma_bound=g), model,
        1.0, 0.04, NOISE, 0.05) for g in (1.0, 10.0, 100.0)]
    follow = [e['disturbance_from_disturbance'][0] for e in errs]
    noise = [e['disturbance_from_noise'][0] for e in errs]
    assert follow[0] > follow[1] > follow[2]
    assert noise[0] < noise[1] < noise[2]
    for e in errs:
        np.testing.assert_allclose(e['faults'], np.hypot(
            e['faults_from_disturbance'], e['faults_from_noise']))


@pytest.mark.parametrize("kwargs, message", [
    (dict(omega=-1.0), r"'omega' must be a non-negative frequency"),
    (dict(omega=float('nan')), r"'omega'"),
    (dict(amplitude=[0.1, 0.2]), r"'amplitude' must be 1 non-negative"),
    (dict(amplitude=-0.1), r"'amplitude' must be 1 non-negative"),
    (dict(noise_std=[0.1, 0.2]), r"'noise_std' must be 5 non-negative"),
    (dict(noise_std=[0.1, np.nan, 0, 0, 0]), r"'noise_std' must be 5"),
    (dict(noise_std=NOISE), r"'noise_sample' must be a positive time"),
    (dict(noise_std=NOISE, noise_sample=0.0),
     r"'noise_sample' must be a positive time"),
    (dict(tau=0.0), r"'tau' must be positive"),
])
def test_bad_input_names_the_argument(estimator, kwargs, message):
    model, est = estimator
    args = {**dict(omega=1.0, amplitude=0.04), **kwargs}
    with pytest.raises(ValueError, match=message):
        design.estimator_error(est, model, **args)


def test_only_an_estimator_design_is_accepted(estimator):
    model, _ = estimator
    nominal = design.nominal_controller(model)
    with pytest.raises(TypeError, match="'estimator' must be"):
        design.estimator_error(nominal, model, 1.0, 0.04)


class _Result:
    def __init__(self, bound, reached=True):
        self.margin = -1.0
        self.info = dict(gamma_bound=bound,
                         gamma_norm=bound if reached else 0.5 * bound)


def test_a_group_of_alternatives_is_ranked_by_its_score():
    scores = {1.0: 3.0, 2.0: 1.0, 3.0: 1.0 * (1 + SCORE_TIE / 2), 4.0: 2.0}

    def fn(bound):
        if bound == 4.0:
            raise design.InfeasibleDesignError('demo', 'infeasible')
        return _Result(bound)
    record = {}
    res = _recorded(record, 'x', fn, [[dict(bound=b) for b in scores]],
                    score=lambda r: scores[r.info['gamma_bound']])
    # 3.0 ties with 2.0 within SCORE_TIE: the earlier one wins.
    assert res.info['gamma_bound'] == 2.0
    assert record['x']['choice'] == 1
    assert record['x']['scores'] == [3.0, 1.0, scores[3.0], None]
    # Without a score the first feasible alternative wins, unscored.
    record = {}
    res = _recorded(record, 'x', fn, [[dict(bound=4.0), dict(bound=1.0),
                                       dict(bound=2.0)]])
    assert res.info['gamma_bound'] == 1.0 and 'scores' not in record['x']


def test_a_design_below_its_bound_ends_the_group():
    solved = []

    def fn(bound):
        solved.append(bound)
        return _Result(bound, reached=bound < 2.0)
    record = {}
    res = _recorded(record, 'x', fn, [[dict(bound=b) for b in (1.0, 2.0,
                                                               3.0)]],
                    score=lambda r: -r.info['gamma_bound'],
                    stop=lambda r: r.info['gamma_norm'] < r.info[
                        'gamma_bound'])
    assert solved == [1.0, 2.0]
    assert res.info['gamma_bound'] == 2.0
    assert record['x']['scores'] == [-1.0, -2.0, None]
