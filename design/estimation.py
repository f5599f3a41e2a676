"""Theorem 3 of the paper: the adaptive augmented observer, and a PI baseline.

The augmented state ``x_au = [x; fbar]`` stacks the plant state and the
coordinates of the output perturbation ``x_fw = F_au fbar`` (eqs. 57-58,
``fbar = [f; w]`` when ``F_au = [F F_w]`` has full column rank), with
``E = [I 0]`` and ``C_au = [C F_au]``.  ``W = [E; C_au]`` has full column
rank and ``[U V] = (W'W)^-1 W'`` satisfies ``U E + V C_au = I`` (eq. 60).

The paper prints ``C_au = [C I_5]``, that is ``F_au = I``: every sensor may
carry its own perturbation, so any state trajectory can be explained by
sensor faults and the state modes are unobservable (the error of x then
decays only as fast as the open-loop A_i).  Once isolation has fixed F, the
observer is built for ``F_au`` spanning ``[F F_w]``, as the paper's
least-squares form of eq. (60) implies; ``F=None`` keeps the literal
identity.  The observer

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

`pi_observer` designs the baseline that assumes a constant disturbance
(``ddhat = -Gamma_I e_y``) as an observer of the pair ``([[U A_au, U D],
[0, 0]], [C_au, 0])``.
"""

import numpy as np

from .algebra import NUMPY_ALGEBRA
from ._options import number
from .lmi import LMIProblem, lipschitz_block, observer_lmi
from .models import vertices
import scipy.linalg as la

from .observer import check_decay, observability
from .result import (Check, InfeasibleDesignError,
                     StructuralInfeasibilityError)

__all__ = ['augmented_observer', 'pi_observer', 'augmented_matrices']


def augmented_matrices(C, F=None):
    """U, V and C_au of the augmented descriptor (eqs. 58-60).

    Parameters
    ----------
    C : array_like, shape (p, n)
    F : array_like, shape (p, k), optional
        Directions of the output perturbation (full column rank); the
        identity (the paper's literal ``C_au = [C I]``) by default.

    Returns
    -------
    U : ndarray, shape (n + k, n)
    V : ndarray, shape (n + k, p)
    C_au : ndarray, shape (p, n + k)

    Examples
    --------
    >>> C = np.eye(3)
    >>> F = np.array([[1.0], [0.0], [0.0]])
    >>> U, V, Cau = design.augmented_matrices(C, F)
    >>> E = np.hstack([np.eye(3), np.zeros((3, 1))])
    >>> bool(np.allclose(U @ E + V @ Cau, np.eye(4)))
    True
    """
    C = np.atleast_2d(np.asarray(C, dtype=float))
    p, n = C.shape
    F = _directions(F, p)
    k = F.shape[1]
    Cau = np.hstack([C, F])
    W = np.vstack([np.hstack([np.eye(n), np.zeros((n, k))]), Cau])
    if np.linalg.matrix_rank(W) < n + k:
        raise ValueError("'F' must have full column rank (and its range "
                         "must not meet the range of C in a way that hides "
                         "the state): [E; C_au] is rank deficient")
    Wp = np.linalg.solve(W.T @ W, W.T)
    return Wp[:, :n], Wp[:, n:], Cau


def _directions(F, p):
    """F as a checked (p, k) array (the identity when None)."""
    F = np.eye(p) if F is None else np.atleast_2d(np.asarray(F, dtype=float))
    if F.shape[0] != p or not np.all(np.isfinite(F)):
        raise ValueError(f"'F' must be finite with {p} rows, got shape "
                         f"{F.shape}")
    return F


def _activations(model, active):
    if active is None:
        has = getattr(model, 'structure', None) is not None
        return [0.0, 1.0] if has else [0.0]
    vals = [float(a) for a in np.atleast_1d(active)]
    if not vals:
        raise ValueError("'active' is empty")
    return vals


def _common_C(v):
    if v.C[0] is None:
        raise ValueError("'model' has no output matrices C_i")
    for name, c in zip(v.names, v.C):
        if not np.allclose(c, v.C[0]):
            raise ValueError(
                f"rule '{name}': the augmented observer needs the same C in "
                f"every rule (C measures sensors, eq. 5)")
    return v.C[0]


def _disturbance(D, n):
    D = np.asarray(D, dtype=float)
    if D.ndim < 2:
        D = D.reshape(-1, 1)
    if D.shape[0] != n or not np.all(np.isfinite(D)):
        raise ValueError(f"'D' must be finite with {n} rows, got shape "
                         f"{D.shape}")
    return D


def _inverse_scale(output_scale, p):
    """``S_y^-1`` from optional output scales (identity when None)."""
    if output_scale is None:
        return np.eye(p)
    sy = np.asarray(output_scale, dtype=float).reshape(-1)
    if sy.size != p or not np.all(np.isfinite(sy)) or np.any(sy <= 0):
        raise ValueError(f"'output_scale' must be {p} positive numbers")
    return np.diag(1.0 / sy)


