"""Detectability, isolability and estimability before synthesis: verdicts
from hand-derived cases, independent of units, and named bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import design
from ftc.examples import four_sensor_model


def _chain():
    # x1' = x2, x2' = -x2 + u, both measured.
    A = np.array([[0.0, 1.0], [0.0, -1.0]])
    return [(A, np.array([[0.0], [1.0]]), np.eye(2))]


def test_a_bias_that_a_state_offset_reproduces_is_not_detectable():
    # A position bias equals a position offset at steady state (A has the
    # integrator's zero column): [[A, 0], [C, e_1]] loses rank.  A
    # velocity bias cannot be reproduced (x2 = b would drive x1).
    rep = design.diagnosability(_chain(), faults=1, band=None)
    assert not rep.detectable['y0'].possible
    assert rep.detectable['y0'].margin < 1e-12
    assert rep.detectable['y1'].possible
    # With sinusoids of interest the position sensor's faults show.
    rep = design.diagnosability(_chain(), faults=1, band=(1.0, 1.0))
    assert rep.detectable['y0'].possible


def test_estimability_needs_the_state_and_each_fault_apart():
    rep = design.diagnosability(_chain(), faults=1, band=None)
    assert rep.estimable[(1,)].possible
    assert not rep.estimable[(0,)].possible


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(1e-3, 1e3), min_size=4, max_size=4))
def test_verdicts_do_not_depend_on_the_units_of_the_states(units):
    # The same plant with its states in other units (x' = T x) and the
    # scaling expressed in those units gives the same numbers.
    model = four_sensor_model()
    v = design.vertices(model, 0.0)
    T = np.diag(units)
    Ti = np.linalg.inv(T)
    other = [(T @ A @ Ti, T @ B, C @ Ti) for A, B, C in zip(v.A, v.B, v.C)]
    base = np.array([1.0, 2.0, 0.5, 1.0])
    a = design.diagnosability(model, faults=2, state_scale=base,
                              active=[0.0])
    b = design.diagnosability(other, faults=2, state_scale=base * units,
                              labels=a.labels)
    for table in ('detectable', 'observer', 'isolable', 'estimable'):
        for key, va in getattr(a, table).items():
            vb = getattr(b, table)[key]
            assert va.possible == vb.possible
            assert vb.margin == pytest.approx(va.margin, rel=1e-6, abs=1e-12)


def test_an_ideal_bank_isolates_every_candidate():
    rep = design.diagnosability(four_sensor_model(), faults=2, active=[0.0])
    assert len(rep.isolable) == 4 + 6
    assert all(v.possible for v in rep.isolable.values())
    assert set(rep.to_dict()['isolable']) >= {'y_x1', 'y_x1&y_x3'}
    assert 'isolable' in rep.summary()


@pytest.mark.parametrize('kw, match', [
    (dict(faults=4), "'faults' must be from 1 to 3"),
    (dict(state_scale=[1.0, 2.0]), "'state_scale' must be 4 positive"),
    (dict(output_scale=[1.0, -1.0, 1.0, 1.0]), "'output_scale' must be 4"),
    (dict(labels=['a', 'b']), "'labels' must name the 4 outputs"),
])
def test_bad_input_is_named(kw, match):
    with pytest.raises(ValueError, match=match):
        design.diagnosability(four_sensor_model(), **kw)
