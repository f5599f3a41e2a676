"""The 4-sensor example end to end: detection, isolation, estimation, FTC,
and the fused path against interconnect."""

import numpy as np
import pytest

import design
import ftc
import fuzzyt2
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


def test_fused_path_equals_interconnect(noise):
    ex = four_sensor_example(ftc=True)
    Ts = T[T <= 20.0]
    U = noise[:, :Ts.size]
    kw = dict(rtol=1e-8, atol=1e-10)
    a = ftc.simulate(ex.loop, Ts, ex.X0, U=U, method='interconnect', **kw)
    b = ftc.simulate(ex.loop, Ts, ex.X0, U=U, method='fused', **kw)
    scale = np.maximum(np.abs(a.states).max(axis=1, keepdims=True), 1e-3)
    assert np.max(np.abs(a.states - b.states) / scale) < 1e-6
    labels = list(a.output_labels)
    for name in ('det_reval', 'est_xfw_x1', 'est_dhat', 'u1'):
        k = labels.index(name)
        np.testing.assert_allclose(b.outputs[k], a.outputs[k], rtol=1e-6,
                                   atol=1e-8)


# -- errors at assembly ------------------------------------------------------

def test_fault_on_an_unknown_sensor():
    with pytest.raises(ValueError, match="unknown sensor 'x9'"):
        ftc.create_sensor_iosystem(STATES, {'x9': ftc.SensorFault(
            'bias', 1.0, 1.0)})


@pytest.mark.parametrize("make, message", [
    (lambda: ftc.SensorFault('spike', 1.0, 1.0), "fault kind must be one of"),
    (lambda: ftc.SensorFault('bias', -1.0, 1.0), "'onset' must be "
     "nonnegative"),
    (lambda: ftc.SensorFault('drift', 1.0, 1.0, tau=0.0), "'tau' must be "
     "positive"),
    (lambda: ftc.SensorFault('intermittent', 1.0, 1.0, duty=1.5),
     r"'duty' must lie in \(0, 1\]"),
])
def test_bad_fault_specifications(make, message):
    with pytest.raises(ValueError, match=message):
        make()


@pytest.fixture(scope='module')
def example():
    return four_sensor_example(ftc=True)


def test_thresholds_must_be_positive(example):
    with pytest.raises(ValueError, match="'threshold' must be positive"):
        ftc.create_detection_iosystem(example.model,
                                      example.designs.detection, 0.0)
    with pytest.raises(ValueError, match="'thresholds' must be positive"):
        ftc.create_isolation_iosystem(example.model, example.designs.bank,
                                      thresholds=-1.0)
    with pytest.raises(ValueError, match="'threshold' must be 4 positive"):
        ftc.create_detection_iosystem(example.model,
                                      example.designs.detection,
                                      [1.0, 1.0, 0.0, 1.0])


def test_gains_that_do_not_fit_the_plant(example):
    other = ftc.examples.four_sensor_model()
    teach = design.lipschitz_observer(
        __import__('fuzzyt2').examples.paper_two_rule_system(), active=0.0)
    with pytest.raises(ValueError, match="must use all outputs of 'model'"):
        ftc.create_detection_iosystem(other, teach, 0.5)


def test_a_failed_or_foreign_design_is_rejected(example):
    with pytest.raises(TypeError, match="must be a lipschitz_observer"):
        ftc.create_detection_iosystem(example.model, {'H': []}, 0.5)
    with pytest.raises(TypeError, match="must be a nominal_controller"):
        ftc.create_fuzzy_controller_iosystem(example.model,
                                             example.designs.detection)


def test_unconnected_input_is_named(example):
    ex = example
    with pytest.raises(ValueError, match="input 'd' of block 'plant' has "
                                         "no source"):
        ftc.create_ftc_loop(ex.plant, ex.sensors, ex.controller,
                            reference=ex.reference, estimator=ex.estimator,
                            isolation=ex.isolation)


