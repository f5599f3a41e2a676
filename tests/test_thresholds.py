"""Thresholds from bounds: peak gains against hand-derived values, the
residual bound against a simulated worst case, unknown-input decoupling,
and the fault sensitivity of a scalar observer by hand."""

import numpy as np
import pytest
import scipy.linalg as la

import design
import fuzzyt2
from fuzzyt2.examples import paper_two_rule_system


def test_peak_gain_of_a_double_pole_is_one_over_a_squared():
    # 1 / (s + a)^2: impulse response t e^{-a t} >= 0, L1 norm 1 / a^2.
    a = 3.0
    A = np.array([[-a, 1.0], [0.0, -a]])
    g = design.peak_gain(A, [[0.0], [1.0]], [[1.0, 0.0]])
    assert g[0] == pytest.approx(1 / a ** 2, rel=1e-3)


def test_peak_gain_refuses_an_unstable_matrix():
    with pytest.raises(ValueError, match="'A' must be Hurwitz"):
        design.peak_gain([[0.1]], [[1.0]], [[1.0]])


def _one_rule_model():
    A = np.array([[-1.0, 1.0, 0.0], [0.0, -1.0, 1.0], [1.0, 0.0, -1.5]])
    rule = fuzzyt2.Rule({}, A, np.eye(3)[:, :1], np.eye(3), name='R1')
    return fuzzyt2.it2ts([rule], states=['x1', 'x2', 'x3'], inputs=['u'],
                         outputs=['y1', 'y2', 'y3'])


def test_the_disturbance_bound_holds_for_the_worst_bounded_signal():
    model = _one_rule_model()
    D = np.array([0.0, 0.0, 1.0])
    obs = design.lipschitz_observer(model, decay=0.3, active=0.0,
                                    outputs=[0, 1], disturbance=D)
    b = design.residual_bound(obs, model, D, d_bound=0.5, active=[0.0],
                              margin=1.0)
    assert b.outputs == (0, 1) and np.all(b.noise == 0)
    # Error dynamics e' = A_cl e - D d, r = C e.  The signal that attains
    # the peak of channel 0 at time T is d = -0.5 sign(C0 e^{A(T-t)} D).
    A_cl = model.rules[0].A + obs.gains['H'][0] @ np.eye(3)[[0, 1]]
    T, dt = 40.0, 1e-3
    Phi, x, kernel = la.expm(A_cl * dt), -D, []
    for _ in range(int(T / dt)):
        kernel.append(x[0])
        x = Phi @ x
    kernel = np.array(kernel)
    worst = abs(np.sum(kernel * -0.5 * np.sign(kernel)) * dt)
    assert worst <= b.disturbance[0] * (1 + 1e-3)
    assert worst >= 0.95 * b.disturbance[0]


def test_noise_bound_matches_the_stationary_deviation():
    model = _one_rule_model()
    obs = design.lipschitz_observer(model, decay=0.3, active=0.0)
    sd = np.array([0.1, 0.0, 0.2])
    b = design.residual_bound(obs, model, noise_std=sd, noise_sample=0.01,
                              active=[0.0], evaluation='raw', margin=1.0)
    # With held noise of sample 0.01, the residual r = C e - n of a channel
    # without noise is the filtered part alone.
    A_cl = model.rules[0].A + obs.gains['H'][0]
    Bn = -obs.gains['H'][0] * sd
    X = la.solve_continuous_lyapunov(A_cl, -(Bn @ Bn.T) * 0.01)
    assert b.noise[1] == pytest.approx(np.sqrt(X[1, 1]), rel=1e-9)
    assert b.noise[0] > sd[0]            # the direct term and the filter
    assert b.threshold[0] == pytest.approx(b.noise_factor * b.noise[0])


def test_unknown_input_decoupling_removes_the_disturbance():
    model = _one_rule_model()
    D = np.array([0.0, 0.0, 1.0])
    obs = design.lipschitz_observer(model, decay=0.3, active=0.0,
                                    disturbance=D)
    T, Hu = obs.info['input_transform'], obs.info['input_gain']
    np.testing.assert_allclose(T @ D, 0.0, atol=1e-12)
    np.testing.assert_allclose(T + Hu @ np.eye(3), np.eye(3), atol=1e-12)
    assert any(c.condition.startswith('T D = 0') and c.ok
               for c in obs.checks)
    b = design.residual_bound(obs, model, D, d_bound=10.0, active=[0.0])
    assert np.all(b.disturbance == 0.0)
    # Without the disturbance's sensor, decoupling is impossible: said.
    with pytest.raises(design.StructuralInfeasibilityError,
                       match=r"rank\(C D\) = 0 < rank\(D\) = 1"):
        design.lipschitz_observer(model, decay=0.3, active=0.0,
                                  outputs=[0, 1], disturbance=D,
                                  decouple=True)
    auto = design.lipschitz_observer(model, decay=0.3, active=0.0,
                                     outputs=[0, 1], disturbance=D)
    assert 'input_gain' not in auto.info and 'rank' in \
        auto.info['decoupling'] and auto.info['attenuation'] > 0


