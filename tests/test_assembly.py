"""The loop's assembly (`ftc.create_ftc_loop`, `ftc.initial_state`): the
blocks connected by name, an unconnected input named, and the initial state
each block declares."""

import numpy as np
import pytest

import ftc
from ftc.examples import four_sensor_example


@pytest.fixture(scope='module')
def example():
    return four_sensor_example(ftc=True)


def test_unconnected_input_is_named(example):
    ex = example
    with pytest.raises(ValueError, match="input 'd' of block 'plant' has "
                                         "no source"):
        ftc.create_ftc_loop(ex.plant, ex.sensors, ex.controller,
                            reference=ex.reference, estimator=ex.estimator,
                            isolation=ex.isolation)


def test_the_loop_names_its_blocks_and_exposes_every_output(example):
    loop = example.loop
    assert set(loop.blocks) == {'plant', 'sensors', 'controller',
                                'disturbance', 'reference', 'detector',
                                'isolation', 'estimator', 'pi_observer'}
    outputs = set(loop.output_labels)
    for blk in loop.blocks.values():
        assert set(blk.output_labels) <= outputs, blk.name
    # The sensors' noise inputs are the loop's only external inputs.
    assert list(loop.input_labels) == list(example.sensors.input_labels[4:])


def test_the_initial_state_is_each_blocks_declared_one(example):
    loop, x0, yd = example.loop, np.array([0.5, -0.2, 0.1, 0.0]), example.yd
    X0 = ftc.initial_state(loop, x0, yd)
    y0 = example.plant.output(0.0, x0, np.zeros(example.plant.ninputs))
    start = 0
    for blk in loop.syslist:
        part = X0[start:start + blk.nstates]
        start += blk.nstates
        if blk is example.plant:
            np.testing.assert_array_equal(part, x0)
        elif blk.nstates:
            np.testing.assert_array_equal(
                part, blk.ftc.initial_state(x0, y0, yd))
    assert start == loop.nstates
