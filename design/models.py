"""Vertex matrices of a fuzzy model, in the form the LMI routines need.

Every routine accepts an `fuzzyt2.IT2TSSystem`, a sequence of
`control.StateSpace` local models, or a sequence of ``(A, B)`` /
``(A, B, C)`` tuples, and works on the matrices of each rule.  With an
IT2 T-S system the variable-structure terms can be included
(``active=1``: ``A_i + A_s``, ``B_i + B_s``, the paper's design model
after the switch).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Union

from dataclasses import dataclass, field

import control as ct
import numpy as np
from numpy.typing import ArrayLike, NDArray

import fuzzyt2

#: What the designs accept as a model: a fuzzy system, or its rules' local
#: models as state-space systems or (A, B[, C]) tuples.
Model = Union[fuzzyt2.IT2TSSystem,
              Sequence[Union[ct.StateSpace, tuple[ArrayLike, ...]]]]

__all__ = ['Vertices', 'vertices']


@dataclass
class Vertices:
    """Rule matrices of a fuzzy model.

    Attributes
    ----------
    A, B, C : list of ndarray
        One matrix per rule (``C`` may be None when not given).
    names : list of str
        Rule names.
    lipschitz : ndarray
        Lipschitz constants mu_i of the rules' nonlinear terms (zeros when
        unknown).
    affine : bool
        Whether any rule has a nonzero affine term.
    output_labels : list of str
        Output names of the model (empty for plain matrices).
    maps : list of (ndarray, ndarray)
        Per rule, ``(E, G)`` of its nonlinear term ``g = E phi(G x)``
        (identities when the rule declares none); see `lipschitz_terms`.
    """
    A: list
    B: list
    C: list
    names: list
    lipschitz: np.ndarray
    affine: bool = False
    output_labels: list = field(default_factory=list)
    maps: list = field(default_factory=list)

    def lipschitz_terms(
            self, i: int, into: ArrayLike,
            arg: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(into E_i, G_i arg)``: rule i's Lipschitz structure in the
        coordinates of a condition.

        `into` maps the model's state equations into the condition's (for
        example ``T_o U`` or ``S_x^-1``); `arg` maps the condition's
        vector to the state error that g reads (``S_x`` or ``[I 0]
        T_o'``).  With them the block of `lipschitz_block` is
        ``kappa mu^2 (G arg)'(G arg)`` next to ``P into E``.

        Examples
        --------
        A term that enters the first equation and reads the second state,
        in states scaled by (100, 0.01): both factors shrink, where a plain
        bound would grow by max(s) / min(s) = 1e4.

        >>> g = lambda x, t: np.stack([np.sin(x[..., 1]),
        ...                            0 * x[..., 1]], axis=-1)
        >>> rule = fuzzyt2.Rule({}, -np.eye(2), np.ones((2, 1)), np.eye(2),
        ...                     g=g, lipschitz=1.0, lipschitz_map=(
        ...                         [[1.0], [0.0]], [[0.0, 1.0]]))
        >>> v = design.vertices(fuzzyt2.it2ts([rule]))
        >>> s = np.array([100.0, 0.01])
        >>> E, G = v.lipschitz_terms(0, np.diag(1 / s), np.diag(s))
        >>> E.ravel().tolist(), G.ravel().tolist()
        ([0.01, 0.0], [0.0, 0.01])
        """
        E, G = self.maps[i] if self.maps else (None, None)
        n = self.nstates
        E = np.eye(n) if E is None else E
        G = np.eye(n) if G is None else G
        return np.asarray(into) @ E, G @ np.asarray(arg)

    @property
    def nrules(self) -> int:
        return len(self.A)

    @property
    def nstates(self) -> int:
        return self.A[0].shape[0]

    @property
    def ninputs(self) -> int:
        return self.B[0].shape[1]

    @property
    def noutputs(self) -> int | None:
        return None if self.C[0] is None else self.C[0].shape[0]


def _finite(mat, label):
    arr = np.atleast_2d(np.array(mat, dtype=float))
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{label} contains NaN or Inf entries")
    return arr


def vertices(model: Model, active: float = 0.0,
             lipschitz: float | Sequence[float] | None = None) -> Vertices:
    """Extract and check the rule matrices of `model`.

    Parameters
    ----------
    model : IT2TSSystem, sequence of StateSpace or of (A, B[, C]) tuples
    active : float, optional
        Variable-structure activation included in A_i, B_i (IT2TSSystem
        only).
    lipschitz : float or sequence, optional
        Lipschitz constants overriding the model's.

    Returns
    -------
    Vertices

    Examples
    --------
    >>> sys = fuzzyt2.examples.paper_two_rule_system(structure='paper')
    >>> v = design.vertices(sys, active=1.0)
    >>> v.nrules, v.nstates, v.ninputs, bool(np.allclose(
    ...     v.A[0], sys.rules[0].A + np.eye(5)))
    (2, 5, 2, True)
    """
    if isinstance(model, fuzzyt2.IT2TSSystem):
        A, B, C = [], [], []
        for rule in model.rules:
            a, b = rule.A, rule.B
            if model.structure is not None and active:
                a = a + active * model.structure.A_s
                b = b + active * model.structure.B_for(rule.ninputs)
            A.append(a), B.append(b), C.append(rule.C)
        names = [r.name for r in model.rules]
        mus = model.lipschitz.copy()
        maps = [r.lipschitz_map or (None, None) for r in model.rules]
        affine = any(np.any(r.a) for r in model.rules)
        labels = list(model.output_labels)
    else:
        try:
            items = list(model)
        except TypeError as exc:
            raise TypeError(
                "'model' must be an IT2TSSystem or a sequence of local "
                "models") from exc
        if not items:
            raise ValueError("'model' has no rules")
        A, B, C, names = [], [], [], []
        for k, item in enumerate(items):
            if isinstance(item, ct.StateSpace):
                a, b, c = item.A, item.B, item.C
            else:
                try:
                    a, b, *rest = item
                except (TypeError, ValueError) as exc:
                    raise TypeError(
                        f"'model'[{k}] must be a StateSpace or an (A, B[, C]) "
                        f"tuple") from exc
                c = rest[0] if rest else None
            A.append(_finite(a, f"rule {k + 1}: 'A'"))
            B.append(_finite(b, f"rule {k + 1}: 'B'"))
            C.append(None if c is None else _finite(c, f"rule {k + 1}: 'C'"))
            names.append(f"R{k + 1}")
        mus = np.zeros(len(A))
        maps = [(None, None)] * len(A)
        affine = False
        labels = []
    n = A[0].shape[0]
    for name, a, b, c in zip(names, A, B, C):
        if a.shape != (n, n):
            raise ct.ControlDimension(
                f"rule '{name}': 'A' has shape {a.shape}, expected ({n}, {n})")
        if b.shape[0] != n or b.shape[1] != B[0].shape[1]:
            raise ct.ControlDimension(
                f"rule '{name}': 'B' has shape {b.shape}, expected "
                f"({n}, {B[0].shape[1]})")
        if (c is None) != (C[0] is None) or (
                c is not None and c.shape != C[0].shape):
            raise ct.ControlDimension(
                f"rule '{name}': 'C' does not match the first rule's")
    if lipschitz is not None:
        mus = np.broadcast_to(np.asarray(lipschitz, dtype=float),
                              (len(A),)).copy()
        if np.any(mus < 0) or not np.all(np.isfinite(mus)):
            raise ValueError("'lipschitz' must be finite and nonnegative")
    return Vertices(A, B, C, names, mus, affine, labels, maps)