def test_fault_sensitivity_of_a_scalar_observer():
    # x' = -x, y = x, observer gain H = -k: A_cl = -1 - k.  A bias f on
    # y leaves r(0) = -f/(1 + k) at DC: |G(0)| = 1/(1 + k).
    model = fuzzyt2.it2ts([fuzzyt2.Rule({}, [[-1.0]], [[1.0]], [[1.0]])])
    k = 3.0
    obs = design.DesignResult('demo', {'H': [np.array([[-k]])]}, {}, 'ok',
                              'none', 0.0, info=dict(outputs=[0]))
    s = design.fault_sensitivity(obs, model, [0.1], [2.0], band=None,
                                 active=[0.0])
    assert s[0] == pytest.approx(2.0 / (1 + k) / 0.1)
    # A bias the observer absorbs: the residual steps to f and decays to
    # f / (1 + k) with rate 1 + k, so |r| > J for t < ln((1 + k / (f / J
    # - 1)) ...): scored by the time above J, computed here for the raw
    # residual.  r(t) = f (1 + k e^{-(1+k) t}) / (1 + k) > J while
    # e^{-(1+k) t} > ((1 + k) J / f - 1) / k.
    f, J = 2.0, 0.9
    T = -np.log(((1 + k) * J / f - 1) / k) / (1 + k)
    s = design.fault_sensitivity(obs, model, [J], [f], band=None,
                                 evaluation='raw', hold=0.1, active=[0.0])
    assert s[0] == pytest.approx(T / 0.1, rel=0.03)
    # As a sinusoid at 2 rad/s: |G(2i)| = |(2i + 1) / (2i + 4)|.
    s = design.fault_sensitivity(obs, model, [J], [f], band=(2.0, 2.0),
                                 bias=False, active=[0.0])
    assert s[0] == pytest.approx(f * abs((2j + 1) / (2j + 4)) / J)
    with pytest.raises(ValueError, match="'fault_scale' must be 1"):
        design.fault_sensitivity(obs, model, [0.1], [2.0, 1.0])


def test_response_times_of_a_scalar_observer():
    # The observer of the test above, a bias f on its sensor, the raw
    # residual: above J from t = 0 until T (formula above).
    model = fuzzyt2.it2ts([fuzzyt2.Rule({}, [[-1.0]], [[1.0]], [[1.0]])])
    k, f, J = 3.0, 2.0, 0.9
    obs = design.DesignResult('demo', {'H': [np.array([[-k]])]}, {}, 'ok',
                              'none', 0.0, info=dict(outputs=[0]))
    T = -np.log(((1 + k) * J / f - 1) / k) / (1 + k)

    def times(J, hold):
        opts = dict(band=None, evaluation='raw', hold=hold, active=[0.0])
        s, t = design.fault_sensitivity(obs, model, [J], [f], times=True,
                                        **opts)
        # The scores are those without the times, to the bit.
        assert np.array_equal(s, design.fault_sensitivity(
            obs, model, [J], [f], **opts))
        return t[0]
    # Above J for T = 0.33 s: with hold 0.1 s it fires at 0.1 s; with
    # hold 1 s it never fires, and its silence is final after T.
    assert T == pytest.approx(0.3304, abs=1e-4)
    dt = 0.1 / 20
    assert times(J, 0.1) == pytest.approx(0.1, abs=dt)
    assert times(J, 1.0) == pytest.approx(T, abs=1.0 / 20)
    # Above J for good (DC ratio 5): it fires after hold.
    assert times(0.1, 0.5) == pytest.approx(0.5, abs=0.5 / 20)


