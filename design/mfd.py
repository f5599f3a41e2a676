"""Membership-function-dependent PDC design for IT2 T-S models.

Rule-wise conditions (`design.pdc`) hold for every grade function, so they
ignore what the IT2 sets say (departure D5).  In the line of H.K. Lam's
IT2 fuzzy-model-based control, this module uses bounds on the grades over
the premise domain.

The closed loop is ``dx = sum_t w_t T_t x`` with terms ``T_ii = G_ii`` and
``T_ij = G_ij + G_ji`` (i < j), ``G_ij = He(A_i X - B_i M_j) + 2 alpha X``,
and weights ``w_ii = h_i^2``, ``w_ij = h_i h_j`` with ``sum_i w_ii + 2
sum_{i<j} w_ij = 1``.  The premise domain is split into cells; in cell k
each weight lies in ``[a_t, b_t]``.  For any symmetric Y^k,
``sum_t w_t T_t = Y + sum_t w_t (T_t - c_t Y)`` (c = 1 for ii, 2 for ij),
and with ``Z_t >= 0``, ``Z_t >= T_t - c_t Y``::

    w_t (T_t - c_t Y) <= a_t (T_t - c_t Y) + (b_t - a_t) Z_t,

so ``Y + sum_t [a_t (T_t - c_t Y) + (b_t - a_t) Z_t] < 0`` in every cell
guarantees stability.  With no information (a = 0, b = 1) the conditions
are implied by the strict basic ones; with tight bounds they admit rules
that are not stabilisable on their own but never dominate.

The bounds come from the IT2 sets: for any weights v_i in [0, 1] of eqs.
(8)-(9), ``h_i`` lies between ``w_low,i / (w_low,i + sum_{j != i}
w_up,j)`` and ``w_up,i / (w_up,i + sum_{j != i} w_low,j)``.  They are
taken over a grid of points inside each cell (``samples`` per premise
axis), so they are as exact as that grid is fine.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import itertools

import numpy as np
from numpy.typing import NDArray

import fuzzyt2

from ._options import number
from .lmi import LMIProblem
from .models import vertices

from .result import DesignResult

__all__ = ['grade_bounds', 'mfd_pdc']


def _premise_axes(sys, region):
    if not isinstance(sys, fuzzyt2.IT2TSSystem):
        raise TypeError("'sys' must be an IT2TSSystem: the design uses its "
                        "membership functions")
    used = []
    for rule, premise in zip(sys.rules, sys.premises):
        for var, _ in premise:
            if not isinstance(var, int):
                raise ValueError(
                    f"rule '{rule.name}': membership-function-dependent "
                    f"design needs premise variables that are states")
            if var not in used:
                used.append(var)
    axes = {}
    for key, rng in region.items():
        idx = sys.state_labels.index(key) if isinstance(key, str) and \
            key in sys.state_labels else key
        if not isinstance(idx, (int, np.integer)) or not \
                0 <= idx < sys.nstates:
            raise ValueError(f"'region': {key!r} is not a state of 'sys'")
        lo, hi = (float(v) for v in rng)
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise ValueError(f"'region': range of {key!r} must be finite "
                             f"with low < high")
        axes[int(idx)] = (lo, hi)
    missing = [sys.state_labels[k] for k in used if k not in axes]
    if missing:
        raise ValueError(f"'region' must give a range for the premise "
                         f"variables {missing}")
    return [k for k in used], axes


def grade_bounds(sys: fuzzyt2.IT2TSSystem,
                 region: Mapping[str | int, tuple[float, float]],
                 cells: int = 10, samples: int = 21,
                 uncertain_weights: bool = True
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Lower and upper grade bounds of each rule in each premise cell.

    Parameters
    ----------
    sys : IT2TSSystem
    region : dict
        State name or index -> (low, high) for every premise variable.
    cells : int, optional
        Cells per premise axis.
    samples : int, optional
        Grid points per axis inside a cell.
    uncertain_weights : bool, optional
        Bounds valid for all weights v_i in [0, 1] (the IT2 footprint);
        False uses the system's own grades.

    Returns
    -------
    lo, hi : ndarray, shape (ncells, r)

    Examples
    --------
    >>> sys = fuzzyt2.examples.paper_two_rule_system()
    >>> lo, hi = design.grade_bounds(sys, {'gamma': (-1, 0)}, cells=4)
    >>> lo.shape, bool(np.all(lo <= hi))
    ((4, 2), True)
    """
    premise, axes = _premise_axes(sys, region)
    cells, samples = int(cells), int(samples)
    if cells < 1 or samples < 2:
        raise ValueError("'cells' must be >= 1 and 'samples' >= 2")
    edges = {k: np.linspace(*axes[k], cells + 1) for k in premise}
    lows, highs = [], []
    for corner in itertools.product(range(cells), repeat=len(premise)):
        grids = [np.linspace(edges[k][c], edges[k][c + 1], samples)
                 for k, c in zip(premise, corner)]
        mesh = np.stack(np.meshgrid(*grids, indexing='ij'), -1).reshape(
            -1, len(premise))
        x = np.zeros((mesh.shape[0], sys.nstates))
        x[:, premise] = mesh
        if uncertain_weights:
            w_low, w_up = sys.firing(x)
            tot_up, tot_low = w_up.sum(-1, keepdims=True), \
                w_low.sum(-1, keepdims=True)
            with np.errstate(invalid='ignore', divide='ignore'):
                h_lo = w_low / (w_low + tot_up - w_up)
                h_hi = w_up / (w_up + tot_low - w_low)
            h_lo = np.nan_to_num(h_lo, nan=0.0)
            h_hi = np.nan_to_num(h_hi, nan=1.0)
        else:
            h_lo = h_hi = sys.grades(x)
        lows.append(h_lo.min(0))
        highs.append(np.minimum(h_hi.max(0), 1.0))
    return np.array(lows), np.array(highs)


