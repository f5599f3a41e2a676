"""The block protocol (`ftc.protocol`): every block declares through one
attribute, `attach` checks what it is given, `block_info` defaults for any
system, and `matvec` computes each time's product as for one time."""

import control as ct
import numpy as np
import pytest

import ftc
from ftc.examples import four_sensor_example
from ftc.protocol import matvec


STATES = ['x1', 'x2', 'x3', 'x4']


@pytest.fixture(scope='module')
def example():
    return four_sensor_example(ftc=True)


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


def test_matvec_computes_each_times_product_as_for_that_time_alone():
    rng = np.random.default_rng(10)
    M = rng.normal(size=(3, 5))
    big = rng.normal(size=(9, 40))
    V = big[2:7, ::3]                      # a strided view, 14 times
    Y = matvec(M, V)
    assert Y.shape == (3, 14)
    assert all(np.array_equal(Y[:, t], M @ np.array(V[:, t]))
               for t in range(V.shape[1]))
    Ms = rng.normal(size=(14, 2, 5))       # one matrix per time
    Y = matvec(Ms, V)
    assert all(np.array_equal(Y[:, t], Ms[t] @ np.array(V[:, t]))
               for t in range(V.shape[1]))


def test_block_info_defaults_and_attach_checks():
    P = ct.rss(2, 1, 1, name='P')
    info = ftc.block_info(P)
    assert (info.feedthrough, info.bulk_output, info.events, info.sensors,
            info.model, dict(info.sampled)) == (None, None, None, None,
                                                None, {})
    with pytest.raises(TypeError, match="'block' must be a python-control "
                                        "system, got int"):
        ftc.attach(3)
    src = ftc.attach(ct.nlsys(None, lambda t, x, u, p: [0.0], inputs=0,
                              outputs='y', name='src'),
                     events=[3.0, 1.0], sensors=['a'])
    assert ftc.event_times(src, t_final=2.0) == [1.0]
    assert ftc.block_info(src).sensors == ('a',)
