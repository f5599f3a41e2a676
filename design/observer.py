"""Lipschitz fuzzy observers: Theorem 2 (eq. 32) and the isolation bank (51).

The observer ``dxhat = sum h_i [(A_i + A_s) xhat + (B_i + B_s) u +
g_i(xhat) + H_i (yhat - y)]`` has error dynamics ``de = sum h_i [(A_i +
A_s + H_i C_i) e + g_i(xhat) - g_i(x)]``.  With ``H_i = P^-1 Y_i`` and
``||g_i(a) - g_i(b)|| <= mu_i ||a - b||``, ``V = e'Pe`` decreases when,
for every rule (the grade-free form of eq. 32, departure D8 of
docs/departures.md)::

    [[He(P (A_i + A_s)) + Y_i C_i + C_i' Y_i' + kappa mu_i^2 I + Q, P],
     [P,                                                  -kappa I]] < 0.

Here ``Q = 2 alpha P`` (alpha the requested decay rate, so ``V`` decays at
least as ``exp(-2 alpha t)``) and the gains of smallest norm are sought.
The objective keeps both the gains and the conditioning of P small (``||Y_i||
<= rho``, ``I <= P <= pbar I``, minimise ``rho + pbar``), since
``lambda_max(P) / lambda_min(P)`` enters the thresholds.  The threshold
figure of eq. (40) is ``lambda = lambda_min(Q) / lambda_max(P)``.

The isolation bank (eq. 51) is the same design with the outputs of each
candidate faulty set removed.  A subset whose remaining sensors leave a
mode unobservable cannot satisfy the strict LMI (departure D23 of
docs/departures.md); if the
unobservable subspace is common to the rules and invariant under them, the
observer is designed on the observable part ``z = T x``, whose reduced
residual that mode cannot reach; otherwise the subset is reported as not
isolable.  States and outputs can be scaled before solving, since the
observability matrices of such models are poorly conditioned.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import itertools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
import scipy.linalg as la

from ._options import count, number
from .lmi import observer_lmi
from .models import vertices
from .result import Check, InfeasibleDesignError, StructuralInfeasibilityError

from .models import Model
from .result import DesignResult

__all__ = ['observability', 'lipschitz_observer', 'isolation_bank',
           'IsolationBank', 'IsolationObserver', 'check_decay']


def _scales(scale, size, argname):
    if scale is None:
        return np.ones(size)
    s = np.asarray(scale, dtype=float).reshape(-1)
    if s.size != size or np.any(~np.isfinite(s)) or np.any(s <= 0):
        raise ValueError(f"'{argname}' must be {size} positive numbers")
    return s


def observability(A: ArrayLike, C: ArrayLike,
                  tol: float = 1e-09) -> dict[str, Any]:
    """Observability and detectability of (A, C) by the PBH test.

    Parameters
    ----------
    A : array_like, shape (n, n)
    C : array_like, shape (p, n)
    tol : float, optional
        Relative singular-value tolerance of the rank decisions.

    Returns
    -------
    dict
        ``observable`` (bool), ``detectable`` (bool), ``rank`` of the
        observability matrix, ``unobservable`` (orthonormal basis, n x k,
        of the unobservable subspace), ``modes`` (eigenvalues that are
        unobservable) and ``conditioning`` (smallest over largest singular
        value of the observability matrix).

    Examples
    --------
    >>> A = np.array([[0.0, 1.0], [0.0, -1.0]])
    >>> info = design.observability(A, [[0.0, 1.0]])
    >>> info['observable'], info['detectable'], info['rank']
    (False, False, 1)
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    C = np.atleast_2d(np.asarray(C, dtype=float))
    n = A.shape[0]
    O = np.vstack([C @ np.linalg.matrix_power(A, k) for k in range(n)])
    sv = la.svdvals(O) if O.size else np.zeros(n)
    top = sv[0] if sv.size and sv[0] > 0 else 1.0
    rank = int(np.sum(sv > tol * top))
    _, _, Vt = la.svd(O) if O.size else (None, None, np.eye(n))
    basis = Vt[rank:].T
    modes = []
    for lam in np.linalg.eigvals(A):
        pbh = np.vstack([lam * np.eye(n) - A, C.astype(complex)])
        s = la.svdvals(pbh)
        if s[-1] <= tol * max(1.0, s[0]):
            modes.append(lam)
    detectable = all(np.real(lam) < -tol * max(1.0, np.abs(lam))
                     for lam in modes)
    return dict(observable=rank == n, detectable=detectable, rank=rank,
                unobservable=basis, modes=np.array(modes),
                conditioning=float(sv[min(n, sv.size) - 1] / top)
                if sv.size else 0.0)


