"""Classic T-S designs: quadratic stability and PDC state feedback.

Parallel distributed compensation (PDC) feeds back ``u = -sum_j h_j K_j x``
with the model's own grades, so the closed loop is
``dx/dt = sum_i sum_j h_i h_j (A_i - B_i K_j) x``.  With ``X = P^-1`` and
``M_j = K_j X`` the Tanaka-Wang conditions are LMIs in ``(X, M_j)``::

    G_ij = He(A_i X - B_i M_j) + 2 alpha X        (He(Z) = Z + Z')

* basic (Wang, Tanaka and Griffin 1996): ``G_ii < 0`` and
  ``G_ij + G_ji <= 0`` for ``i < j``;
* relaxed (Tanaka, Ikeda and Wang 1998), with Y >= 0 common and s the
  largest number of rules that fire together: ``G_ii + (s - 1) Y < 0`` and
  ``(G_ij + G_ji) / 2 - Y <= 0``;

alpha > 0 asks for a decay rate: ``V = x'Px`` falls at least as
``exp(-2 alpha t)``.  Because the conditions are homogeneous in (X, M, Y),
``X >= I`` fixes the scale without loss.  The rule-wise conditions hold
for every grade function, so they never use the membership functions
(departure D5, docs/departures.md); `design.mfd` adds conditions that do.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import itertools
import warnings

import numpy as np
from numpy.typing import ArrayLike

from ._options import number
from .lmi import LMIProblem
from .models import vertices
from .result import Check

from .models import Model
from .result import DesignResult

__all__ = ['quadratic_stability', 'pdc', 'pdc_hinf']

_METHODS = ('basic', 'relaxed')


def _nonneg(value, argname):
    val = number(value, argname)
    if val < 0:
        raise ValueError(f"'{argname}' must be a nonnegative number, got "
                         f"{value!r}")
    return val


def _gains_list(gains, v, argname='gains'):
    K = [np.atleast_2d(np.asarray(k, dtype=float)) for k in gains]
    if len(K) != v.nrules:
        raise ValueError(
            f"'{argname}' has {len(K)} gains, the model has {v.nrules} rules")
    for name, k in zip(v.names, K):
        if k.shape != (v.ninputs, v.nstates):
            raise ValueError(
                f"'{argname}': gain of rule '{name}' has shape {k.shape}, "
                f"expected ({v.ninputs}, {v.nstates})")
    return K


def quadratic_stability(model: Model, gains: Sequence[ArrayLike] | None = None,
                        active: float = 0.0, discrete: bool = False,
                        solver: str = 'clarabel',
                        **options: Any) -> DesignResult:
    """Common quadratic Lyapunov function of a fuzzy system.

    Open loop (``gains=None``): find ``P > 0`` with ``A_i'P + P A_i < 0``
    for every rule (``A_i'P A_i - P < 0`` when `discrete`).  Closed loop
    under PDC gains: the basic conditions on ``A_i - B_i K_j``.

    Parameters
    ----------
    model : IT2TSSystem or sequence of local models
    gains : sequence of array_like, optional
        PDC gains K_i (``u = -sum h_i K_i x``).
    active : float, optional
        Variable-structure activation included in the model.
    discrete : bool, optional
        Discrete-time conditions (open loop only).
    solver : str, optional
    **options
        Passed to `LMIProblem.solve`.

    Returns
    -------
    DesignResult
        ``variables['P']``.

    Raises
    ------
    InfeasibleDesignError
        When no common P exists (or none is found).

    Examples
    --------
    The textbook discrete-time pair: each A_i is stable, but A_1 A_2 is
    not, so no common P exists.

    >>> A1 = [[1.0, -0.5], [1.0, 0.0]]
    >>> A2 = [[-1.0, -0.5], [1.0, 0.0]]
    >>> B = [[0.0], [0.0]]
    >>> design.quadratic_stability([(A1, B), (A2, B)], discrete=True)
    Traceback (most recent call last):
    ...
    design.result.InfeasibleDesignError: quadratic stability (discrete \
time) is infeasible...
    """
    v = vertices(model, active)
    n = v.nstates
    if discrete and gains is not None:
        raise ValueError("'discrete' supports open-loop analysis only")
    closed = None if gains is None else _gains_list(gains, v)
    title = "quadratic stability" + (" (discrete time)" if discrete else "")
    lp = LMIProblem(title)
    lp.symmetric('P', n)
    lp.positive('P >= I', lambda alg, x: x['P'] - np.eye(n), strict=False)
    if closed is None:
        for name, A in zip(v.names, v.A):
            if discrete:
                lp.negative("A'PA - P < 0", lambda alg, x, A=A: alg.mm(
                    A.T, x['P'], A) - x['P'], rule=name)
            else:
                lp.negative("A'P + PA < 0", lambda alg, x, A=A: alg.he(
                    alg.mm(A.T, x['P'])), rule=name)
    else:
        G = {(i, j): v.A[i] - v.B[i] @ closed[j]
             for i in range(v.nrules) for j in range(v.nrules)}
        for i in range(v.nrules):
            lp.negative("G_ii'P + P G_ii < 0", lambda alg, x, g=G[i, i]:
                        alg.he(alg.mm(g.T, x['P'])), rule=v.names[i])
        for i, j in itertools.combinations(range(v.nrules), 2):
            g = G[i, j] + G[j, i]
            lp.negative("(G_ij + G_ji)'P + P(G_ij + G_ji) <= 0",
                        lambda alg, x, g=g: alg.he(alg.mm(g.T, x['P'])),
                        rule=f"{v.names[i]},{v.names[j]}", strict=False)
    return lp.solve(solver=solver, **options)


def _g(alg, x, A, B, j, alpha):
    """He(A X - B M_j) + 2 alpha X."""
    body = alg.he(alg.mm(A, x['X']) - alg.mm(B, x[f"M{j}"]))
    return body + 2 * alpha * x['X'] if alpha else body


def pdc(model: Model, method: str = 'basic', decay_rate: float = 0.0,
        overlap: int | None = None, active: float = 0.0,
        solver: str = 'clarabel', **options: Any) -> DesignResult:
    """PDC state-feedback gains by the Tanaka-Wang LMI conditions.

    Parameters
    ----------
    model : IT2TSSystem or sequence of local models
    method : {'basic', 'relaxed'}, optional
        Conditions of Wang-Tanaka-Griffin (1996) or the relaxed ones of
        Tanaka-Ikeda-Wang (1998).
    decay_rate : float, optional
        alpha >= 0: ``V(x(t)) <= exp(-2 alpha t) V(x(0))``.
    overlap : int, optional
        s, the largest number of rules that fire at the same time
        (relaxed conditions); all rules by default.
    active : float, optional
        Variable-structure activation included in the model.
    solver : str, optional
        ``'clarabel'`` (default) or another PICOS solver name.
    **options
        Passed to `LMIProblem.solve` (``strict_margin``, ``timelimit`` ...).

    Returns
    -------
    DesignResult
        ``gains['K']``: list of K_i with ``u = -sum_i h_i K_i x``;
        ``variables``: X, M_i (and Y), plus ``P = X^-1``.  The checks also
        contain the closed-loop conditions in the original coordinates,
        ``(A_i - B_i K_j)'P + P(A_i - B_i K_j)``, evaluated with the
        recovered gains.

    Raises
    ------
    InfeasibleDesignError
    ValueError
        Unknown method, negative decay rate, or overlap out of range.

    Examples
    --------
    The textbook example (Tanaka and Wang, section 3.2) with a = 2.5,
    b = 25:

    >>> A1 = [[2.0, -10.0], [1.0, 0.0]]
    >>> A2 = [[2.5, -10.0], [1.0, 0.0]]
    >>> res = design.pdc([(A1, [[1.0], [0.0]]), (A2, [[25.0], [0.0]])],
    ...                  method='relaxed')
    >>> len(res.gains['K']), bool(res.margin < 0)
    (2, True)
    """
    if method not in _METHODS:
        raise ValueError(f"'method' must be one of {_METHODS}, got "
                         f"{method!r}")
    alpha = _nonneg(decay_rate, 'decay_rate')
    v = vertices(model, active)
    r, n, m = v.nrules, v.nstates, v.ninputs
    s = r if overlap is None else int(overlap)
    if method == 'relaxed' and not 1 <= s <= r:
        raise ValueError(f"'overlap' must lie in [1, {r}], got {overlap}")
    if v.affine:
        warnings.warn("the model has affine terms a_i; PDC conditions "
                      "stabilise the origin of the linear part only",
                      UserWarning, stacklevel=2)
    title = f"PDC ({method} conditions" + (
        f", decay rate {alpha:g})" if alpha else ")")
    lp = LMIProblem(title)
    lp.symmetric('X', n)
    for j in range(r):
        lp.matrix(f"M{j}", (m, n))
    lp.positive('X >= I', lambda alg, x: x['X'] - np.eye(n), strict=False)
    relaxed = method == 'relaxed' and r > 1
    if relaxed:
        lp.symmetric('Y', n)
        lp.positive('Y >= 0', lambda alg, x: x['Y'], strict=False)
    for i in range(r):
        def diag(alg, x, i=i):
            g = _g(alg, x, v.A[i], v.B[i], i, alpha)
            return g + (s - 1) * x['Y'] if relaxed else g
        lp.negative('G_ii + (s-1)Y < 0' if relaxed else 'G_ii < 0', diag,
                    rule=v.names[i])
    for i, j in itertools.combinations(range(r), 2):
        def pair(alg, x, i=i, j=j):
            g = _g(alg, x, v.A[i], v.B[i], j, alpha) + \
                _g(alg, x, v.A[j], v.B[j], i, alpha)
            return 0.5 * g - x['Y'] if relaxed else g
        lp.negative('(G_ij + G_ji)/2 - Y <= 0' if relaxed
                    else 'G_ij + G_ji <= 0', pair,
                    rule=f"{v.names[i]},{v.names[j]}", strict=False)

    def recover(x):
        P = np.linalg.inv(x['X'])
        K = [x[f"M{j}"] @ P for j in range(r)]
        return {'K': K}, {'P': P, 'decay_rate': alpha, 'overlap': s}

    res = lp.solve(solver=solver, gains=recover, info={'method': method},
                   **options)
    res.variables['P'] = res.info.pop('P')
    res.checks += _closed_loop_checks(v, res.gains['K'], res.variables['P'],
                                      alpha)
    return res.require_ok()


def _closed_loop_checks(v, K, P, alpha):
    """The conditions in the original coordinates, with recovered gains."""
    checks = []
    for i in range(v.nrules):
        g = v.A[i] - v.B[i] @ K[i] + alpha * np.eye(v.nstates)
        m = g.T @ P + P @ g
        margin = float(np.linalg.eigvalsh(0.5 * (m + m.T))[-1])
        checks.append(Check("closed loop (A_i - B_i K_i)'P + P(.) < 0",
                            v.names[i], margin, True, margin < 0))
    return checks


def pdc_hinf(model: Model, Bw: ArrayLike, Cz: ArrayLike,
             Dz: ArrayLike | None = None, active: float = 0.0,
             solver: str = 'clarabel', **options: Any) -> DesignResult:
    """PDC gains minimising the L2 gain gamma from w to z.

    For ``dx/dt = sum h_i (A_i x + B_i u + Bw w)`` and ``z = Cz x + Dz u``,
    the bounded real lemma with ``X = P^-1``, ``M_j = K_j X`` gives::

        Phi_ij = [[He(A_i X - B_i M_j), Bw, (Cz X - Dz M_j)'],
                  [Bw',                 -gamma I, 0         ],
                  [Cz X - Dz M_j,       0,       -gamma I   ]]

    with ``Phi_ii < 0`` and ``Phi_ij + Phi_ji <= 0`` (i < j);
    ``||z||_2 < gamma ||w||_2`` from zero initial state.

    Parameters
    ----------
    model : IT2TSSystem or sequence of local models
    Bw : array_like, shape (n, q)
    Cz : array_like, shape (p_z, n)
    Dz : array_like, shape (p_z, m), optional
    active, solver, **options
        As in `pdc`.

    Returns
    -------
    DesignResult
        ``gains['K']`` and ``info['gamma']``.

    Examples
    --------
    >>> A = [[0.0, 1.0], [-1.0, -0.2]]
    >>> B = [[0.0], [1.0]]
    >>> res = design.pdc_hinf([(A, B)], Bw=[[0.0], [1.0]],
    ...                       Cz=[[1.0, 0.0]], Dz=[[0.1]])
    >>> bool(0 < res.info['gamma'] < 1)
    True
    """
    v = vertices(model, active)
    r, n, m = v.nrules, v.nstates, v.ninputs
    Bw = np.atleast_2d(np.asarray(Bw, dtype=float))
    Cz = np.atleast_2d(np.asarray(Cz, dtype=float))
    if Bw.shape[0] != n:
        raise ValueError(f"'Bw' has {Bw.shape[0]} rows, the model has {n} "
                         f"states")
    if Cz.shape[1] != n:
        raise ValueError(f"'Cz' has {Cz.shape[1]} columns, the model has "
                         f"{n} states")
    pz, q = Cz.shape[0], Bw.shape[1]
    Dz = np.zeros((pz, m)) if Dz is None else \
        np.atleast_2d(np.asarray(Dz, dtype=float))
    if Dz.shape != (pz, m):
        raise ValueError(f"'Dz' has shape {Dz.shape}, expected ({pz}, {m})")
    for arr, label in ((Bw, 'Bw'), (Cz, 'Cz'), (Dz, 'Dz')):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"'{label}' contains NaN or Inf entries")

    lp = LMIProblem("PDC H-infinity (bounded real lemma)")
    lp.symmetric('X', n)
    lp.scalar('gamma')
    for j in range(r):
        lp.matrix(f"M{j}", (m, n))
    lp.positive('X > 0', lambda alg, x: x['X'])

    def phi(alg, x, i, j):
        g = alg.he(alg.mm(v.A[i], x['X']) - alg.mm(v.B[i], x[f"M{j}"]))
        z = alg.mm(Cz, x['X']) - alg.mm(Dz, x[f"M{j}"])
        gam = x['gamma']
        return alg.block([
            [g, Bw, z.T],
            [Bw.T, alg.scale(-gam, np.eye(q)), np.zeros((q, pz))],
            [z, np.zeros((pz, q)), alg.scale(-gam, np.eye(pz))]])

    for i in range(r):
        lp.negative('Phi_ii < 0', lambda alg, x, i=i: phi(alg, x, i, i),
                    rule=v.names[i])
    for i, j in itertools.combinations(range(r), 2):
        lp.negative('Phi_ij + Phi_ji <= 0',
                    lambda alg, x, i=i, j=j: phi(alg, x, i, j) +
                    phi(alg, x, j, i),
                    rule=f"{v.names[i]},{v.names[j]}", strict=False)
    lp.minimize(lambda alg, x: x['gamma'])

    def recover(x):
        P = np.linalg.inv(x['X'])
        return {'K': [x[f"M{j}"] @ P for j in range(r)]}, \
            {'gamma': float(x['gamma'])}

    res = lp.solve(solver=solver, gains=recover, **options)
    res.variables['P'] = np.linalg.inv(res.variables['X'])
    res.checks += _closed_loop_checks(v, res.gains['K'], res.variables['P'],
                                      0.0)
    return res.require_ok()