def mfd_pdc(sys: fuzzyt2.IT2TSSystem,
            region: Mapping[str | int, tuple[float, float]], cells: int = 10,
            samples: int = 21, decay_rate: float = 0.0,
            uncertain_weights: bool = True, solver: str = 'clarabel',
            **options: Any) -> DesignResult:
    """PDC gains from membership-function-dependent conditions.

    Parameters
    ----------
    sys : IT2TSSystem
    region : dict
        Premise domain: state name or index -> (low, high).
    cells, samples, uncertain_weights
        As in `grade_bounds`.
    decay_rate : float, optional
    solver : str, optional
    **options
        Passed to `LMIProblem.solve`.

    Returns
    -------
    DesignResult
        ``gains['K']`` (``u = -sum h_i K_i x``), ``variables``: X, M_i,
        per-cell Y and Z; ``info``: ``cells`` and the grade bounds.

    Examples
    --------
    Rule 2 is unstable and has no input, so the rule-wise conditions fail,
    but its grade never exceeds about 0.14 on the premise domain:

    >>> far = fuzzyt2.GaussianUncertainStd(3.0, 0.5, 1.0)
    >>> near = fuzzyt2.GaussianUncertainStd(0.0, 2.0, 3.0)
    >>> A1, A2 = np.array([[0.0, 1.0], [1.0, 0.0]]), np.eye(2)
    >>> B1, B2 = np.array([[0.0], [1.0]]), np.zeros((2, 1))
    >>> sys = fuzzyt2.it2ts([fuzzyt2.Rule({0: near}, A1, B1, np.eye(2)),
    ...                      fuzzyt2.Rule({0: far}, A2, B2, np.eye(2))])
    >>> design.pdc(sys)
    Traceback (most recent call last):
    ...
    design.result.InfeasibleDesignError: PDC (basic conditions) is \
infeasible: condition G_ii < 0 of rule rule2...
    >>> res = design.mfd_pdc(sys, {0: (-1.0, 1.0)}, cells=4)
    >>> bool(res.margin < 0)
    True
    """
    alpha = number(decay_rate, 'decay_rate')
    if alpha < 0:
        raise ValueError(f"'decay_rate' must be nonnegative, got "
                         f"{decay_rate!r}")
    lo, hi = grade_bounds(sys, region, cells, samples, uncertain_weights)
    v = vertices(sys)
    r, n, m = v.nrules, v.nstates, v.ninputs
    terms = [(i, i) for i in range(r)] + list(
        itertools.combinations(range(r), 2))
    lp = LMIProblem("membership-function-dependent PDC")
    lp.symmetric('X', n)
    for j in range(r):
        lp.matrix(f"M{j}", (m, n))
    lp.positive('X >= I', lambda alg, x: x['X'] - np.eye(n), strict=False)

    def G(alg, x, i, j):
        g = alg.he(alg.mm(v.A[i], x['X']) - alg.mm(v.B[i], x[f"M{j}"]))
        return g + 2 * alpha * x['X'] if alpha else g

    def T(alg, x, t, k):
        i, j = terms[t]
        c = 1.0 if i == j else 2.0
        body = G(alg, x, i, i) if i == j else G(alg, x, i, j) + \
            G(alg, x, j, i)
        return body - c * x[f"Y{k}"]

    for k in range(lo.shape[0]):
        lp.symmetric(f"Y{k}", n)
        a = [lo[k, i] * lo[k, j] for i, j in terms]
        b = [hi[k, i] * hi[k, j] for i, j in terms]
        for t in range(len(terms)):
            lp.symmetric(f"Z{k}_{t}", n)
            lp.positive('Z >= 0', lambda alg, x, k=k, t=t: x[f"Z{k}_{t}"],
                        rule=f"cell {k}", strict=False)
            lp.positive('Z >= T - cY', lambda alg, x, k=k, t=t:
                        x[f"Z{k}_{t}"] - T(alg, x, t, k),
                        rule=f"cell {k}", strict=False)

        def cell(alg, x, k=k, a=a, b=b):
            total = x[f"Y{k}"]
            for t in range(len(terms)):
                total = total + a[t] * T(alg, x, t, k) + \
                    (b[t] - a[t]) * x[f"Z{k}_{t}"]
            return total
        lp.negative('Y + sum a T + (b - a) Z < 0', cell, rule=f"cell {k}")

    def recover(x):
        P = np.linalg.inv(x['X'])
        return {'K': [x[f"M{j}"] @ P for j in range(r)]}, {'P': P}

    res = lp.solve(solver=solver, gains=recover, diagnose=False,
                   info=dict(cells=lo.shape[0], grade_low=lo, grade_high=hi),
                   **options)
    res.variables['P'] = res.info.pop('P')
    return res
