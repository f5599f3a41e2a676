"""The sampled-data loop at a fixed step (`ftc.fixedstep`) on the 4-sensor
example: its python-control form runs the fast runner's trajectory, and
thresholds are only ever raised for the sampling."""

import control as ct
import numpy as np
import pytest

import ftc


@pytest.fixture(scope='module')
def ex():
    return ftc.examples.four_sensor_example()


def test_sampled_loop_through_interconnect(ex):
    # The discrete-time python-control loop gives the fast runner's
    # trajectory (both hold the control; the runner also samples the
    # disturbance at the half steps and reads tabulated grades).
    Ts = 0.01
    sl = ftc.create_sampled_loop(ex.loop, Ts)
    T = np.arange(0.0, 1.0 + Ts / 2, Ts)
    resp = ct.input_output_response(sl, T, np.zeros((sl.ninputs, T.size)),
                                    X0=sl.initial_state(ex.X0))
    fast = ftc.simulate_sampled(ex.loop, T, ex.X0, stack=sl.stack)
    for name in ('y_x1', 'u1', 'det_r', 'est_dhat'):
        a = np.asarray(resp.outputs)[list(sl.output_labels).index(name)]
        b = ftc.signal(fast, name)
        assert np.allclose(a, b, rtol=1e-3, atol=1e-5), name


def test_calibration_only_raises_thresholds(ex):
    stack = ftc.sample_stack(ex.loop, 0.01)
    cal = ftc.calibrate_thresholds(stack, ex.loop, np.linspace(0, 5, 51),
                                   ex.X0)
    for key in ('det.Jc', 'iso.J'):
        a, b = stack.arrays[key], cal.arrays[key]
        fin = np.isfinite(a)
        assert np.all(b[fin] >= a[fin])
    assert set(cal.meta['floor']) == {'detector', 'isolation'}
