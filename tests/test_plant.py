"""The plant block (`ftc.create_plant_iosystem`) and deviation coordinates
(`ftc.create_deviation_iosystem`): the disturbance input, the named true
outputs, what the block declares, and every bad argument refused."""

import control as ct
import numpy as np
import pytest

import ftc
from ftc.examples import four_sensor_model

STATES = ['x1', 'x2', 'x3', 'x4']


def test_the_disturbance_enters_through_d():
    model = four_sensor_model()
    D = np.array([0.0, 0.0, 0.0, 1.0])
    plant = ftc.create_plant_iosystem(model, D=D, sensors=STATES)
    assert plant.input_labels == ['u1', 'u2', 'd']
    assert plant.output_labels == [f"y_{s}" for s in STATES]
    x, u = np.array([0.3, -0.1, 0.2, 0.4]), np.array([0.5, -0.5])
    np.testing.assert_allclose(
        plant.dynamics(0.0, x, np.append(u, 2.0)),
        model.dynamics(0.0, x, u) + 2.0 * D, rtol=1e-15)
    np.testing.assert_array_equal(plant.output(0.0, x, np.append(u, 2.0)),
                                  x)
    bare = ftc.create_plant_iosystem(model)
    assert bare.input_labels == ['u1', 'u2']
    assert bare.ftc.sensors == ('x1', 'x2', 'x3', 'x4')


def test_what_the_block_declares():
    model = four_sensor_model()
    plant = ftc.create_plant_iosystem(model, D=[0, 0, 0, 1.0])
    info = plant.ftc
    # y = C x: the outputs read no input, and come over a time axis.
    assert info.feedthrough == frozenset() and info.model is model
    np.testing.assert_array_equal(info.sampled['D'], [[0], [0], [0], [1.0]])
    X = np.random.default_rng(11).normal(size=(4, 6))
    point = np.stack([plant.outfcn(0.0, X[:, j], np.zeros(3), plant.params)
                      for j in range(6)], axis=1)
    assert np.array_equal(info.bulk_output(np.zeros(6), X, None, None),
                          point)
    # Any other system: outputs may read every input, time by time.
    other = ct.nlsys(lambda t, x, u, p: -x + u, lambda t, x, u, p: x + u,
                     inputs='u', outputs='y', states=1, name='P')
    wrapped = ftc.create_plant_iosystem(other, sensors=['s'])
    assert wrapped.ftc.feedthrough == frozenset({'u'})
    assert wrapped.ftc.bulk_output is None


@pytest.mark.parametrize("kwargs, error, message", [
    (dict(D=np.ones(3)), ValueError, r"'D' must be finite with 4 rows, got "
     r"shape \(3, 1\)"),
    (dict(D=[0, 0, np.nan, 1.0]), ValueError, "'D' must be finite"),
    (dict(sensors=['a', 'b']), ValueError, "'sensors' must name the 4 "
     "outputs"),
    (dict(sensors=['a', 'b', 'a', 'c']), ValueError, "sensor 'a' is given "
     "twice"),
    (dict(D=np.ones((4, 2)), disturbances=('d',)), ValueError,
     "'disturbances' must name the 2 disturbance inputs"),
])
def test_bad_plants_are_refused(kwargs, error, message):
    with pytest.raises(error, match=message):
        ftc.create_plant_iosystem(four_sensor_model(), **kwargs)


def test_a_plant_must_be_a_continuous_time_system():
    with pytest.raises(TypeError, match="'sys' must be a continuous-time"):
        ftc.create_plant_iosystem(ct.rss(2, 1, 1, dt=0.1))


def test_deviation_coordinates_by_hand():
    # dx = -x + u^2, y = x^2 about x = 2, u = sqrt(2) (an equilibrium).
    sys = ct.nlsys(lambda t, x, u, p: -x + u ** 2,
                   lambda t, x, u, p: x ** 2, inputs='u', outputs='y',
                   states='x', name='sq')
    dev = ftc.create_deviation_iosystem(sys, [2.0], [np.sqrt(2.0)])
    assert dev.name == 'sq_dev' and dev.state_labels == ['x']
    np.testing.assert_allclose(dev.dynamics(0.0, [0.0], [0.0]), [0.0],
                               atol=1e-15)
    np.testing.assert_allclose(dev.dynamics(0.0, [0.5], [0.0]), [-0.5],
                               rtol=1e-14)
    np.testing.assert_allclose(dev.output(0.0, [0.5], [0.0]), [2.25])
    xr, ur, yr = dev.reference
    assert (xr.tolist(), yr.tolist()) == ([2.0], [4.0])
    with pytest.raises(ValueError, match="'x_ref' must be 1 finite numbers, "
                                         "got 2"):
        ftc.create_deviation_iosystem(sys, [2.0, 1.0], [0.0])
    sampled = ct.nlsys(lambda t, x, u, p: x, lambda t, x, u, p: x,
                       inputs=1, outputs=1, states=1, dt=0.1)
    with pytest.raises(TypeError, match="must be a continuous-time "
                                        "control.NonlinearIOSystem"):
        ftc.create_deviation_iosystem(sampled, [0.0], [0.0])
