"""IT2 Takagi-Sugeno rules: premise sets and a local affine model.

A rule reads::

    IF z_1 is F_1 AND ... AND z_k is F_k
    THEN dx/dt = A x + B u + a + g(x, t),   y = C x + D u + c

where the z_j are premise variables (states by name or index, or
functions of the state), the F_j are IT2 sets and g is an optional
nonlinear term with a declared Lipschitz constant.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._check import finite_matrix, finite_scalar
from .sets import IT2Set

#: A premise variable: a state name, a state index or a function of the
#: states.
PremiseVariable = Union[str, int,
                        Callable[[NDArray[np.float64]], NDArray[np.float64]]]
#: The premise of a rule.
Premise = Union[Mapping[PremiseVariable, IT2Set],
                Sequence[tuple[PremiseVariable, IT2Set]]]
#: A rule's nonlinear term g(x, t).
NonlinearTerm = Callable[[NDArray[np.float64], float], ArrayLike]

__all__ = ['Rule']


class Rule:
    """One rule of an IT2 T-S model.

    Parameters
    ----------
    premise : dict or sequence of (variable, IT2Set)
        Premise variables and their sets.  A variable is a state name, a
        state index, or a callable ``z(x)`` that maps states of shape
        ``(..., n)`` to premise values of shape ``(...)``.  An empty
        premise fires with grade 1.
    A, B, C : array_like
        Local model matrices, shapes (n, n), (n, m), (p, n).
    D : array_like, optional
        Feedthrough (p, m), zero by default.
    a : array_like, optional
        Affine state term (n,), zero by default; nonzero where the local
        model was linearised away from an equilibrium.
    c : array_like, optional
        Affine output term (p,), zero by default.
    g : callable, optional
        Nonlinear term ``g(x, t) -> (n,)`` added to the local dynamics.
        Banks of observers call it once on a stack of states, shape
        ``(k, n)``: a term written on the last axis (``x[..., j]``)
        returns ``(k, n)`` and is evaluated in one call; for any other
        shape the blocks call it once per state.
    lipschitz : float, optional
        Lipschitz constant mu of `g` in x (eq. 11 of the paper); used by
        observer designs.  Zero when `g` is None, required otherwise.
    lipschitz_map : (E, G), optional
        Structure of `g`: ``g(x, t) = E phi(G x, t)`` with
        ``||phi(a) - phi(b)|| <= mu ||a - b||``, E of shape (n, k_out) and
        G of shape (k_in, n).  A term that enters one equation and reads
        one state is then bounded in any units, where the plain
        ``||g(x) - g(y)|| <= mu ||x - y||`` (E = G = I, the default) mixes
        m/s with rad.  The designs use it in their S-procedure block.
    name : str, optional
        Rule name used in messages, state-space names and reports.

    Examples
    --------
    >>> near = fuzzyt2.GaussianUncertainStd(0.0, 0.3, 0.5)
    >>> rule = fuzzyt2.Rule({'x[0]': near}, A=[[-1.0]], B=[[1.0]],
    ...                     C=[[1.0]], name='R1')
    >>> rule.nstates, rule.ninputs, rule.noutputs
    (1, 1, 1)
    """

    def __init__(self, premise: Premise, A: ArrayLike, B: ArrayLike,
                 C: ArrayLike, D: ArrayLike | None = None,
                 a: ArrayLike | None = None, c: ArrayLike | None = None,
                 g: NonlinearTerm | None = None,
                 lipschitz: float | None = None,
                 lipschitz_map: tuple[ArrayLike, ArrayLike] | None = None,
                 name: str | None = None) -> None:
        self.name = 'rule' if name is None else str(name)
        # Whether the name was given (an unnamed rule may be renamed by
        # its system, on a copy; given names must be unique there).
        self._named = name is not None
        owner = f"rule '{self.name}'"
        self.premise = self._premise(premise, owner)
        self.A = finite_matrix(A, 'A', owner)
        n = self.A.shape[0]
        if self.A.shape != (n, n):
            raise ValueError(
                f"{owner}: 'A' must be square, got shape {self.A.shape}")
        self.B = finite_matrix(B, 'B', owner, shape=(n, None))
        self.C = finite_matrix(C, 'C', owner, shape=(None, n))
        m, p = self.B.shape[1], self.C.shape[0]
        self.D = np.zeros((p, m)) if D is None else \
            finite_matrix(D, 'D', owner, shape=(p, m))
        self.a = np.zeros(n) if a is None else \
            finite_matrix(a, 'a', owner, shape=(n,), ndim=1)
        self.c = np.zeros(p) if c is None else \
            finite_matrix(c, 'c', owner, shape=(p,), ndim=1)
        if g is not None and not callable(g):
            raise TypeError(f"{owner}: 'g' must be callable g(x, t)")
        self.g = g
        if g is None:
            self.lipschitz = 0.0 if lipschitz is None else finite_scalar(
                lipschitz, 'lipschitz', owner, nonnegative=True)
        elif lipschitz is None:
            raise ValueError(
                f"{owner}: 'lipschitz' must be declared when 'g' is given")
        else:
            self.lipschitz = finite_scalar(
                lipschitz, 'lipschitz', owner, nonnegative=True)
        self.lipschitz_map = self._map(lipschitz_map, n, g, owner)

    @staticmethod
    def _map(spec, n, g, owner):
        if spec is None:
            return None
        if g is None:
            raise ValueError(f"{owner}: 'lipschitz_map' describes 'g', "
                             f"which is not given")
        try:
            E, G = spec
        except (TypeError, ValueError) as exc:
            raise TypeError(f"{owner}: 'lipschitz_map' must be a pair "
                            f"(E, G)") from exc
        E = finite_matrix(E, 'lipschitz_map E', owner, shape=(n, None))
        G = finite_matrix(G, 'lipschitz_map G', owner, shape=(None, n))
        return E, G

    @staticmethod
    def _premise(premise, owner):
        items = list(premise.items()) if isinstance(premise, dict) \
            else list(premise)
        out = []
        for item in items:
            try:
                var, fset = item
            except (TypeError, ValueError) as exc:
                raise TypeError(
                    f"{owner}: 'premise' entries must be (variable, set) "
                    f"pairs") from exc
            if not isinstance(fset, IT2Set):
                raise TypeError(
                    f"{owner}: premise set for {var!r} must be an IT2Set, "
                    f"got {type(fset).__name__}")
            if not (isinstance(var, (str, int, np.integer)) or callable(var)):
                raise TypeError(
                    f"{owner}: premise variable {var!r} must be a state "
                    f"name, a state index or a callable z(x)")
            out.append((var, fset))
        return out

    @property
    def nstates(self) -> int:
        """Number of states of the local model."""
        return self.A.shape[0]

    @property
    def ninputs(self) -> int:
        """Number of inputs of the local model."""
        return self.B.shape[1]

    @property
    def noutputs(self) -> int:
        """Number of outputs of the local model."""
        return self.C.shape[0]

    def __repr__(self):
        names = ', '.join(f"{v if not callable(v) else 'z(x)'} is {s.name}"
                          for v, s in self.premise)
        return (f"<Rule {self.name!r}: IF {names or 'always'} THEN "
                f"({self.nstates} states, {self.ninputs} inputs, "
                f"{self.noutputs} outputs)>")
