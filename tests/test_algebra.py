"""One condition written once, built twice (`design.algebra`): with
`PICOS_ALGEBRA` the PICOS expression, at the variables' values, is the
numpy matrix that `NUMPY_ALGEBRA` builds for the design's checks."""

import numpy as np
import picos

from design.algebra import NUMPY_ALGEBRA, PICOS_ALGEBRA


def condition(alg, v):
    """``[He(A X) + s I, X B; B' X, -t I]``: a typical LMI block."""
    A = np.array([[0.0, 1.0], [-2.0, -3.0]])
    B = np.array([[0.0], [1.0]])
    X = v['X']
    return alg.block([[alg.he(alg.mm(A, X)) + alg.scale(v['s'], np.eye(2)),
                       alg.mm(X, B)],
                      [alg.mm(B.T, X), alg.scale(v['t'], -np.eye(1))]])


def test_numpy_algebra_by_hand():
    X = np.array([[2.0, 0.5], [0.5, 1.0]])
    M = condition(NUMPY_ALGEBRA, {'X': X, 's': np.array([0.5]), 't': 4.0})
    # A X = [[0.5, 1], [-5.5, -4]]; He(A X) = [[1, -4.5], [-4.5, -8]].
    np.testing.assert_allclose(M, [[1.5, -4.5, 0.5],
                                   [-4.5, -7.5, 1.0],
                                   [0.5, 1.0, -4.0]])
    assert NUMPY_ALGEBRA.trace(X) == 3.0
    assert NUMPY_ALGEBRA.mm(np.eye(2), X, 2 * np.eye(2)).tolist() == \
        (2 * X).tolist()


def test_picos_expression_takes_the_numpy_value():
    X = picos.SymmetricVariable('X', 2)
    s, t = picos.RealVariable('s'), picos.RealVariable('t')
    expr = condition(PICOS_ALGEBRA, {'X': X, 's': s, 't': t})
    X.value = [[2.0, 0.5], [0.5, 1.0]]
    s.value, t.value = 0.5, 4.0
    want = condition(NUMPY_ALGEBRA, {'X': np.array(X.value), 's': 0.5,
                                     't': 4.0})
    np.testing.assert_allclose(np.array(expr.value), want, atol=1e-12)
    assert float(PICOS_ALGEBRA.trace(X).value) == 3.0
    # Constant products stay numpy arrays (nothing for the solver).
    assert isinstance(PICOS_ALGEBRA.mm(np.eye(2), np.ones((2, 1))),
                      np.ndarray)
    assert NUMPY_ALGEBRA.name == 'numpy' and PICOS_ALGEBRA.name == 'picos'
