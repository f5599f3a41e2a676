"""Theorem 1 of the paper: the nominal fuzzy variable-structure controller.

Eq. (15) asks for ``P_c > 0``, ``G > 0`` and gains ``K_i`` with::

    [[He(T_i' P_c), -T_i' P_c], [-P_c T_i, G - 2 P_c]] < 0,
    T_i = (A_i + A_s) - (B_i + B_s) K_i,

which is bilinear in (K_i, P_c).  The congruence ``diag(X, X)`` with
``X = P_c^-1``, ``M_i = K_i X`` and ``Ghat = X G X`` turns it into the LMI
(departure D7, docs/departures.md)::

    [[Tx_i + Tx_i', -Tx_i'], [-Tx_i, Ghat - 2 X]] < 0,
    Tx_i = (A_i + A_s) X - (B_i + B_s) M_i,

solved here; ``K_i = M_i X^-1``, ``P_c = X^-1`` and ``G = P_c Ghat P_c``
are recovered and checked against the original (15) with numpy.  The
tracking error then obeys ``||e||^2 <= eta_1 / eps_i`` ultimately, with
``eta_1 = g_1^2 lambda_max(Gamma_1^-1 G^-1 Gamma_1^-1)`` (eq. 24) and
``eps_i = lambda_min(-Pi_i)`` (eq. 28), both reported.

The controller (13) acts on the output error ``e_yd = y - y_d``; as in the
paper's proof, y must measure the full state (C = I).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .lmi import LMIProblem
from .models import vertices
from .result import Check

from .models import Model
from .result import DesignResult

__all__ = ['nominal_controller']


def _pi_matrix(T, P, G):
    """The matrix of eq. (15)/(26) in the original variables."""
    return np.block([[T.T @ P + P @ T, -T.T @ P],
                     [-P @ T, G - 2 * P]])


def nominal_controller(model: Model, active: float = 1.0, g1: float = 0.0,
                       Gamma1: ArrayLike | None = None,
                       solver: str = 'clarabel',
                       **options: Any) -> DesignResult:
    """Gains K_i, P_c and G of the paper's Theorem 1 (eq. 15).

    Parameters
    ----------
    model : IT2TSSystem or sequence of local models
        The fuzzy model; ``active`` selects whether the variable-structure
        terms are included (the paper designs with ``A_i + A_s``).
    active : float, optional
        Variable-structure activation used in the design (default 1).
    g1 : float, optional
        Bound on ``||d g_i / dt||`` (Assumption 2), for eta_1.
    Gamma1 : array_like, optional
        Adaptation gain Gamma_1 of eq. (14) (identity by default).
    solver : str, optional
    **options
        Passed to `LMIProblem.solve`.

    Returns
    -------
    DesignResult
        ``gains``: ``K`` (list), ``Bplus`` (pseudo-inverses of
        ``B_i + B_s``, eq. 13); ``variables``: X, M_i, Ghat, ``P_c``, ``G``;
        ``info``: ``eta1``, ``eps`` (per rule) and ``bound`` (eta1/eps_i).
        The checks include eq. (15) in the original variables.

    Examples
    --------
    >>> sys = fuzzyt2.examples.paper_two_rule_system(structure='paper')
    >>> res = design.nominal_controller(sys, g1=0.05)
    >>> [K.shape for K in res.gains['K']]
    [(2, 5), (2, 5)]
    >>> [c.ok for c in res.checks if c.condition.startswith('eq. (15) orig')]
    [True, True]
    """
    v = vertices(model, active)
    r, n, m = v.nrules, v.nstates, v.ninputs
    g1 = float(g1)
    if not np.isfinite(g1) or g1 < 0:
        raise ValueError(f"'g1' must be a nonnegative number, got {g1}")
    Gamma1 = np.eye(n) if Gamma1 is None else \
        np.atleast_2d(np.asarray(Gamma1, dtype=float))
    if Gamma1.shape != (n, n) or np.any(np.linalg.eigvalsh(
            0.5 * (Gamma1 + Gamma1.T)) <= 0):
        raise ValueError(
            f"'Gamma1' must be a symmetric positive definite ({n}, {n}) "
            f"matrix")

    lp = LMIProblem("Theorem 1, eq. (15) (nominal controller)")
    lp.symmetric('X', n)
    lp.symmetric('Ghat', n)
    for i in range(r):
        lp.matrix(f"M{i}", (m, n))
    lp.positive('X >= I', lambda alg, x: x['X'] - np.eye(n), strict=False)
    lp.positive('Ghat > 0', lambda alg, x: x['Ghat'])
    for i in range(r):
        def cond(alg, x, i=i):
            T = alg.mm(v.A[i], x['X']) - alg.mm(v.B[i], x[f"M{i}"])
            return alg.block([[alg.he(T), -1.0 * T.T],
                              [-1.0 * T, x['Ghat'] - 2.0 * x['X']]])
        lp.negative('eq. (15) in X = P_c^-1', cond, rule=v.names[i])

    def recover(x):
        P = np.linalg.inv(x['X'])
        K = [x[f"M{i}"] @ P for i in range(r)]
        return {'K': K, 'Bplus': [np.linalg.pinv(b) for b in v.B]}, {}

    res = lp.solve(solver=solver, gains=recover, **options)
    P = np.linalg.inv(res.variables['X'])
    G = P @ res.variables['Ghat'] @ P
    res.variables.update(P_c=P, G=G)
    eps = []
    for i in range(r):
        T = v.A[i] - v.B[i] @ res.gains['K'][i]
        Pi = _pi_matrix(T, P, G)
        eig = np.linalg.eigvalsh(0.5 * (Pi + Pi.T))
        res.checks.append(Check("eq. (15) original variables", v.names[i],
                                float(eig[-1]), True, bool(eig[-1] < 0)))
        eps.append(float(-eig[-1]))
    Gi = np.linalg.inv(Gamma1)
    eta1 = g1 ** 2 * float(np.linalg.eigvalsh(Gi @ np.linalg.inv(G) @ Gi)
                           [-1])
    res.info.update(eta1=eta1, eps=eps,
                    bound=[eta1 / e for e in eps], Gamma1=Gamma1)
    return res.require_ok()