def check_decay(pairs: Sequence[tuple[str, ArrayLike, ArrayLike]],
                decay: float, design: str, tol: float = 1e-09) -> None:
    """Raise before solving when unobservable modes forbid the decay rate.

    An error that lives in an unobservable subspace evolves with the
    open-loop modes there; no gain makes it decay faster.

    Parameters
    ----------
    pairs : sequence of (label, A, C)
    decay : float
        Requested decay rate alpha.
    design : str
        Name used in the message.
    tol : float, optional
        Relative tolerance of the PBH test (see `observability`).

    Raises
    ------
    StructuralInfeasibilityError
        Naming the rule, the mode and the largest admissible decay rate.

    Examples
    --------
    >>> A = np.array([[-1.0, 0.0], [0.0, -0.05]])
    >>> design.check_decay([('R1', A, [[1.0, 0.0]])], 0.1, 'demo')
    Traceback (most recent call last):
    ...
    design.result.StructuralInfeasibilityError: demo: rule R1 has the \
unobservable mode -0.05, so no gain gives a decay rate above 0.05; 'decay' \
= 0.1 is out of reach
    """
    for label, A, C in pairs:
        info = observability(A, C, tol)
        for lam in info['modes']:
            limit = -float(np.real(lam))
            if limit <= 0:
                raise StructuralInfeasibilityError(
                    design, f"{design}: rule {label} has the unobservable "
                    f"mode {complex(lam).real:.6g} (not detectable); no "
                    f"observer gain stabilises the error", label, limit)
            if decay >= limit:
                raise StructuralInfeasibilityError(
                    design, f"{design}: rule {label} has the unobservable "
                    f"mode {complex(lam).real:.6g}, so no gain gives a decay "
                    f"rate above {limit:.6g}; 'decay' = {decay:g} is out of "
                    f"reach", label, limit)