def test_model_error_signals_add_the_residual_they_drive():
    # A constant model error w0 on x3 from t = 0: the raw residual rises
    # to the DC response C A_cl^-1 e3 w0 (monotone for this observer, so
    # its peak is the value at the end of a long window), checked against
    # a fine-step integration of the frozen error dynamics.
    model = _one_rule_model()
    obs = design.lipschitz_observer(model, decay=0.3, active=0.0,
                                    outputs=[0, 1])
    A_cl = model.rules[0].A + obs.gains['H'][0] @ np.eye(3)[[0, 1]]
    w0 = 0.2
    W = np.zeros((2, 3, 4001))
    W[0, 2] = w0
    W[1, 2] = -0.5 * w0            # the worse of the two cases wins
    plain = design.residual_bound(obs, model, active=[0.0],
                                  evaluation='raw', margin=1.0)
    b = design.residual_bound(obs, model, active=[0.0], evaluation='raw',
                              margin=1.0, model_error_signals=(0.01, W))
    dt, x, peak = 1e-4, np.zeros(3), np.zeros(2)
    Phi = la.expm(A_cl * dt)
    Gam = np.linalg.solve(A_cl, (Phi - np.eye(3)) @ np.eye(3)[:, 2] * w0)
    for _ in range(int(40.0 / dt)):
        x = Phi @ x + Gam
        peak = np.maximum(peak, np.abs(x[:2]))
    assert np.allclose(b.model_error - plain.model_error, peak, rtol=1e-3)
    with pytest.raises(ValueError, match="'model_error_signals' must be"):
        design.residual_bound(obs, model, active=[0.0],
                              model_error_signals=(0.01, W[:, :2]))
    with pytest.raises(ValueError, match="sample time must be positive"):
        design.residual_bound(obs, model, active=[0.0],
                              model_error_signals=(0.0, W))


@pytest.mark.parametrize('kw, match', [
    (dict(d_bound=-1.0), "'d_bound' must be >= 0"),
    (dict(noise_std=[1.0]), "'noise_std' must be 3 nonnegative"),
    (dict(margin=0.5), "'margin' must be >= 1"),
    (dict(evaluation='max'), "'evaluation' must be 'rms'"),
    (dict(false_alarm=0.7), "'false_alarm' must be in"),
])
def test_residual_bound_refuses_bad_options(kw, match):
    model = _one_rule_model()
    obs = design.lipschitz_observer(model, decay=0.3, active=0.0)
    with pytest.raises(ValueError, match=match):
        design.residual_bound(obs, model, active=[0.0], **kw)


def test_thresholds():
    sys = paper_two_rule_system()
    obs = design.lipschitz_observer(sys, decay=0.2, active=0.0)
    J = design.threshold(obs, epsilon=0.5, beta=2.0, r0=1.0)
    t = np.array([0.0, 1.0, 5.0])
    expected = 2.0 * np.sqrt(obs.info['cond_P']) * np.exp(
        -obs.info['lambda'] * t / 2) + 0.5
    np.testing.assert_allclose(J(t), expected)
    assert design.threshold(obs, epsilon=0.5)(3.0) == 0.5


def test_moving_rms_quantile_holds_for_a_slow_residual():
    # A residual that the error dynamics filter slowly (decay a = 0.5 /s)
    # is nearly constant over a 0.5 s RMS window: it has 1 + 2 a tau =
    # 1.5 effective samples there (`rms_dof`), not the 2 tau / Ts = 100
    # of white noise held at 10 ms, and the quantile at 1.5 holds its
    # false-alarm rate where the one at 100 does not.
    from scipy.signal import lfilter
    from scipy import stats
    a, tau, dt, fa = 0.5, 0.5, 0.01, 0.01
    nu = design.rms_dof(np.array([[-a]]), np.array([[1.0]]), np.eye(1),
                        tau)[0]
    assert nu == pytest.approx(1.0 + 2.0 * a * tau, rel=1e-12)
    rng = np.random.default_rng(3)
    phi = np.exp(-a * dt)
    r = lfilter([np.sqrt(1 - phi ** 2)], [1, -phi], rng.normal(size=400_000))
    b = np.exp(-dt / tau)
    rms = np.sqrt(lfilter([1 - b], [1, -b], r ** 2))[5000:]

    def exceeded(nu):
        return np.mean(rms > np.sqrt(stats.chi2.ppf(1 - fa, nu) / nu))
    assert 0.3 * fa < exceeded(nu) < 2.0 * fa
    assert exceeded(2 * tau / dt) > 10 * fa


def test_the_noise_factor_of_a_slow_channel_is_larger():
    # In the bound, a channel whose noise response is slow gets the
    # quantile at its own degrees of freedom.
    model = _one_rule_model()
    sd = np.array([0.1, 0.0, 0.2])
    fast = design.lipschitz_observer(model, decay=3.0, active=0.0)
    slow = design.lipschitz_observer(model, decay=0.05, max_rate=0.2,
                                     active=0.0)
    kw = dict(noise_std=sd, noise_sample=0.01, active=[0.0], tau=1.0)
    f_fast = design.residual_bound(fast, model, **kw).noise_factor
    f_slow = design.residual_bound(slow, model, **kw).noise_factor
    assert f_fast.shape == (3,)
    assert np.all(f_slow[1:] > f_fast[1:])
    from scipy import stats
    one = np.sqrt(stats.chi2.ppf(1 - 1e-6, 1.0))      # one sample
    assert np.all(f_slow <= one + 1e-12)
