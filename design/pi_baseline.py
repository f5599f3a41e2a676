"""The PI baseline: the augmented observer with a constant-disturbance model.

`pi_observer` designs the baseline that assumes a constant disturbance
(``ddhat = -Gamma_I e_y``) as an observer of the pair ``([[U A_au, U D],
[0, 0]], [C_au, 0])`` on the augmented descriptor of `design.descriptor`,
with the same scaling, reduction and standby options as Theorem 3
(`design.theorem3`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
import scipy.linalg as la

from ._options import number
from .descriptor import _setup, _reduction, _tagged, _zero_fault_rows
from .lmi import observer_lmi
from .models import Model
from .observer import check_decay
from .result import Check, DesignResult

__all__ = ['pi_observer']


def pi_observer(model: Model, D: ArrayLike, F: ArrayLike | None = None,
                decay: float = 0.1,
                lipschitz: float | Sequence[float] | None = None,
                active: float | Sequence[float] | None = None,
                reduce: bool = True, coupling_tol: float = 1e-3,
                output_scale: ArrayLike | None = None,
                state_scale: ArrayLike | None = None, standby: bool = False,
                attenuation: float | None = None, solver: str = 'clarabel',
                **options: Any) -> DesignResult:
    """Baseline PI observer: the augmented observer with a constant-d model.

    The disturbance estimate integrates the output error,
    ``ddhat = -Gamma_I e_y``, and the augmented gains ``[R_i; Gamma_I]`` are
    those of an observer of the pair ``([[U A_au,i, U D], [0, 0]],
    [C_au, 0])``: with ``Y_i = P Lbar_i``, ``He(P Abar_i - Y_i Cbar) + 2
    alpha P + kappa mu_i^2 I`` with the Lipschitz block, as in eq. (32).

    With `standby`, as in `augmented_observer`, it also designs the gains
    used before the alarm (``gains['standby']``: ``M``, ``N``, ``R``,
    ``GammaI`` on the outputs and ``GammaF`` on the pseudo-measurement
    ``fbar = 0``).

    Parameters
    ----------
    model, D, F, lipschitz, active, reduce, coupling_tol, output_scale, \