class _Scaling:
    """Coordinates a design is solved in, and the way back.

    With state scales s_x (and output scales s_y) the design runs on
    ``x = S_x xs``, ``y = S_y ys`` and ``fbar = S_f fs`` (s_f: the size of
    each perturbation direction in scaled outputs, so F_s has unit
    columns), i.e. ``x_au = T z`` with ``T = diag(S_x, S_f)``.  Without
    state scales everything is the identity and the outputs are scaled
    inside the laws only (the original behaviour).
    """

    def __init__(self, n, p, F, state_scale, output_scale):
        self.scaled = state_scale is not None
        k = F.shape[1]
        if not self.scaled:
            self.Sx = self.Sxi = np.eye(n)
            self.Sy = self.Syi = np.eye(p)
            self.Sfi = np.eye(k)
            self.law_Syi = _inverse_scale(output_scale, p)
        else:
            sx = np.asarray(state_scale, dtype=float).reshape(-1)
            if sx.size != n or not np.all(np.isfinite(sx)) or np.any(
                    sx <= 0):
                raise ValueError(f"'state_scale' must be {n} positive "
                                 f"numbers")
            self.Sx, self.Sxi = np.diag(sx), np.diag(1.0 / sx)
            self.Syi = _inverse_scale(output_scale, p)
            self.Sy = np.diag(1.0 / np.diag(self.Syi))
            size = np.linalg.norm(self.Syi @ F, axis=0)
            if np.any(size == 0) or not np.all(np.isfinite(size)):
                raise ValueError("'F' has a zero column")
            self.Sfi = np.diag(size)
            self.law_Syi = np.eye(p)    # the outputs are scaled already
        # F_s = S_y^-1 F S_f: unit columns in the scaled outputs.
        self.F = self.Syi @ F @ np.diag(1.0 / np.diag(self.Sfi))
        self.T = la.block_diag(self.Sx, np.diag(1.0 / np.diag(self.Sfi)))
        self.Ti = la.block_diag(self.Sxi, self.Sfi)

    def physical(self, g):
        """Gains of the scaled design in the model's units (in place)."""
        if not self.scaled:
            return g
        T, Ti, Syi = self.T, self.Ti, self.Syi
        per = lambda key, f: [f(m) for m in g[key]]      # noqa: E731
        g['M'] = per('M', lambda m: T @ m @ Ti)
        g['M_s'] = T @ g['M_s'] @ Ti
        g['R'] = per('R', lambda m: T @ m @ Syi)
        g['N'] = per('N', lambda m: T @ m @ Syi)
        g['N_s'] = T @ g['N_s'] @ Syi
        g['U'] = T @ g['U'] @ self.Sxi
        g['V'] = T @ g['V'] @ Syi
        g['C_au'] = self.Sy @ g['C_au'] @ Ti
        if 'Gamma2' in g:
            g['Gamma2'] = g['Gamma2'] @ Syi
        if 'GammaI' in g:
            g['GammaI'] = per('GammaI', lambda m: m @ Syi)
        sb = g.get('standby')
        if sb is not None:
            both = la.block_diag(Syi, self.Sfi)
            sb['M'] = [T @ m @ Ti for m in sb['M']]
            sb['N'] = [T @ m @ Syi for m in sb['N']]
            sb['R'] = [T @ m @ both for m in sb['R']]
            if 'Gamma2' in sb:
                sb['Gamma2'] = sb['Gamma2'] @ Syi
            if 'GammaI' in sb:
                sb['GammaI'] = [m @ Syi for m in sb['GammaI']]
                sb['GammaF'] = [m @ self.Sfi for m in sb['GammaF']]
        return g

    def projection(self, Tu, extra=0, default=None):
        """Observable-part projection in the model's units (`default`,
        the solved one, where the two coincide)."""
        if not self.scaled or Tu.shape[1] == 0:
            return default
        T = la.block_diag(self.T, np.eye(extra))
        Tu = la.orth(T @ Tu)
        return la.null_space(Tu.T).T


