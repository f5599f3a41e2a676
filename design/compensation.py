"""Fault compensation: eqs. (99), (102) and the bound (104) on h.

Under the FTC law (92)-(94) the tracking error ``e_yd`` and the augmented
estimation error ``e_au`` interact; the paper's Lyapunov function
``V_f = e_yd' P_f1 e_yd + h e_au' P_f2 e_au`` (eq. 97) decreases when

* (99), for each rule: ``[[He(P_f2 (M_i + M_s)) + kappa mu_i^2 I,
  P_f2 U], [*, -kappa I]] < 0`` (consistent form, U for U*), which gives
  ``dV_f2 <= -h delta_i ||e_au||^2`` (eq. 100);
* (102), for each rule and every admissible dhat:
  ``He(P_f1 (A_i + A_s - (B_i + B_s)(K_i + Gamma_3 dhat Gamma_4))) <=
  -varsigma_i I``; the condition is affine in dhat, so it is imposed at
  ``dhat = -d0`` and ``dhat = +d0``;
* (104): ``h >= 4 (mu_i ||P_f1 Xi U|| + ||P_f1 Xi (M_i + M_s)||)^2 /
  (varsigma_i delta_i)``, with ``Xi = F_au [0 I]`` picking the
  output-perturbation part of e_au (the paper's ``[0 I_5]``).

With an estimator designed on the observable part (Theorem 3 with
unobservable marginal modes), (99) and (104) are posed on that part
``e_o = T_o e_au``: the unobservable error stays at rest.

With an estimator of Theorem 3's coupled form (departure D32), whose
``e_au`` is stable only together with the disturbance error, (99) and
(104) are posed on ``[e_au; z]``, ``z = e_d + Gamma_2 C_au e_au``, with
the law's error matrix ``[[M - U D Gamma_2 C_au, U D], [-Gamma_2 C_au,
0]]``.  Both are solved in the coordinates the estimator was solved in
(``estimator.info['scaling']``).

``h`` always exists once (99) and (102) hold; its value measures how much
the estimator must dominate the tracking loop.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import scipy.linalg as la
from numpy.typing import ArrayLike

from .lmi import LMIProblem, lipschitz_block
from .models import vertices
from .result import Check, DesignResult

from .models import Model

__all__ = ['ftc_conditions']


def ftc_conditions(model: Model, nominal: DesignResult,
                   estimator: DesignResult, Gamma3: ArrayLike | None = None,
                   Gamma4: ArrayLike | None = None, d0: float = 0.0,
                   lipschitz: float | Sequence[float] | None = None,
                   active: float = 1.0, state_scale: ArrayLike | None = None,
                   solver: str = 'clarabel', **options: Any) -> DesignResult:
    """Check and size the FTC loop: eqs. (99), (102) and (104).

    Parameters
    ----------
    model : IT2TSSystem or sequence of local models
    nominal : DesignResult
        Result of `nominal_controller` (gains K_i).
    estimator : DesignResult
        Result of `augmented_observer` (M_i, M_s, U, C_au).
    Gamma3, Gamma4 : array_like, optional
        Disturbance-dependent gain ``Gamma_3 dhat Gamma_4`` of eq. (92),
        shapes (m, q) and (q, n); zero by default.
    d0 : float, optional
        Bound on ``|dhat|`` over which (102) must hold.
    lipschitz : float or sequence, optional
    active : float, optional
        Structure activation of the tracking model (eq. 102).
    state_scale : array_like, optional
        Positive state scales: (102) is solved for ``x = diag(s) xs``
        (models such as the winged cone mix entries of 1e3 and 1e-5);
        ``P_f1`` and varsigma are returned in original units.
    solver : str, optional
    **options
        Passed to `LMIProblem.solve`.

    Returns
    -------
    DesignResult
        ``variables``: ``P_f1``, ``P_f2`` (on the estimation error in the
        coordinates the estimator was solved in, ``e_au = diag(s) e_s``
        with ``s = estimator.info['scaling']``, and on its observable
        part when the estimator is reduced), ``kappa_f2``; ``info``:
        ``varsigma`` and ``delta`` per rule, ``h`` (eq. 104); the
        sub-designs' checks are included.

    Examples
    --------
    >>> sys = fuzzyt2.examples.paper_two_rule_system()
    >>> nom = design.nominal_controller(sys, active=0.0)
    >>> F = np.zeros((5, 2)); F[0, 0] = F[2, 1] = 1
    >>> est = design.augmented_observer(sys, [0, 0, 0, 0, np.pi / 60], F=F,
    ...                                 decay=0.02, lipschitz=0.01)
    >>> res = design.ftc_conditions(sys, nom, est, lipschitz=0.01,
    ...                             active=0.0)
    >>> bool(res.info['h'] > 0), all(c.ok for c in res.checks)
    (True, True)
    """
    for label, obj in (('nominal', nominal), ('estimator', estimator)):
        if not isinstance(obj, DesignResult):
            raise TypeError(f"'{label}' must be a DesignResult")
    v = vertices(model, active, lipschitz=lipschitz)
    r, n, m = v.nrules, v.nstates, v.ninputs
    K = nominal.gains.get('K')
    M = estimator.gains.get('M')
    if K is None or len(K) != r or M is None or len(M) != r:
        raise ValueError("'nominal' and 'estimator' must come from designs "
                         f"of this {r}-rule model")
    Ms, U, Cau = (estimator.gains[k] for k in ('M_s', 'U', 'C_au'))
    N = M[0].shape[0]
    k = N - n
    F_au = Cau[:, n:]
    Xi = F_au @ np.hstack([np.zeros((k, n)), np.eye(k)])
    D = estimator.gains['D']
    q = D.shape[1]
    Gamma3 = np.zeros((m, q)) if Gamma3 is None else np.atleast_2d(
        np.asarray(Gamma3, dtype=float))
    Gamma4 = np.zeros((q, n)) if Gamma4 is None else np.atleast_2d(
        np.asarray(Gamma4, dtype=float))
    if Gamma3.shape != (m, q) or Gamma4.shape != (q, n):
        raise ValueError(f"'Gamma3' and 'Gamma4' must have shapes ({m}, {q}) "
                         f"and ({q}, {n})")
    d0 = float(d0)
    if not np.isfinite(d0) or d0 < 0:
        raise ValueError(f"'d0' must be a nonnegative number, got {d0}")
    mu = v.lipschitz
    Mt = [M[i] + active * Ms for i in range(r)]
    t = np.asarray(estimator.info.get('scaling', np.ones(N)), dtype=float)
    To = estimator.info.get('projection')
    Sel = np.eye(n, N)                 # the state part of e_au
    if estimator.info.get('form') == 'coupled':
        # Theorem 3's coupled form (departure D32) stabilises e_au only
        # together with the disturbance error: (99) is posed on [e_au; z],
        # z = e_d + Gamma_2 C_au e_au, with the law's error matrix.
        G2 = estimator.gains['Gamma2']
        UD = U @ D
        Mt = [np.block([[m_ - UD @ G2 @ Cau, UD],
                        [-G2 @ Cau, np.zeros((q, q))]]) for m_ in Mt]
        U = np.vstack([U, np.zeros((q, n))])
        Xi = np.hstack([Xi, np.zeros((Xi.shape[0], q))])
        Sel = np.hstack([Sel, np.zeros((n, q))])
        t = np.concatenate([t, np.ones(q)])
        if To is not None:
            To = la.block_diag(To, np.eye(q))
        N += q
    # (99) and (104) are posed in the coordinates the estimator was solved
    # in, e_au = T e_s: in the model's units the winged cone's M mixes
    # 1e3 with 1e-5 and (99) fails numerically.
    T, Ti = np.diag(t), np.diag(1.0 / t)
    Mt = [Ti @ m_ @ T for m_ in Mt]
    U = Ti @ U
    Xi = Xi @ T
    Sel = Sel @ T
    # A reduced estimator (Theorem 3 on the observable part) leaves the
    # unobservable directions at rest: (99) and (104) hold on e_o = T_o e.
    if To is not None and To.shape[0] < N:
        Tu = la.orth(Ti @ la.null_space(To))
        To = la.null_space(Tu.T).T
        Mt = [To @ m_ @ To.T for m_ in Mt]
        U = To @ U
        Xi = Xi @ To.T
        Sel = Sel @ To.T
        N = To.shape[0]
    # g_i = E_i phi(G_i x): it enters through U E_i and reads G_i Sel e.
    terms = [v.lipschitz_terms(i, U, Sel) for i in range(r)]

    # (99): P_f2, kappa_f2.
    lip = bool(np.any(mu > 0))
    lp = LMIProblem("eq. (99) (estimation part of the FTC Lyapunov function)")
    lp.symmetric('P', N)
    lp.positive('P_f2 >= I', lambda alg, x: x['P'] - np.eye(N), strict=False)
    if lip:
        lp.scalar('kappa')
        lp.positive('kappa > 0', lambda alg, x: alg.scale(x['kappa'],
                                                          np.eye(1)))
    for i in range(r):
        lp.negative('eq. (99)', lambda alg, x, i=i: lipschitz_block(
            alg, x, alg.he(alg.mm(x['P'], Mt[i])), alg.mm(
                x['P'], terms[i][0]), mu[i] if lip else None,
            terms[i][0].shape[1], terms[i][1]), rule=v.names[i])
    est = lp.solve(solver=solver, **options)
    P2 = est.variables['P']
    kap = est.variables.get('kappa', 0.0)
    delta = []
    for i in range(r):
        body = Mt[i].T @ P2 + P2 @ Mt[i]
        if lip:
            UE, arg = terms[i]
            body = body + kap * mu[i] ** 2 * arg.T @ arg + \
                P2 @ UE @ UE.T @ P2 / kap
        delta.append(float(-np.linalg.eigvalsh(0.5 * (body + body.T))[-1]))

    # (102): P_f1 and the largest varsigma, at dhat = -d0 and +d0.
    lp2 = LMIProblem("eq. (102) (tracking part of the FTC Lyapunov function)")
    lp2.symmetric('P', n)
    lp2.scalar('varsigma')
    lp2.positive('P_f1 > 0', lambda alg, x: x['P'])
    lp2.positive('P_f1 <= I', lambda alg, x: np.eye(n) - x['P'],
                 strict=False)
    dhats = [0.0] if d0 == 0 else [-d0, d0]
    sx = np.ones(n) if state_scale is None else np.asarray(
        state_scale, dtype=float).reshape(-1)
    if sx.size != n or np.any(sx <= 0) or not np.all(np.isfinite(sx)):
        raise ValueError(f"'state_scale' must be {n} positive numbers")
    Sx, Sxi = np.diag(sx), np.diag(1.0 / sx)
    closed = {}
    for i in range(r):
        for dh in dhats:
            Acl = v.A[i] - v.B[i] @ (K[i] + dh * Gamma3 @ Gamma4)
            closed[i, dh] = Acl
            As = Sxi @ Acl @ Sx
            lp2.negative('eq. (102)', lambda alg, x, As=As: alg.he(
                alg.mm(x['P'], As)) + alg.scale(x['varsigma'], np.eye(n)),
                rule=f"{v.names[i]},dhat={dh:g}", strict=False)
        lp2.positive('varsigma > 0', lambda alg, x: alg.scale(
            x['varsigma'], np.eye(1)))
    lp2.maximize(lambda alg, x: x['varsigma'])
    trk = lp2.solve(solver=solver, **options)
    P1 = Sxi @ trk.variables['P'] @ Sxi        # V = xs' P xs = x' P1 x
    varsigma = []
    for i in range(r):
        worst = min(float(-np.linalg.eigvalsh(
            closed[i, dh].T @ P1 + P1 @ closed[i, dh])[-1]) for dh in dhats)
        varsigma.append(worst)
    # ||U g~|| <= ||U E_i|| mu_i ||G_i Sel|| ||e||.
    h = max(4 * (mu[i] * np.linalg.norm(P1 @ Xi @ terms[i][0], 2) *
                 np.linalg.norm(terms[i][1], 2) +
                 np.linalg.norm(P1 @ Xi @ Mt[i], 2)) ** 2 /
            (varsigma[i] * delta[i]) for i in range(r))
    checks = est.checks + trk.checks + [
        Check("delta_i > 0 (eq. 100)", v.names[i], -delta[i], True,
              delta[i] > 0) for i in range(r)] + [
        Check("varsigma_i > 0 (eq. 102)", v.names[i], -varsigma[i], True,
              varsigma[i] > 0) for i in range(r)]
    res = DesignResult(
        "FTC conditions, eqs. (99), (102), (104)", {},
        dict(P_f1=P1, P_f2=P2, kappa_f2=kap), est.status,
        est.solver, est.solve_time + trk.solve_time, checks,
        dict(varsigma=varsigma, delta=delta, h=float(h), d0=d0))
    return res.require_ok()
