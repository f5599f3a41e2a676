"""Forked workers (`design._parallel`): results in order and equal to the
serial calls, closures that cannot be pickled, the serial cases, and the
core counts."""

import os

import numpy as np
import pytest

from design import _parallel as P

fork = pytest.mark.skipif(
    'fork' not in __import__('multiprocessing').get_all_start_methods(),
    reason='needs fork')


@fork
def test_results_come_back_in_order_from_other_processes():
    # The closure over an array and a lambda is not picklable; forked
    # workers run it anyway, and some call runs in another process.
    table = np.arange(10.0) ** 2
    f = lambda x: x + 1.0                                    # noqa: E731
    got = P.forked_map(lambda i: (f(table[i]), os.getpid()), 10, workers=2)
    assert [v for v, _ in got] == [f(x) for x in table]
    assert any(pid != os.getpid() for _, pid in got)


def test_serial_cases_run_in_this_process():
    for workers in (0, 1, None):
        got = P.forked_map(lambda i: (i, os.getpid()), 3, workers=workers)
        assert got == [(i, os.getpid()) for i in range(3)]
    # A single call is not worth a process.
    assert P.forked_map(lambda i: os.getpid(), 1, workers=4) == [os.getpid()]
    assert P.forked_map(lambda i: i, 0, workers=2) == []


@fork
def test_no_nested_pools():
    # Inside a worker the inner map is serial: the inner calls share the
    # worker's process.
    def outer(i):
        return {pid for pid in P.forked_map(lambda j: os.getpid(), 3, 2)}
    for pids in P.forked_map(outer, 2, workers=2):
        assert len(pids) == 1


@fork
def test_a_failing_call_raises_and_the_next_map_works():
    def task(i):
        if i == 2:
            raise ValueError('call 2 failed')
        return i
    with pytest.raises(ValueError, match='call 2 failed'):
        P.forked_map(task, 4, workers=2)
    assert P.forked_map(lambda i: -i, 3, workers=2) == [0, -1, -2]


def test_core_counts(monkeypatch):
    cores = P.available_cores()
    assert cores >= 1
    monkeypatch.setattr(os, 'getloadavg', lambda: (0.0, 0.0, 0.0))
    assert P.idle_cores() == cores
    monkeypatch.setattr(os, 'getloadavg', lambda: (cores + 5.0, 0.0, 0.0))
    assert P.idle_cores() == 1
