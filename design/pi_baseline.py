"""The PI baseline: the augmented observer with a constant-disturbance model.

`pi_observer` designs the baseline that assumes a constant disturbance
(``ddhat = -Gamma_I e_y``) as an observer of the pair ``([[U A_au, U D],
[0, 0]], [C_au, 0])`` on the augmented descriptor of `design.descriptor`,
with the same scaling, reduction and standby options as Theorem 3
(`design.theorem3`).

A constant-disturbance model does not stop the baseline from following a
moving disturbance: its disturbance error is ``e_d = T(s) d`` with
``T(0) = 0`` (integral action) and ``|T(j w)| <= w gamma``, gamma the L2
gain from ``d-dot`` to ``e_d``.  Designed for the smallest gains that meet
a slow decay, gamma is large and the estimate barely moves; the objective
``'disturbance'`` minimises gamma instead, with every mode in a disk of a
given radius.  `disturbance_error_gain` evaluates ``|T(j w)|`` of a design
at each rule.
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
from .result import Check, DesignResult, StructuralInfeasibilityError

_OBJECTIVES = ('gains', 'disturbance')

__all__ = ['pi_observer', 'disturbance_error_gain']


def pi_observer(model: Model, D: ArrayLike, F: ArrayLike | None = None,
                decay: float = 0.1,
                lipschitz: float | Sequence[float] | None = None,
                active: float | Sequence[float] | None = None,
                reduce: bool = True, coupling_tol: float = 1e-3,
                output_scale: ArrayLike | None = None,
                state_scale: ArrayLike | None = None, standby: bool = False,
                attenuation: float | None = None,
                objective: str = 'gains', max_modulus: float | None = None,
                solver: str = 'clarabel', **options: Any) -> DesignResult:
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
        Objective ``'gains'`` only: weight w of a bounded-real block in
        the objective: the L2 gain ``sqrt(g)`` from ``d-dot`` to the error
        of the disturbance estimate is bounded and ``w g`` minimised with
        the gains' norm (``info['attenuation']``).  Without it the
        baseline has the smallest gains that meet `decay`, which on a
        disturbance faster than `decay` estimates little of it.
    objective : {'gains', 'disturbance'}, optional
        ``'gains'`` (default): the smallest gains that meet `decay` (with
        `attenuation`, the weighted bound).  ``'disturbance'``: the
        smallest L2 gain gamma from ``d-dot`` to ``e_d`` (reported as
        ``info['attenuation']``), every mode of the error in the disk
        ``|lambda| <= max_modulus``, which it needs: without a bound on
        the modes gamma falls only as the gains grow without limit.  A
        disturbance of frequency w is then estimated with an error of at
        most ``w gamma`` of its amplitude (`disturbance_error_gain` gives
        the frozen rules' own figure, usually well below).
    max_modulus : float, optional
        Radius r (1/s, above `decay`) of the disk ``|lambda| <= r`` that
        holds every mode of the error dynamics at every rule and
        activation: no mode faster than r, oscillating ones included.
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

    Designed for the disturbance instead, with no mode faster than 10 1/s,
    it follows a 1.05 rad/s disturbance (the error gain far below 1,
    under its bound ``w gamma``):

    >>> fast = design.pi_observer(sys, [0, 0, 0, 0, np.pi / 60], F=F,
    ...                           decay=0.02, lipschitz=0.01,
    ...                           objective='disturbance', max_modulus=10.0)
    >>> gain = design.disturbance_error_gain(fast, 1.05)
    >>> bool(gain.max() < 0.2 < 1.05 * fast.info['attenuation'])
    True
    >>> float(design.disturbance_error_gain(res, 1.05).max()) > 0.9
    True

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
    if objective not in _OBJECTIVES:
        raise ValueError(f"'objective' must be one of {_OBJECTIVES}, got "
                         f"{objective!r}")
    radius = None if max_modulus is None else number(max_modulus,
                                                     'max_modulus')
    if radius is not None and not radius > alpha:
        raise ValueError(f"'max_modulus' must exceed the decay rate "
                         f"{alpha:g}, got {max_modulus!r}")
    rated = objective == 'disturbance'
    if rated and weight is not None:
        raise ValueError("'attenuation' weighs the bound against the gains "
                         "(objective 'gains'); objective 'disturbance' "
                         "minimises the bound itself")
    if rated and radius is None:
        raise ValueError("objective 'disturbance' needs 'max_modulus': "
                         "without a bound on the modes the L2 gain from "
                         "d-dot to e_d falls only as the gains grow without "
                         "limit")
    bounded = rated or weight is not None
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
    To, Tu, _ = _reduction(pairs, coupling_tol,
                           title="PI observer") if reduce else (
        np.eye(Cbar.shape[1]), np.zeros((Cbar.shape[1], 0)), [])
    check_decay([(lab, To @ A @ To.T, C @ To.T) for lab, A, C in pairs],
                alpha, "PI observer")
    Bz = np.vstack([np.zeros((N, q)), np.eye(q)])
    block = _disturbance_block(To, Bz, coupling_tol, "PI observer") \
        if bounded else None
    # What shapes the gains besides the decay: the disk, the objective.
    shape = dict(max_modulus=radius,
                 objective='attenuation' if rated else 'gains',
                 attenuation_weight=1.0 if weight is None else weight)
    Sel = scl.Sx @ np.hstack([np.eye(n), np.zeros((n, N + q - n))])
    lp = observer_lmi(
        "PI observer (constant-disturbance baseline)",
        [(f"{nm}@{s:g}", i, To @ (Abar[i] + s * Abar_s) @ To.T,
          Cbar_s @ To.T)
         for i, nm in enumerate(base.names) for s in acts], To @ Ubar, alpha,
        [mu[i] for i in range(r) for _ in acts], 'Y', r,
        maps=[base.lipschitz_terms(i, To @ Ubar @ scl.Sxi, Sel @ To.T)
              for i in range(r) for _ in acts],
        disturbance=block, **shape)
    res = lp.solve(solver=solver, **options)
    if bounded:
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
            res.checks += _mode_checks(
                f"{base.names[i]}@{s:g}",
                To @ (Abar[i] + s * Abar_s - Lbar[i] @ Cbar) @ To.T, radius)
    res.gains.update(M=M, M_s=Ms, R=R, N=[R[i] + M[i] @ V for i in range(r)],
                     N_s=Ms @ V, GammaI=GammaI, U=U, V=V, C_au=Cau, D=D)
    res.info.update(projection=To, objective=objective,
                    max_modulus=radius, activations=list(acts),
                    unobservable_dimension=int(Cbar.shape[1] - To.shape[0]))
    if standby:
        res.checks += _pi_standby(res, pairs, Ubar, Cbar, Syi, UA, V, base,
                                  acts, alpha, coupling_tol, scl, solver,
                                  options, shape, Bz if bounded else None)
    scl.physical(res.gains)
    res.gains['D'] = scl.Sx @ D
    res.info['projection'] = scl.projection(Tu, q, default=To)
    return res.require_ok()


def disturbance_error_gain(result: DesignResult, omega: float,
                           activations: Sequence[float] | None = None
                           ) -> np.ndarray:
    """``|e_d / d|`` at ``s = j omega`` of a PI observer, per rule.

    With the gains of `result` (a `pi_observer` design, in the model's
    units), the error ``e = [e_au; e_d]`` of rule i at activation s obeys
    ``de = A_e e - [0; I] d-dot`` with ``A_e = [[M_i + s M_s, U D],
    [-Gamma_I,i C_au, 0]]``, so ``e_d = T(s) d`` with ``T(s) = -s [0 I]
    (s I - A_e)^-1 [0; I]``.  A sinusoid of frequency omega is estimated
    with an error of ``|T(j omega)|`` of its amplitude: 0 is a perfect
    estimate, 1 no estimate at all.

    Parameters
    ----------
    result : DesignResult
        A `pi_observer` design.
    omega : float
        Frequency (rad/s), positive.
    activations : sequence of float, optional
        Activations of the variable structure; those of the design by
        default.

    Returns
    -------
    ndarray, shape (rules, activations)
        The largest singular value of ``T(j omega)`` (``|T|`` for one
        disturbance) of each frozen rule.  It means an error only where
        the frozen error dynamics are stable (the design checks them on
        the observable part; the modes it leaves at rest do not reach
        ``e_d``).

    Examples
    --------
    >>> sys = fuzzyt2.examples.paper_two_rule_system()
    >>> F = np.zeros((5, 2)); F[0, 0] = F[2, 1] = 1
    >>> res = design.pi_observer(sys, [0, 0, 0, 0, np.pi / 60], F=F,
    ...                          decay=0.02, lipschitz=0.01)
    >>> gain = design.disturbance_error_gain(res, 1.05)
    >>> gain.shape, bool(gain.min() > 0.9)
    ((2, 1), True)
    """
    g = getattr(result, 'gains', None)
    if not isinstance(g, dict) or 'GammaI' not in g:
        raise TypeError("'result' must be a pi_observer design")
    w = number(omega, 'omega')
    if not w > 0:
        raise ValueError(f"'omega' must be positive, got {omega!r}")
    acts = result.info.get('activations', [0.0]) if activations is None \
        else [number(a, 'activations') for a in np.atleast_1d(activations)]
    UD = g['U'] @ g['D']
    N, q = UD.shape
    Bz = np.vstack([np.zeros((N, q)), np.eye(q)])
    out = np.zeros((len(g['M']), len(acts)))
    for i, (M, GI) in enumerate(zip(g['M'], g['GammaI'])):
        for j, s in enumerate(acts):
            Ae = np.block([[M + s * g['M_s'], UD],
                           [-GI @ g['C_au'], np.zeros((q, q))]])
            T = -1j * w * Bz.T @ np.linalg.solve(
                1j * w * np.eye(N + q) - Ae, Bz)
            out[i, j] = float(np.linalg.norm(T, 2))
    return out


def _mode_checks(label, Ae, radius):
    """The checks of one frozen error matrix: Hurwitz, and with `radius`
    every mode in the disk ``|lambda| <= radius``."""
    eig = np.linalg.eigvals(Ae)
    worst = float(np.max(eig.real))
    checks = [Check("PI error dynamics Hurwitz", label, worst, True,
                    worst < 0)]
    if radius is not None:
        far = float(np.max(np.abs(eig))) - radius
        checks.append(Check(
            "PI error modes in the disk |lambda| <= max_modulus", label, far,
            False, far <= 1e-6 * radius))
    return checks


def _disturbance_block(To, Bz, coupling_tol, title):
    """``(B_d, C_z)`` of d-dot -> e_d on the observable part ``T_o``.

    The bound speaks of e_d only if d lies in the observable part: a
    disturbance coordinate left at rest is never estimated.
    """
    hidden = float(np.linalg.norm(Bz - To.T @ (To @ Bz), 2))
    if hidden > coupling_tol:
        raise StructuralInfeasibilityError(
            title, f"{title}: the disturbance is unobservable for this "
            f"pair ({hidden:.2g} of its coordinate lies in the unobservable "
            f"part, where no gain moves its estimate), so no bound from "
            f"d-dot to e_d holds", None, hidden)
    return To @ Bz, Bz.T @ To.T


def _pi_standby(res, pairs, Ubar, Cbar, Syi, UA, V, base, acts, alpha,
                coupling_tol, scl, solver, options, objective, Bz):
    """Standby gains of the PI observer (all sensors, ``fbar = 0``).

    The pseudo-measurement rows are scaled like the sensors they perturb,
    so the gain bound weighs them as the outputs.  `objective` holds the
    `observer_lmi` options of the design (its disk and objective), `Bz`
    the disturbance coordinate when the design bounds d-dot -> e_d.
    Returns the checks.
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
    To = _reduction(pairs0, coupling_tol,
                    title="PI observer standby (all sensors)")[0]
    check_decay([(lab, To @ A @ To.T, C @ To.T) for lab, A, C in pairs0],
                alpha, "PI observer standby (all sensors)")
    block = None if Bz is None else _disturbance_block(
        To, Bz, coupling_tol, "PI observer standby (all sensors)")
    sb = observer_lmi(
        "PI observer standby (all sensors, fbar = 0)",
        [(lab, i // len(acts), To @ A @ To.T, Sfi @ Cf @ To.T)
         for i, (lab, A, _) in enumerate(pairs0)], To @ Ubar, alpha,
        [mu[i] for i in range(r) for _ in acts], 'Y', r,
        maps=[base.lipschitz_terms(i, To @ Ubar @ scl.Sxi, scl.Sx @ np.eye(
            n, Cbar.shape[1]) @ To.T) for i in range(r) for _ in acts],
        disturbance=block, **objective).solve(solver=solver, **options)
    Pi = np.linalg.inv(sb.variables['P'])
    Lbar = [To.T @ Pi @ sb.variables[f"Y{i}"] @ Sfi for i in range(r)]
    R0 = [lb[:N] for lb in Lbar]
    M0 = [UA[i] - R0[i] @ Cf[:, :N] for i in range(r)]
    checks = sb.checks
    for c, (lab, A, _) in enumerate(pairs0):
        i = c // len(acts)            # pairs run over rules, then activations
        checks += _mode_checks(lab, To @ (A - Lbar[i] @ Cf) @ To.T,
                               objective['max_modulus'])
    res.gains['standby'] = dict(
        M=M0, N=[R0[i][:, :p] + M0[i] @ V for i in range(r)], R=R0,
        GammaI=[lb[N:, :p] for lb in Lbar],
        GammaF=[lb[N:, p:] for lb in Lbar])
    res.info['standby'] = dict(steps=[sb.to_dict()])
    if Bz is not None:
        res.info['standby']['attenuation'] = float(np.sqrt(max(
            sb.variables['g'], 0.0)))
    return _tagged(checks, 'standby')