def lipschitz_observer(model: Model, decay: float = 0.1,
                       outputs: Sequence[int] | None = None,
                       lipschitz: float | Sequence[float] | None = None,
                       active: float = 1.0,
                       state_scale: ArrayLike | None = None,
                       output_scale: ArrayLike | None = None,
                       projection: ArrayLike | None = None,
                       max_rate: float | None = None,
                       disturbance: ArrayLike | None = None,
                       residual_scale: ArrayLike | None = None,
                       attenuation_weight: float = 1.0,
                       decouple: bool | str = 'auto', solver: str = 'clarabel',
                       name: str | None = None,
                       **options: Any) -> DesignResult:
    """Observer gains H_i of the paper's Theorem 2 (eq. 32).

    Parameters
    ----------
    model : IT2TSSystem or sequence of (A, B, C) local models
    decay : float, optional
        alpha > 0 with ``Q_d = 2 alpha P_d``.
    outputs : sequence of int, optional
        Rows of C used by the observer (all by default); the isolation
        bank passes the sensors it keeps.
    lipschitz : float or sequence, optional
        mu_i, overriding the model's declared constants.
    active : float, optional
        Variable-structure activation of the design model (default 1:
        ``A_i + A_s`` as in the paper).
    state_scale, output_scale : array_like, optional
        Positive scales: the LMI is solved for ``x = diag(s_x) xs`` and
        ``y = diag(s_y) ys``; gains are returned in original units.
    projection : array_like, shape (k, n), optional
        Design on ``z = T xs`` (xs the scaled state; rows of T orthonormal,
        spanning the complement of an invariant unobservable subspace);
        used by the bank.
    max_rate : float, optional
        Bound r on the speed of every mode of the frozen error systems,
        ``Re(lambda(A_i + H_i C_i)) >= -r``; without it a poorly
        conditioned pair of (A, C) can get modes at -1e3 that make any
        simulation stiff.
    disturbance : array_like, shape (n,) or (n, q), optional
        Disturbance input matrix D of the plant (``dx = ... + D d``, in
        the model's units).  The design then also bounds the L2 gain from
        d to the residual of the used outputs, each divided by its
        `residual_scale`, by ``info['attenuation']`` (the bounded-real
        lemma, see `observer_lmi`), and minimises it together with the
        gains: the residual generator is made insensitive to d as far as
        the kept sensors allow.
    residual_scale : array_like, shape (p,), optional
        Size of each output in the attenuated residual (for example the
        smallest fault of interest per sensor); `output_scale` by default.
    attenuation_weight : float, optional
        Weight of the squared gain bound in the objective.
    decouple : {'auto', True, False}, optional
        With a `disturbance`, True removes it exactly, which needs the
        used outputs to see it (``rank(C D) = rank(D)``, a common C and
        the full state): an unknown-input observer ``xhat = z + H_u y``
        with ``H_u = D (C D)^+`` and ``dz = T f_TS(xhat, u) + H_i (yhat -
        y)``, ``T = I - H_u C``, whose error ``de = (T A_i + H_i C) e``
        does not depend on d (``T D = 0``); the gains are designed for
        ``(T A_i, C)``.  False attenuates it (see `disturbance`).
        ``'auto'`` decouples where that is possible and feasible and
        attenuates elsewhere (``info['decoupling']`` says why not).
    solver : str, optional
    name : str, optional
        Name of the design in messages.
    **options
        Passed to `LMIProblem.solve`.

    Returns
    -------
    DesignResult
        ``gains['H']``: list of H_i acting on the residual ``yhat - y`` of
        the used outputs (original units): n x p_used gains of the state
        estimate, or, with a `projection`, k x p_used gains of
        ``z = Pi x`` where ``info['projection']`` is Pi and
        ``info['reconstruction']`` R gives ``xhat = R zhat``.
        ``variables``: P, Q = 2 alpha P, kappa, rho, Y_i (solved, scaled
        coordinates); ``info``: ``lambda`` (eq. 40) and ``cond_P``
        (``lambda_max(P) / lambda_min(P)``, eq. 43) in those coordinates,
        ``decay``, ``outputs``; with unknown-input decoupling also
        ``input_gain`` (H_u, n x p_used) and ``input_transform`` (T), in
        the model's units.

    Examples
    --------
    >>> sys = fuzzyt2.examples.paper_two_rule_system(structure='paper')
    >>> res = design.lipschitz_observer(sys, decay=0.2, lipschitz=0.1)
    >>> [H.shape for H in res.gains['H']], bool(res.info['lambda'] > 0)
    ([(5, 5), (5, 5)], True)
    """
    if decouple == 'auto' and disturbance is not None:
        # Exact decoupling where it is possible and its LMI feasible;
        # attenuation otherwise.
        kw = dict(decay=decay, outputs=outputs, lipschitz=lipschitz,
                  active=active, state_scale=state_scale,
                  output_scale=output_scale, projection=projection,
                  max_rate=max_rate, disturbance=disturbance,
                  residual_scale=residual_scale,
                  attenuation_weight=attenuation_weight, solver=solver,
                  name=name, **options)
        try:
            return lipschitz_observer(model, decouple=True, **kw)
        except InfeasibleDesignError as exc:
            res = lipschitz_observer(model, decouple=False, **kw)
            res.info['decoupling'] = f"not used: {exc}"
            return res
    alpha = number(decay, 'decay')
    if alpha <= 0:
        raise ValueError(f"'decay' must be positive, got {decay!r}")
    v = vertices(model, active, lipschitz=lipschitz)
    if v.C[0] is None:
        raise ValueError("'model' has no output matrices C_i")
    n, p = v.nstates, v.noutputs
    rows = list(range(p)) if outputs is None else [int(k) for k in outputs]
    if not rows or any(not 0 <= k < p for k in rows) or \
            len(set(rows)) != len(rows):
        raise ValueError(
            f"'outputs' must be distinct indices of the {p} outputs, got "
            f"{outputs!r}")
    sx = _scales(state_scale, n, 'state_scale')
    sy = _scales(output_scale, p, 'output_scale')[rows]
    T = np.eye(n) if projection is None else \
        np.atleast_2d(np.asarray(projection, dtype=float))
    if T.shape[1] != n or not np.allclose(T @ T.T, np.eye(T.shape[0]),
                                          atol=1e-9):
        raise ValueError("'projection' must have orthonormal rows of length "
                         f"{n}")
    k = T.shape[0]
    # Scaled coordinates xs = Sx^-1 x; the reduced state is z = T xs.
    Sx, Sxi = np.diag(sx), np.diag(1 / sx)
    Syi = np.diag(1 / sy)
    Dm = None
    if disturbance is not None:
        Dm = np.asarray(disturbance, dtype=float)
        Dm = Dm[:, None] if Dm.ndim == 1 else Dm
        if Dm.ndim != 2 or Dm.shape[0] != n or not np.all(np.isfinite(Dm)):
            raise ValueError(f"'disturbance' must be a finite matrix with {n} "
                             f"rows, got shape {np.shape(disturbance)}")
    if decouple not in ('auto', True, False):
        raise ValueError(f"'decouple' must be 'auto', True or False, got "
                         f"{decouple!r}")
    # Unknown-input decoupling (scaled coordinates): H_u = D (C D)^+.
    Tu = np.eye(n)
    Hu = None
    if Dm is not None and decouple is True:
        Cs, Ds = Syi @ v.C[0][rows] @ Sx, Sxi @ Dm
        CD = Cs @ Ds
        rank = np.linalg.matrix_rank
        why = None
        if projection is not None:
            why = "the observer estimates only part of the state"
        elif not all(np.allclose(c, v.C[0]) for c in v.C):
            why = "the rules' output matrices differ"
        elif rank(CD, tol=1e-9 * max(np.abs(CD).max(), 1e-300)) != rank(Ds):
            why = (f"rank(C D) = {rank(CD)} < rank(D) = {rank(Ds)}: the used "
                   f"outputs do not see the disturbance")
        if why:
            raise StructuralInfeasibilityError(
                name or "Theorem 2 (Lipschitz observer)",
                f"no unknown-input decoupling: {why}")
        Hu = Ds @ np.linalg.pinv(CD)
        Tu = np.eye(n) - Hu @ Cs
    A = [T @ Tu @ Sxi @ a @ Sx @ T.T for a in v.A]
    C = [Syi @ c[rows] @ Sx @ T.T for c in v.C]
    mu = v.lipschitz
    # The nonlinear terms in the solved coordinates: they enter through
    # T Sx^-1 and read x = Sx T' z, so scaling loses nothing (a plain
    # ||g~|| <= mu ||e|| would cost the factor max(s_x) / min(s_x)).
    maps = [v.lipschitz_terms(i, T @ Tu @ Sxi, Sx @ T.T)
            for i in range(v.nrules)]

    title = name or "Theorem 2, eq. (32) (Lipschitz observer)"
    check_decay(list(zip(v.names, A, C)), alpha, title)
    perf = None
    if Dm is not None and Hu is None:
        sz = _scales(output_scale if residual_scale is None else
                     residual_scale, p, 'residual_scale')[rows]
        # The error xhat - x is driven by -D d; z is the residual of the
        # used outputs in units of residual_scale (the rules share C here
        # or the first rule's is used: the bank's models have C = I).
        perf = (-(T @ Sxi @ Dm), np.diag(1 / sz) @ v.C[0][rows] @ Sx @ T.T)
    # -C: the helper writes He(P A - Y C); eq. (32) has + Y_i C_i.
    lp = observer_lmi(title, [(v.names[i], i, A[i], -C[i])
                              for i in range(v.nrules)], np.eye(k), alpha,
                      mu, 'Y', v.nrules, bound_P=True, max_rate=max_rate,
                      maps=maps, disturbance=perf,
                      attenuation_weight=attenuation_weight)

    def recover(x):
        # Gains of the solved coordinates, acting on the scaled residual.
        Hs = [np.linalg.inv(x['P']) @ x[f"Y{i}"] for i in range(v.nrules)]
        if projection is None:
            # Full state: x = Sx xs, residual in original units.
            info = {'projection': np.eye(n), 'reconstruction': np.eye(n)}
            if Hu is not None:
                info.update(input_gain=Sx @ Hu @ Syi,
                            input_transform=Sx @ Tu @ Sxi)
            return {'H': [Sx @ h @ Syi for h in Hs], 'H_solved': Hs}, info
        return {'H': [h @ Syi for h in Hs], 'H_solved': Hs}, \
            {'projection': T @ Sxi, 'reconstruction': Sx @ T.T}

    res = lp.solve(solver=solver, gains=recover, **options)
    P = res.variables['P']
    res.variables['Q'] = 2 * alpha * P
    for i, Hs in enumerate(res.gains['H_solved']):
        worst = float(np.max(np.linalg.eigvals(A[i] + Hs @ C[i]).real))
        res.checks.append(Check("A_i + H_i C_i Hurwitz", v.names[i], worst,
                                True, worst < 0))
    eig = np.linalg.eigvalsh(P)
    res.info.update(decay=alpha, outputs=rows, cond_P=float(eig[-1] / eig[0]),
                    **{'lambda': float(2 * alpha * eig[0] / eig[-1])})
    if perf is not None:
        g = float(np.asarray(res.variables['g']).reshape(-1)[0])
        res.info['attenuation'] = float(np.sqrt(max(g, 0.0)))
    if Hu is not None:
        # Exact decoupling, checked: T D = 0 in the model's units.
        TD = res.info['input_transform'] @ Dm
        worst = float(np.max(np.abs(Sxi @ TD)))
        res.checks.append(Check("T D = 0 (disturbance decoupled)", 'all',
                                worst, False, worst <= 1e-9 * max(
                                    1.0, float(np.abs(Sxi @ Dm).max()))))
        res.info['attenuation'] = 0.0
    return res.require_ok()


