"""The design routines' option checks (`design._options`): numbers and
counts accepted as they are meant, and every bad value refused with its
name before any LMI is built."""

import numpy as np
import pytest

from design._options import count, number, solve_options


def test_numbers_and_counts():
    assert number(2, 'decay') == 2.0 and isinstance(number(2, 'x'), float)
    assert number(0.0, 'margin', nonnegative=True) == 0.0
    assert count(3, 'faults') == 3 and count(2.0, 'faults') == 2
    assert count(5, 'cells', minimum=1, maximum=5) == 5


@pytest.mark.parametrize("call, error, message", [
    (lambda: number('fast', 'decay'), TypeError,
     "'decay' must be a real number, got 'fast'"),
    (lambda: number(np.nan, 'decay'), ValueError, "'decay' must be finite"),
    (lambda: number(0.0, 'decay', positive=True), ValueError,
     "'decay' must be positive, got 0.0"),
    (lambda: number(-1, 'g1', nonnegative=True), ValueError,
     "'g1' must be nonnegative, got -1.0"),
    (lambda: count(2.5, 'faults'), ValueError,
     "'faults' must be an integer, got 2.5"),
    (lambda: count(True, 'faults'), TypeError,
     "'faults' must be an integer, got True"),
    (lambda: count('2', 'faults'), TypeError, "'faults' must be an integer"),
    (lambda: count(0, 'cells', minimum=1), ValueError,
     "'cells' must be >= 1, got 0"),
    (lambda: count(9, 'cells', maximum=8), ValueError,
     "'cells' must be <= 8, got 9"),
])
def test_bad_numbers_and_counts_are_named(call, error, message):
    with pytest.raises(error, match=message):
        call()


def test_solver_limits():
    opts = {'timelimit': 10, 'max_iterations': 50, 'rel_ipm_opt_tol': 1e-8}
    assert solve_options(opts) is opts
    assert solve_options({'timelimit': np.inf, 'max_iterations': None})
    with pytest.raises(ValueError, match="'timelimit' must be positive"):
        solve_options({'timelimit': 0})
    with pytest.raises(ValueError, match="'rel_prim_fsb_tol' must be "
                                         "positive"):
        solve_options({'rel_prim_fsb_tol': -1e-9})
    with pytest.raises(ValueError, match="'max_iterations' must be >= 1"):
        solve_options({'max_iterations': 0})
    with pytest.raises(TypeError, match="'abs_ipm_opt_tol' must be a real"):
        solve_options({'abs_ipm_opt_tol': 'tight'})
