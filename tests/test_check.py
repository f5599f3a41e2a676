"""The argument checks shared by fuzzyt2 (`fuzzyt2._check`): values come
back in the form the callers use, and each bad value is refused with the
argument's name and owner."""

import numpy as np
import pytest

from fuzzyt2._check import (finite_matrix, finite_scalar, integer,
                            unique_names, vector_length)


def test_matrices_come_back_as_float_arrays_of_their_dimension():
    assert finite_matrix(2, 'A').tolist() == [[2.0]]
    assert finite_matrix([1, 2], 'B').shape == (1, 2)
    assert finite_matrix(3, 'a', ndim=1).tolist() == [3.0]
    got = finite_matrix([[1, 2], [3, 4]], 'C', shape=(None, 2))
    assert got.dtype == float and got.tolist() == [[1.0, 2.0], [3.0, 4.0]]


@pytest.mark.parametrize("call, error, message", [
    (lambda: finite_matrix('x', 'A', "rule 'R1'"), TypeError,
     "rule 'R1': 'A' must be a numeric array"),
    (lambda: finite_matrix(np.ones((2, 2, 2)), 'A'), ValueError,
     r"'A' must be 2-D, got shape \(2, 2, 2\)"),
    (lambda: finite_matrix(np.ones((2, 3)), 'C', shape=(None, 2)),
     ValueError, r"'C' has shape \(2, 3\), expected \(\*, 2\)"),
    (lambda: finite_matrix(np.ones(3), 'a', shape=(2,), ndim=1),
     ValueError, r"'a' has shape \(3,\), expected \(2,\)"),
    (lambda: finite_matrix([[1.0, np.nan]], 'B', 'set s'), ValueError,
     "set s: 'B' contains NaN or Inf entries"),
])
def test_bad_matrices_are_named(call, error, message):
    with pytest.raises(error, match=message):
        call()


def test_scalars_and_integers():
    assert finite_scalar('2.5', 'x') == 2.5
    assert finite_scalar(0, 'x', nonnegative=True, unit_interval=True) == 0.0
    assert integer(3.0, 'n') == 3 and isinstance(integer(3.0, 'n'), int)
    assert integer(np.int64(4), 'n', minimum=4, maximum=4) == 4


@pytest.mark.parametrize("call, error, message", [
    (lambda: finite_scalar(None, 'mu', "rule 'R2'"), TypeError,
     "rule 'R2': 'mu' must be a real number, got None"),
    (lambda: finite_scalar(np.inf, 'mu'), ValueError, "'mu' must be finite"),
    (lambda: finite_scalar(0, 'w', positive=True), ValueError,
     "'w' must be positive, got 0.0"),
    (lambda: finite_scalar(-0.5, 'w', nonnegative=True), ValueError,
     "'w' must be nonnegative, got -0.5"),
    (lambda: finite_scalar(1.5, 'v', unit_interval=True), ValueError,
     r"'v' must lie in \[0, 1\], got 1.5"),
    (lambda: integer(True, 'n'), TypeError, "'n' must be an integer, got "
     "True"),
    (lambda: integer('2', 'n'), TypeError, "'n' must be an integer"),
    (lambda: integer(2.5, 'n'), ValueError, "'n' must be an integer, got "
     "2.5"),
    (lambda: integer(np.nan, 'n'), ValueError, "'n' must be an integer"),
    (lambda: integer(0, 'n', minimum=1), ValueError, "'n' must be >= 1, got "
     "0"),
    (lambda: integer(6, 'n', maximum=5), ValueError, "'n' must be <= 5, got "
     "6"),
])
def test_bad_scalars_are_named(call, error, message):
    with pytest.raises(error, match=message):
        call()


def test_names_must_be_unique():
    assert unique_names(('a', 'b'), 'states') == ['a', 'b']
    with pytest.raises(ValueError, match="'sensors': sensor 'h' is given "
                                         r"twice \(entries 1 and 3\)"):
        unique_names(['V', 'h', 'q', 'h'], 'sensors', what='sensor')


def test_vector_length_checks_the_last_axis_only():
    assert vector_length(np.ones((3, 4)), 4, 'x').shape == (3, 4)
    assert np.isnan(vector_length([1.0, None], 2, 'x')[1])
    with pytest.raises(ValueError, match=r"'x' must have 5 entries \(last "
                                         r"axis\), got shape \(4,\)"):
        vector_length(np.ones(4), 5, 'x')
    with pytest.raises(ValueError, match=r"got shape \(\)"):
        vector_length(1.0, 1, 'x')
    with pytest.raises(TypeError, match="'x' must be a numeric array"):
        vector_length(['a'], 1, 'x')