@dataclass
class IsolationObserver:
    """One observer of the bank: the design for one candidate faulty set.

    Attributes
    ----------
    faulty : tuple of int
        Outputs assumed faulty (ignored by this observer).
    kept : tuple of int
        Outputs the observer uses.
    method : str
        ``'full'`` (eq. 51 as printed), ``'observable part'`` (designed on
        ``z = T x``), or ``'not isolable'``.
    result : DesignResult or None
    projection : ndarray
        T, rows spanning the estimated part of the state.
    reason : str
        Why the subset is not isolable, or how it was built.
    labels : list of str
        Output names, for `name`.
    """
    faulty: tuple
    kept: tuple
    method: str
    result: object = None
    projection: np.ndarray = None
    reason: str = ''
    labels: list = field(default_factory=list)

    @property
    def isolable(self) -> bool:
        return self.result is not None

    @property
    def name(self) -> str:
        names = [self.labels[k] if self.labels else str(k)
                 for k in self.faulty]
        return "not " + "&".join(names)


@dataclass
class IsolationBank:
    """Designs of all isolation observers for m faults among p sensors.

    Attributes
    ----------
    observers : list of IsolationObserver
        One per candidate faulty set, in lexicographic order.
    nfaults : int
        m, the bank's hypothesis on the number of faulty sensors.
    labels : list of str
        Output names.
    """
    observers: list
    nfaults: int
    labels: list

    def __iter__(self):
        return iter(self.observers)

    def __len__(self):
        return len(self.observers)

    @property
    def isolable(self) -> list[tuple[int, ...]]:
        """Faulty sets whose observer exists."""
        return [o.faulty for o in self.observers if o.isolable]

    def structure_matrix(self) -> NDArray[np.int_]:
        """Rows: observers; columns: sensors; 1 where a sensor is used.

        Row m zeroes the sensors of the m-th candidate faulty set, as in a
        fault signature (structure) matrix.
        """
        p = len(self.labels)
        S = np.zeros((len(self.observers), p), dtype=int)
        for row, obs in enumerate(self.observers):
            S[row, list(obs.kept)] = 1
        return S

    def summary(self) -> str:
        lines = [f"isolation bank: {len(self.observers)} observers for "
                 f"{self.nfaults} faulty sensors of {len(self.labels)}"]
        for obs in self.observers:
            lam = f", lambda {obs.result.info['lambda']:.3g}" \
                if obs.isolable else ''
            lines.append(f"  {obs.name}: {obs.method}{lam}; {obs.reason}")
        return "\n".join(lines)


