"""Clarabel as a PICOS solver, through PICOS's ``ad_hoc_solver`` option.

PICOS 2.6 ships no Clarabel interface.  `ClarabelSolver` imports a PICOS
problem (affine equalities and inequalities, second-order and rotated
second-order cones, real LMIs) into Clarabel's standard form::

    minimise q'x   subject to   A x + s = b,  s in K

and maps the solution and status back.  Each LMI ``smaller << greater``
becomes a ``PSDTriangleConeT(n)`` on ``S = greater - smaller``: the upper
triangle stacked column by column, off-diagonal entries scaled by sqrt(2)
(they are symmetrised first, so a rounding asymmetry cannot bias the cone).

Use it as ``problem.solve(ad_hoc_solver=ClarabelSolver)``; `solver_options`
turns a solver name (``'clarabel'`` or a PICOS solver such as ``'cvxopt'``)
into the keyword arguments of ``problem.solve``.
"""

from __future__ import annotations

from typing import Any

import functools
import math

import cvxopt
import numpy as np
import picos
import scipy.sparse as sp
from picos.constraints import (AffineConstraint, DummyConstraint,
                               LMIConstraint, RSOCConstraint, SOCConstraint)
from picos.constraints.con_lmi import ComplexLMIConstraint
from picos.expressions import (AffineExpression, BinaryVariable,
                               IntegerVariable)
from picos.modeling import Solution
from picos.modeling.footprint import Specification
from picos.modeling.solution import (PS_FEASIBLE, PS_INFEASIBLE, PS_UNBOUNDED,
                                     PS_UNKNOWN, PS_UNSTABLE, SS_FAILURE,
                                     SS_INFEASIBLE, SS_OPTIMAL, SS_PREMATURE,
                                     SS_UNKNOWN)
from picos.solvers import Solver

__all__ = ['ClarabelSolver', 'solver_options', 'SOLVERS']

# Solver names accepted by the design routines.
SOLVERS = ('clarabel', 'cvxopt')

_SQRT2 = math.sqrt(2.0)


def _status_map():
    import clarabel
    S = clarabel.SolverStatus
    return {
        # status: (primal, dual, problem, claimed success)
        S.Solved: (SS_OPTIMAL, SS_OPTIMAL, PS_FEASIBLE),
        S.AlmostSolved: (SS_OPTIMAL, SS_OPTIMAL, PS_FEASIBLE),
        S.PrimalInfeasible: (SS_INFEASIBLE, SS_UNKNOWN, PS_INFEASIBLE),
        S.AlmostPrimalInfeasible: (SS_INFEASIBLE, SS_UNKNOWN, PS_INFEASIBLE),
        S.DualInfeasible: (SS_UNKNOWN, SS_INFEASIBLE, PS_UNBOUNDED),
        S.AlmostDualInfeasible: (SS_UNKNOWN, SS_INFEASIBLE, PS_UNBOUNDED),
        S.MaxIterations: (SS_PREMATURE, SS_PREMATURE, PS_UNKNOWN),
        S.MaxTime: (SS_PREMATURE, SS_PREMATURE, PS_UNKNOWN),
        S.NumericalError: (SS_FAILURE, SS_FAILURE, PS_UNSTABLE),
        S.InsufficientProgress: (SS_PREMATURE, SS_PREMATURE, PS_UNSTABLE),
    }


@functools.lru_cache(maxsize=64)
def _svec_indices(n):
    """Rows and columns of the upper triangle, column by column."""
    cols, rows = np.triu_indices(n)[::-1]
    order = np.lexsort((rows, cols))
    return rows[order], cols[order]


@functools.lru_cache(maxsize=64)
def _svec_map(n):
    """Sparse map from column-major vec(S) (n*n) to Clarabel's scaled
    upper triangle (n(n+1)/2), averaging S[i, j] and S[j, i]."""
    i, j = _svec_indices(n)
    k = np.arange(i.size)
    diag = i == j
    off = ~diag
    half = _SQRT2 / 2.0
    rows = np.concatenate([k[diag], k[off], k[off]])
    cols = np.concatenate([(j * n + i)[diag], (j * n + i)[off],
                           (i * n + j)[off]])
    vals = np.concatenate([np.ones(diag.sum()), np.full(off.sum(), half),
                           np.full(off.sum(), half)])
    return sp.csc_matrix((vals, (rows, cols)), shape=(i.size, n * n))


