"""Design results that carry their own verification.

Every design routine returns a `DesignResult`: the gains, the decision
matrices, the solver's status and time, and one `Check` per matrix
inequality, whose margin is the largest eigenvalue of the matrix that must
be negative (definite for strict conditions), evaluated with numpy at the
returned values.  A routine never returns a result whose solver did not
report success or whose checks fail: it raises `InfeasibleDesignError`.

`DesignResult.save` writes the gains, decision matrices and array-valued
figures to a ``.npz`` file (with the status, checks and scalar figures
as JSON inside it) and `DesignResult.load` reads them back.
"""

from __future__ import annotations

from typing import Any

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ['DesignResult', 'Check', 'InfeasibleDesignError',
           'StructuralInfeasibilityError', 'SolverLimitError']

#: Solver statuses that mean "stopped early", not "infeasible".
LIMIT_STATUSES = ('MaxTime', 'MaxIterations')


class InfeasibleDesignError(ValueError):
    """A design's conditions have no solution (or the solution fails them).

    Parameters
    ----------
    design, status, condition, rule, margin
        The attributes below (all but `design` and `status` optional).
    detail : str, optional
        Appended to the message.

    Attributes
    ----------
    design : str
        Name of the design routine.
    condition : str or None
        The condition that fails, where known.
    rule : str or None
        The rule (or sensor subset) of that condition, where known.
    status : str
        The solver's status, or ``'verification'`` when the solver claimed
        success but the returned values violate a condition.
    margin : float or None
        Largest eigenvalue of the violated condition, where evaluated.
    """

    def __init__(self, design: str, status: str, condition: str | None = None,
                 rule: object = None, margin: float | None = None,
                 detail: str | None = None) -> None:
        self.design, self.status = design, status
        self.condition, self.rule, self.margin = condition, rule, margin
        where = ""
        if condition is not None:
            where = f": condition {condition}"
            if rule is not None:
                where += f" of rule {rule}"
        msg = f"{design} is infeasible{where} (solver status: {status}"
        if margin is not None:
            msg += f", margin {margin:.3g}"
        msg += ")"
        if detail:
            msg += f"; {detail}"
        super().__init__(msg)


class StructuralInfeasibilityError(InfeasibleDesignError):
    """No gain can meet the design's conditions, known before any solve.

    A structural verdict (an unobservable mode that is not stable enough
    for the requested decay, unobservable subspaces that the rules do not
    share) rather than a solver failure; ``status`` is ``'structural'``.

    Parameters
    ----------
    design : str
        Name of the design routine.
    message : str
        The whole message of the error.
    rule, margin : optional
        As in `InfeasibleDesignError`.

    Examples
    --------
    >>> err = design.StructuralInfeasibilityError('demo', "no gain", 'R1')
    >>> err.status, str(err), isinstance(err, design.InfeasibleDesignError)
    ('structural', 'no gain', True)
    """

    def __init__(self, design: str, message: str, rule: object = None,
                 margin: float | None = None) -> None:
        self.design, self.status = design, 'structural'
        self.condition, self.rule, self.margin = None, rule, margin
        ValueError.__init__(self, message)


class SolverLimitError(InfeasibleDesignError):
    """The solver stopped at a limit before it could decide feasibility.

    Raised where a design ends with Clarabel's ``MaxTime`` or
    ``MaxIterations``: the design is *not* shown infeasible.  It derives
    from `InfeasibleDesignError` so that the routines that record failed
    designs (`design.method_designs`) record it too, with this message.

    Parameters
    ----------
    design : str
        Name of the design routine.
    status : str
        The solver's status.

    Examples
    --------
    >>> err = design.SolverLimitError('demo', 'MaxTime')
    >>> str(err)  # doctest: +NORMALIZE_WHITESPACE
    "demo was not solved: the solver stopped at its time limit (status
    MaxTime) before deciding feasibility; raise 'timelimit' (a PICOS
    option) or remove it"
    """

    def __init__(self, design: str, status: str) -> None:
        self.design, self.status = design, status
        self.condition = self.rule = self.margin = None
        what, opt = ('time limit', 'timelimit') if status == 'MaxTime' \
            else ('iteration limit', 'max_iterations')
        ValueError.__init__(
            self, f"{design} was not solved: the solver stopped at its "
            f"{what} (status {status}) before deciding feasibility; raise "
            f"'{opt}' (a PICOS option) or remove it")