def _common_unobservable(v, rows, sx, tol):
    """Span of the rules' unobservable subspaces (scaled coordinates)."""
    bases, reports = [], []
    for a, c in zip(v.A, v.C):
        a_s = np.diag(1 / sx) @ a @ np.diag(sx)
        c_s = c[rows] @ np.diag(sx)
        rep = observability(a_s, c_s, tol)
        reports.append(rep)
        if rep['unobservable'].size:
            bases.append(rep['unobservable'])
    if not bases:
        return None, reports
    U = la.orth(np.hstack(bases), rcond=1e-8)
    return U, reports


def isolation_bank(model: Model, faults: int = 2, decay: float = 0.1,
                   lipschitz: float | Sequence[float] | None = None,
                   active: float = 1.0, state_scale: ArrayLike | None = None,
                   output_scale: ArrayLike | None = None, tol: float = 1e-09,
                   coupling_tol: float = 0.001, max_rate: float | None = None,
                   disturbance: ArrayLike | None = None,
                   residual_scale: ArrayLike | None = None,
                   attenuation_weight: float = 1.0, solver: str = 'clarabel',
                   **options: Any) -> IsolationBank:
    """Design the whole bank of isolation observers of eq. (51).

    One observer per set of `faults` sensors assumed faulty: it ignores
    those outputs (the paper's ``C^r_ks``), so its reduced residual stays
    small exactly when the faults are in that set.  The paper's case is 2
    faults among 5 sensors: 10 observers.

    Parameters
    ----------
    model : IT2TSSystem or sequence of (A, B, C) local models
    faults : int, optional
        m, the number of simultaneous sensor faults (``1 <= m < p``).
    decay, lipschitz, active, state_scale, output_scale, max_rate, solver
        As in `lipschitz_observer`.
    disturbance, residual_scale, attenuation_weight
        As in `lipschitz_observer`: each observer then also attenuates
        the disturbance in its reduced residual.
    tol : float, optional
        Rank tolerance of the observability analysis.
    coupling_tol : float, optional
        Largest relative coupling ``||T A_i U||/||A_i||`` between the
        observable part and an unobservable subspace U that still allows
        a reduced observer.  Rules linearised at different points have
        slightly different unobservable directions (about 1e-5 for the
        winged cone's V-h mode); the neglected coupling acts on the reduced
        error as a small disturbance, reported in the observer's reason.
    **options
        Passed to `LMIProblem.solve`.

    Returns
    -------
    IsolationBank
        One `IsolationObserver` per subset, in lexicographic order; each
        says how it was built or why the subset is not isolable.

    Examples
    --------
    >>> sys = fuzzyt2.examples.paper_two_rule_system(structure='paper')
    >>> bank = design.isolation_bank(sys, faults=2, lipschitz=0.05)
    >>> len(bank), bank.structure_matrix()[0].tolist()
    (10, [0, 0, 1, 1, 1])
    """
    v = vertices(model, active, lipschitz=lipschitz)
    if v.C[0] is None:
        raise ValueError("'model' has no output matrices C_i")
    p, n = v.noutputs, v.nstates
    m = count(faults, 'faults')
    if not 1 <= m < p:
        raise ValueError(
            f"'faults' must satisfy 1 <= m < p = {p}, got {faults!r}")
    sx = _scales(state_scale, n, 'state_scale')
    labels = v.output_labels or [f"y[{k}]" for k in range(p)]
    observers = []
    for faulty in itertools.combinations(range(p), m):
        kept = tuple(k for k in range(p) if k not in faulty)
        U, reports = _common_unobservable(v, list(kept), sx, tol)
        tag = "&".join(labels[k] for k in faulty)
        name = f"eq. (51) observer ignoring {tag}"
        if U is None:
            proj, method = None, 'full'
            how = "all rules observable from the kept sensors"
        else:
            proj = la.null_space(U.T).T
            coupling = max(
                np.linalg.norm(proj @ (np.diag(1 / sx) @ a @ np.diag(sx)) @ U)
                / max(1e-300, np.linalg.norm(a)) for a in v.A)
            modes = np.concatenate([r['modes'] for r in reports])
            if proj.shape[0] == 0 or coupling > coupling_tol:
                observers.append(IsolationObserver(
                    faulty, kept, 'not isolable', None, None,
                    f"unobservable modes {np.round(modes, 6).tolist()} with "
                    f"coupling {coupling:.2e} to the observable part",
                    labels))
                continue
            method = 'observable part'
            how = (f"unobservable subspace of dimension {U.shape[1]} "
                   f"(modes {np.round(modes, 6).tolist()}) removed, relative "
                   f"coupling {coupling:.1e}; the reduced residual does not "
                   f"depend on it")
        try:
            res = lipschitz_observer(
                model, decay=decay, outputs=kept, lipschitz=lipschitz,
                active=active, state_scale=sx, output_scale=output_scale,
                projection=proj if proj is not None else None,
                max_rate=max_rate, disturbance=disturbance,
                residual_scale=residual_scale,
                attenuation_weight=attenuation_weight, solver=solver,
                name=name, **options)
        except InfeasibleDesignError as exc:
            observers.append(IsolationObserver(
                faulty, kept, 'not isolable', None, proj,
                f"LMI infeasible: {exc}", labels))
            continue
        observers.append(IsolationObserver(
            faulty, kept, method, res, res.info['projection'], how, labels))
    return IsolationBank(observers, m, labels)