def _setup(model, D, F, decay, lipschitz, active, state_scale=None,
           output_scale=None):
    """Checked arguments and the augmented matrices both designs share,
    in the coordinates of the design (`_Scaling`)."""
    alpha = number(decay, 'decay')
    if alpha <= 0:
        raise ValueError(f"'decay' must be positive, got {decay!r}")
    acts = _activations(model, active)
    base = vertices(model, 0.0, lipschitz=lipschitz)
    C = _common_C(base)
    n = base.nstates
    D = _disturbance(D, n)
    F = _directions(F, C.shape[0])
    scl = _Scaling(n, C.shape[0], F, state_scale, output_scale)
    Cs = scl.Syi @ C @ scl.Sx if scl.scaled else C
    U, V, Cau = augmented_matrices(Cs, scl.F if scl.scaled else F)
    k = Cau.shape[1] - n
    structure = getattr(model, 'structure', None)
    A_s = structure.A_s if structure is not None else np.zeros((n, n))
    sim = (lambda a: scl.Sxi @ a @ scl.Sx)
    UA = [U @ np.hstack([sim(a), np.zeros((n, k))]) for a in base.A]
    UAs = U @ np.hstack([sim(A_s), np.zeros((n, k))])
    return alpha, acts, base, scl.Sxi @ D, U, V, Cau, UA, UAs, scl


