"""A set of named LMI conditions that is solved, then verified.

`LMIProblem` stores decision variables and conditions as ``build(alg, v)``
functions (see `design.algebra`).  `LMIProblem.solve` compiles them into a
PICOS problem (strict conditions ``F < 0`` as ``F <= -eps I``), solves it
with the chosen solver, evaluates every condition again with numpy at the
returned values and raises `InfeasibleDesignError` unless the solver
reported success and every check passes.  When the solver reports
infeasibility and the conditions are tagged by rule, each rule's conditions
are solved alone to name the rule that fails.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
import picos

from .algebra import NUMPY_ALGEBRA, PICOS_ALGEBRA
from ._options import number, solve_options
from .result import (LIMIT_STATUSES, Check, DesignResult,
                     InfeasibleDesignError, SolverLimitError)
from .solver import solver_options

#: A condition or objective: (algebra, decision variables) -> a matrix
#: expression, a PICOS expression when solving and an ndarray when
#: verifying (the algebras of `design.algebra`).
Build = Callable[[Any, Mapping[str, Any]], Any]
#: `LMIProblem.solve`'s gains: decision values -> (gains, info).
Recover = Callable[[dict[str, Any]], tuple[dict[str, Any], dict[str, Any]]]
#: A case of `observer_lmi`: (label, gain index, A, C).
ObserverCase = tuple[str, int, NDArray[np.float64], NDArray[np.float64]]
#: A Lipschitz structure of `observer_lmi`: (G E, arg) or (G, None).
LipschitzMap = tuple[NDArray[np.float64], 'NDArray[np.float64] | None']

__all__ = ['LMIProblem', 'lipschitz_block', 'observer_lmi']


class _Condition:
    __slots__ = ('name', 'rule', 'build', 'strict')

    def __init__(self, name, rule, build, strict):
        self.name, self.rule, self.build, self.strict = \
            name, rule, build, strict


def lipschitz_block(alg: Any, x: Mapping[str, Any], top: Any, PG: Any,
                    mu: float | None, size: int,
                    arg: ArrayLike | None = None) -> Any:
    """Schur form of ``top + kappa mu^2 W + PG PG' / kappa``.

    ``[[top + kappa mu^2 W, PG], [PG', -kappa I]]`` bounds the cross term
    ``2 e' PG phi~`` of a Lipschitz nonlinearity ``||phi~|| <= mu ||arg
    e||`` (Lemma 1 of the paper, ``W = arg' arg``; ``W = I`` without
    `arg`); ``size`` is the dimension of phi~.  With ``mu = None`` (no
    nonlinear terms) the condition is just `top`, and no ``kappa`` is
    declared: a block that nothing needs would only let the solver push
    kappa to infinity.

    Parameters
    ----------
    alg : algebra
        `design.algebra.PICOS_ALGEBRA` or `design.algebra.NUMPY_ALGEBRA`.
    x : dict
        Decision variables; ``x['kappa']`` is used when `mu` is given.
    top : matrix
        The condition without the nonlinear term.
    PG : matrix
        Gain of phi~ in the cross term, shape (n, size).
    mu : float or None
        Lipschitz constant of phi~.
    size : int
        Dimension of phi~.
    arg : ndarray, shape (k, n), optional
        Map from e to the argument of the nonlinearity (the identity by
        default).

    Examples
    --------
    >>> from design.algebra import NUMPY_ALGEBRA as alg
    >>> blk = design.lipschitz_block(alg, {'kappa': 2.0}, -np.eye(2),
    ...                              np.eye(2), 0.5, 2)
    >>> blk.shape, float(blk[0, 0]), float(blk[2, 2])
    ((4, 4), -0.5, -2.0)

    A term that reads only the second coordinate weighs only it:

    >>> blk = design.lipschitz_block(alg, {'kappa': 2.0}, -np.eye(2),
    ...                              np.ones((2, 1)), 0.5, 1,
    ...                              arg=np.array([[0.0, 1.0]]))
    >>> float(blk[0, 0]), float(blk[1, 1])
    (-1.0, -0.5)
    """
    if mu is None:
        return top
    n = top.shape[0]
    W = np.eye(n) if arg is None else arg.T @ arg
    return alg.block([
        [top + alg.scale(x['kappa'], mu ** 2 * W), PG],
        [PG.T, alg.scale(-1.0 * x['kappa'], np.eye(size))]])


def _check_tolerances(strict_margin, tol):
    for label, val in (('strict_margin', strict_margin), ('tol', tol)):
        if not number(val, label) > 0:
            raise ValueError(f"'{label}' must be positive, got {val}")


class LMIProblem:
    """Named decision variables and matrix inequalities of one design.

    Parameters
    ----------
    design : str
        Name used in results and errors.

    Examples
    --------
    Lyapunov stability of a stable matrix:

    >>> A = np.array([[0.0, 1.0], [-2.0, -3.0]])
    >>> lp = design.LMIProblem('Lyapunov')
    >>> lp.symmetric('P', 2)
    >>> lp.positive('P > 0', lambda alg, v: v['P'])
    >>> lp.negative("A'P + PA < 0",
    ...             lambda alg, v: alg.he(alg.mm(A.T, v['P'])))
    >>> res = lp.solve()
    >>> res.status, bool(res.margin < 0)
    ('Solved', True)
    """

    def __init__(self, design: str) -> None:
        self.design = design
        self._vars = {}
        self._conditions = []
        self._equalities = []
        self._objective = None

    # -- declarations ---------------------------------------------------------
    def _declare(self, name, kind, shape):
        if name in self._vars:
            raise ValueError(f"variable {name!r} is declared twice")
        self._vars[name] = (kind, shape)

    def symmetric(self, name: str, n: int) -> None:
        """Declare a symmetric n x n decision matrix."""
        self._declare(name, 'sym', (int(n), int(n)))

    def matrix(self, name: str, shape: tuple[int, int]) -> None:
        """Declare a real decision matrix of the given shape."""
        self._declare(name, 'real', tuple(int(s) for s in shape))

    def scalar(self, name: str) -> None:
        """Declare a real decision scalar (returned as a float)."""
        self._declare(name, 'scalar', (1, 1))

    def negative(self, name: str, build: Build, rule: object = None,
                 strict: bool = True) -> None:
        """Add ``build(alg, v) < 0`` (``<= 0`` if not strict)."""
        self._conditions.append(_Condition(name, rule, build, strict))

    def positive(self, name: str, build: Build, rule: object = None,
                 strict: bool = True) -> None:
        """Add ``build(alg, v) > 0`` (``>= 0`` if not strict)."""
        self._conditions.append(_Condition(
            name, rule, lambda alg, v: -1.0 * build(alg, v), strict))

    def equal(self, name: str, build: Build) -> None:
        """Add the affine equality ``build(alg, v) == 0``."""
        self._equalities.append((name, build))

    def minimize(self, build: Build) -> None:
        """Minimise the scalar ``build(alg, v)``."""
        self._objective = ('min', build)

    def maximize(self, build: Build) -> None:
        """Maximise the scalar ``build(alg, v)``."""
        self._objective = ('max', build)

    @property
    def conditions(self) -> list[tuple[str, object]]:
        """Names and rules of the matrix inequalities, in order."""
        return [(c.name, c.rule) for c in self._conditions]

    # -- compile and solve ---------------------------------------------------
    def _compile(self, conditions, strict_margin):
        prob = picos.Problem()
        v = {}
        for name, (kind, shape) in self._vars.items():
            if kind == 'sym':
                v[name] = picos.SymmetricVariable(name, shape[0])
            elif kind == 'scalar':
                v[name] = picos.RealVariable(name)
            else:
                v[name] = picos.RealVariable(name, shape)
        for cond in conditions:
            expr = cond.build(PICOS_ALGEBRA, v)
            size = expr.shape[0]
            eps = strict_margin if cond.strict else 0.0
            if size == 1:
                prob.add_constraint(expr <= -eps)
            else:
                prob.add_constraint(expr << -eps * np.eye(size))
        for _, build in self._equalities:
            prob.add_constraint(build(PICOS_ALGEBRA, v) == 0)
        if self._objective is None:
            prob.set_objective('find')
        else:
            prob.set_objective(self._objective[0],
                               self._objective[1](PICOS_ALGEBRA, v))
        return prob, v

    @staticmethod
    def _status(solution):
        info = solution.info or {}
        if 'clarabel_status' in info:
            return info['clarabel_status']
        return f"{solution.problemStatus}/{solution.primalStatus}"

    @staticmethod
    def _success(solution):
        return solution.problemStatus == 'feasible' and \
            solution.primalStatus == 'optimal'

    def _run(self, conditions, solver, strict_margin, options):
        prob, v = self._compile(conditions, strict_margin)
        try:
            solution = prob.solve(**solver_options(solver, **options))
        except picos.SolutionFailure as exc:
            return None, None, f"failure ({exc})", 0.0
        values = None
        if self._success(solution):
            values = {}
            for name, var in v.items():
                kind, shape = self._vars[name]
                val = np.array(var.value if var.value is not None else 0.0,
                               dtype=float)
                if val.size != np.prod(shape):
                    # A variable no constraint uses: any value does.
                    val = np.zeros(shape)
                values[name] = float(val.reshape(-1)[0]) \
                    if kind == 'scalar' else val.reshape(shape)
        return solution, values, self._status(solution), \
            float(solution.searchTime or 0.0)

    def verify(self, values: Mapping[str, ArrayLike],
               tol: float = 1e-07) -> list[Check]:
        """Evaluate every condition with numpy at `values`.

        Returns
        -------
        list of Check
        """
        checks = []
        for cond in self._conditions:
            mat = np.atleast_2d(np.asarray(
                cond.build(NUMPY_ALGEBRA, values), dtype=float))
            sym = 0.5 * (mat + mat.T)
            eigs = np.linalg.eigvalsh(sym)
            margin = float(eigs[-1])
            scale = max(1.0, float(np.max(np.abs(sym))))
            ok = margin < 0 if cond.strict else margin <= tol * scale
            # The matrix's size, for the relative margin of the report.
            size = float(max(abs(eigs[0]), abs(eigs[-1])))
            checks.append(Check(cond.name, cond.rule, margin, cond.strict,
                                bool(ok), size))
        return checks

    def solve(
            self, solver: str | type[picos.solvers.Solver] = 'clarabel',
            strict_margin: float = 1e-07, tol: float = 1e-07,
            diagnose: bool = True,
            gains: Recover | None = None,
            info: Mapping[str, Any] | None = None,
            **options: Any) -> DesignResult:
        """Solve, verify and return a `DesignResult`.

        Parameters
        ----------
        solver : str or picos Solver subclass, optional
            See `design.solver_options`; Clarabel by default.
        strict_margin : float, optional
            Strict conditions ``F < 0`` are imposed as ``F <= -eps I``.
        tol : float, optional
            Relative tolerance of non-strict conditions in the check
            (above the solvers' feasibility tolerance, about 1e-8).
        diagnose : bool, optional
            On infeasibility, solve each rule's conditions alone to name
            the rule that fails.
        gains : callable, optional
            ``gains(values) -> (gains dict, info dict)`` computed from the
            decision values after verification.
        info : dict, optional
            Extra entries for the result's info.
        **options
            PICOS options (``timelimit``, ``verbosity``, ...).

        Raises
        ------
        InfeasibleDesignError
        """
        _check_tolerances(strict_margin, tol)
        solve_options(options)
        solution, values, status, stime = self._run(
            self._conditions, solver, strict_margin, options)
        if values is None:
            if status in LIMIT_STATUSES:
                raise SolverLimitError(self.design, status)
            self._raise_infeasible(status, solver, strict_margin, options,
                                   diagnose)
        checks = self.verify(values, tol)
        retries = 2
        while not all(c.ok for c in checks) and retries:
            # The solver's accuracy fell short of the strict margin: ask
            # for a margin a hundred times larger and check again.
            strict_margin *= 100.0
            retries -= 1
            again = self._run(self._conditions, solver, strict_margin,
                              options)
            if again[1] is None:
                break
            solution, values, status, stime = again
            checks = self.verify(values, tol)
        for chk in checks:
            if not chk.ok:
                raise InfeasibleDesignError(
                    self.design, 'verification', chk.condition, chk.rule,
                    chk.margin, detail=f"the solver reported {status} but "
                    f"the returned values violate this condition (also "
                    f"with larger strict margins)")
        gain_dict, extra = ({}, {}) if gains is None else gains(values)
        result_info = dict(info or {})
        result_info.update(extra)
        # Clarabel's own figures (iterations, internal solve time).
        result_info['solver_info'] = {
            k: v for k, v in (solution.info or {}).items()
            if k.startswith('clarabel_')}
        solver_name = solver if isinstance(solver, str) else \
            getattr(solver, '__name__', str(solver))
        return DesignResult(self.design, gain_dict, values, status,
                            solver_name, stime, checks, result_info)

    def _raise_infeasible(self, status, solver, strict_margin, options,
                          diagnose):
        rules = []
        for cond in self._conditions:
            if cond.rule is not None and cond.rule not in rules:
                rules.append(cond.rule)
        if diagnose and len(rules) > 1:
            common = [c for c in self._conditions if c.rule is None]
            for rule in rules:
                own = [c for c in self._conditions if c.rule == rule]
                _, vals, sub_status, _ = self._run(
                    common + own, solver, strict_margin, options)
                if vals is None and sub_status not in LIMIT_STATUSES:
                    names = ', '.join(dict.fromkeys(c.name for c in own))
                    raise InfeasibleDesignError(
                        self.design, status, names, rule,
                        detail=f"this rule's conditions alone are "
                        f"infeasible ({sub_status})")
            names = ', '.join(dict.fromkeys(c.name for c in self._conditions))
            raise InfeasibleDesignError(
                self.design, status, names, detail="each rule's conditions "
                "are feasible alone; they have no common solution")
        names = ', '.join(dict.fromkeys(c.name for c in self._conditions))
        raise InfeasibleDesignError(self.design, status, names,
                                    rules[0] if len(rules) == 1 else None)


def observer_lmi(
        title: str, cases: Sequence[ObserverCase], G: ArrayLike, decay: float,
        mu: Sequence[float] | NDArray[np.float64], gains: str, ngains: int,
        bound_P: bool = False, max_rate: float | None = None,
        maps: Sequence[LipschitzMap] | None = None,
        disturbance: tuple[ArrayLike, ArrayLike] | None = None,
        attenuation_weight: float = 1.0, max_modulus: float | None = None,
        objective: str = 'gains') -> LMIProblem:
    """The observer-gain problem shared by the observer designs.

    Find ``P >= I`` (``P > 0`` for the objective ``'attenuation'``) and
    gains ``Y_j`` such that, for every case
    ``(label, j, A, C)``,

        He(P A - Y_j C) + 2 decay P   (+ the Lipschitz block of P G) < 0,

    with ``||Y_j|| <= rho`` and rho minimised (plus pbar, with
    ``P <= pbar I``, when `bound_P`, so that cond(P) stays small).  With
    `max_rate` r, also ``He(P A - Y_j C) + 2 r P >= 0``: every mode of each
    frozen error system then has ``Re(lambda) >= -r`` (an LMI region,
    Chilali and Gahinet 1996), which keeps poorly conditioned designs from
    placing modes so fast that the simulation turns stiff.  With
    `max_modulus` r, ``[[-r P, P A - Y_j C], [*, -r P]] <= 0``: every mode
    then lies in the disk ``|lambda| <= r`` (the disk region of the same
    paper), so that no mode is faster than r in any direction, oscillating
    modes included.  Eq. (32)
    (``H = -P^-1 Y``), Theorem 3's first step and the PI observer are all
    this problem for their own matrices.

    Parameters
    ----------
    title : str
    cases : sequence of (label, int, ndarray, ndarray)
        Rule (and activation) label, gain index, A and C.
    G : ndarray
        Input matrix of the Lipschitz nonlinearity (``P G`` block).
    decay : float
    mu : sequence of float
        Lipschitz constant of each case (only used when some are > 0).
    gains : str
        Name prefix of the gains (``Y`` gives ``Y0``, ``Y1``, ...).
    ngains : int
    bound_P : bool, optional
    max_rate : float, optional
        Largest admissible decay rate r of a mode (``> decay``).
    maps : sequence of (ndarray, ndarray), optional
        Per case, the Lipschitz structure ``(G E, arg)`` in the problem's
        coordinates (`Vertices.lipschitz_terms`): the block is then
        ``P G E`` with ``kappa mu^2 arg' arg``; without it ``P G`` with
        ``kappa mu^2 I``.
    disturbance : (ndarray, ndarray), optional
        ``(B_d, C_z)``: the error is driven by ``B_d d`` and the
        performance output is ``z = C_z e``.  The bounded-real-lemma
        block bounds the L2 gain from d to z by ``sqrt(g)`` (variable
        ``g``), every case, and ``attenuation_weight * g`` joins the
        objective:

            [[He(P A - Y C) + 2 decay P + C_z' C_z, P B_d], [*, -g I]] < 0

        (with the Lipschitz rows in between).  V = e'Pe then also gives
        ``dV/dt <= g |d|^2 - |z|^2``.
    attenuation_weight : float, optional
        Weight of g against the gain bound rho (and pbar).
    max_modulus : float, optional
        Radius r of the disk ``|lambda| <= r`` that holds every mode of
        each frozen error system (``> decay``).
    objective : {'gains', 'attenuation'}, optional
        ``'gains'`` (default) minimises rho (+ pbar, + the weighted g);
        ``'attenuation'`` minimises g alone, the squared L2 gain of the
        `disturbance` block (which it needs), with ``P > 0`` for ``P >=
        I`` (the block is not homogeneous in P, so the normalisation
        would cap the attenuation).  The gains are then bounded only by
        the conditions, so pair it with `max_modulus`.

    Returns
    -------
    LMIProblem
        Not yet solved.

    Examples
    --------
    A scalar observer: dx = x, y = x; the gain must give a decay of 1.

    >>> lp = design.observer_lmi('demo', [('R1', 0, np.array([[1.0]]),
    ...                                    np.array([[1.0]]))],
    ...                          np.eye(1), 1.0, [0.0], 'Y', 1)
    >>> res = lp.solve()
    >>> H = -res.variables['Y0'] / res.variables['P']
    >>> bool(1.0 + H[0, 0] < -1.0 + 1e-6)
    True

    The smallest L2 gain from w to the error of dx = x + w, with the mode
    in the disk of radius 4: the pole at -4 gives about 1/4.

    >>> lp = design.observer_lmi('demo', [('R1', 0, np.array([[1.0]]),
    ...                                    np.array([[1.0]]))],
    ...                          np.eye(1), 0.01, [0.0], 'Y', 1,
    ...                          disturbance=(np.eye(1), np.eye(1)),
    ...                          max_modulus=4.0, objective='attenuation')
    >>> res = lp.solve()
    >>> round(float(np.sqrt(res.variables['g'])), 2)
    0.25
    """
    k = cases[0][2].shape[0]
    p = cases[0][3].shape[0]
    if max_rate is not None and not (np.isfinite(max_rate) and
                                     max_rate > decay):
        raise ValueError(f"'max_rate' must exceed the decay rate {decay:g}, "
                         f"got {max_rate!r}")
    if max_modulus is not None and not (np.isfinite(max_modulus) and
                                        max_modulus > decay):
        raise ValueError(f"'max_modulus' must exceed the decay rate "
                         f"{decay:g}, got {max_modulus!r}")
    if objective not in ('gains', 'attenuation'):
        raise ValueError(f"'objective' must be 'gains' or 'attenuation', "
                         f"got {objective!r}")
    if objective == 'attenuation' and disturbance is None:
        raise ValueError("objective 'attenuation' needs the 'disturbance' "
                         "block (B_d, C_z) whose L2 gain it minimises")
    mu = np.asarray(mu, dtype=float)
    lip = bool(np.any(mu > 0))
    lp = LMIProblem(title)
    lp.symmetric('P', k)
    lp.scalar('rho')
    for j in range(ngains):
        lp.matrix(f"{gains}{j}", (k, p))
    if objective == 'attenuation':
        # The bounded-real block is not homogeneous in P (C_z' C_z): a
        # normalisation P >= I would cap the attenuation reached.
        lp.positive('P > 0', lambda alg, x: x['P'])
    else:
        lp.positive('P >= I', lambda alg, x: x['P'] - np.eye(k),
                    strict=False)
    if bound_P:
        lp.scalar('pbar')
        lp.positive('P <= pbar I', lambda alg, x: alg.scale(
            x['pbar'], np.eye(k)) - x['P'], strict=False)
    if lip:
        lp.scalar('kappa')
        lp.positive('kappa > 0', lambda alg, x: alg.scale(x['kappa'],
                                                          np.eye(1)))
    maps = [(G, None)] * len(cases) if maps is None else list(maps)
    if disturbance is not None:
        Bd, Cz = (np.atleast_2d(np.asarray(a, dtype=float))
                  for a in disturbance)
        if Bd.shape[0] != k or Cz.shape[1] != k:
            raise ValueError(f"'disturbance' must be (B_d, C_z) with {k} "
                             f"rows of B_d and {k} columns of C_z")
        w = float(attenuation_weight)
        if not (np.isfinite(w) and w > 0):
            raise ValueError(f"'attenuation_weight' must be positive, got "
                             f"{attenuation_weight!r}")
        lp.scalar('g')
        CzCz = Cz.T @ Cz
    for (label, j, A, C), m, (Gin, arg) in zip(cases, mu, maps):
        def cond(alg, x, j=j, A=A, C=C, m=m, Gin=Gin, arg=arg):
            top = alg.he(alg.mm(x['P'], A) - alg.mm(x[f"{gains}{j}"], C)) \
                + 2 * decay * x['P']
            if disturbance is not None:
                top = top + CzCz
            blk = lipschitz_block(alg, x, top, alg.mm(x['P'], Gin),
                                  m if lip else None, Gin.shape[1], arg)
            if disturbance is None:
                return blk
            # The d column: P B_d against the state rows, zero against
            # the Lipschitz rows.
            rows = blk.shape[0]
            col = alg.mm(x['P'], Bd)
            if rows > k:
                col = alg.block([[col], [np.zeros((rows - k, Bd.shape[1]))]])
            return alg.block([[blk, col], [col.T, alg.scale(
                -1.0 * x['g'], np.eye(Bd.shape[1]))]])
        what = " + C_z' C_z (d block)" if disturbance is not None else ""
        lp.negative(f"He(P A - {gains} C) + 2 alpha P{what} (Lipschitz "
                    f"block)", cond, rule=label)
        if max_rate is not None:
            lp.positive(f"He(P A - {gains} C) + 2 r P >= 0 (modes no faster "
                        f"than r)", lambda alg, x, j=j, A=A, C=C: alg.he(
                            alg.mm(x['P'], A) - alg.mm(x[f"{gains}{j}"], C))
                        + 2 * max_rate * x['P'], rule=label, strict=False)
        if max_modulus is not None:
            def disk(alg, x, j=j, A=A, C=C):
                PA = alg.mm(x['P'], A) - alg.mm(x[f"{gains}{j}"], C)
                return alg.block([[-max_modulus * x['P'], PA],
                                  [PA.T, -max_modulus * x['P']]])
            lp.negative(f"[[-r P, P A - {gains} C], [*, -r P]] <= 0 (modes "
                        f"in the disk |lambda| <= r)", disk, rule=label,
                        strict=False)
    for j in range(ngains):
        lp.positive(f"||{gains}_j|| <= rho", lambda alg, x, j=j: alg.block([
            [alg.scale(x['rho'], np.eye(p)), x[f"{gains}{j}"].T],
            [x[f"{gains}{j}"], alg.scale(x['rho'], np.eye(k))]]),
            strict=False)
    def cost(alg, x):
        if objective == 'attenuation':
            return x['g']
        val = x['rho'] + x['pbar'] if bound_P else x['rho']
        if disturbance is not None:
            val = val + w * x['g']
        return val
    lp.minimize(cost)
    return lp
