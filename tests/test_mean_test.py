"""The bank's mean test (departure D46): each channel's signed low-pass
against its own bound.  Its noise bound by hand on an integrating
observer, the slow ramp that it sees and the moving RMS does not, the
block's two executions agreeing, and the errors for each misuse."""

import numpy as np
import pytest
from scipy import optimize, stats

import design
import ftc
import fuzzyt2
from ftc import hfv


def _integrator_observer(k):
    # x' = 0 (u = 0), y = x; observer gain H = -k: e' = -k e + k f,
    # r = e - f.  A bias is absorbed (G(s) = -s / (s + k)), a ramp of
    # slope a leaves r = -a / k while it rises.
    model = fuzzyt2.it2ts([fuzzyt2.Rule({}, [[0.0]], [[1.0]], [[1.0]])])
    obs = design.DesignResult('demo', {'H': [np.array([[-k]])]}, {}, 'ok',
                              'none', 0.0, info=dict(outputs=[0]))
    return model, obs


def test_the_mean_tests_noise_bound_by_hand():
    # The held noise n (std s, sample dt) read as white of intensity
    # s^2 dt.  r = -s / (s + k) n, and its low-pass over tau has the
    # squared H2 norm 1 / (2 tau (k tau + 1)) (from ||s / ((s + a)(s +
    # b))||^2 = 1 / (2 (a + b)) with b = 1 / tau).
    k, s, dt, tau = 1.5, 0.1, 0.01, 2.0
    model, obs = _integrator_observer(k)
    b = design.residual_bound(obs, model, noise_std=[s], noise_sample=dt,
                              evaluation='mean', tau=tau, active=[0.0],
                              margin=1.0, false_alarm=1e-6)
    want = s * np.sqrt(dt / (2 * tau * (k * tau + 1)))
    assert b.noise[0] == pytest.approx(want, rel=1e-6)
    assert b.evaluation == 'mean'
    # All of the noise passes the filter: a Gaussian quantile.
    q = stats.norm.ppf(1 - 1e-6 / 2)
    assert b.threshold[0] == pytest.approx(q * want, rel=1e-6)
    # The moving RMS of the same residual is bounded far higher: the
    # direct term passes it unfiltered.
    rms = design.residual_bound(obs, model, noise_std=[s], noise_sample=dt,
                                evaluation='rms', tau=tau, active=[0.0],
                                margin=1.0)
    assert rms.threshold[0] > 10 * b.threshold[0]


def test_the_mean_test_sees_the_slow_ramp_the_rms_hides():
    # A ramp to f = 1 over 10 s: r = -0.1 / k while it rises, under the
    # RMS threshold of the noise, far above the mean test's.
    k, s, dt, tau = 1.0, 0.1, 0.01, 2.0
    model, obs = _integrator_observer(k)
    opts = dict(noise_std=[s], noise_sample=dt, tau=tau, active=[0.0])
    rms = design.residual_bound(obs, model, evaluation='rms', **opts)
    mean = design.residual_bound(obs, model, evaluation='mean', **opts)
    assert rms.threshold[0] > 0.1 / k > 5 * mean.threshold[0]
    kw = dict(band=None, bias=False, ramp=10.0, tau=tau, hold=1.0,
              active=[0.0], times=True)
    alone, _ = design.fault_sensitivity(obs, model, rms, [1.0], **kw)
    both, when = design.fault_sensitivity(obs, model, rms, [1.0],
                                          mean_thresholds=mean, **kw)
    assert alone[0] < 1 < both[0]
    # By hand (k = 1, tau = 2): while the ramp rises, the low-pass of r is
    # 0.1 (1 - 2 e^{-t/2} + e^{-t}) (the step response of 1 / ((s + 1)
    # (2 s + 1))); after it, r decays at rate k and the low-pass is
    # 0.1 (2 e^{-t/2} - e^{-t}).  Over J from `enter` to 10 s + `leave`.
    J = mean.threshold[0]
    enter = optimize.brentq(
        lambda t: 0.1 * (1 - 2 * np.exp(-t / 2) + np.exp(-t)) - J, 0, 10)
    leave = optimize.brentq(
        lambda t: 0.1 * (2 * np.exp(-t / 2) - np.exp(-t)) - J, 0, 60)
    assert both[0] == pytest.approx(10.0 - enter + leave, abs=0.2)
    # It fires a hold after it first crosses.
    assert when[0] == pytest.approx(enter + 1.0, abs=0.1)


