"""The grade engine: a rule base's premises compiled once for fast grades.

Every block that runs an IT2 T-S model asks for its grades ``h_i(x)`` at
every evaluation, so `IT2TSSystem.grades` is on the hot path of every
simulation.  `GradeEngine` compiles the premises once: each distinct
(variable, set) pair becomes one step, evaluated once per call however
many rules share it, and a complement reuses its base set's grades
(``1 - upper, 1 - lower``) instead of evaluating the set again.  At one
state it works on Python floats, where a set offers a scalar form; at many
states (rows of X) on numpy columns.  Both give the type reduction of
`fuzzyt2.reduction` (weighted, eq. 9, Nie-Tan or BMM); with weights that
depend on the state, or when no rule fires, the engine hands over to the
system's general path, which evaluates them (or raises).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .reduction import Pair, bmm_grades
from .sets import Complement

__all__ = ['GradeEngine']


class GradeEngine:
    """Normalised grades of a rule base, from premises compiled once.

    `IT2TSSystem` builds one from its rules; its `IT2TSSystem.grades` uses
    `at_state` for one state and `at_rows` for rows of states.

    Parameters
    ----------
    premises : sequence of sequence of (variable, set)
        Per rule, its premise with each variable a state index or a
        function of the state (`IT2TSSystem.premises`).
    reduction : {'weighted', 'nie-tan', 'bmm'}
        Type reduction (see `it2ts`).
    weights : sequence of float or None
        The weights v_i of a weighted reduction when they are constant;
        None when they depend on the state.
    bmm_weight : float
        Weight m of a BMM reduction.
    general : callable
        ``general(x) -> (phi_low, phi_up)``, the system's general path
        (`IT2TSSystem.normalized`): used for state-dependent weights, and
        to raise its error when no rule fires.

    Attributes
    ----------
    takes_rows : bool
        Whether `at_rows` applies (a weighted reduction with constant
        weights, or Nie-Tan); otherwise rows go through `general`.

    Examples
    --------
    >>> sys = fuzzyt2.examples.paper_two_rule_system()
    >>> engine = fuzzyt2.GradeEngine(sys.premises, 'weighted', [0.5, 0.5],
    ...                              0.5, sys.normalized)
    >>> x = np.array([0.0, -0.3, 0.0, 0.0, 0.0])
    >>> bool(np.array_equal(engine.at_state(x), sys.grades(x)))
    True
    >>> engine.at_rows(np.stack([x, 2 * x])).shape
    (2, 2)
    """

    def __init__(self, premises: Sequence[Sequence[tuple[Any, Any]]],
                 reduction: str, weights: Sequence[float] | None,
                 bmm_weight: float,
                 general: Callable[[NDArray[np.float64]], Pair]) -> None:
        self.reduction = reduction
        self.bmm_weight = bmm_weight
        self._weights = None if weights is None else \
            [float(v) for v in weights]
        self._general = general
        self._steps, self._rules = self._compile(premises)
        self.takes_rows = reduction == 'nie-tan' or (
            reduction == 'weighted' and self._weights is not None)

    @staticmethod
    def _compile(premises):
        """Each distinct (variable, set) pair is one step ``(var, set,
        scalar, base)``, a complement pointing at its base set's step, and
        each rule lists the steps whose grades it multiplies."""
        steps, index = [], {}

        def step(var, fset):
            key = (var if isinstance(var, int) else id(var), id(fset))
            if key not in index:
                if isinstance(fset, Complement):
                    steps.append((None, None, None, step(var, fset.base)))
                else:
                    steps.append((var, fset, getattr(fset, '_scalar_grades',
                                                     None), None))
                index[key] = len(steps) - 1
            return index[key]
        rules = [[step(var, fset) for var, fset in premise]
                 for premise in premises]
        return steps, rules

    def _values(self, x, scalar):
        """(lower, upper) of every step at x: one state (`scalar`, on
        Python floats where a set allows) or rows of X."""
        vals = []
        for var, fset, fn, base in self._steps:
            if base is not None:
                lo, up = vals[base]
                vals.append((1.0 - up, 1.0 - lo))
                continue
            z = (x[var] if scalar else x[:, var]) if isinstance(var, int) \
                else var(x)
            if scalar and fn is not None:
                vals.append(fn(float(z)))
            elif scalar:
                lo, up = fset._grades(np.asarray(z, dtype=float))
                vals.append((float(lo), float(up)))
            else:
                vals.append(fset._grades(np.asarray(z, dtype=float)))
        return vals

    def at_state(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Grades at one state.

        Parameters
        ----------
        x : ndarray, shape (n,)
            Not checked (`IT2TSSystem.grades` checks).

        Returns
        -------
        h : ndarray, shape (r,)
        """
        vals = self._values(x, scalar=True)
        lows, ups = [], []
        for idx in self._rules:
            lo = up = 1.0
            for j in idx:
                a, b = vals[j]
                lo *= a
                up *= b
            lows.append(lo)
            ups.append(up)
        if self.reduction == 'bmm':
            return sum(bmm_grades(np.array(lows), np.array(ups),
                                  self.bmm_weight))
        if self.reduction == 'nie-tan':
            v = [0.5] * len(lows)
        elif self._weights is not None:
            v = self._weights
        else:
            return sum(self._general(x))
        h = [vk * lo + (1.0 - vk) * up for vk, lo, up in zip(v, lows, ups)]
        total = sum(h)
        if not total > 0:
            return sum(self._general(x))        # raises: no rule fires
        return np.array(h) / total

    def at_rows(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        """Grades at the rows of X (where `takes_rows`).

        Parameters
        ----------
        X : ndarray, shape (N, n)
            Not checked.

        Returns
        -------
        H : ndarray, shape (N, r)
        """
        if X.shape[0] == 1:
            return self.at_state(X[0])[None, :]
        v = [0.5] * len(self._rules) if self.reduction == 'nie-tan' \
            else self._weights
        vals = self._values(X, scalar=False)
        H = np.empty((X.shape[0], len(self._rules)))
        for k, (vk, idx) in enumerate(zip(v, self._rules)):
            lo = up = 1.0
            for j in idx:
                a, b = vals[j]
                lo = lo * a
                up = up * b
            # Weighted type reduction, eq. (9): v lo + (1 - v) up.
            H[:, k] = vk * lo + (1.0 - vk) * up
        total = H.sum(axis=1, keepdims=True)
        if not total.min() > 0:
            return sum(self._general(X))        # raises: no rule fires
        return H / total
