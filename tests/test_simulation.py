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