def test_the_mean_test_only_adds_evidence_on_the_four_sensor_bank():
    # Capped at 1 (what the decision uses), the scores with the mean test
    # are never below those of the RMS alone.
    model = ftc.examples.four_sensor_model()
    D = np.array([0.0, 0.0, 0.0, 1.0])
    bank = design.isolation_bank(model, faults=1, decay=0.3, active=0.0,
                                 disturbance=D)
    opts = dict(d_bound=0.2, noise_std=[0.01] * 4, noise_sample=0.01,
                tau=0.5, active=[0.0])
    kw = dict(band=(0.5, 2.0), ramp=10.0, tau=0.5, hold=0.5, active=[0.0])
    gained = 0
    for o in bank:
        rms = design.residual_bound(o.result, model, D, **opts)
        mean = design.residual_bound(o.result, model, D, evaluation='mean',
                                     **opts)
        for size in (0.01, 0.03):
            a = np.minimum(design.fault_sensitivity(
                o.result, model, rms, [size] * 4, **kw), 1)
            b = np.minimum(design.fault_sensitivity(
                o.result, model, rms, [size] * 4, mean_thresholds=mean,
                **kw), 1)
            assert np.all(b >= a - 1e-12), (o.name, size, a, b)
            gained += int(np.sum(b > a + 1e-9))
    assert gained > 0


@pytest.fixture(scope='module')
def ex():
    return ftc.examples.four_sensor_example(mean_test=True)


def test_the_blocks_mean_test_runs_alike_continuous_and_sampled(ex):
    iso = ex.isolation
    M, p = len(iso.faulty_sets), 4
    assert iso.thresholds.shape == (M, 2 * p)
    # The mean test's columns are finite exactly on the kept sensors.
    kept = np.array([[j not in k for j in range(p)] for k in
                     iso.faulty_sets])
    assert np.array_equal(np.isfinite(iso.thresholds[:, p:]), kept)
    # Per observer: its state (4), its RMS filters and its mean filters
    # (4 each), then the evidence and age clocks and the enable clock.
    assert iso.nstates == M * (4 + 2 * p) + 2 * M + 1
    T = np.arange(0.0, 18.0 + 0.005, 0.01)
    cont = ftc.simulate(ex.loop, T, ex.X0, method='fused')
    samp = ftc.simulate_sampled(ex.loop, T, ex.X0,
                                stack=ftc.sample_stack(ex.loop, 0.002))
    for m in range(M):
        a, b = (ftc.signal(r, f'iso_r[{m}]') for r in (cont, samp))
        assert np.max(np.abs(a - b)) <= 0.01 * max(1.0, np.max(a)), m
    # Read back per channel (`ftc.bank_channels`), the block's own ratio
    # is the largest of its channels'; and each fault first crosses on its
    # own sensor's channel, in every observer that keeps it and was quiet
    # until its onset (x1 from 10 s, x3 from 15 s), the others only later,
    # through the dynamics.
    ratios = ftc.bank_channels(cont, iso)
    for m in range(M):
        np.testing.assert_allclose(np.nanmax(ratios[m], axis=0),
                                   ftc.signal(cont, f'iso_r[{m}]'),
                                   rtol=1e-12, atol=1e-12)
    first = [[T[np.argmax(row > 1)] if np.any(row > 1) else np.inf
              for row in ratios[m]] for m in range(M)]
    for j, onset in ((0, 10.0), (2, 15.0)):
        keep = [m for m in range(M) if kept[m, j] and
                min(first[m]) >= onset and first[m][j] < 18.0]
        assert keep
        for m in keep:
            assert onset <= first[m][j] < onset + 0.1, (m, j)
            late = [first[m][k] for k in range(p) if k != j and
                    first[m][k] >= onset]
            assert all(first[m][j] < t for t in late), (m, j)
    sensors = ['x1', 'x2', 'x3', 'x4']
    (sa, ta), (sb, tb) = (ftc.isolation_decision(r, sensors)
                          for r in (cont, samp))
    assert sa == sb == ['x1', 'x3'] and abs(ta - tb) <= 0.02
    # The sampled thresholds are floored for the sampling on both tests.
    stack = ftc.calibrate_thresholds(ftc.sample_stack(ex.loop, 0.01),
                                     ex.loop, T[:501], ex.X0)
    assert stack.arrays['iso.J'].shape == (M, 2 * p)