@dataclass
class Check:
    """Verification of one matrix inequality at the returned values.

    ``margin`` is the largest eigenvalue of the matrix that must be
    negative definite (``strict``) or semidefinite; ``ok`` says whether it
    is below zero (strict) or below the tolerance (non-strict).

    Attributes
    ----------
    condition : str
        Name of the matrix inequality.
    rule : object
        Rule (or vertex) of the condition, None for a common one.
    margin : float
        Largest eigenvalue of the matrix that must be negative.
    strict : bool
        Whether the inequality is strict.
    ok : bool
        Whether the condition holds at the returned values.
    scale : float or None
        Largest absolute eigenvalue of the matrix, where evaluated (the
        LMI checks of `design.LMIProblem`); `relative` divides by it.
    """
    condition: str
    rule: object
    margin: float
    strict: bool
    ok: bool
    scale: float = None

    @property
    def relative(self) -> float | None:
        """The margin over the matrix's size (None without `scale`).

        An LMI at -1e-7 on a matrix of size 1e-7 is met by as much as one
        at -1 on a matrix of size 1: the relative margin says which.

        Examples
        --------
        >>> design.Check('F < 0', 'R1', -2e-7, True, True, scale=4e-7).relative
        -0.5
        """
        if self.scale is None or not self.scale > 0:
            return None
        return self.margin / self.scale

    def __str__(self):
        where = f" [{self.rule}]" if self.rule is not None else ""
        sign = '< 0' if self.strict else '<= 0'
        flag = 'ok' if self.ok else 'VIOLATED'
        return f"{self.condition}{where}: max eig {self.margin:.3e} " \
               f"({sign}: {flag})"


