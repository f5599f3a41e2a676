"""The 4-sensor example end to end: detection, isolation, estimation, FTC,
and the fused path's bulk outputs against its pointwise ones.  The blocks'
own tests are in the test files of their modules (tests/test_detection.py,
tests/test_isolation.py, ...)."""

import numpy as np
import pytest

import ftc
from ftc.examples import four_sensor_example

T = np.linspace(0.0, 40.0, 401)
ONSET = 10.0
STATES = ['x1', 'x2', 'x3', 'x4']


@pytest.fixture(scope='module')
def noise():
    return ftc.noise_signal(T, channels=4, seed=3)[1]


@pytest.fixture(scope='module')
def ftc_run(noise):
    ex = four_sensor_example(ftc=True)
    return ex, ftc.simulate(ex.loop, T, ex.X0, U=noise, method='fused')


@pytest.fixture(scope='module')
def nominal_run(noise):
    ex = four_sensor_example(ftc=False)
    return ex, ftc.simulate(ex.loop, T, ex.X0, U=noise, method='fused')


@pytest.mark.parametrize("run", ['ftc_run', 'nominal_run'])
def test_no_alarm_before_the_fault_and_a_prompt_alarm_after(run, request):
    _, resp = request.getfixturevalue(run)
    assert ftc.false_alarms(resp, ONSET) == 0
    assert ftc.alarm_time(resp) >= ONSET
    assert ftc.detection_delay(resp, ONSET) <= 0.5


def test_the_faulty_pair_is_isolated_as_its_faults_appear(ftc_run):
    ex, resp = ftc_run
    sensors, when = ftc.isolation_decision(resp, STATES)
    assert sensors == ['x1', 'x3']
    # x3 fails at 15 s; the bank needs `hold` seconds of evidence.
    assert 15.0 < when < 15.0 + 5.0
    # Before x3's fault the decision names x1 alone, never x3.
    line = ftc.isolation_timeline(resp, STATES)
    assert line[0]['sensors'] == ['x1'] and 10.0 < line[0]['time'] < 15.0
    for entry in line:
        if 'x3' in entry['sensors']:
            assert entry['time'] > 15.0


def test_fault_estimates_converge(ftc_run):
    _, resp = ftc_run
    assert ftc.rmse(resp, 'est_xfw_x1', 1.0, after=25.0) < 0.05
    assert ftc.rmse(resp, 'est_xfw_x3', lambda t: 0.5 * np.sin(t),
                    after=25.0) < 0.05
    # Healthy sensors get no fault estimate.
    assert np.all(ftc.signal(resp, 'est_xfw_x2') == 0.0)


def test_adaptive_disturbance_estimate_beats_the_pi_observer(ftc_run):
    ex, resp = ftc_run
    adaptive = ftc.rmse(resp, 'est_dhat', ex.disturbance, after=25.0)
    pi = ftc.rmse(resp, 'pi_dhat', ex.disturbance, after=25.0)
    assert adaptive < 0.5 * pi
    assert adaptive < 0.2 * 0.2           # below 20 % of the amplitude


def test_ftc_restores_tracking_that_nominal_control_loses(ftc_run,
                                                          nominal_run):
    _, resp_f = ftc_run
    _, resp_n = nominal_run
    nominal = ftc.rmse(resp_n, 'y_x1', 0.5, after=25.0)
    tolerant = ftc.rmse(resp_f, 'y_x1', 0.5, after=25.0)
    # The nominal loop makes the biased measurement track: x1 sits ~1 off.
    assert nominal > 0.8
    assert tolerant < nominal / 5
    assert ftc.rmse(resp_f, 'y_x3', 0.0, after=25.0) < \
        ftc.rmse(resp_n, 'y_x3', 0.0, after=25.0) / 5


# -- the fused path ---------------------------------------------------------

def test_bulk_outputs_equal_the_pointwise_ones(ftc_run, noise):
    ex, resp = ftc_run
    fused = ftc.FusedLoop(ex.loop)
    X = np.asarray(resp.states)
    pick = np.arange(0, T.size, 7)
    bulk = fused.bulk_outputs(T[pick], X[:, pick], noise[:, pick])
    point = np.stack([fused.outputs(T[j], X[:, j], noise[:, j])
                      for j in pick], axis=1)
    scale = np.maximum(np.abs(point).max(axis=1, keepdims=True), 1e-9)
    assert np.max(np.abs(bulk - point) / scale) < 1e-12
    # Every heavy block brings its own bulk pass.
    for role in ('plant', 'detector', 'isolation', 'estimator',
                 'controller'):
        assert ex.loop.blocks[role].ftc.bulk_output is not None, role