def test_the_mean_test_refuses_misuse(ex):
    model = ftc.examples.four_sensor_model()
    md = ex.designs
    D = ex.D
    opts = dict(d_bound=0.2, noise_std=[0.01] * 4, noise_sample=0.1,
                tau=0.5, active=[0.0])
    rms = md.residual_bounds(model, D, **opts)[1]
    mean = md.residual_bounds(model, D, evaluation='mean', **opts)[1]
    make = ftc.create_isolation_iosystem
    with pytest.raises(ValueError, match="'mean_thresholds' needs "
                                         "thresholds per channel"):
        make(model, md.bank, 0.5, mean_thresholds=mean)
    with pytest.raises(ValueError, match="not 'raw'"):
        make(model, md.bank, rms, evaluation='raw', mean_thresholds=mean)
    with pytest.raises(ValueError, match=r"'mean_thresholds'\[\(0, 1\)\] "
                                         r"bounds the 'rms' evaluation"):
        make(model, md.bank, rms, mean_thresholds=rms)
    with pytest.raises(ValueError, match=r"'thresholds'\[\(0, 1\)\] bounds "
                                         r"the 'mean' evaluation"):
        make(model, md.bank, mean, mean_thresholds=mean)
    with pytest.raises(ValueError, match="'mean_thresholds' has no entry"):
        make(model, md.bank, rms, mean_thresholds={(0, 1): mean[(0, 1)]})
    o = next(iter(md.bank))
    with pytest.raises(ValueError, match="'mean_thresholds' must be 2"):
        design.fault_sensitivity(o.result, model, rms[o.faulty], [0.1] * 4,
                                 mean_thresholds=[1.0, 2.0, 3.0],
                                 active=[0.0])
    with pytest.raises(ValueError, match="with evaluation 'mean'"):
        design.fault_sensitivity(o.result, model, mean[o.faulty], [0.1] * 4,
                                 evaluation='mean',
                                 mean_thresholds=mean[o.faulty],
                                 active=[0.0])
    with pytest.raises(ValueError, match="'mean_test' needs the thresholds"):
        ftc.examples.four_sensor_example(mean_test=True, epsilon=0.5)


@pytest.mark.parametrize('setting, match', [
    ('diagnosis.thresholds="paper"', "'diagnosis.thresholds' = \"bounds\""),
    ('diagnosis.evaluation="raw"', "a filtered 'diagnosis.evaluation'"),
    ('diagnosis.mean_test="yes"', "diagnosis.mean_test"),
])
def test_a_scenario_with_a_mean_test_it_cannot_run_is_refused(setting,
                                                              match):
    table = hfv.scenario_table('paper')[0]
    hfv.apply_setting(table, 'diagnosis.mean_test=true')
    hfv.apply_setting(table, setting)
    with pytest.raises(hfv.ScenarioError, match=match):
        hfv.parse_scenario(table)
