"""The augmented descriptor (`design.augmented_matrices`, eqs. 57-60): U and
V recover the augmented state from the state and the measurement, rank
deficient directions are refused, and the paper's literal augmentation
cannot beat the open loop's decay."""

import numpy as np
import pytest

import design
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