def test_every_fault_kind_and_its_events():
    kinds = {
        'bias': ftc.SensorFault('bias', 1.0, 2.0),
        'ramp': ftc.SensorFault('ramp', 1.0, 2.0),
        'drift': ftc.SensorFault('drift', 1.0, 2.0, tau=0.5),
        'stuck': ftc.SensorFault('stuck', 1.0, 7.0),
        'intermittent': ftc.SensorFault('intermittent', 1.0, 2.0,
                                        period=1.0, duty=0.25),
        'sinusoid': ftc.SensorFault('sinusoid', 1.0, 2.0, omega=3.0),
    }
    y = 5.0
    assert kinds['bias'].value(0.5, y) == 0.0
    assert kinds['bias'].value(1.5, y) == 2.0
    assert kinds['ramp'].value(2.0, y) == pytest.approx(2.0)
    assert kinds['drift'].value(1.5, y) == pytest.approx(
        2.0 * (1 - np.exp(-1.0)))
    assert y + kinds['stuck'].value(3.0, y) == 7.0
    assert kinds['intermittent'].value(1.1, y) == 2.0
    assert kinds['intermittent'].value(1.5, y) == 0.0
    assert kinds['sinusoid'].value(2.0, y) == pytest.approx(2 * np.sin(6.0))
    assert kinds['intermittent'].events(3.0) == [1.0, 1.25, 2.0, 2.25, 3.0]
    sens = ftc.create_sensor_iosystem(['a', 'b'], {'a': kinds['stuck'],
                                                   'b': [kinds['bias'],
                                                         kinds['ramp']]})
    assert ftc.event_times(sens, t_final=10.0) == [1.0]
    np.testing.assert_allclose(sens.output(2.0, [], [5.0, 1.0]),
                               [7.0, 1.0 + 2.0 + 2.0])


def test_evaluations():
    with pytest.raises(ValueError, match="residual evaluation must be one"):
        ftc.Evaluation('boxcar')
    low = ftc.Evaluation('lowpass', tau=2.0)
    np.testing.assert_allclose(low.derivative(np.array([1.0]),
                                              np.array([3.0])), [1.0])
    assert ftc.Evaluation('raw').nstates(5) == 0


def test_bank_update_matches_its_equations_after_a_primed_memo(example):
    # The fused path evaluates the bank's outputs before the control input
    # is known; the state update must still use the actual input.
    # Observers that decouple the disturbance read xhat = z + H_u y and
    # update dz = T f(xhat) + H e.
    iso, model = example.isolation, example.model
    M, n, p, nu = len(iso.observers), 4, 4, 2
    rng = np.random.default_rng(0)
    x, u = rng.normal(size=iso.nstates), rng.normal(size=iso.ninputs)
    iso._out(1.0, x, np.concatenate([np.zeros(nu), u[nu:]]))
    got = iso._rhs(1.0, x, u)[:M * n].reshape(M, n)
    Z = x[:M * n].reshape(M, n)
    y = u[nu:nu + p]
    X, T = Z.copy(), np.stack([np.eye(n)] * M)
    for m, obs in enumerate(iso.observers):
        if 'input_gain' in obs.result.info:
            X[m] += obs.result.info['input_gain'] @ y[list(obs.kept)]
            T[m] = obs.result.info['input_transform']
    assert any('input_gain' in o.result.info for o in iso.observers)
    h = model.grades(X)
    f = model.batch_dynamics(1.0, X, u[:nu], {}, h=h)
    want = np.einsum('mab,mb->ma', T, f)
    E = model.batch_output(X, u[:nu], h=h) - y
    for m, obs in enumerate(iso.observers):
        gain = np.zeros((n, p))
        gain[:, list(obs.kept)] = sum(h[m, i] * obs.result.gains['H'][i]
                                      for i in range(model.nrules))
        want[m] += gain @ E[m]
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_filtered_reference_is_smooth_and_reaches_each_value():
    ref = ftc.create_reference_iosystem([10.0], ['yd'], steps=[(5.0, [4.0])],
                                        tau=0.5, start=[0.0])
    t = np.linspace(0, 12, 1201)
    y = np.array([ref.output(tk, [], [])[0] for tk in t])
    assert y[0] == 0.0
    # Zero initial rate: after 0.01 s a first-order filter would be at
    # 0.198, the critically damped shape is at 10 (1 - 1.02 e^-0.02).
    assert y[1] == pytest.approx(10 * (1 - 1.02 * np.exp(-0.02)))
    assert y[t.searchsorted(4.99)] == pytest.approx(10.0, abs=1e-2)
    assert y[-1] == pytest.approx(4.0, abs=1e-3)
    assert np.max(np.abs(np.diff(y))) < 0.1      # no jump at 5 s
    with pytest.raises(ValueError, match="'tau' must be"):
        ftc.create_reference_iosystem([1.0], ['yd'], tau=-1.0)


def test_isolation_evidence_waits_for_the_enable_input():
    ex = four_sensor_example()
    model, bank = ex.model, ex.designs.bank
    iso = ftc.create_isolation_iosystem(model, bank, thresholds=0.3,
                                        evaluation='raw', enable='det_latch')
    assert iso.input_labels[-1] == 'det_latch'
    x0 = np.array([0.2, -0.1, 0.3, 0.0])
    # Sensors x1 and x3 off by 2: only the observer ignoring them matches.
    y = x0 + np.array([2.0, 0.0, 2.0, 0.0])
    X = iso.ftc.initial_state(x0)
    k = iso.faulty_sets.index((0, 2))
    M = len(iso.faulty_sets)
    for gate, expect in ((0.0, 0.0), (1.0, 1.0)):
        u = np.concatenate([[0.0, 0.0], y, [gate]])
        dX = iso.updfcn(0.0, X, u, iso.params)
        evidence, age, enabled = dX[-2 * M - 1:-M - 1], dX[-M - 1:-1], dX[-1]
        assert not age.any()            # nothing has fired yet
        assert enabled == expect
        # Only the observer ignoring both faulty sensors stays under its
        # threshold; every other one gathers evidence once enabled.
        assert evidence[k] == 0.0
        assert evidence.sum() == expect * (M - 1)