def _reduction(pairs, coupling_tol, tol=1e-9):
    """Observable-part projection of augmented pairs (identity if none).

    Returns (T_o, T_u, modes): rows of T_o span the complement of the
    union of the pairs' unobservable subspaces (columns of T_u).
    """
    bases, modes = [], []
    for _, A, C in pairs:
        info = observability(A, C, tol)
        if info['unobservable'].size:
            bases.append(info['unobservable'])
            modes += list(info['modes'])
    N = pairs[0][1].shape[0]
    if not bases:
        return np.eye(N), np.zeros((N, 0)), []
    unstable = [m_ for m_ in modes if np.real(m_) > tol * max(1.0, abs(m_))]
    if unstable:
        # An unstable unobservable error grows from rounding alone.
        raise StructuralInfeasibilityError(
            "Theorem 3 (augmented observer)",
            f"Theorem 3 (augmented observer): unobservable modes "
            f"{np.round(unstable, 6).tolist()} are unstable; no observer, "
            f"full or reduced, can estimate this fault set")
    Tu = la.orth(np.hstack(bases), rcond=1e-8)
    To = la.null_space(Tu.T).T
    for label, A, _ in pairs:
        coupling = np.linalg.norm(To @ A @ Tu) / max(np.linalg.norm(A),
                                                     1e-300)
        if coupling > coupling_tol:
            raise StructuralInfeasibilityError(
                "Theorem 3 (augmented observer)",
                f"Theorem 3 (augmented observer): rule {label} has "
                f"unobservable modes {np.round(modes, 6).tolist()} whose "
                f"subspace is not common to the rules (coupling "
                f"{coupling:.1e}); the observer cannot be reduced", label,
                coupling)
    return To, Tu, modes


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
    if form == 'coupled' or _seen_by_law(CG, UD):
        return form if form != 'auto' else 'diagonal'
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
    variables, checks)``; raises `InfeasibleDesignError` when a step is
    infeasible or fails its check."""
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
                 step1_P1=step1.variables['P']), res.checks)


def _coupled_design(title, cases, C_R, S, Syi, To, UD, Cz, r, alpha, mus,
                    terms, gamma_bound, max_rate, solver, options):
    """The coupled form (`_coupled_step`), its gains in the augmented
    coordinates and its checks; same return as `_diagonal_design`."""
    res, Rt, Gamma, xi = _coupled_step(
        f"{title}, coupled form of eq. (70) (departure D32)",
        'eq. (70), coupled Lyapunov function', cases, C_R, S, UD, Cz, r,
        alpha, mus, terms, gamma_bound, max_rate, solver, options)
    res.checks = res.checks + _coupled_checks(cases, Rt, C_R, S @ C_R, UD,
                                              Gamma)
    res.require_ok()
    R = [To.T @ Rt[i] for i in range(r)]
    # Gamma acts on C_G e = S_y^-1 e_y; the law reads e_y.
    return (res, R, Gamma @ Syi, _coupled_sigma(xi, res.variables, cases, 0.0),
            {}, res.checks)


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
                  terms, gamma_bound, max_rate, solver, options):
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
    norm).  Stage 2 keeps its P and finds the gains of the PD structure
    nearest stage 1's with ``He(P (Abar_i - Lbar_i Cbar)) + 2 alpha P < 0``
    and ``||Gamma_2|| <= bound``.  Returns stage 2's result, ``R_i``,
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
    first = observer_lmi(
        f"{title}, stage 1 (free gains)", [
            (lab, j, Ab, Cbar) for (lab, j, _), Ab in zip(cases, Abar)],
        maps[0][0], alpha, mu, 'Y', nrules, max_rate=max_rate,
        maps=maps, disturbance=brl).solve(solver=solver, **options)
    P = first.variables['P']
    Pinv = np.linalg.inv(P)
    free = [Pinv @ first.variables[f"Y{j}"] for j in range(nrules)]

    lp = LMIProblem(f"{title}, stage 2 (common Gamma_2, P fixed)")
    lp.scalar('t')
    lp.matrix('Gamma', (q, p))
    for j in range(nrules):
        lp.matrix(f"R{j}", (No, pr))
    if lip:
        lp.scalar('kappa')
        lp.positive('kappa > 0', lambda alg, x: alg.scale(x['kappa'],
                                                          np.eye(1)))

    def gain(alg, x, j):
        return alg.block([[x[f"R{j}"]], [alg.mm(x['Gamma'], S)]])

    def xi(alg, x, c, decay):
        body = alg.he(alg.mm(P, Abar[c]) - alg.mm(
            P, gain(alg, x, cases[c][1]), Cbar)) + 2 * decay * P
        GE, arg = maps[c]
        return lipschitz_block(alg, x, body, P @ GE, mu[c] if lip else None,
                               GE.shape[1], arg)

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


def _error_matrix(A, R, C_R, C_G, UD, Gamma2):
    """The PD law's error matrix on ``[e; e_d]`` (eq. 78, rho = 0); the
    law reads ``C_G e``."""
    M = A - R @ C_R
    G = Gamma2 @ C_G
    return np.block([[M, UD], [-G @ (np.eye(M.shape[0]) + M), -G @ UD]])


def _coupled_checks(cases, R, C_R, C_G, UD, Gamma2, tag=''):
    """Independent check of a coupled design: the error matrix of the law
    as the block runs it, Hurwitz at every case."""
    checks = []
    for lab, j, A in cases:
        worst = float(np.max(np.linalg.eigvals(_error_matrix(
            A, R[j], C_R, C_G, UD, Gamma2)).real))
        checks.append(Check(f"{tag}PD error dynamics Hurwitz", lab, worst,
                            True, worst < 0))
    return checks


def _coupled_sigma(xi, x, cases, rho_label):
    """``lambda_min(-Xi)`` per case (Xi without the decay term)."""
    return {f"{lab},rho={rho_label:g}": float(-np.linalg.eigvalsh(
        (lambda m: 0.5 * (m + m.T))(xi(NUMPY_ALGEBRA, x, c, 0.0)))[-1])
        for c, (lab, _, _) in enumerate(cases)}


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


def _tagged(checks, tag):
    for chk in checks:
        chk.condition = f"{tag}: {chk.condition}"
    return checks


def _zero_fault_rows(n, N):
    """``P_f = [0 I]``: the pseudo-measurement ``fbar = 0`` of standby."""
    return np.hstack([np.zeros((N - n, n)), np.eye(N - n)])


def augmented_observer(model, D, F=None, decay=0.1, lipschitz=None,
                       active=None, rate_range=(0.0, 0.0), gamma_bound=10.0,
                       d1=0.0, reduce=True, coupling_tol=1e-3,
                       output_scale=None, state_scale=None, standby=False,
                       form='auto', max_rate=None, solver='clarabel',
                       **options):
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
        (eq. 89), ``steps``.  Step 2 maximises tau in ``Xi <= -tau I`` with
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
    mu = base.lipschitz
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
    fallback = form == 'auto' and rhos == [0.0]
    form = _form(form, rate_range, CG, To @ UD)
    why = None
    if form == 'diagonal':
        try:
            out = _diagonal_design(
                ("Theorem 3 step 1 (e_au dynamics, Z_i = P_1 R_i)",
                 "Theorem 3, eq. (70) consistent form (step 2)"), cases,
                Cau, To, U, UD, Cau, Syi, UA, UAs, mu, lip, acts, rhos, base, gamma_bound, alpha, terms,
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
            options)
    res, R, Gamma2, sigma, extra, checks = out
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
        activations=acts, rate_range=(rho_lo, rho_hi))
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
            sb, R0, G0, sigma0, _, checks0 = _diagonal_design(
                ("Theorem 3 standby, step 1 (all sensors, fbar = 0)",
                 "Theorem 3 standby, eq. (70) (step 2)"), cases0, Cf, np.eye(N), U, UD, Cau, Syi,
                UA, UAs, mu, lip, acts, rhos, base, gamma_bound, alpha,
                terms0, [base.lipschitz_terms(i, scl.Sxi, Sel)
                         for i in range(r)], solver, options)
        else:
            sb, R0, G0, sigma0, _, checks0 = _coupled_design(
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
        checks += _tagged(checks0, 'standby')
    res.checks = checks
    scl.physical(res.gains)
    res.gains['D'] = scl.Sx @ D
    res.info['projection'] = scl.projection(Tu, default=To)
    # x_au = diag(scaling) x_au,s: the coordinates it was solved in.
    res.info['scaling'] = np.diag(scl.T).copy()
    return res.require_ok()


def pi_observer(model, D, F=None, decay=0.1, lipschitz=None, active=None,
                reduce=True, coupling_tol=1e-3, output_scale=None,
                state_scale=None, standby=False, attenuation=None,
                solver='clarabel', **options):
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
