"""The augmented descriptor (`design.augmented_matrices`, eqs. 57-60): U and
V recover the augmented state from the state and the measurement, rank
deficient directions are refused, the paper's literal augmentation
cannot beat the open loop's decay, and whether the augmented pair is
observable does not depend on the units."""

import numpy as np
import pytest

import design
import fuzzyt2
from design import InfeasibleDesignError
from fuzzyt2.examples import paper_two_rule_system


def test_literal_paper_augmentation_cannot_beat_open_loop_decay():
    sys = paper_two_rule_system()
    with pytest.raises(ValueError, match="unobservable mode -0.05"):
        design.augmented_observer(sys, [0, 0, 0, 0, 1.0], decay=0.1,
                                  reduce=False)
    # Reduced: with C_au = [C I] every state mode is unobservable; the
    # disturbance then acts on unobservable states only: the paper's
    # block-diagonal form fails in step 2, the coupled form in its first
    # stage (no gain of any structure estimates d).
    with pytest.raises(InfeasibleDesignError, match="step 2"):
        design.augmented_observer(sys, [0, 0, 0, 0, 1.0], decay=0.1,
                                  form='diagonal')
    with pytest.raises(InfeasibleDesignError, match="coupled form.*stage 1"):
        design.augmented_observer(sys, [0, 0, 0, 0, 1.0], decay=0.1)


def test_u_and_v_recover_the_augmented_state_by_hand():
    # Two states, both measured; a fault on sensor 1 only: C_au = [C F],
    # and U x + V (C x + F f) = [x; f] for every x and f (eq. 59).
    C = np.eye(2)
    F = np.array([[1.0], [0.0]])
    U, V, Cau = design.augmented_matrices(C, F)
    np.testing.assert_array_equal(Cau, [[1.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    assert U.shape == (3, 2) and V.shape == (3, 2)
    x, f = np.array([2.0, -3.0]), np.array([0.5])
    np.testing.assert_allclose(U @ x + V @ (C @ x + F @ f), [2.0, -3.0, 0.5],
                               atol=1e-12)
    # The paper's literal augmentation: F = I, one fault per sensor.
    U, V, Cau = design.augmented_matrices(C)
    np.testing.assert_array_equal(Cau, np.hstack([C, np.eye(2)]))
    np.testing.assert_allclose(U @ np.eye(2, 4) + V @ Cau, np.eye(4),
                               atol=1e-12)


def test_rank_deficient_fault_directions_are_refused():
    with pytest.raises(ValueError, match="must have full column rank"):
        design.augmented_matrices(np.eye(2), np.array([[1.0, 2.0],
                                                       [0.0, 0.0]]))


def test_observability_verdicts_do_not_depend_on_the_units():
    # dx1 = -x2, dx2 = 0.1 x1 - x2, dx3 = x2 - x3 + d, every state
    # measured, sensor 1 faulty: y2 = x2 sees x1 (x1 = 10 (x2' + x2)), and
    # the fault is f = y1 - x1, so the augmented pair is observable.  With
    # x1 in units 1e4 times smaller (x = S xs, S = diag(1e-4, 1, 1)) the
    # PBH test relative to the largest singular value flags the fault's
    # mode at 0 (margin 5e-10, under the 1e-9 tolerance), and Theorem 3 and
    # the PI baseline used to be refused as "not detectable".  Balanced,
    # the observability matrix's relative conditioning is 0.05 to 0.07
    # whatever the units (plain: 2.7e-2 down to 3.8e-8).
    A = np.array([[0.0, -1.0, 0.0], [0.1, -1.0, 0.0], [0.0, 1.0, -1.0]])
    B = np.array([[1.0], [0.0], [0.0]])
    F = np.eye(3)[:, [0]]
    for s1 in (1e-6, 1e-4, 1e-2, 1.0, 1e2, 1e4):
        S = np.diag([s1, 1.0, 1.0])
        U, _, Cau = design.augmented_matrices(S, F)
        Aau = U @ np.hstack([np.linalg.solve(S, A @ S), np.zeros((3, 1))])
        plain = design.observability(Aau, Cau)
        bal = design.observability(Aau, Cau, balance=True)
        assert bal['observable'] and bal['modes'].size == 0, s1
        assert 0.04 < bal['conditioning'] < 0.08, s1
        assert plain['modes'].size == (1 if s1 == 1e-4 else
                                       4 if s1 == 1e-6 else 0), s1
    S = np.diag([1e-4, 1.0, 1.0])
    model = fuzzyt2.it2ts([fuzzyt2.Rule({}, np.linalg.solve(S, A @ S),
                                        np.linalg.solve(S, B), S)])
    est = design.augmented_observer(model, [0, 0, 1.0], F=F, decay=0.1)
    pio = design.pi_observer(model, [0, 0, 1.0], F=F, decay=0.1)
    for res in (est, pio):
        assert res.checks and all(c.ok for c in res.checks)
    # Step 1's decay, from the gains alone, in the model's units.
    assert np.max(np.linalg.eigvals(est.gains['M'][0]).real) < -0.1 + 1e-6