def _svec_to_matrix(z, n):
    """Inverse of the scaled packing: a symmetric n x n matrix."""
    i, j = _svec_indices(n)
    vals = np.where(i == j, z, z / _SQRT2)
    mat = np.zeros((n, n))
    mat[i, j] = vals
    mat[j, i] = vals
    return mat


def _check_setting(key, value):
    """Refuse an unknown Clarabel setting, a value of the wrong type or
    one out of range, naming the setting."""
    import clarabel
    defaults = clarabel.DefaultSettings()
    if not hasattr(defaults, key) or key.startswith('_') or \
            key == 'default':
        raise ValueError(f"unknown Clarabel setting {key!r}")
    current = getattr(defaults, key)
    if isinstance(current, bool):
        if not isinstance(value, (bool, np.bool_)):
            raise TypeError(f"Clarabel setting {key!r} must be true or "
                            f"false, got {value!r}")
        return
    if isinstance(current, (int, float)):
        if isinstance(value, (bool, np.bool_)) or not isinstance(
                value, (int, float, np.integer, np.floating)):
            raise TypeError(f"Clarabel setting {key!r} must be a number, "
                            f"got {value!r}")
        if isinstance(current, int) and int(value) != value:
            raise TypeError(f"Clarabel setting {key!r} must be an integer, "
                            f"got {value!r}")
        if math.isnan(value) or (math.isinf(value) and key != 'time_limit'):
            raise ValueError(f"Clarabel setting {key!r} must be finite, got "
                             f"{value!r}")
        positive = key != 'max_threads' and key.startswith(
            ('tol_', 'reduced_tol_', 'max_', 'time_limit', 'equilibrate_max',
             'iterative_refinement_', 'linesearch_', 'min_'))
        if positive and not value > 0:
            raise ValueError(f"Clarabel setting {key!r} must be positive, "
                             f"got {value!r}")
        if key in ('max_step_fraction', 'linesearch_backtrack_step') and \
                value > 1:
            raise ValueError(f"Clarabel setting {key!r} must lie in (0, 1], "
                             f"got {value!r}")
    try:
        setattr(defaults, key, value)
    except Exception as exc:            # noqa: BLE001 - pyo3 conversions
        raise TypeError(f"Clarabel setting {key!r}: {value!r} is not "
                        f"accepted ({exc})") from exc


def _probe_settings(settings):
    """Build a one-variable Clarabel problem with `settings`: Clarabel
    checks some values (``direct_solve_method``) only there."""
    import clarabel
    st = clarabel.DefaultSettings()
    for key, value in settings.items():
        setattr(st, key, value)
    st.verbose = False
    try:
        clarabel.DefaultSolver(
            sp.csc_matrix((1, 1)), np.ones(1), sp.csc_matrix(-np.ones((1, 1))),
            np.zeros(1), [clarabel.NonnegativeConeT(1)], st)
    except Exception as exc:            # noqa: BLE001 - Clarabel's own
        raise ValueError(f"Clarabel settings {settings} are refused by "
                         f"Clarabel: {exc}") from exc


