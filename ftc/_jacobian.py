"""A sparse finite-difference Jacobian for the implicit integrators.

A loop's state derivative is sparse in its states: a block's states move
its own derivative and those of the blocks that read it, nothing else.
Columns whose rows do not overlap share one evaluation (Curtis, Powell and
Reid's grouping), so the winged cone's 411 states cost about 20 right-hand
sides per Jacobian instead of 411.

The pattern is probed, not declared: one perturbation per state at two
base points, so that a term that vanishes at one point (a product of two
states that are both zero at the start) still shows.  An entry the probe
misses (a path that opens later, such as compensation by a decided set's
estimator) only makes the implicit method's Newton iteration take more
iterations: the step is accepted on its converged solution and its error
estimate, never on the Jacobian.  For the same reason one Jacobian serves
several pieces of a run (`reuse_once`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

#: Relative size of a finite-difference step (the square root of the
#: machine precision, scaled by the state's own size).
_STEP = np.sqrt(np.finfo(float).eps)


def group_columns(pattern: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Greedy grouping of the columns of a sparsity pattern: two columns
    share a group only if no row has an entry in both.

    Parameters
    ----------
    pattern : array of bool, shape (n, m)

    Returns
    -------
    numpy.ndarray of int, shape (m,)
        Group of each column, numbered from 0.

    Examples
    --------
    >>> S = np.array([[1, 0, 1], [0, 1, 1], [1, 0, 0]], dtype=bool)
    >>> group_columns(S).tolist()
    [0, 0, 1]
    """
    pattern = np.asarray(pattern, dtype=bool)
    groups = np.empty(pattern.shape[1], dtype=np.int64)
    taken: list[NDArray[np.bool_]] = []
    for j in range(pattern.shape[1]):
        col = pattern[:, j]
        for g, rows in enumerate(taken):
            if not np.any(rows & col):
                rows |= col
                groups[j] = g
                break
        else:
            taken.append(col.copy())
            groups[j] = len(taken) - 1
    return groups


class SparseJacobian:
    """Finite-difference Jacobian of ``fun(t, x)`` on a probed pattern.

    Parameters
    ----------
    fun : callable
        ``fun(t, x) -> dx``, the right-hand side.
    n : int
        Number of states.

    Examples
    --------
    >>> A = np.array([[-1.0, 2.0, 0.0], [0.0, -3.0, 0.0], [0.0, 0.0, -5.0]])
    >>> jac = SparseJacobian(lambda t, x: A @ x + x[0] ** 2, 3)
    >>> jac.probe(0.0, np.ones(3))
    >>> jac.groups.tolist()   # column 2 touches only row 2, beside column 1
    [0, 1, 1]
    >>> J = jac(0.0, np.ones(3)).toarray()   # d(x0**2)/dx0 = 2 in every row
    >>> bool(np.allclose(J, A + np.outer(np.ones(3), [2.0, 0.0, 0.0]),
    ...                  atol=1e-6))
    True
    """

    def __init__(self, fun: Callable[[float, NDArray], NDArray],
                 n: int) -> None:
        self.fun = fun
        self.pattern = np.eye(n, dtype=bool)
        self._regroup()
        self.evaluations = 0
        self._last = None
        self._reuse = False

    def _regroup(self):
        # The groups and the entries' coordinates depend on the pattern
        # only: computed once per probe, not per Jacobian.
        self.groups = group_columns(self.pattern)
        self._cols, self._rows = np.nonzero(self.pattern.T)
        self._ngroups = int(self.groups.max()) + 1

    def _steps(self, x):
        return _STEP * np.maximum(1.0, np.abs(x))

    def probe(self, t: float, x: NDArray) -> None:
        """Add the entries seen at (t, x) and at a nearby point to the
        pattern, and regroup the columns."""
        x = np.asarray(x, dtype=float)
        n = x.size
        # The second point moves every state by a few per cent of its size
        # (deterministic signs), so products of states at zero show.
        signs = np.where(np.arange(n) % 2, 1.0, -1.0)
        for base in (x, x + 0.03 * signs * np.maximum(1e-3, np.abs(x))):
            f0 = self.fun(t, base)
            h = self._steps(base)
            for j in range(n):
                xp = base.copy()
                xp[j] += h[j]
                self.pattern[:, j] |= self.fun(t, xp) != f0
            self.evaluations += n + 1
        self._regroup()

    def reuse_once(self) -> None:
        """Let the next call return the last Jacobian (a new piece of the
        same run starts from where the last one ended)."""
        self._reuse = self._last is not None

    def __call__(self, t: float, x: NDArray) -> sp.csc_matrix:
        if self._reuse:
            self._reuse = False
            return self._last
        x = np.asarray(x, dtype=float)
        f0 = self.fun(t, x)
        h = self._steps(x)
        # One difference per group; each entry reads its column's group.
        df = np.empty((self._ngroups, x.size))
        for g in range(self._ngroups):
            xp = x.copy()
            cols = self.groups == g
            xp[cols] += h[cols]
            df[g] = self.fun(t, xp) - f0
        self.evaluations += self._ngroups + 1
        vals = df[self.groups[self._cols], self._rows] / h[self._cols]
        self._last = sp.csc_matrix((vals, (self._rows, self._cols)),
                                   shape=(x.size, x.size))
        return self._last
