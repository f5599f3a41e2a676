"""Checks of the design routines' numeric options, before any LMI is built.

A wrongly typed option (``decay_rate='fast'``) raises a `TypeError`, and a
value out of range a `ValueError`, whose message names the option; PICOS
solver limits (``timelimit``, ``max_iterations``) are checked here too, so
that a limit that cannot be met is not reported as an infeasible design.
"""

import numpy as np

from fuzzyt2._check import finite_scalar, integer

__all__ = []


def number(value, argname, positive=False, nonnegative=False):
    """`value` as a finite float; `TypeError`/`ValueError` naming it."""
    return finite_scalar(value, argname, positive=positive,
                         nonnegative=nonnegative)


def count(value, argname, minimum=None, maximum=None):
    """`value` as an int (``2.5`` and ``True`` refused)."""
    return integer(value, argname, minimum=minimum, maximum=maximum)


def solve_options(options):
    """Check the PICOS options of a solve; return them unchanged.

    ``timelimit`` must be a positive number of seconds, ``max_iterations``
    a positive integer and the tolerances positive numbers; ``None``
    means the solver's default.
    """
    for key in ('timelimit', 'rel_prim_fsb_tol', 'rel_dual_fsb_tol',
                'abs_ipm_opt_tol', 'rel_ipm_opt_tol'):
        val = options.get(key)
        if val is not None:
            val = finite_scalar(val, key) if not (
                isinstance(val, (int, float)) and np.isinf(val) and
                key == 'timelimit') else val
            if not val > 0:
                raise ValueError(f"'{key}' must be positive, got {val!r}")
    if options.get('max_iterations') is not None:
        integer(options['max_iterations'], 'max_iterations', minimum=1)
    return options
