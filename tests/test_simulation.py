"""Simulation of an assembled loop (`ftc.simulate`, `ftc.FusedLoop`): the
fused single pass gives interconnect's trajectories, blocks are evaluated
after the outputs they read, and a loop is split at its blocks' events."""

import control as ct
import numpy as np
import pytest

import ftc
from ftc.examples import four_sensor_example


T = np.linspace(0.0, 40.0, 401)


@pytest.fixture(scope='module')
def noise():
    return ftc.noise_signal(T, channels=4, seed=3)[1]


def test_fused_path_equals_interconnect(noise):
    ex = four_sensor_example(ftc=True)
    # Through both decisions ({x1} at 11.1 s, {x1, x3} at 16.3 s) and the
    # estimator switch that follows the second.
    Ts = T[T <= 17.0]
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


def _lag_and_gain(declare):
    """dx = -x + u, y = x, and u = -2 y: dx = -3 x."""
    P = ct.nlsys(lambda t, x, u, p: -x + u, lambda t, x, u, p: x,
                 inputs='u', outputs='y', states=1, name='P')
    K = ct.nlsys(None, lambda t, x, u, p: -2.0 * u, inputs='y',
                 outputs='u', name='K')
    if declare:
        ftc.attach(P, feedthrough=())          # y reads no input
    return ct.interconnect([P, K], inplist=[], outlist='y')


def test_blocks_are_evaluated_after_the_outputs_they_read():
    fused = ftc.FusedLoop(_lag_and_gain(declare=True))
    assert fused.order == [0, 1]
    np.testing.assert_allclose(fused.rhs(0.0, np.array([1.0]), np.zeros(0)),
                               [-3.0])
    # Undeclared, the plant's output may read the controller's: a cycle,
    # and python-control's own evaluation gives the same derivative.
    cyclic = ftc.FusedLoop(_lag_and_gain(declare=False))
    assert cyclic.order is None
    np.testing.assert_allclose(cyclic.rhs(0.0, np.array([1.0]),
                                          np.zeros(0)), [-3.0])


def test_a_loop_is_split_at_its_blocks_events():
    P = ct.nlsys(lambda t, x, u, p: -x + u, lambda t, x, u, p: x,
                 inputs='u', outputs='y', states=1, name='P')
    step = ftc.attach(ct.nlsys(None, lambda t, x, u, p: [1.0 if t >= 1.0
                                                          else 0.0],
                               inputs=0, outputs='u', name='step'),
                      events=[1.0, 5.0])
    loop = ct.interconnect([P, step], inplist=[], outlist='y')
    assert ftc.loop_events(loop, 3.0) == [1.0]
    T = np.linspace(0.0, 3.0, 31)
    for method in ('interconnect', 'fused'):
        resp = ftc.simulate(loop, T, [0.0], method=method)
        np.testing.assert_allclose(
            np.ravel(resp.outputs), 1 - np.exp(-np.maximum(T - 1.0, 0.0)),
            atol=1e-5)
    with pytest.raises(ValueError, match="'method' must be 'interconnect' "
                                         "or 'fused'"):
        ftc.simulate(loop, T, [0.0], method='euler')


def _stiff_loop(rate, counter):
    """A slow plant read through a fast, well-damped sensor filter:
    dx = -x + u + w, dz = rate (x - z), u = -z.  The closed loop has one
    mode near -1 - 1/rate and one near -rate."""
    def filt(t, z, u, p):
        counter[0] += 1
        return rate * (u[0] - z)
    P = ct.nlsys(lambda t, x, u, p: -x + u[0] + u[1],
                 lambda t, x, u, p: x, inputs=['u', 'w'], outputs='y',
                 states=1, name='P')
    F = ct.nlsys(filt, lambda t, z, u, p: z, inputs='y', outputs='z',
                 states=1, name='F')
    K = ct.nlsys(None, lambda t, x, u, p: -u, inputs='z', outputs='u',
                 name='K')
    for blk in (P, F):
        ftc.attach(blk, feedthrough=())
    return ct.interconnect([P, F, K], inplist='w', inputs='w',
                           outlist='y', outputs='y')


