"""Sources and sensors (`ftc.sources`): every fault kind by hand with its
events, the filtered reference, seeded noise, and bad specifications."""

import numpy as np
import pytest

import ftc


STATES = ['x1', 'x2', 'x3', 'x4']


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


def test_noise_is_seeded_and_sampled_on_its_own_grid():
    T = np.linspace(0.0, 1.0, 11)
    t, w = ftc.noise_signal(T, channels=2, std=[1.0, 0.1], seed=4, dt=0.25)
    np.testing.assert_allclose(t, [0.0, 0.25, 0.5, 0.75, 1.0])
    want = np.random.default_rng(4).standard_normal((2, 5)) * [[1.0], [0.1]]
    np.testing.assert_array_equal(w, want)
    t, w = ftc.noise_signal(T)                     # the grid's own spacing
    assert t.size == 11 and w.shape == (1, 11)
    with pytest.raises(ValueError, match="'dt' must be positive"):
        ftc.noise_signal(T, dt=0.0)


def test_disturbance_source_outputs_its_function():
    dist = ftc.create_disturbance_iosystem(lambda t: 0.2 * np.sin(0.5 * t))
    assert dist.output(np.pi, [], []) == pytest.approx([0.2])
    assert (dist.ninputs, dist.nstates, dist.output_labels) == (0, 0, ['d'])
    two = ftc.create_disturbance_iosystem(lambda t: [t, 2 * t],
                                          outputs=['d1', 'd2'])
    np.testing.assert_allclose(two.output(1.5, [], []), [1.5, 3.0])
    with pytest.raises(TypeError, match="'fn' must be a callable d"):
        ftc.create_disturbance_iosystem(0.2)