state_scale, standby, solver
        As in `augmented_observer`.
    decay : float, optional
        Decay rate alpha of the augmented error ``[e_au; e_d]``.
    attenuation : float, optional
        Weight w of a bounded-real block in the objective: the L2 gain
        ``sqrt(g)`` from ``d-dot`` to the error of the disturbance
        estimate is bounded and ``w g`` minimised with the gains' norm
        (``info['attenuation']``).  Without it the baseline
        has the smallest gains that meet `decay`, which on a disturbance
        faster than `decay` estimates little of it.
    **options
        Passed to `LMIProblem.solve`.

    Returns
    -------
    DesignResult
        ``gains``: ``M``, ``N``, ``R`` and ``GammaI`` (per rule), ``M_s``,
        ``N_s``, ``U``, ``V``, ``C_au``.

    Examples
    --------
    >>> sys = fuzzyt2.examples.paper_two_rule_system()
    >>> F = np.zeros((5, 2)); F[0, 0] = F[2, 1] = 1
    >>> res = design.pi_observer(sys, [0, 0, 0, 0, np.pi / 60], F=F,
    ...                          decay=0.02, lipschitz=0.01)
    >>> [g.shape for g in res.gains['GammaI']]
    [(1, 5), (1, 5)]

    Like `augmented_observer`, it is designed on the observable part when
    the augmented pair has marginal unobservable modes (``reduce``),
    `output_scale` makes its gains act on comparable residuals and
    `state_scale` solves it in scaled coordinates.
    """
    alpha, acts, base, D, U, V, Cau, UA, UAs, scl = _setup(
        model, D, F, decay, lipschitz, active, state_scale, output_scale)
    n, p, r = base.nstates, base.noutputs, base.nrules
    q = D.shape[1]
    N = Cau.shape[1]
    weight = None if attenuation is None else number(attenuation,
                                                     'attenuation')
    if weight is not None and not weight > 0:
        raise ValueError(f"'attenuation' must be positive, got "
                         f"{attenuation!r}")
    Abar = [np.block([[ua, U @ D], [np.zeros((q, N + q))]]) for ua in UA]
    Abar_s = np.block([[UAs, np.zeros((N, q))], [np.zeros((q, N + q))]])
    Cbar = np.hstack([Cau, np.zeros((p, q))])
    Ubar = np.vstack([U, np.zeros((q, n))])
    mu = base.lipschitz
    Syi = scl.law_Syi
    Cbar_s = Syi @ Cbar            # gains act on comparable residuals
    pairs = [(f"{nm}@{s:g}", Abar[i] + s * Abar_s, Cbar)
             for i, nm in enumerate(base.names) for s in acts]
    # As for Theorem 3: marginal unobservable modes are left at rest.
    To, Tu, _ = _reduction(pairs, coupling_tol) if reduce else (
        np.eye(Cbar.shape[1]), np.zeros((Cbar.shape[1], 0)), [])
    check_decay([(lab, To @ A @ To.T, C @ To.T) for lab, A, C in pairs],
                alpha, "PI observer")
    Sel = scl.Sx @ np.hstack([np.eye(n), np.zeros((n, N + q - n))])
    lp = observer_lmi(
        "PI observer (constant-disturbance baseline)",
        [(f"{nm}@{s:g}", i, To @ (Abar[i] + s * Abar_s) @ To.T,
          Cbar_s @ To.T)
         for i, nm in enumerate(base.names) for s in acts], To @ Ubar, alpha,
        [mu[i] for i in range(r) for _ in acts], 'Y', r,
        maps=[base.lipschitz_terms(i, To @ Ubar @ scl.Sxi, Sel @ To.T)
              for i in range(r) for _ in acts],
        disturbance=None if weight is None else (
            To @ np.vstack([np.zeros((N, q)), np.eye(q)]),
            np.hstack([np.zeros((q, N)), np.eye(q)]) @ To.T),
        attenuation_weight=1.0 if weight is None else weight)
    res = lp.solve(solver=solver, **options)
    if weight is not None:
        res.info['attenuation'] = float(np.sqrt(max(res.variables['g'],
                                                    0.0)))
    Pi = np.linalg.inv(res.variables['P'])
    Lbar = [To.T @ Pi @ res.variables[f"Y{i}"] @ Syi for i in range(r)]
    R = [lb[:N] for lb in Lbar]
    GammaI = [lb[N:] for lb in Lbar]
    M = [UA[i] - R[i] @ Cau for i in range(r)]
    Ms = UAs
    for i in range(r):
        for s in acts:
            Ae = To @ (Abar[i] + s * Abar_s - Lbar[i] @ Cbar) @ To.T
            worst = float(np.max(np.linalg.eigvals(Ae).real))
            res.checks.append(Check("PI error dynamics Hurwitz",
                                    f"{base.names[i]}@{s:g}", worst, True,
                                    worst < 0))
    res.gains.update(M=M, M_s=Ms, R=R, N=[R[i] + M[i] @ V for i in range(r)],
                     N_s=Ms @ V, GammaI=GammaI, U=U, V=V, C_au=Cau, D=D)
    res.info.update(projection=To,
                    unobservable_dimension=int(Cbar.shape[1] - To.shape[0]))
    if standby:
        res.checks += _pi_standby(res, pairs, Ubar, Cbar, Syi, UA, V, base,
                                  acts, alpha, coupling_tol, scl, solver,
                                  options)
    scl.physical(res.gains)
    res.gains['D'] = scl.Sx @ D
    res.info['projection'] = scl.projection(Tu, q, default=To)
    return res.require_ok()


def _pi_standby(res, pairs, Ubar, Cbar, Syi, UA, V, base, acts, alpha,
                coupling_tol, scl, solver, options):
    """Standby gains of the PI observer (all sensors, ``fbar = 0``).

    The pseudo-measurement rows are scaled like the sensors they perturb,
    so the gain bound weighs them as the outputs.  Returns the checks.
    """
    p, N = Syi.shape[0], UA[0].shape[0]
    r, n, mu = len(UA), base.nstates, base.lipschitz
    Cau = Cbar[:, :N]
    Pf = _zero_fault_rows(n, N)
    Cf = np.vstack([Cbar, np.hstack([Pf, np.zeros((N - n, Cbar.shape[1] -
                                                       N))])])
    Sfi = la.block_diag(Syi, np.diag(np.linalg.norm(Syi @ Cau[:, n:],
                                                    axis=0)))
    pairs0 = [(lab, A, Cf) for lab, A, _ in pairs]
    To = _reduction(pairs0, coupling_tol)[0]
    check_decay([(lab, To @ A @ To.T, C @ To.T) for lab, A, C in pairs0],
                alpha, "PI observer standby (all sensors)")
    sb = observer_lmi(
        "PI observer standby (all sensors, fbar = 0)",
        [(lab, i // len(acts), To @ A @ To.T, Sfi @ Cf @ To.T)
         for i, (lab, A, _) in enumerate(pairs0)], To @ Ubar, alpha,
        [mu[i] for i in range(r) for _ in acts], 'Y', r,
        maps=[base.lipschitz_terms(i, To @ Ubar @ scl.Sxi, scl.Sx @ np.eye(
            n, Cbar.shape[1]) @ To.T) for i in range(r) for _ in acts]).solve(
            solver=solver, **options)
    Pi = np.linalg.inv(sb.variables['P'])
    Lbar = [To.T @ Pi @ sb.variables[f"Y{i}"] @ Sfi for i in range(r)]
    R0 = [lb[:N] for lb in Lbar]
    M0 = [UA[i] - R0[i] @ Cf[:, :N] for i in range(r)]
    checks = sb.checks
    for c, (lab, A, _) in enumerate(pairs0):
        i = c // len(acts)            # pairs run over rules, then activations
        worst = float(np.max(np.linalg.eigvals(To @ (A - Lbar[i] @ Cf) @
                                               To.T).real))
        checks.append(Check("PI error dynamics Hurwitz", lab, worst, True,
                            worst < 0))
    res.gains['standby'] = dict(
        M=M0, N=[R0[i][:, :p] + M0[i] @ V for i in range(r)], R=R0,
        GammaI=[lb[N:, :p] for lb in Lbar],
        GammaF=[lb[N:, p:] for lb in Lbar])
    res.info['standby'] = dict(steps=[sb.to_dict()])
    return _tagged(checks, 'standby')
