"""The 4-sensor example (`ftc.examples`): its plant by hand, its faults and
disturbance, and which faulty sets its designs cover."""

import numpy as np
import pytest

from ftc.examples import four_sensor_example, four_sensor_model


def test_the_plant_by_hand():
    model = four_sensor_model()
    R1, R2 = model.rules
    # A cyclic chain x1 -> x4 -> x1; rule 2 damps x1 less and x3 more.
    np.testing.assert_array_equal(R1.A, [[-1.0, 1.0, 0.0, 0.0],
                                         [0.0, -1.0, 1.0, 0.0],
                                         [0.0, 0.0, -1.0, 1.0],
                                         [1.0, 0.0, 0.0, -1.5]])
    diff = R2.A - R1.A
    assert diff[0, 0] == pytest.approx(0.3) and diff[2, 2] == \
        pytest.approx(-0.4)
    assert np.count_nonzero(diff) == 2
    np.testing.assert_array_equal(R1.B, [[1, 0], [0, 0], [0, 1], [0, 0]])
    np.testing.assert_array_equal(R1.C, np.eye(4))
    assert [v for v, _ in R1.premise] == ['x1']
    assert list(model.output_labels) == ['y_x1', 'y_x2', 'y_x3', 'y_x4']


@pytest.fixture(scope='module')
def example():
    return four_sensor_example()


def test_faults_disturbance_and_reference(example):
    ex = example
    bias, sine = ex.faults['x1'], ex.faults['x3']
    assert (bias.kind, bias.onset, bias.magnitude) == ('bias', 10.0, 1.0)
    assert (sine.kind, sine.onset, sine.magnitude) == ('sinusoid', 15.0, 0.5)
    assert ex.disturbance(np.pi) == pytest.approx(0.2)   # 0.2 sin(t / 2)
    np.testing.assert_array_equal(ex.D, [0, 0, 0, 1.0])
    np.testing.assert_array_equal(ex.yd, [0.5, 0, 0, 0])
    assert ex.states == ['x1', 'x2', 'x3', 'x4']
    assert ex.X0.size == ex.loop.nstates


def test_every_pair_is_isolable_and_estimable(example):
    # The disturbance enters x4, so a faulty x4 sensor hides it from the
    # estimator's law: those sets get Theorem 3's coupled form.
    ex = example
    pairs = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    assert sorted(ex.isolation.faulty_sets) == pairs
    singles = [(0,), (1,), (2,), (3,)]
    for blk in (ex.estimator, ex.pi_observer):
        assert sorted(blk.faulty_sets) == sorted(singles + pairs)
    forms = {key: res.info['form'] for key, res in
             ex.designs.estimators.items()}
    assert {key for key, form in forms.items() if form == 'coupled'} == \
        {(3,), (0, 3), (1, 3), (2, 3)}


def test_the_nominal_loop_has_no_compensation():
    ex = four_sensor_example(ftc=False)
    assert not any(n.startswith('est_') for n in ex.controller.input_labels)
    assert ex.controller.ftc.sampled['fault_tolerant'] is False