def test_an_implicit_integrator_steps_over_a_fast_damped_mode(noise):
    """BDF gives RK45's trajectory of a stiff loop (a 2000 1/s mode) with
    a tenth of the right-hand sides: RK45's step is held by that mode's
    stability, BDF's by accuracy."""
    Ts = T[T <= 10.0]
    W = noise[:1, :Ts.size]
    runs = {}
    for solver in ('RK45', 'BDF', 'Radau'):
        counter = [0]
        loop = _stiff_loop(2000.0, counter)
        runs[solver] = ftc.simulate(loop, Ts, [1.0, 1.0], U=W,
                                    method='fused', rtol=1e-6, atol=1e-8,
                                    solve_ivp_method=solver), counter[0]
    ref = runs['RK45'][0].outputs
    for solver in ('BDF', 'Radau'):
        resp, calls = runs[solver]
        np.testing.assert_allclose(resp.outputs, ref, atol=2e-5)
        assert calls < 0.2 * runs['RK45'][1], (solver, calls,
                                                runs['RK45'][1])


def test_an_implicit_run_passes_a_switch_that_depends_on_the_state():
    """A latch whose condition is a state: Newton's iterates cross it back
    and forth, and the piece is finished by RK45."""
    P = ct.nlsys(lambda t, x, u, p: [1.0 - 50.0 * x[1] * x[0],
                                     1.0 if x[0] > 0.5 else 0.0],
                 lambda t, x, u, p: x[:1], inputs=0, outputs='y', states=2,
                 name='P')
    ftc.attach(P, feedthrough=())
    loop = ct.interconnect([P], inplist=[], outlist='y')
    Ts = np.linspace(0.0, 3.0, 31)
    a = ftc.simulate(loop, Ts, [0.0, 0.0], method='fused', rtol=1e-8,
                     atol=1e-10)
    b = ftc.simulate(loop, Ts, [0.0, 0.0], method='fused', rtol=1e-8,
                     atol=1e-10, solve_ivp_method='BDF')
    np.testing.assert_allclose(b.states, a.states, atol=1e-5)


def test_the_four_sensor_loop_decides_alike_with_an_implicit_integrator(
        noise):
    """The x1 bias from 10 s: the alarm, the decision and the estimates
    do not depend on the integrator."""
    ex = four_sensor_example(ftc=True)
    Ts = T[T <= 12.0]
    U = noise[:, :Ts.size]
    a = ftc.simulate(ex.loop, Ts, ex.X0, U=U, method='fused', rtol=1e-6,
                     atol=1e-8)
    b = ftc.simulate(ex.loop, Ts, ex.X0, U=U, method='fused', rtol=1e-6,
                     atol=1e-8, solve_ivp_method='BDF')
    labels = list(a.output_labels)
    for name in ('det_alarm', 'iso_status'):
        k = labels.index(name)
        assert a.outputs[k].max() > 0, name       # it does decide
        np.testing.assert_array_equal(b.outputs[k], a.outputs[k])
    for name in ('est_xfw_x1', 'est_dhat', 'u1'):
        k = labels.index(name)
        scale = np.abs(a.outputs[k]).max()
        np.testing.assert_allclose(b.outputs[k], a.outputs[k],
                                   atol=1e-3 * scale)


def test_the_integrator_is_named_in_its_error():
    loop = _lag_and_gain(declare=True)
    with pytest.raises(ValueError, match="'solve_ivp_method' must be one "
                                         "of RK45, BDF, Radau, got 'LSODA'"):
        ftc.simulate(loop, np.linspace(0, 1, 11), [0.0], method='fused',
                     solve_ivp_method='LSODA')