def test_detector_latches_its_first_alarm():
    ex = four_sensor_example()
    det = ex.detector
    labels = det.output_labels
    assert labels[3:5] == ['det_alarm', 'det_latch']
    assert labels[5:] == [f"det_xhat_{s}" for s in STATES]
    x = det.ftc.initial_state(np.zeros(4))
    assert det.outfcn(0.0, x, np.zeros(6), det.params)[4] == 0.0
    x[-1] = 0.5                       # half a second in alarm so far
    out = det.outfcn(0.0, x, np.zeros(6), det.params)
    assert out[3] == 0.0 and out[4] == 1.0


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


def test_estimator_runs_its_standby_gains_until_the_gate_rises():
    model = fuzzyt2.examples.paper_two_rule_system()
    D = [0, 0, 0, 0, np.pi / 60]
    F = np.zeros((5, 2))
    F[0, 0] = F[2, 1] = 1
    res = design.augmented_observer(model, D, F=F, decay=0.02,
                                    lipschitz=0.01, standby=True)
    gated = ftc.create_augmented_observer_iosystem(model, res,
                                                   standby='det_latch')
    plain = ftc.create_augmented_observer_iosystem(model, res)
    # A design whose own gains are the standby ones: what gate 0 must run.
    swapped = design.DesignResult(res.design, dict(res.gains), {}, 'ok',
                                  'none', 0.0, info=dict(res.info))
    swapped.gains.update(M=res.gains['standby']['M'],
                         N=res.gains['standby']['N'],
                         Gamma2=res.gains['standby']['Gamma2'])
    standby = ftc.create_augmented_observer_iosystem(model, swapped)
    assert gated.input_labels[-1] == 'det_latch'
    rng = np.random.default_rng(1)
    x = rng.normal(size=gated.nstates)
    u = rng.normal(size=plain.ninputs)
    for gate, ref in ((1.0, plain), (0.0, standby)):
        np.testing.assert_allclose(
            gated.updfcn(25.0, x, np.append(u, gate), gated.params),
            ref.updfcn(25.0, x, u, ref.params), rtol=1e-12, atol=1e-12)
    bare = design.augmented_observer(model, D, F=F, decay=0.02,
                                     lipschitz=0.01)
    with pytest.raises(ValueError, match="no standby gains"):
        ftc.create_augmented_observer_iosystem(model, bare, standby='g')
    with pytest.raises(TypeError, match="'standby' must be a signal name"):
        ftc.create_pi_observer_iosystem(model, design.pi_observer(
            model, D, F=F, decay=0.02, lipschitz=0.01), standby=1)


OLD_NAMES = ('_feedthrough', 'bulk_output', 'initial', 'events',
             'event_times', 'sensor_names', 'sensor_labels', 'state_count',
             'model', 'premise', 'input_gain', 'reconstruction', 'kept')


def test_every_block_declares_through_the_protocol(example):
    # One attribute, block.ftc, holds what the toolbox reads; none of the
    # names the blocks used to carry is left on them.
    for role, blk in example.loop.blocks.items():
        assert isinstance(blk.ftc, ftc.BlockInfo), role
        assert not [a for a in OLD_NAMES if hasattr(blk, a)], role
    blocks = example.loop.blocks
    assert blocks['plant'].ftc.sensors == tuple(STATES)
    assert blocks['plant'].ftc.model is example.model
    assert blocks['detector'].ftc.feedthrough == frozenset(
        f"ym_{s}" for s in STATES)
    assert ftc.event_times(blocks['sensors'], blocks['reference'],
                           t_final=40.0) == [10.0, 15.0]
    X0 = ftc.initial_state(example.loop, np.ones(4), example.yd)
    x = blocks['controller'].ftc.initial_state(np.ones(4), np.ones(4),
                                               example.yd)
    assert np.array_equal(X0[-8:], x) and np.array_equal(
        x[4:], np.ones(4) - example.yd)


def test_attach_checks_the_feedthrough_names():
    blk = ftc.create_reference_iosystem([0.0], ['yd'])
    assert ftc.block_info(blk).feedthrough is None
    with pytest.raises(ValueError, match=r"\['u'\], which are not inputs"):
        ftc.attach(blk, feedthrough=['u'])