class ClarabelSolver(Solver):
    """PICOS interface to the Clarabel interior-point conic solver.

    Pass the class itself as PICOS's ``ad_hoc_solver`` option.  PICOS
    options honoured: ``verbosity``, ``max_iterations``, ``timelimit``,
    ``rel_prim_fsb_tol``/``rel_dual_fsb_tol`` (Clarabel's ``tol_feas``),
    ``abs_ipm_opt_tol`` and ``rel_ipm_opt_tol`` (``tol_gap_abs`` and
    ``tol_gap_rel``).  Other Clarabel settings are given by deriving a
    configured class with `configured`.  Clarabel runs on one thread
    (``max_threads = 1``) unless so configured: the toolbox's problems are
    small, its linear-algebra threads only waited for a core (the paper's
    design set took a quarter less CPU on one, with the same values to the
    last bit), and a process forked after a threaded solve would wait
    forever for the parent's pool.

    Parameters
    ----------
    problem : picos.Problem
        The problem to solve; PICOS creates the solver with it.

    Examples
    --------
    A small SDP: the smallest t with ``t I >= [[2, 1], [1, 2]]`` is 3.

    >>> import picos
    >>> P = picos.Problem()
    >>> t = picos.RealVariable('t')
    >>> _ = P.add_constraint(t * picos.Constant(np.eye(2)) >>
    ...                      picos.Constant([[2.0, 1.0], [1.0, 2.0]]))
    >>> P.set_objective('min', t)
    >>> sol = P.solve(ad_hoc_solver=design.ClarabelSolver)
    >>> round(float(t.value), 6), sol.problemStatus
    (3.0, 'feasible')
    """

    SUPPORTED = Specification(
        objectives=[AffineExpression],
        constraints=[DummyConstraint, AffineConstraint, SOCConstraint,
                     RSOCConstraint, LMIConstraint])

    #: Extra Clarabel settings (attribute name -> value) of this class.
    settings = {}

    @classmethod
    def configured(cls, **settings: Any) -> type[ClarabelSolver]:
        """A subclass that applies the given Clarabel settings.

        Examples
        --------
        >>> Quiet = design.ClarabelSolver.configured(max_iter=50)
        >>> Quiet.settings
        {'max_iter': 50}
        """
        for key, value in settings.items():
            _check_setting(key, value)
        merged = dict(cls.settings, **settings)
        _probe_settings(merged)
        return type(cls.__name__, (cls,), {'settings': merged})

    @classmethod
    def supports(cls, footprint, explain=False):
        """Implement `picos.solvers.Solver.supports`."""
        result = Solver.supports(footprint, explain)
        if not result or (explain and not result[0]):
            return result
        if footprint not in cls.SUPPORTED:
            return (False, cls.SUPPORTED.mismatch_reason(footprint)) \
                if explain else False
        if footprint.integer:
            return (False, "Integer variables.") if explain else False
        if ("con", ComplexLMIConstraint) in footprint:
            return (False, "Complex LMIs.") if explain else False
        return (True, None) if explain else True

    @classmethod
    def default_penalty(cls):
        """Implement `picos.solvers.Solver.default_penalty`."""
        return 1.0

    @classmethod
    def penalty(cls, options):
        """Implement `picos.solvers.Solver.penalty`.

        PICOS keeps a ``penalty_<name>`` option for its registered solvers
        only; an ad hoc solver has its default penalty.
        """
        return cls.default_penalty()

    @classmethod
    def test_availability(cls):
        """Implement `picos.solvers.Solver.test_availability`."""
        cls.check_import("clarabel")

    @classmethod
    def names(cls):
        """Implement `picos.solvers.Solver.names`."""
        return "clarabel", "Clarabel", "Clarabel conic solver", "clarabel"

    @classmethod
    def is_free(cls):
        """Implement `picos.solvers.Solver.is_free`."""
        return True

    def __init__(self, problem):
        super().__init__(problem)
        self._offsets = {}
        self._blocks = {}

    def reset_problem(self):
        """Implement `picos.solvers.Solver.reset_problem`."""
        self.int = None
        self._offsets.clear()
        self._blocks.clear()

    # -- import ---------------------------------------------------------------
    def _form(self, expression):
        """(G, h) with vec(expression) = G x + h, h dense."""
        return expression.scipy_sparse_matrix_form(
            varOffsetMap=self._offsets, dense_b=True)

    def _rows_affine(self, con):
        G, h = self._form(con.le0)
        return G, -h

    def _rows_soc(self, con):
        A, b = self._form(con.ne)
        c, d = self._form(con.ub)
        return sp.vstack([-c, -A], format='csc'), np.concatenate([d, b])

    def _rows_rsoc(self, con):
        # ||ne||^2 <= ub1 ub2 as (ub1 + ub2, 2 ne, ub1 - ub2) in the SOC.
        A, b = self._form(con.ne)
        c1, d1 = self._form(con.ub1)
        c2, d2 = self._form(con.ub2)
        return (sp.vstack([-(c1 + c2), -2.0 * A, c2 - c1], format='csc'),
                np.concatenate([d1 + d2, 2.0 * b, d1 - d2]))

    def _rows_lmi(self, con):
        G_s, h_s = self._form(con.smaller)
        G_g, h_g = self._form(con.greater)
        n = con.size[0]
        T = _svec_map(n)
        return -(T @ (G_g - G_s)), T @ (h_g - h_s), n

    def _import_problem(self):
        import clarabel
        if any(isinstance(v, (BinaryVariable, IntegerVariable))
               for v in self.ext.variables.values()):
            raise NotImplementedError("Clarabel has no integer variables")
        offset = 0
        for var in self.ext.variables.values():
            self._offsets[var] = offset
            offset += var.dim
        nvar = offset

        # Clarabel takes cones in the order given; group rows by cone.
        eq, ineq, socs, lmis = [], [], [], []
        cons = list(self.ext.constraints.values())
        cons += [v.bound_constraint for v in self.ext.variables.values()
                 if v.bound_constraint]
        for con in cons:
            if isinstance(con, DummyConstraint):
                continue
            if isinstance(con, AffineConstraint):
                (eq if con.is_equality() else ineq).append(
                    (con, *self._rows_affine(con)))
            elif isinstance(con, RSOCConstraint):
                socs.append((con, *self._rows_rsoc(con)))
            elif isinstance(con, SOCConstraint):
                socs.append((con, *self._rows_soc(con)))
            elif isinstance(con, LMIConstraint):
                lmis.append((con, *self._rows_lmi(con)))
            else:
                raise NotImplementedError(
                    f"Clarabel interface: unsupported constraint "
                    f"{type(con).__name__}")

        A_parts, b_parts, cones = [], [], []
        row = 0

        def add(con, A, b, cone, kind):
            nonlocal row
            A_parts.append(A)
            b_parts.append(b)
            cones.append(cone)
            self._blocks[con] = (kind, row, row + len(b))
            row += len(b)

        for con, A, b in eq:
            add(con, A, b, clarabel.ZeroConeT(len(b)), 'eq')
        for con, A, b in ineq:
            add(con, A, b, clarabel.NonnegativeConeT(len(b)), 'ineq')
        for con, A, b in socs:
            add(con, A, b, clarabel.SecondOrderConeT(len(b)),
                'rsoc' if isinstance(con, RSOCConstraint) else 'soc')
        for con, A, b, n in lmis:
            add(con, A, b, clarabel.PSDTriangleConeT(n), ('lmi', n))

        direction, objective = self.ext.no
        sign = 1.0 if direction == "min" else -1.0
        q = np.zeros(nvar)
        for var, coef in objective._linear_coefs.items():
            start = self._offsets[var]
            q[start:start + var.dim] = sign * np.array(
                cvxopt.matrix(coef), dtype=float).reshape(-1)
        self.int = dict(
            P=sp.csc_matrix((nvar, nvar)), q=q,
            A=sp.vstack(A_parts, format='csc') if A_parts
            else sp.csc_matrix((0, nvar)),
            b=np.concatenate(b_parts) if b_parts else np.zeros(0),
            cones=cones, sign=sign,
            constant=float(objective._constant_coef[0]))

    def _update_problem(self):
        # Clarabel's data cannot be modified in place: re-import.
        raise NotImplementedError

    # -- solve --------------------------------------------------------------
    def _settings(self):
        import clarabel
        opts = self.ext.options
        st = clarabel.DefaultSettings()
        st.verbose = self.verbosity() >= 1
        st.max_threads = 1
        if opts.max_iterations is not None:
            st.max_iter = int(opts.max_iterations)
        if opts.timelimit is not None:
            st.time_limit = float(opts.timelimit)
        feas = [t for t in (opts.rel_prim_fsb_tol, opts.rel_dual_fsb_tol)
                if t is not None]
        if feas:
            st.tol_feas = min(feas)
        if opts.abs_ipm_opt_tol is not None:
            st.tol_gap_abs = opts.abs_ipm_opt_tol
        if opts.rel_ipm_opt_tol is not None:
            st.tol_gap_rel = opts.rel_ipm_opt_tol
        self._handle_unsupported_options(
            "lp_root_method", "lp_node_method", "treememory",
            "max_fsb_nodes", "hotstart")
        for key, value in self.settings.items():
            setattr(st, key, value)
        return st

    def _solve(self):
        import clarabel
        data = self.int
        settings = self._settings()
        with self._header(), self._stopwatch():
            solver = clarabel.DefaultSolver(
                data['P'], data['q'], data['A'], data['b'], data['cones'],
                settings)
            result = solver.solve()

        primal_st, dual_st, problem_st = _status_map().get(
            result.status, (SS_UNKNOWN, SS_UNKNOWN, PS_UNKNOWN))
        has_point = primal_st in (SS_OPTIMAL, SS_PREMATURE)
        x = np.asarray(result.x)
        z = np.asarray(result.z)

        primals = {}
        if self.ext.options.primals is not False and has_point:
            for var, start in self._offsets.items():
                primals[var] = list(x[start:start + var.dim])

        duals = {}
        if self.ext.options.duals is not False and has_point:
            for con in self.ext.constraints.values():
                if isinstance(con, DummyConstraint):
                    duals[con] = cvxopt.spmatrix([], [], [], con.size)
                    continue
                kind, lo, hi = self._blocks[con]
                block = z[lo:hi]
                if kind == 'eq':
                    dual = cvxopt.matrix(-block)
                elif kind in ('ineq', 'soc'):
                    dual = cvxopt.matrix(block)
                elif kind == 'rsoc':
                    dual = cvxopt.matrix(np.concatenate(
                        [[block[0] + block[-1], block[0] - block[-1]],
                         2.0 * block[1:-1]]))
                else:
                    dual = cvxopt.matrix(_svec_to_matrix(block, kind[1]))
                if dual.size == (1, 1):
                    dual = float(dual[0])
                duals[con] = dual

        value = None
        if has_point:
            value = data['sign'] * result.obj_val + data['constant']
        info = dict(clarabel_status=str(result.status),
                    clarabel_iterations=result.iterations,
                    clarabel_solve_time=result.solve_time)
        # Solver._make_solution looks the class up in PICOS's registry, which
        # an ad hoc solver is not part of; build the Solution directly.
        return Solution(
            primals=primals, duals=duals, problem=self.ext,
            solver=self.names()[0], primalStatus=primal_st,
            dualStatus=dual_st, problemStatus=problem_st,
            searchTime=self.timer, info=info, vectorizedPrimals=True,
            reportedValue=value)


def solver_options(solver: str | type[Solver] = 'clarabel',
                   **options: Any) -> dict[str, Any]:
    """Keyword arguments of ``picos.Problem.solve`` for a named solver.

    Parameters
    ----------
    solver : str or picos Solver subclass
        ``'clarabel'`` (this project's bridge, the default of every design
        routine), ``'cvxopt'``, any other PICOS solver name, or a Solver
        subclass such as ``ClarabelSolver.configured(...)``.
    **options
        Further PICOS options (``timelimit``, ``verbosity``, ...).

    Examples
    --------
    >>> design.solver_options('cvxopt')
    {'primals': None, 'duals': None, 'solver': 'cvxopt'}
    """
    opts = dict(primals=None, duals=None)
    opts.update(options)
    if isinstance(solver, type) and issubclass(solver, Solver):
        opts['ad_hoc_solver'] = solver
    elif solver == 'clarabel':
        opts['ad_hoc_solver'] = ClarabelSolver
    elif isinstance(solver, str) and solver in picos.available_solvers():
        opts['solver'] = solver
    else:
        raise ValueError(
            f"unknown solver {solver!r}: use 'clarabel' or one of the "
            f"available PICOS solvers {picos.available_solvers()}")
    return opts