@dataclass
class DesignResult:
    """Gains and decision matrices of a design, with their verification.

    Attributes
    ----------
    design : str
        Name of the routine and the condition it implements.
    gains : dict
        Gains by name (for example ``'K'``: list of K_i per rule).
    variables : dict
        Decision matrices by name, as returned by the solver.
    status : str
        Solver status.
    solver : str
        Solver used.
    solve_time : float
        Seconds spent in the solver.
    checks : list of Check
    info : dict
        Derived figures (decay rate lambda, gamma, ...).
    """
    design: str
    gains: dict
    variables: dict
    status: str
    solver: str
    solve_time: float
    checks: list = field(default_factory=list)
    info: dict = field(default_factory=dict)

    @property
    def margin(self) -> float:
        """Largest eigenvalue over the strict conditions (negative: met).

        Non-strict normalisations such as ``P >= I`` sit at zero up to the
        solver's tolerance by design; they are listed in `checks` but do
        not set the margin.
        """
        strict = [c.margin for c in self.checks if c.strict]
        return max(strict or [c.margin for c in self.checks],
                   default=-np.inf)

    @property
    def relative_margin(self) -> float | None:
        """Largest relative margin (`Check.relative`) over the strict
        conditions that have one, or None."""
        rel = [c.relative for c in self.checks
               if c.strict and c.relative is not None]
        return max(rel) if rel else None

    @property
    def feasible(self) -> bool:
        """True: a result exists only for a verified design."""
        return all(c.ok for c in self.checks)

    def require_ok(self) -> DesignResult:
        """Raise `InfeasibleDesignError` for the first failed check."""
        for chk in self.checks:
            if not chk.ok:
                raise InfeasibleDesignError(
                    self.design, 'verification', chk.condition, chk.rule,
                    chk.margin, detail=f"the solver reported {self.status} "
                    f"but the returned values violate this condition")
        return self

    def __getitem__(self, key):
        if key in self.gains:
            return self.gains[key]
        if key in self.variables:
            return self.variables[key]
        if key in self.info:
            return self.info[key]
        raise KeyError(key)

    def summary(self) -> str:
        """Multi-line text: status, time and every check."""
        lines = [f"{self.design}: {self.status} with {self.solver} in "
                 f"{self.solve_time:.3f} s, margin {self.margin:.3e}"]
        lines += [f"  {c}" for c in self.checks]
        for key, val in self.info.items():
            if isinstance(val, (int, float, np.number)):
                lines.append(f"  {key} = {val:.6g}")
            elif isinstance(val, str):
                lines.append(f"  {key} = {val}")
        return "\n".join(lines)

    def arrays(self) -> 'dict[str, np.ndarray]':
        """The result's matrices as a flat ``name -> ndarray`` dict.

        Names are ``gains/K/0`` (rule 0 of a list of per-rule gains),
        ``gains/M_s``, ``variables/P``, ``info/projection``; scalars of
        the decision variables are 0-d arrays.  Values that are neither
        arrays, numbers nor lists of arrays (dicts, strings) are left out
        (`to_dict` and `save` keep the scalar and string figures).

        Examples
        --------
        >>> res = design.pdc(fuzzyt2.examples.paper_two_rule_system())
        >>> sorted(k for k in res.arrays() if k.startswith('gains/'))
        ['gains/K/0', 'gains/K/1']
        """
        out = {}
        for group in ('gains', 'variables', 'info'):
            for name, value in getattr(self, group).items():
                _flatten(out, f"{group}/{name}", value,
                         scalars=group != 'info')
        return out

    def save(self, path: 'str | Path') -> Path:
        """Write the matrices and the verification to a ``.npz`` file.

        Parameters
        ----------
        path : str or path-like
            File name (numpy adds ``.npz`` when missing).

        Returns
        -------
        pathlib.Path
            The file written.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> res = design.pdc(fuzzyt2.examples.paper_two_rule_system())
        >>> path = res.save(pathlib.Path(tempfile.mkdtemp()) / 'pdc')
        >>> back = design.DesignResult.load(path)
        >>> np.allclose(back.gains['K'][1], res.gains['K'][1]), back.feasible
        (True, True)
        """
        path = Path(path)
        if path.suffix != '.npz':
            path = path.with_name(path.name + '.npz')
        meta = dict(self.to_dict(), info={
            k: v for k, v in self.info.items()
            if isinstance(v, (str, bool, int, float, np.number))},
            lists=_list_names(self))
        meta['checks'] = [dict(c, strict=bool(chk.strict), scale=chk.scale)
                          for c, chk in zip(meta['checks'], self.checks)]
        np.savez_compressed(path, __meta__=np.array(json.dumps(
            meta, default=float)), **self.arrays())
        return path

    @classmethod
    def load(cls, path: 'str | Path') -> 'DesignResult':
        """Read a result written by `save`.

        Parameters
        ----------
        path : str or path-like

        Returns
        -------
        DesignResult
            With the gains, decision matrices and array-valued info of the
            saved result (per-rule lists as lists), its status, solver,
            time, checks and scalar info.
        """
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data['__meta__']))
            arrays = {k: data[k] for k in data.files if k != '__meta__'}
        groups = dict(gains={}, variables={}, info=dict(meta['info']))
        lists = set(meta.get('lists', []))
        for key in sorted(arrays, key=_natural):
            group, name, *index = key.split('/')
            value = arrays[key]
            if value.ndim == 0 and group != 'info':
                value = value.item()
            if f"{group}/{name}" in lists:
                groups[group].setdefault(name, []).append(value)
            else:
                groups[group][name] = value
        checks = [Check(c['condition'], c['rule'], c['margin'], c['strict'],
                        c['ok'], c.get('scale')) for c in meta['checks']]
        return cls(design=meta['design'], gains=groups['gains'],
                   variables=groups['variables'], status=meta['status'],
                   solver=meta['solver'], solve_time=meta['solve_time_s'],
                   checks=checks, info=groups['info'])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (no matrices)."""
        return {"design": self.design, "feasible": self.feasible,
                "margin": float(self.margin), "status": self.status,
                "solver": self.solver, "solve_time_s": float(self.solve_time),
                "checks": [dict(condition=c.condition,
                                rule=None if c.rule is None else str(c.rule),
                                margin=float(c.margin), ok=bool(c.ok))
                           for c in self.checks]}


def _is_matrix(value):
    return isinstance(value, np.ndarray) or (
        isinstance(value, (int, float, np.number))
        and not isinstance(value, bool))


def _flatten(out, key, value, scalars=True):
    """Add `value` (an array, a number or a list of arrays) under `key`."""
    if isinstance(value, np.ndarray):
        if value.dtype != object:
            out[key] = value
    elif isinstance(value, (list, tuple)) and value and \
            all(isinstance(v, np.ndarray) and v.dtype != object
                for v in value):
        for k, v in enumerate(value):
            out[f"{key}/{k}"] = v
    elif scalars and _is_matrix(value):
        out[key] = np.asarray(value)


def _list_names(res):
    """``group/name`` of the per-rule lists (so that `load` rebuilds them)."""
    names = []
    for group in ('gains', 'variables', 'info'):
        for name, value in getattr(res, group).items():
            if isinstance(value, (list, tuple)) and value and all(
                    isinstance(v, np.ndarray) and v.dtype != object
                    for v in value):
                names.append(f"{group}/{name}")
    return names


def _natural(key):
    return [int(p) if p.isdigit() else p for p in key.split('/')]
