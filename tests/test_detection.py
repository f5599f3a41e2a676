"""The detection observer block (`ftc.create_detection_iosystem`): its
alarm latches, its output law is one for one time and for all, and bad
thresholds or designs are refused."""

import numpy as np
import pytest

import design
import ftc
import fuzzyt2
from ftc.examples import four_sensor_example


STATES = ['x1', 'x2', 'x3', 'x4']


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


def _rule_dependent_model():
    """The 4-sensor plant with an output map that differs by rule."""
    base = ftc.examples.four_sensor_model()
    C2 = np.eye(4)
    C2[0, 1] = 0.2
    rules = [fuzzyt2.Rule(r.premise, r.A, r.B, C, name=r.name)
             for r, C in zip(base.rules, (np.eye(4), C2))]
    return fuzzyt2.it2ts(rules, states=STATES, inputs=['u1', 'u2'],
                         outputs=[f"y_{s}" for s in STATES])


@pytest.mark.parametrize('threshold', [0.5, [0.3, 0.3, 0.3, 0.3]])
def test_residual_norm_threshold_and_alarm_by_hand(threshold):
    # Raw evaluation at xhat = 0: the residual is -y whatever the grades.
    model = _rule_dependent_model()
    obs = design.lipschitz_observer(model, decay=0.3, active=0.0)
    det = ftc.create_detection_iosystem(model, obs, threshold, 'raw')
    per_channel = np.ndim(threshold) == 1
    for y, alarmed in (([0.3, 0.4, 0.0, 0.0], 0.0),
                       ([0.6, 0.8, 0.0, 0.0], 0.2)):
        x = np.concatenate([np.zeros(4), [alarmed]])
        out = det.outfcn(1.0, x, np.concatenate([np.zeros(2), y]),
                         det.params)
        r = np.hypot(y[0], y[1])
        reval, J = (max(y) / 0.3, 1.0) if per_channel else (r, 0.5)
        np.testing.assert_allclose(out[:3], [r, reval, J], rtol=1e-14)
        assert out[3] == float(reval > J) and out[4] == float(alarmed > 0)
        np.testing.assert_array_equal(out[5:], np.zeros(4))


@pytest.mark.parametrize('rule_dependent', [False, True])
def test_the_output_law_is_one_for_one_time_and_for_all(rule_dependent,
                                                        example):
    # The bulk pass (all times) gives the output function's bits at each
    # time, with one output map for all rules and with one per rule.
    if rule_dependent:
        model = _rule_dependent_model()
        obs = design.lipschitz_observer(model, decay=0.3, active=0.0)
        det = ftc.create_detection_iosystem(model, obs, [0.3] * 4)
    else:
        det = example.detector
    rng = np.random.default_rng(5)
    T = np.linspace(0.0, 3.0, 9)
    X = rng.normal(size=(det.nstates, T.size))
    X[-1] = np.where(rng.random(T.size) < 0.5, 0.0, 0.3)
    U = rng.normal(size=(det.ninputs, T.size))
    point = np.stack([det.outfcn(t, X[:, j], U[:, j], det.params)
                      for j, t in enumerate(T)], axis=1)
    assert np.array_equal(det.ftc.bulk_output(T, X, U, det.params), point)
