"""Theorem 3 of the paper: the adaptive augmented observer.

On the augmented descriptor of `design.descriptor` (``x_au = [x; fbar]``,
``C_au = [C F_au]``, ``U E + V C_au = I``) the observer

    dxi = sum h_i [(M_i + M_s) xi + (N_i + N_s) y + U ((B_i + B_s) u
                   + g_i(xhat) + D dhat)],      xhat_au = xi + V y

with ``M_i = U A_au,i - R_i C_au``, ``M_s = U A_au,s``, ``N_i = R_i + M_i V``,
``N_s = M_s V`` (eqs. 65-66) has the error dynamics

    de_au = sum h_i [(M_i + M_s) e_au + U (g_i(xhat) - g_i(x)) + U D e_d]

whatever the faults do: the consistent form of eq. (67), with U itself in
the structural part (departure D11; the printed ``U* = theta_1 dhat-dot
theta_2 U`` vanishes for constant dhat and breaks ``U E + V C = I``).

The disturbance law is the PD-type update of eq. (69),
``ddhat = -(1 + rho) Gamma_2 (e_y + de_y)`` with ``e_y = C_au e_au``
measurable.  The paper's "fast adaptive compensation" enters here: the
factor ``1 + rho(t)``, ``rho = theta_1 theta_2 dhat-dot`` clipped to a
design range, raises the adaptation gain while the disturbance moves fast.
The conditions are affine in rho and in the structure activation, so they
are imposed at the vertices of both ranges (departure D10, docs/departures.md).

With ``e = [e_au; e_d]`` the error matrices are (eq. 78, consistent form)::

    A_e = [[M, U D], [-(1+rho) Gamma_2 C_au (I + M), -(1+rho) Gamma_2 C_au U D]]
    B_e = [U; -(1+rho) Gamma_2 C_au U]

and eq. (70)/(84) reads, with ``P_e = diag(P_1, P_2)``, ``S = diag(S_1,
S_2)``::

    [[He(P_e A_e) + S + kappa mu_i^2 I, P_e B_e], [*, -kappa I]] < 0.

It is bilinear in (Gamma_2, R_i).  It is solved in two LMI steps: (1) R_i
from the ``e_au`` block with ``Z_i = P_1 R_i``; (2) with M_i fixed, the full
condition in ``(P_1, L = P_2 Gamma_2, kappa, S)``, with ``P_2 = I`` fixing
the scale.  The full condition is then checked with numpy at every vertex.

Where a faulty sensor hides the disturbance from the law (``C_au U D``
rank deficient) the block-diagonal P_e has no solution; ``form='coupled'``
solves the same law with a coupled Lyapunov function (departure D32).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import scipy.linalg as la
from numpy.typing import ArrayLike

from .algebra import NUMPY_ALGEBRA
from ._options import number
from .descriptor import _setup, _reduction, _tagged, _zero_fault_rows
from .innovation import estimator_modes
from .lmi import LMIProblem, lipschitz_block, observer_lmi
from .models import Model
from .observer import check_decay
from .result import (Check, DesignResult, InfeasibleDesignError,
                     StructuralInfeasibilityError)

__all__ = ['augmented_observer']


def augmented_observer(model: Model, D: ArrayLike, F: ArrayLike | None = None,
                       decay: float = 0.1,
                       lipschitz: float | Sequence[float] | None = None,
                       active: float | Sequence[float] | None = None,
                       rate_range: tuple[float, float] = (0.0, 0.0),
                       gamma_bound: float = 10.0, d1: float = 0.0,
                       reduce: bool = True, coupling_tol: float = 1e-3,
                       output_scale: ArrayLike | None = None,
                       state_scale: ArrayLike | None = None,
                       standby: bool = False, form: str = 'auto',
                       max_rate: float | None = None,
                       max_modulus: float | None = None,
                       filter_tau: float = 0.05,
                       kalman: Mapping[str, Any] | None = None,
                       solver: str = 'clarabel',
                       **options: Any) -> DesignResult:
    """Gains of the adaptive augmented observer (Theorem 3, eq. 70).

    Parameters
    ----------
    model : IT2TSSystem or sequence of (A, B, C) local models
        Rules with a common C.
    D : array_like, shape (n,) or (n, q)
        Disturbance input matrix.
    F : array_like, shape (p, k), optional
        Output-perturbation directions ``F_au`` (see `augmented_matrices`);
        after isolation, a basis of the range of ``[F F_w]``.
    decay : float, optional
        Decay rate alpha of the ``e_au`` dynamics in step 1.
    lipschitz : float or sequence, optional
        mu_i (the model's declared constants by default).
    active : float or sequence, optional
        Variable-structure activations to be robust over; both 0 and 1
        when the model has a structure.
    rate_range : (float, float), optional
        Range of rho (``1 + rho > 0``) of the fast adaptive compensation;
        (0, 0) is the plain PD law.
    gamma_bound : float, optional
        Bound on ``||Gamma_2||`` (adaptation speed versus noise).
    d1 : float, optional
        Bound on ``|d-dot|`` (Assumption 2), for eta_2 (eq. 81).
    reduce : bool, optional
        When the augmented pair has unobservable modes (the winged cone's
        V-h mode once V and h are faulty, departure D23), design on the
        observable part ``e_o = T_o e_au``: the unobservable subspace
        lies in ker C_au and is invariant, so ``T_o M T_u = 0`` and
        ``C_au M T_u = 0`` for any gain with ``R = T_o' R~``; the error
        ``e_o`` and the disturbance law then decouple from it, and the
        unobservable error keeps its initial value (zero with the observer
        started at the plant's state) up to what the disturbance error
        and the nonlinearity feed into it.  False rejects such pairs.
    coupling_tol : float, optional
        Largest relative coupling of the rules' unobservable subspaces.
    output_scale : array_like, optional
        Typical sizes s_y of the outputs: the disturbance law is designed
        on ``S_y^-1 e_y`` (``Gamma_2 = L S_y^-1``), so `gamma_bound` bounds
        a gain on comparable signals (for the winged cone, m/s and m next
        to rad and rad/s).
    state_scale : array_like, optional
        Typical sizes s_x of the states: the whole design is then solved
        on ``x = S_x xs``, ``y = S_y ys`` and unit-size perturbation
        directions, and the gains are returned in the model's units.
        Rank and detectability verdicts then do not depend on the units:
        unscaled, a state measured in metres next to one in radians can
        make an observable mode look unobservable to the PBH test.
        ``variables``, ``sigma`` and the margins are in the solved
        coordinates.
    standby : bool, optional
        Also design the gains used before the alarm
        (``gains['standby']``): with the same U, V and state layout, every
        sensor corrects the estimate and the candidate faults enter as the
        pseudo-measurement ``fbar = 0``, so the pair's weakly observable
        states are not dead-reckoned from t = 0.  Both steps are solved and
        checked again for these gains (checks tagged ``standby:``).  The
        price: between a fault's onset and the switch the faulty sensors
        still correct the estimate, and what that puts into a mode the
        pair's own sensors cannot see stays there.  On the winged cone
        (``nonlinear`` scenario, 30 ms from onset to alarm) the V fault
        estimate's RMSE is 3.4 instead of 4.5 m/s at decay 0.1, but 15.7
        instead of 1.8 m/s at decay 0.5 with the curvature terms.
    form : {'auto', 'diagonal', 'coupled'}, optional
        Lyapunov function of eq. (70).  ``'diagonal'`` is the paper's
        ``P_e = diag(P_1, P_2)``, solved in two steps (R_i, then Gamma_2
        with M_i fixed).  It needs the disturbance in the derivative of
        the residual the law reads (``C_au U D`` of full column rank);
        where a faulty sensor hides it (a fault on the sensor of the
        state d drives: q on the winged cone) it has no solution.
        ``'coupled'`` solves R_i and Gamma_2 together in one LMI with the
        coupled function ``V = e' P_1 e + z' Pi z`` on ``e - U D z`` and
        ``z = e_d + Gamma_2 C_au e``, with the whole error decaying at
        `decay` and the margin maximised (departure D32); it needs
        ``rate_range = (0, 0)``.  ``'auto'`` (default) uses the diagonal
        form where d reaches the law and falls back to the coupled one
        when the diagonal form is infeasible (``info['form']`` says which
        was solved, ``info['diagonal_infeasible']`` why).
    max_rate : float, optional
        Coupled form only: no mode of the frozen error dynamics faster
        than ``-max_rate`` (an LMI region), so that maximising the margin
        does not make the estimator stiff.
    max_modulus : float, optional
        Verified after the solve: every frozen mode of the estimator block
        as it runs (the PD law reads the innovation through a low-pass of
        time constant `filter_tau`), at every rule and activation and for
        the standby gains, lies in the disk ``|s| <= max_modulus``
        (`design.estimator_modes`).  That filter closes a loop through
        the disturbance estimate that eq. (70) does not contain, and a
        large ``Gamma_2`` makes it fast: on the winged cone, alpha and q
        faulty, a mode at -1197 1/s against -54 for the design's own, and
        the continuous execution's integrator takes 2.5 ms steps to
        follow it.  Gains outside the disk are refused
        (`InfeasibleDesignError`, status ``'mode bound'``); a smaller
        `gamma_bound` slows the mode.  None (default): no bound.
    filter_tau : float, optional
        Time constant of that filter (s); the block's ``tau``.
    kalman : dict, optional
        The coupled form with a Kalman filter's gains as its first stage
        instead of the LMI's (departure D47): ``noise_std`` (each output's
        noise, the model's units, positive), ``noise_sample`` (its hold
        time, s) and ``intensity`` (of d-dot, white).  Per rule, the
        stationary Kalman gain of the coupled pair ``([[A_i, U D], [0,
        0]], [C_au, 0])`` at the mean activation, shifted by twice
        `decay`; the rules' mean disturbance row is the common
        ``Gamma_2``.  A Lyapunov matrix common to every rule and
        activation is then found for those gains (an LMI in P alone, at
        `decay`), eq. (70) is checked with it, and so is the block with
        its filtered derivative (`filter_tau`).  The noise caps the
        gains, not their norm or `gamma_bound` (ignored): a set whose
        faulty sensors must be rebuilt from weakly coupled ones gets the
        gains its measurements allow.  Implies ``form='coupled'``; only
        for sets whose faulty sensors hide the disturbance from the law
        (``C_au U D`` rank deficient: the q sensor's on the paper's
        model), and not with a Lipschitz block, `standby` or `max_rate`.
    solver : str, optional
    **options
        Passed to `LMIProblem.solve`.

    Returns
    -------
    DesignResult
        ``gains``: ``M``, ``M_s``, ``N``, ``N_s``, ``R`` (per rule),
        ``Gamma2``, ``U``, ``V``, ``C_au`` (and ``standby``: ``M``, ``N``,
        ``R``, ``Gamma2``); ``variables``: ``P1``, ``P2``,
        ``S2 = tau I`` (and ``kappa``) of step 2; ``info``: ``sigma``
        (``lambda_min(-Xi)`` per rule and vertex), ``eta2``, ``bound``
        (eq. 89), ``steps``, ``gamma_bound`` and ``gamma_norm``
        (``||Gamma_2||`` on the signals the bound is stated for: below the
        bound, a larger one gives the same design), ``first_stage``
        (``'lmi'`` or ``'kalman'``, with its ``intensity``).  Step 2 maximises tau
        in ``Xi <= -tau I`` with
        ``S2 = tau I``, so the margin and the bound improve together.

    Examples
    --------
    With faults on V and h the altitude mode (-0.05) is unobservable, which
    bounds the decay rate (and the paper's literal A_s = I would make it
    undetectable after the switch):

    >>> sys = fuzzyt2.examples.paper_two_rule_system()
    >>> D = [0, 0, 0, 0, np.pi / 60]
    >>> F = np.zeros((5, 2)); F[0, 0] = F[2, 1] = 1     # sensors V and h
    >>> res = design.augmented_observer(sys, D, F=F, decay=0.02,
    ...                               lipschitz=0.01)
    >>> res.gains['Gamma2'].shape, res.gains['M'][0].shape
    ((1, 5), (7, 7))
    >>> all(c.ok for c in res.checks)
    True
    """
    alpha, acts, base, D, U, V, Cau, UA, UAs, scl = _setup(
        model, D, F, decay, lipschitz, active, state_scale, output_scale)
    n, p, r = base.nstates, base.noutputs, base.nrules
    q = D.shape[1]
    N = Cau.shape[1]
    rho_lo, rho_hi = (float(x) for x in rate_range)
    if not (rho_lo <= rho_hi and 1 + rho_lo > 0):
        raise ValueError(f"'rate_range' must satisfy -1 < rho_min <= "
                         f"rho_max, got {rate_range!r}")
    if not gamma_bound > 0:
        raise ValueError(f"'gamma_bound' must be positive, got {gamma_bound}")
    if max_rate is not None and not (np.isfinite(number(
            max_rate, 'max_rate')) and max_rate > alpha):
        raise ValueError(f"'max_rate' must exceed 'decay' ({alpha:g}), got "
                         f"{max_rate!r}")
    if max_modulus is not None and not (np.isfinite(number(
            max_modulus, 'max_modulus')) and max_modulus > alpha):
        raise ValueError(f"'max_modulus' must exceed 'decay' ({alpha:g}), "
                         f"got {max_modulus!r}")
    if not (np.isfinite(number(filter_tau, 'filter_tau')) and
            filter_tau > 0):
        raise ValueError(f"'filter_tau' must be a positive number of "
                         f"seconds, got {filter_tau!r}")
    if form not in _FORMS:
        raise ValueError(f"'form' must be one of {', '.join(_FORMS)}, got "
                         f"{form!r}")
    kf = _kalman_weights(kalman, form, standby, p, scl)
    mu = base.lipschitz
    if kf is not None:
        if max_rate is not None:
            raise ValueError("'max_rate' bounds the LMI first stage; with "
                             "'kalman' the noise sets the modes")
        if np.any(np.asarray(mu) > 0):
            raise StructuralInfeasibilityError(
                "Theorem 3 (augmented observer)", "Theorem 3: the Kalman "
                "first stage takes no Lipschitz block (the model has "
                "nonlinear terms with mu > 0); use the LMI first stage")
        form = 'coupled'
    UD = U @ D
    Syi = scl.law_Syi
    pairs = [(f"{nm}@{s:g}", UA[i] + s * UAs, Cau)
             for i, nm in enumerate(base.names) for s in acts]
    if reduce:
        To, Tu, modes = _reduction(pairs, coupling_tol)
    else:
        To, Tu, modes = np.eye(N), np.zeros((N, 0)), []
    check_decay([(lab, To @ A @ To.T, C @ To.T) for lab, A, C in pairs],
                alpha, "Theorem 3 (augmented observer)")

    lip = bool(np.any(mu > 0))
    # g_i enters through U S_x^-1 and reads x = S_x [I 0] T_o' e_o.
    Sel = scl.Sx @ np.hstack([np.eye(n), np.zeros((n, N - n))])
    Ug = U @ scl.Sxi
    rhos = sorted({rho_lo, rho_hi})
    labels = [(f"{nm}@{s:g}", i) for i, nm in enumerate(base.names)
              for s in acts]
    cases = [(lab, i, To @ (UA[i] + s * UAs) @ To.T)
             for (lab, i), s in zip(labels, acts * r)]
    terms = [base.lipschitz_terms(i, To @ Ug, Sel @ To.T) for _, i in labels]
    CG = Syi @ Cau @ To.T
    if kf is not None and _seen_by_law(CG, To @ UD):
        # Where the PD law reads d directly, a Kalman filter's gains make
        # Gamma_2 C_au U D large, and the loop the block's filtered
        # derivative closes through it is unstable (on paper at +75 to
        # +3600 1/s for every such set): refused before any solve.
        raise StructuralInfeasibilityError(
            "Theorem 3 (augmented observer)", "Theorem 3: the Kalman first "
            "stage is for sets whose faulty sensors hide the disturbance "
            "from the law (C_au U D rank deficient); here the law reads it "
            "directly, and the LMI first stage is the one to use")
    # 'auto' falls back to the coupled form, which needs a fixed rho.
    fallback = form == 'auto' and rhos == [0.0]
    form = _form(form, rate_range, CG, To @ UD)
    why = None
    if form == 'diagonal':
        try:
            out = _diagonal_design(
                ("Theorem 3 step 1 (e_au dynamics, Z_i = P_1 R_i)",
                 "Theorem 3, eq. (70) consistent form (step 2)"), cases,
                Cau, To, U, UD, Cau, Syi, UA, UAs, mu, lip, acts, rhos, base,
                gamma_bound, alpha, terms,
                [base.lipschitz_terms(i, scl.Sxi, Sel @ To.T)
                 for i in range(r)], solver, options)
        except InfeasibleDesignError as exc:
            if not fallback:
                raise
            # The paper's block-diagonal Lyapunov function is a sufficient
            # condition only: try the coupled one before giving up.
            why = str(exc)
            form = 'coupled'
    if form == 'coupled':
        out = _coupled_design(
            "Theorem 3", cases, Cau @ To.T, Syi, Syi, To, To @ UD,
            _zero_fault_rows(n, N) @ To.T, r, alpha,
            [mu[i] for _, i in labels], terms, gamma_bound, max_rate, solver,
            options, kf)
    res, R, Gamma2, sigma, extra = out
    # ||Gamma_2|| on the signals the bound is stated for (S_y^-1 e_y):
    # below the bound, a larger bound would not change the design.
    gamma_norm = float(np.linalg.norm(Gamma2 @ np.linalg.inv(Syi), 2))
    checks = res.checks
    if form == 'coupled':
        # d-dot enters z: V-dot <= -sigma |e|^2 + 2 |e| ||P [0; I]|| d1.
        beta = float(np.linalg.norm(res.variables['P'][:, -q:], 2))
        eta2 = float(2 * beta ** 2 * d1 ** 2 / min(sigma.values()))
        bound = max(4 * beta ** 2 * d1 ** 2 / s_ ** 2
                    for s_ in sigma.values())
    else:
        eta2 = float(d1 ** 2 / res.variables['tau'])
        bound = max(eta2 / s_ for s_ in sigma.values())
    M = [UA[i] - R[i] @ Cau for i in range(r)]     # M_i (structure off)
    Ms = UAs
    res.gains.update(
        M=M, M_s=Ms, R=R, N=[R[i] + M[i] @ V for i in range(r)],
        N_s=Ms @ V, Gamma2=Gamma2, U=U, V=V, C_au=Cau, D=D)
    res.variables.update(extra)
    res.info.update(unobservable=dict(
        dimension=int(Tu.shape[1]),
        modes=[complex(m_) for m_ in modes]), projection=To,
        sigma=sigma, eta2=eta2, bound=bound, form=form,
        activations=acts, rate_range=(rho_lo, rho_hi),
        gamma_bound=float(gamma_bound) if kf is None else None,
        gamma_norm=gamma_norm,
        first_stage='lmi' if kf is None else 'kalman')
    if kf is not None:
        res.info['intensity'] = kf['intensity']
    if why is not None:
        res.info['diagonal_infeasible'] = why
    if standby:
        # Until the alarm every sensor corrects the estimate: the candidate
        # faults enter as the pseudo-measurement fbar = 0 (rows P_f).  U, V
        # and the state layout are the pair's, so xi, dhat and the filters
        # carry over when the block switches to the pair's gains.
        Cf = np.vstack([Cau, _zero_fault_rows(n, N)])
        check_decay([(lab, UA[i] + s * UAs, Cf)
                     for (lab, i), s in zip(labels, acts * r)], alpha,
                    "Theorem 3 standby (all sensors)")
        cases0 = [(lab, i, UA[i] + s * UAs)
                  for (lab, i), s in zip(labels, acts * r)]
        terms0 = [base.lipschitz_terms(i, Ug, Sel) for _, i in labels]
        if form == 'diagonal':
            sb, R0, G0, sigma0, _ = _diagonal_design(
                ("Theorem 3 standby, step 1 (all sensors, fbar = 0)",
                 "Theorem 3 standby, eq. (70) (step 2)"), cases0, Cf,
                np.eye(N), U, UD, Cau, Syi, UA, UAs, mu, lip, acts, rhos,
                base, gamma_bound, alpha, terms0,
                [base.lipschitz_terms(i, scl.Sxi, Sel) for i in range(r)],
                solver, options)
        else:
            sb, R0, G0, sigma0, _ = _coupled_design(
                "Theorem 3 standby", cases0, Cf, np.hstack([
                    Syi, np.zeros((p, N - n))]), Syi, np.eye(N), UD,
                _zero_fault_rows(n, N), r, alpha, [mu[i] for _, i in labels],
                terms0, gamma_bound, max_rate, solver, options)
        M0 = [UA[i] - R0[i] @ Cf for i in range(r)]
        res.gains['standby'] = dict(
            M=M0, N=[R0[i][:, :p] + M0[i] @ V for i in range(r)], R=R0,
            Gamma2=G0)
        res.info['standby'] = dict(sigma=sigma0, steps=sb.info['steps'] + [
            sb.to_dict()])
        checks += _tagged(sb.checks, 'standby')
    res.checks = checks
    scl.physical(res.gains)
    res.gains['D'] = scl.Sx @ D
    res.info['projection'] = scl.projection(Tu, default=To)
    # x_au = diag(scaling) x_au,s: the coordinates it was solved in.
    res.info['scaling'] = np.diag(scl.T).copy()
    res.require_ok()
    _check_block_stable(res, model, filter_tau, kf is not None)
    if max_modulus is not None:
        _check_modulus(res, model, max_modulus, filter_tau)
    return res


#: A frozen mode whose real part is this small against the block's fastest
#: is on the imaginary axis (rounding), not unstable: the mode no healthy
#: sensor sees and the estimator dead-reckons (V&h's altitude mode on the
#: winged cone's models, at about 1e-15 relative).
MARGINAL = 1e-9


def _check_block_stable(res, model, tau, kalman):
    """The block as it runs, innovation filter included, has no frozen
    mode in the open right half-plane (relative tolerance `MARGINAL`).
    Eq. (70) assumes an exact derivative: the filter closes a loop through
    the disturbance estimate that it does not contain, which large gains
    (a Kalman first stage's) can make unstable; such gains are refused."""
    condition = (f"Re(s) <= 0 for the block's frozen modes (innovation "
                 f"filter {tau:g} s)")
    for label, lam in estimator_modes(res, model, tau).items():
        worst = float(np.max(lam.real))
        size = float(np.max(np.abs(lam)))
        chk = Check(condition, label, worst, False,
                    worst <= MARGINAL * size, scale=size)
        res.checks.append(chk)
        if not chk.ok:
            hint = ("a smaller 'kalman' intensity slows them" if kalman
                    else "a smaller 'gamma_bound' slows the disturbance "
                    "estimate's loop")
            raise InfeasibleDesignError(
                res.design, 'verification', condition, label, worst,
                detail=f"its rightmost mode has Re(s) = {worst:.3g} 1/s: the "
                f"gains meet eq. (70) but not with the filtered derivative "
                f"the block runs; {hint}")


def _check_modulus(res, model, max_modulus, tau):
    """Refuse gains whose block, as it runs, has a mode outside the disk
    |s| <= max_modulus; record the check of each rule and gain set."""
    condition = (f"|s| <= {max_modulus:g} for the block's frozen modes "
                 f"(innovation filter {tau:g} s)")
    worst, speeds = None, []
    for label, lam in estimator_modes(res, model, tau).items():
        fastest = float(np.abs(lam).max())
        speeds.append(fastest)
        chk = Check(condition, label, fastest - max_modulus, False,
                    fastest <= max_modulus, scale=max_modulus)
        res.checks.append(chk)
        if not chk.ok and (worst is None or chk.margin > worst.margin):
            worst = chk
    res.info['fastest_mode'] = max(speeds)
    if worst is not None:
        raise InfeasibleDesignError(
            res.design, 'mode bound', condition, worst.rule, worst.margin,
            detail=f"a mode at |s| = {worst.margin + max_modulus:.4g} 1/s; "
            f"a smaller 'gamma_bound' slows it")


def _adaptation_step(title, label, M, Ms, To, U, UD, Cau, Syi, mu, lip, acts,
                     rhos, names, gamma_bound, terms, solver, options):
    """Step 2 of Theorem 3: eq. (70) with the e_au gains M fixed.

    Solves for ``(P1, L = P2 Gamma_2, kappa, tau)`` with ``P2 = I``, at
    every rule, activation and rho vertex; returns the solved result and
    the condition as a function ``xi(alg, x, i, s, rho)``.  ``terms[i] =
    (E_i, G_i [I 0] T_o')``: rule i's nonlinear term in these coordinates.
    """
    N, No = Cau.shape[1], To.shape[0]
    p, q = Cau.shape[0], UD.shape[1]
    lp2 = LMIProblem(title)
    lp2.symmetric('P1', No)
    lp2.scalar('tau')
    lp2.matrix('L', (q, p))
    lp2.positive('P1 > 0', lambda alg, x: x['P1'])
    lp2.positive('tau > 0', lambda alg, x: alg.scale(x['tau'], np.eye(1)))
    if lip:
        lp2.scalar('kappa')
        lp2.positive('kappa > 0', lambda alg, x: alg.scale(x['kappa'],
                                                           np.eye(1)))
    lp2.positive('||Gamma_2|| <= bound', lambda alg, x: alg.block([
        [gamma_bound * np.eye(p), x['L'].T],
        [x['L'], gamma_bound * np.eye(q)]]), strict=False)

    def xi(alg, x, i, s, rho):
        # On [e_o; e_d]: e_y = C_au T_o' e_o and C_au M T_u = 0.
        Mt = M[i] + s * Ms
        f = 1.0 + rho
        LC = alg.mm(x['L'], Syi @ Cau)
        top_l = alg.mm(x['P1'], To @ Mt @ To.T)
        top_r = alg.mm(x['P1'], To @ UD)
        bot_l = -f * alg.mm(LC, (np.eye(N) + Mt) @ To.T)
        bot_r = -f * alg.mm(LC, UD)
        PA = alg.block([[top_l, top_r], [bot_l, bot_r]])
        E, Gx = terms[i]
        PB = alg.block([[alg.mm(x['P1'], To @ U @ E)],
                        [-f * alg.mm(LC, U @ E)]])
        # S = diag(0, S2) with S2 = tau I, and the condition asks for a
        # margin tau: sigma >= tau and eta_2 = d1^2 / tau improve together.
        Sblk = alg.block([[np.zeros((No, No)), np.zeros((No, q))],
                          [np.zeros((q, No)), alg.scale(x['tau'],
                                                        np.eye(q))]])
        top = alg.he(PA) + Sblk + alg.scale(x['tau'], np.eye(No + q))
        arg = np.hstack([Gx, np.zeros((Gx.shape[0], q))])
        return lipschitz_block(alg, x, top, PB, mu[i] if lip else None,
                               E.shape[1], arg)

    for i in range(len(M)):
        for s in acts:
            for rho in rhos:
                lp2.negative(label, lambda alg, x, i=i, s=s, rho=rho:
                             xi(alg, x, i, s, rho),
                             rule=f"{names[i]}@{s:g},rho={rho:g}")
    lp2.maximize(lambda alg, x: x['tau'])
    return lp2.solve(solver=solver, **options), xi


def _sigma(xi, x, nrules, acts, rhos, names):
    """``lambda_min(-Xi)`` per rule and vertex (Xi without its tau I)."""
    sigma = {}
    for i in range(nrules):
        for s in acts:
            for rho in rhos:
                mat = xi(NUMPY_ALGEBRA, x, i, s, rho)
                eig = np.linalg.eigvalsh(0.5 * (mat + mat.T))
                sigma[f"{names[i]}@{s:g},rho={rho:g}"] = float(
                    -eig[-1] + x['tau'])
    return sigma


_FORMS = ('auto', 'diagonal', 'coupled')


def _form(form, rate_range, CG, UD):
    """The form of Theorem 3 to solve (see `augmented_observer`)."""
    if form not in _FORMS:
        raise ValueError(f"'form' must be one of {', '.join(_FORMS)}, got "
                         f"{form!r}")
    fixed = tuple(float(r_) for r_ in rate_range) == (0.0, 0.0)
    if form == 'coupled' and not fixed:
        raise ValueError("'form'='coupled' needs rate_range=(0, 0): its "
                         "Lyapunov function depends on the adaptation "
                         "factor 1 + rho")
    if form == 'coupled':
        return form
    if _seen_by_law(CG, UD):
        return 'diagonal'
    why = ("Theorem 3 (augmented observer): the disturbance does not reach "
           "the derivative of the residual the PD law reads (C_au U D is "
           "rank deficient), so eq. (70) with a block-diagonal P_e has no "
           "solution")
    if form == 'diagonal':
        raise StructuralInfeasibilityError(
            "Theorem 3 (augmented observer)",
            f"{why}; form='coupled' solves it with a coupled Lyapunov "
            f"function (departure D32)")
    if not fixed:
        raise StructuralInfeasibilityError(
            "Theorem 3 (augmented observer)",
            f"{why}, and the coupled form needs rate_range=(0, 0)")
    return 'coupled'


def _diagonal_design(titles, cases, C_full, To, U, UD, Cau, Syi, UA, UAs,
                     mu, lip, acts, rhos, base, gamma_bound, alpha, terms1,
                     terms2, solver, options):
    """The paper's form in two LMI steps (step 1: R_i; step 2: eq. (70)
    with ``P_e = diag(P_1, I)``).  Returns ``(result, R, Gamma_2, sigma,
    variables)``, the checks in ``result.checks``; raises
    `InfeasibleDesignError` when a step is infeasible or fails its
    check."""
    r = len(UA)
    step1 = observer_lmi(
        titles[0], [(lab, i, A, C_full @ To.T) for lab, i, A in cases],
        To @ U, alpha, [mu[i] for _, i, _ in cases], 'Z', r,
        maps=terms1).solve(solver=solver, **options)
    P1i = np.linalg.inv(step1.variables['P'])
    # No gain into the unobservable subspace: R = T_o' R~.
    R = [To.T @ P1i @ step1.variables[f"Z{i}"] for i in range(r)]
    M = [UA[i] - R[i] @ C_full for i in range(r)]
    res, xi = _adaptation_step(
        titles[1], 'eq. (70)/(84), consistent form', M, UAs, To, U, UD,
        Cau, Syi, mu, lip, acts, rhos, base.names, gamma_bound, terms2,
        solver, options)
    res.checks = step1.checks + res.checks
    res.require_ok()
    q = UD.shape[1]
    res.info['steps'] = [step1.to_dict()]
    return (res, R, res.variables['L'] @ Syi,
            _sigma(xi, res.variables, r, acts, rhos, base.names),
            dict(P2=np.eye(q), S2=res.variables['tau'] * np.eye(q),
                 step1_P1=step1.variables['P']))


def _kalman_weights(kalman, form, standby, p, scl):
    """The Kalman first stage's noise and intensity in the solved
    coordinates (None without `kalman`)."""
    if kalman is None:
        return None
    if not isinstance(kalman, Mapping):
        raise TypeError("'kalman' must be a dict with 'noise_std', "
                        "'noise_sample' and 'intensity'")
    unknown = set(kalman) - {'noise_std', 'noise_sample', 'intensity'}
    if unknown:
        raise ValueError(f"'kalman' has the unknown key "
                         f"{sorted(unknown)[0]!r} (noise_std, noise_sample, "
                         f"intensity)")
    missing = [k for k in ('noise_std', 'noise_sample', 'intensity')
               if k not in kalman]
    if missing:
        raise ValueError(f"'kalman' needs {missing[0]!r}")
    if form == 'diagonal':
        raise ValueError("'kalman' sets the coupled form's first stage; "
                         "form='diagonal' has none (use 'auto' or "
                         "'coupled')")
    if standby:
        raise ValueError("'kalman' has no standby gains yet (the "
                         "pseudo-measurement fbar = 0 has no noise to "
                         "weigh); use standby=False")
    sd = np.asarray(kalman['noise_std'], dtype=float).reshape(-1)
    if sd.shape != (p,) or not np.all(np.isfinite(sd)) or \
            not np.all(sd > 0):
        raise ValueError(f"'kalman'['noise_std'] must be {p} positive finite "
                         f"numbers (a noise-free channel would take an "
                         f"unbounded gain), got {kalman['noise_std']!r}")
    ts = number(kalman['noise_sample'], "kalman['noise_sample']")
    qd = number(kalman['intensity'], "kalman['intensity']")
    for key, val in (('noise_sample', ts), ('intensity', qd)):
        if not (np.isfinite(val) and val > 0):
            raise ValueError(f"'kalman'[{key!r}] must be positive, got "
                             f"{val!r}")
    # Held noise of std sigma over ts: white of intensity sigma^2 ts, on
    # the solved outputs S_y^-1 y.
    Wn = scl.Syi @ np.diag(sd * np.sqrt(ts))
    return dict(R=Wn @ Wn.T, intensity=qd)


def _kalman_stage(title, cases, Abar, Cbar, nrules, alpha, q, kf):
    """The Kalman first stage of the coupled form: per rule the
    stationary gain of its pair at the mean activation, shifted by twice
    the decay.  Returns a result holding the rules' mean Riccati solution
    ``X``, and the gains."""
    k = Cbar.shape[1]
    Q = np.zeros((k, k))
    Q[k - q:, k - q:] = kf['intensity'] * np.eye(q)
    Rinv = np.linalg.inv(kf['R'])
    gains, Xs = [], []
    for j in range(nrules):
        mine = [Ab for (_, jj, _), Ab in zip(cases, Abar) if jj == j]
        # Shifted by twice the decay: every mode of the rule's filter then
        # lies left of -2 alpha, one that no noise drives included.
        A = sum(mine) / len(mine) + 2 * alpha * np.eye(k)
        try:
            X = la.solve_continuous_are(A.T, Cbar.T, Q, kf['R'])
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise InfeasibleDesignError(
                title, 'Riccati', f"the stationary Kalman filter of rule "
                f"{j + 1}", detail=f"the Riccati equation has no "
                f"stabilising solution ({exc})") from None
        gains.append(X @ Cbar.T @ Rinv)
        Xs.append(X)
    return DesignResult(f"{title} (stationary Kalman gains)", gains={},
                        variables=dict(X=sum(Xs) / len(Xs)),
                        status='optimal',
                        solver='scipy.linalg.solve_continuous_are',
                        solve_time=0.0), gains


def _coupled_design(title, cases, C_R, S, Syi, To, UD, Cz, r, alpha, mus,
                    terms, gamma_bound, max_rate, solver, options, kf=None):
    """The coupled form (`_coupled_step`), its gains in the augmented
    coordinates and its checks; same return as `_diagonal_design`."""
    res, Rt, Gamma, xi = _coupled_step(
        f"{title}, coupled form of eq. (70) (departure D32)",
        'eq. (70), coupled Lyapunov function', cases, C_R, S, UD, Cz, r,
        alpha, mus, terms, gamma_bound, max_rate, solver, options, kf)
    res.checks = res.checks + _coupled_checks(cases, Rt, C_R, S @ C_R, UD,
                                              Gamma)
    res.require_ok()
    R = [To.T @ Rt[i] for i in range(r)]
    # Gamma acts on C_G e = S_y^-1 e_y; the law reads e_y.
    return res, R, Gamma @ Syi, _coupled_sigma(xi, res.variables, cases), {}


def _seen_by_law(CG, UD, tol=1e-9):
    """Whether the PD law sees d directly: ``C_G U D`` of full column rank.

    Otherwise the (2, 2) block of eq. (70) with ``P_e = diag(P_1, P_2)``
    is ``He(-Gamma_2 C_G U D) + S_2``, which is not negative on the null
    space of ``C_G U D`` whatever Gamma_2: the paper's form has no
    solution (departure D32).  Relative to ``||C_G|| ||U D||``.
    """
    M = CG @ UD
    scale = np.linalg.norm(CG, 2) * np.linalg.norm(UD, 2)
    if scale == 0:
        return False
    sv = np.linalg.svd(M, compute_uv=False)
    return bool(sv.size == UD.shape[1] and sv[-1] > tol * scale)


def _coupled_step(title, label, cases, C_R, S, UD, Cz, nrules, alpha, mu,
                  terms, gamma_bound, max_rate, solver, options, kf=None):
    """Theorem 3 with a full Lyapunov matrix, in two LMI stages (D32).

    The law reads ``C_G e = S C_R e`` (``e``: the observable part of
    ``e_au``).  With ``z = e_d + Gamma_2 C_G e`` the PD law's error is

        de = (A_i - R'_i C_R) e + U D z + G g~,   R'_i = R_i + U D Gamma_2 S
        dz = -Gamma_2 S C_R e + d-dot

    the error of an observer of ``(Abar_i, Cbar) = ([[A_i, U D], [0, 0]],
    [C_R, 0])`` with gain ``[R'_i; Gamma_2 S]``, whose bottom rows are
    common to all rules.  Stage 1 solves that observer with free gains
    (`observer_lmi`: decay alpha, the Lipschitz block, and the L2 gain from
    d-dot to the fault-estimate error ``Cz e`` minimised with the gains'
    norm; with `kf`, `_kalman_stage` and `_kalman_gains` instead).  Stage
    2 keeps its P and finds the gains of the PD structure nearest stage
    1's with ``He(P (Abar_i - Lbar_i Cbar)) + 2 alpha P < 0`` and
    ``||Gamma_2|| <= bound``.  Returns stage 2's result, ``R_i``,
    ``Gamma_2`` and the condition ``xi(alg, x, c, decay)``.
    """
    No, q = UD.shape
    pr, p = C_R.shape[0], S.shape[0]
    mu = np.asarray(mu, dtype=float)
    lip = bool(np.any(mu > 0))
    Cbar = np.hstack([C_R, np.zeros((pr, q))])
    Abar = [np.block([[A, UD], [np.zeros((q, No + q))]]) for _, _, A in cases]
    maps = [(np.vstack([GE, np.zeros((q, GE.shape[1]))]),
             np.hstack([arg, np.zeros((arg.shape[0], q))]))
            for GE, arg in terms]
    brl = (np.vstack([np.zeros((No, q)), np.eye(q)]),
           np.hstack([Cz, np.zeros((Cz.shape[0], q))]))
    if kf is None:
        first = observer_lmi(
            f"{title}, stage 1 (free gains)", [
                (lab, j, Ab, Cbar) for (lab, j, _), Ab in zip(cases, Abar)],
            maps[0][0], alpha, mu, 'Y', nrules, max_rate=max_rate,
            maps=maps, disturbance=brl).solve(solver=solver, **options)
        P = first.variables['P']
        Pinv = np.linalg.inv(P)
        free = [Pinv @ first.variables[f"Y{j}"] for j in range(nrules)]
    else:
        first, free = _kalman_stage(f"{title}, stage 1", cases, Abar, Cbar,
                                    nrules, alpha, q, kf)
        # (augmented_observer refuses a Lipschitz block before this.)
        return _kalman_gains(title, label, cases, first, free, S, UD, q,
                             No, nrules, alpha, Abar, Cbar, maps, solver,
                             options)

    lp = LMIProblem(f"{title}, stage 2 (common Gamma_2, P fixed)")
    lp.scalar('t')
    lp.matrix('Gamma', (q, p))
    for j in range(nrules):
        lp.matrix(f"R{j}", (No, pr))
    if lip:
        lp.scalar('kappa')
        lp.positive('kappa > 0', lambda alg, x: alg.scale(x['kappa'],
                                                          np.eye(1)))

    gain, xi = _coupled_condition(P, Abar, Cbar, S, cases, maps,
                                  mu if lip else None)

    for c, (lab, _, _) in enumerate(cases):
        lp.negative(label, lambda alg, x, c=c: xi(alg, x, c, alpha), rule=lab)
    for j in range(nrules):
        lp.positive(f"||[R'_{j}; Gamma_2 S] - stage 1's gain|| <= t",
                    lambda alg, x, j=j: alg.block([
                        [alg.scale(x['t'], np.eye(pr)),
                         (gain(alg, x, j) - free[j]).T],
                        [gain(alg, x, j) - free[j],
                         alg.scale(x['t'], np.eye(No + q))]]), strict=False)
    lp.positive(f"||Gamma_2|| <= {gamma_bound:g}", lambda alg, x: alg.block([
        [gamma_bound * np.eye(p), x['Gamma'].T],
        [x['Gamma'], gamma_bound * np.eye(q)]]), strict=False)
    lp.minimize(lambda alg, x: x['t'])
    res = lp.solve(solver=solver, **options)
    x = res.variables
    x['P'] = P
    Gamma2 = x['Gamma']
    R = [x[f"R{j}"] - UD @ Gamma2 @ S for j in range(nrules)]
    res.checks = first.checks + res.checks
    res.info['steps'] = [first.to_dict()]
    # Stage 1's L2 bound (stage 2 moves the gains by t).
    res.info['attenuation'] = float(np.sqrt(max(first.variables['g'], 0.0)))
    res.info['gain_change'] = float(x['t'])
    return res, R, Gamma2, xi


def _coupled_condition(P, Abar, Cbar, S, cases, maps, mu):
    """Eq. (70) with the coupled function at a fixed P: the PD structure's
    gain ``[R'_j; Gamma_2 S]`` and the condition ``xi(alg, x, c, decay)``
    of case c (mu: the cases' Lipschitz constants, None without the
    block)."""
    def gain(alg, x, j):
        return alg.block([[x[f"R{j}"]], [alg.mm(x['Gamma'], S)]])

    def xi(alg, x, c, decay):
        body = alg.he(alg.mm(P, Abar[c]) - alg.mm(
            P, gain(alg, x, cases[c][1]), Cbar)) + 2 * decay * P
        GE, arg = maps[c]
        return lipschitz_block(alg, x, body, P @ GE,
                               None if mu is None else mu[c], GE.shape[1],
                               arg)
    return gain, xi


def _kalman_gains(title, label, cases, first, free, S, UD, q, No, nrules,
                  alpha, Abar, Cbar, maps, solver, options):
    """Stage 2 of the Kalman first stage: the PD structure takes the
    rules' mean disturbance row as its common ``Gamma_2 S`` and each
    rule's state rows as ``R'_i``.  One Lyapunov matrix for every rule and
    activation is then found for these gains (an LMI in P alone, started
    from the mean of the frozen closed loops' own), and eq. (70) with the
    coupled function is checked at it."""
    drow = sum(g[No:] for g in free) / nrules
    Gamma = drow @ np.linalg.inv(S)
    x = {f"R{j}": free[j][:No] for j in range(nrules)}
    x.update(Gamma=Gamma, t=float(max(
        np.linalg.norm(free[j][No:] - drow, 2) for j in range(nrules))))
    closed = [Ab - np.vstack([x[f"R{cases[c][1]}"], Gamma @ S]) @ Cbar
              for c, Ab in enumerate(Abar)]
    # A common Lyapunov matrix: the mean of each frozen closed loop's own
    # (``(A_c + alpha I)' P_c + P_c (A_c + alpha I) = -I``, scaled to unit
    # trace) starts it; eq. (70) is then checked with it at every case.
    Ps = []
    for (lab, _, _), A_ in zip(cases, closed):
        As = A_ + alpha * np.eye(A_.shape[0])
        worst = float(np.max(np.linalg.eigvals(As).real))
        if not worst < 0:
            raise InfeasibleDesignError(
                title, 'verification', "the Kalman gains' frozen error "
                "dynamics decay at 'decay'", lab, worst, detail="the gains "
                "of the rules' mean activation and mean disturbance row do "
                "not meet the decay at this rule and activation")
        Pc = la.solve_continuous_lyapunov(As.T, -np.eye(A_.shape[0]))
        Ps.append(Pc / np.trace(Pc))
    P0 = sum(Ps) / len(Ps)
    P0 = 0.5 * (P0 + P0.T)
    # That mean is close but not always enough: an LMI in P alone, posed
    # in the coordinates where it is I (so well conditioned), corrects it.
    w, E = np.linalg.eigh(P0)
    w = np.maximum(w, 1e-12 * w.max())      # P0 > 0 up to rounding
    T, Ti = E @ np.diag(np.sqrt(w)) @ E.T, E @ np.diag(w ** -0.5) @ E.T
    k = P0.shape[0]
    lp = LMIProblem(f"{title}, stage 2 (common P for the Kalman gains)")
    lp.symmetric('Pt', k)
    lp.scalar('pbar')
    lp.positive('Pt >= I', lambda alg, x_: x_['Pt'] - np.eye(k),
                strict=False)
    lp.positive('Pt <= pbar I', lambda alg, x_: alg.scale(
        x_['pbar'], np.eye(k)) - x_['Pt'], strict=False)
    for c, (lab, _, _) in enumerate(cases):
        At = T @ closed[c] @ Ti
        lp.negative("He(Pt At) + 2 alpha Pt", lambda alg, x_, At=At: alg.he(
            alg.mm(x_['Pt'], At)) + 2 * alpha * x_['Pt'], rule=lab)
    lp.minimize(lambda alg, x_: x_['pbar'])
    found = lp.solve(solver=solver, **options)
    P = T @ found.variables['Pt'] @ T
    x['P'] = P = 0.5 * (P + P.T)

    _, xi = _coupled_condition(P, Abar, Cbar, S, cases, maps, None)

    check = LMIProblem(f"{title}, stage 2 (Kalman gains, common Gamma_2)")
    for c, (lab, _, _) in enumerate(cases):
        check.negative(label, lambda alg, x, c=c: xi(alg, x, c, alpha),
                       rule=lab)
    checks = check.verify(x, 1e-7)
    for chk in checks:
        if not chk.ok:
            raise InfeasibleDesignError(
                check.design, 'verification', chk.condition, chk.rule,
                chk.margin, detail="the Kalman gains with the rules' mean "
                "disturbance row do not meet it with the common P found")
    res = DesignResult(check.design, {}, x, found.status, found.solver,
                       found.solve_time, checks, {})
    Gamma2 = x['Gamma']
    R = [x[f"R{j}"] - UD @ Gamma2 @ S for j in range(nrules)]
    res.checks = found.checks + res.checks
    res.info['steps'] = [first.to_dict(), found.to_dict()]
    res.info['gain_change'] = x['t']
    return res, R, Gamma2, xi


def _error_matrix(A, R, C_R, C_G, UD, Gamma2):
    """The PD law's error matrix on ``[e; e_d]`` (eq. 78, rho = 0); the
    law reads ``C_G e``."""
    M = A - R @ C_R
    G = Gamma2 @ C_G
    return np.block([[M, UD], [-G @ (np.eye(M.shape[0]) + M), -G @ UD]])


def _coupled_checks(cases, R, C_R, C_G, UD, Gamma2):
    """Independent check of a coupled design: the error matrix of the law
    as the block runs it, Hurwitz at every case."""
    checks = []
    for lab, j, A in cases:
        worst = float(np.max(np.linalg.eigvals(_error_matrix(
            A, R[j], C_R, C_G, UD, Gamma2)).real))
        checks.append(Check("PD error dynamics Hurwitz", lab, worst, True,
                            worst < 0))
    return checks


def _coupled_sigma(xi, x, cases):
    """``lambda_min(-Xi)`` per case (Xi without the decay term; rho = 0,
    keyed as `_sigma` keys the diagonal form)."""
    sigma = {}
    for c, (lab, _, _) in enumerate(cases):
        mat = xi(NUMPY_ALGEBRA, x, c, 0.0)
        sigma[f"{lab},rho=0"] = float(
            -np.linalg.eigvalsh(0.5 * (mat + mat.T))[-1])
    return sigma
