"""IT2 T-S models from a nonlinear model.

Two constructions are offered:

* local linearisation: `linearize` gives ``(A, B, C, D)`` and the affine
  terms ``a = f(x0, u0) - A x0 - B u0`` (zero at an equilibrium) at an
  operating point, optionally in deviation coordinates about a reference;
  `local_rule` turns one into a `Rule`;
* sector nonlinearity: `sector_model` represents ``dx/dt = A(z) x + B(z) u``
  exactly inside the sector ``z_min <= z(x) <= z_max`` of each bounded
  scalar nonlinearity, with ``2**k`` vertex rules.

`approximation_report` samples a region to estimate what the observer LMIs
need: the bound g0 on the approximation error and, per rule, the Lipschitz
constant mu_i of ``g_i = f - (A_i x + B_i u + a_i)``, from the largest
spectral norm of ``df/dx - A_i`` over the region (mean-value theorem on a
convex box).  Sampling can only find a value below the supremum, so the
largest samples are refined by a bounded local search; still, treat the
figures as estimates and add a margin before relying on them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

import itertools
from dataclasses import dataclass

import control as ct
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize
from scipy.stats import qmc

from ._check import finite_matrix
from .rules import Rule
from .sets import Trapezoidal
from .system import it2ts

from .rules import NonlinearTerm, Premise
from .system import IT2TSSystem

#: An operating point (x_ref, u_ref) of deviation coordinates.
Reference = tuple[ArrayLike, ArrayLike]
#: A scalar nonlinearity of `sector_model`: (z(x), z_min, z_max).
Sector = tuple[Callable[..., ArrayLike], float, float]

__all__ = ['LocalModel', 'linearize', 'local_rule', 'sector_model',
           'ApproximationReport', 'approximation_report']


@dataclass
class LocalModel:
    """Affine model ``dx = A x + B u + a``, ``y = C x + D u + c``.

    In deviation coordinates about ``(x_ref, u_ref)`` the variables are
    ``x - x_ref`` and ``u - u_ref`` and y is measured from the reference
    output.

    Attributes
    ----------
    A, B, C, D : ndarray
        Jacobians of the state and output functions.
    a, c : ndarray
        Affine terms of the state and output equations (zero at an
        equilibrium).
    x0, u0 : ndarray
        Operating point (state and input) of the linearisation.
    """
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    a: np.ndarray
    c: np.ndarray
    x0: np.ndarray
    u0: np.ndarray


def _point(value, size, argname):
    vec = finite_matrix(np.zeros(size) if value is None else value,
                        argname, shape=(size,), ndim=1)
    return vec


def _check_plant(sys):
    if not isinstance(sys, ct.InputOutputSystem) or not hasattr(
            sys, 'dynamics'):
        raise TypeError(
            f"'sys' must be a python-control I/O system, got "
            f"{type(sys).__name__}")
    if not sys.isctime():
        raise ValueError("'sys' must be a continuous-time system")


def _jacobians(sys, t, x0, u0, params, rel_step):
    n, m = x0.size, u0.size

    def both(x, u):
        return (np.asarray(sys.dynamics(t, x, u, params), dtype=float),
                np.asarray(sys.output(t, x, u, params), dtype=float))

    f0, y0 = both(x0, u0)
    jac_x = np.zeros((f0.size + y0.size, n))
    jac_u = np.zeros((f0.size + y0.size, m))
    # Central differences with steps relative to each variable's size.
    for cols, base, other, is_x in ((jac_x, x0, u0, True),
                                    (jac_u, u0, x0, False)):
        for j in range(base.size):
            step = rel_step * max(1.0, abs(base[j]))
            plus, minus = base.copy(), base.copy()
            plus[j] += step
            minus[j] -= step
            fp, yp = both(plus, other) if is_x else both(other, plus)
            fm, ym = both(minus, other) if is_x else both(other, minus)
            cols[:, j] = np.concatenate([fp - fm, yp - ym]) / (2 * step)
    nf = f0.size
    return f0, y0, jac_x[:nf], jac_u[:nf], jac_x[nf:], jac_u[nf:]


def linearize(sys: ct.NonlinearIOSystem, x0: ArrayLike,
              u0: ArrayLike | None = None, t: float = 0.0,
              params: Mapping[str, Any] | None = None,
              reference: Reference | None = None,
              rel_step: float = 1e-06) -> LocalModel:
    """Jacobian linearisation of a nonlinear I/O system, with affine terms.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        Continuous-time model ``dx/dt = f(t, x, u)``, ``y = h(t, x, u)``.
    x0, u0 : array_like
        Operating point (need not be an equilibrium).
    t : float, optional
    params : dict, optional
        Parameters passed to `sys`.
    reference : (x_ref, u_ref), optional
        Express the model in deviation coordinates about this point; by
        default the model is in the system's own coordinates.
    rel_step : float, optional
        Central-difference step relative to ``max(1, |x_j|)``.

    Returns
    -------
    LocalModel
        With ``a = f(x0, u0) - A (x0 - x_ref) - B (u0 - u_ref)`` and
        ``c = h(x0, u0) - h(x_ref, u_ref) - C (x0 - x_ref) - D (u0 - u_ref)``
        (``x_ref = 0``, ``u_ref = 0`` and ``h(x_ref, u_ref) = 0`` by
        default), so the affine model matches f and h at the operating point.

    Examples
    --------
    A pendulum linearised at 30 degrees, which is not an equilibrium:

    >>> pend = ct.nlsys(lambda t, x, u, p: [x[1], -np.sin(x[0]) + u[0]],
    ...                 lambda t, x, u, p: x[:1], states=2, inputs=1,
    ...                 outputs=1)
    >>> lm = fuzzyt2.linearize(pend, [np.pi / 6, 0], [0])
    >>> np.round(lm.A, 6)
    array([[ 0.      ,  1.      ],
           [-0.866025,  0.      ]])
    >>> np.round(lm.a, 6)       # -sin(pi/6) + cos(pi/6) pi/6
    array([ 0.     , -0.04655])
    """
    _check_plant(sys)
    x0 = _point(x0, sys.nstates, 'x0')
    u0 = _point(u0, sys.ninputs, 'u0')
    if not rel_step > 0:
        raise ValueError(f"'rel_step' must be positive, got {rel_step}")
    f0, y0, A, B, C, D = _jacobians(sys, t, x0, u0, params, rel_step)
    if reference is None:
        x_ref, u_ref, y_ref = np.zeros_like(x0), np.zeros_like(u0), 0.0
    else:
        try:
            x_ref, u_ref = reference
        except (TypeError, ValueError) as exc:
            raise TypeError("'reference' must be a pair (x_ref, u_ref)") \
                from exc
        x_ref = _point(x_ref, sys.nstates, 'reference x_ref')
        u_ref = _point(u_ref, sys.ninputs, 'reference u_ref')
        y_ref = np.asarray(sys.output(t, x_ref, u_ref, params), dtype=float)
    dx, du = x0 - x_ref, u0 - u_ref
    a = f0 - A @ dx - B @ du
    c = y0 - y_ref - C @ dx - D @ du
    return LocalModel(A, B, C, D, a, c, x0, u0)


def local_rule(
        sys: ct.NonlinearIOSystem, x0: ArrayLike, u0: ArrayLike,
        premise: Premise, name: str | None = None, t: float = 0.0,
        params: Mapping[str, Any] | None = None,
        reference: Reference | None = None, g: NonlinearTerm | None = None,
        lipschitz: float | None = None,
        lipschitz_map: tuple[ArrayLike, ArrayLike] | None = None) -> Rule:
    """A `Rule` whose local model is the linearisation of `sys` at a point.

    Parameters
    ----------
    sys, x0, u0, t, params, reference
        As in `linearize`.
    premise : dict or sequence of (variable, IT2Set)
        Premise of the rule (in the coordinates of the model: deviation
        coordinates when `reference` is given).
    name : str, optional
    g, lipschitz, lipschitz_map : optional
        Nonlinear term, its Lipschitz constant and structure, as in `Rule`.

    Returns
    -------
    Rule

    Examples
    --------
    >>> pend = ct.nlsys(lambda t, x, u, p: [x[1], -np.sin(x[0]) + u[0]],
    ...                 None, states=2, inputs=1)
    >>> near0 = fuzzyt2.GaussianUncertainStd(0, 0.4, 0.6)
    >>> rule = fuzzyt2.local_rule(pend, [0, 0], [0], {0: near0}, name='R0')
    >>> np.round(rule.A, 6)
    array([[ 0.,  1.],
           [-1.,  0.]])
    """
    lm = linearize(sys, x0, u0, t=t, params=params, reference=reference)
    return Rule(premise, lm.A, lm.B, lm.C, lm.D, a=lm.a, c=lm.c, g=g,
                lipschitz=lipschitz, lipschitz_map=lipschitz_map, name=name)


def sector_model(
        A_of: Callable[[NDArray[np.float64]], ArrayLike],
        B_of: Callable[[NDArray[np.float64]], ArrayLike], C: ArrayLike,
        nonlinearities: Sequence[Sector],
        D: ArrayLike | None = None, **kwargs: Any) -> IT2TSSystem:
    """Exact T-S model of ``dx/dt = A(z) x + B(z) u`` by sector nonlinearity.

    Each scalar nonlinearity ``z_j(x)`` bounded by ``[z_min,j, z_max,j]``
    is written as ``z_j = M_j z_max,j + (1 - M_j) z_min,j`` with
    ``M_j = (z_j - z_min,j) / (z_max,j - z_min,j)``; the ``2**k`` rules sit
    at the vertices and fire with products of M_j and 1 - M_j.  If A and B
    are affine in each z_j, the blended model equals the nonlinear one
    wherever every z_j is inside its sector.

    Parameters
    ----------
    A_of, B_of : callable
        ``A_of(z) -> (n, n)`` and ``B_of(z) -> (n, m)`` for a vector z of
        the k nonlinearity values.
    C : array_like, shape (p, n)
    nonlinearities : sequence of (callable, float, float)
        ``(z_j, z_min, z_max)``; ``z_j`` maps states of shape (..., n) to
        shape (...).
    D : array_like, optional
    **kwargs
        Passed to `it2ts` (names, structure, ...).

    Returns
    -------
    IT2TSSystem
        Its grades are type-1 (lower equal to upper) and exact in the
        sector; IT2 footprints come from sets with uncertainty (for
        instance `UncertainParameterSet`) in rules built by hand.

    Examples
    --------
    >>> # dx/dt = -x + sin(x) u, with z = sin(x) in [-1, 1]
    >>> sys = fuzzyt2.sector_model(
    ...     lambda z: [[-1.0]], lambda z: [[z[0]]], [[1.0]],
    ...     [(lambda x: np.sin(x[..., 0]), -1.0, 1.0)])
    >>> x, u = np.array([0.7]), np.array([2.0])
    >>> exact = -x + np.sin(x) * u
    >>> bool(np.allclose(sys.dynamics(0, x, u), exact))
    True
    """
    items = list(nonlinearities)
    if not items:
        raise ValueError("'nonlinearities' is empty")
    bounds = []
    for k, item in enumerate(items):
        try:
            fn, zmin, zmax = item
        except (TypeError, ValueError) as exc:
            raise TypeError(
                f"'nonlinearities'[{k}] must be (z, z_min, z_max)") from exc
        if not callable(fn):
            raise TypeError(f"'nonlinearities'[{k}]: z must be callable")
        zmin, zmax = float(zmin), float(zmax)
        if not (np.isfinite(zmin) and np.isfinite(zmax) and zmin < zmax):
            raise ValueError(
                f"'nonlinearities'[{k}]: need finite z_min < z_max, got "
                f"({zmin}, {zmax})")
        low = Trapezoidal((-np.inf, -np.inf, zmin, zmax),
                          (-np.inf, -np.inf, zmin, zmax), name=f"z{k}_min")
        high = Trapezoidal((zmin, zmax, np.inf, np.inf),
                           (zmin, zmax, np.inf, np.inf), name=f"z{k}_max")
        bounds.append((fn, (zmin, low), (zmax, high)))
    rules = []
    for corner in itertools.product((1, 2), repeat=len(bounds)):
        zvec = np.array([b[c][0] for b, c in zip(bounds, corner)])
        premise = [(b[0], b[c][1]) for b, c in zip(bounds, corner)]
        label = ''.join('L' if c == 1 else 'H' for c in corner)
        rules.append(Rule(premise, A_of(zvec), B_of(zvec), C, D,
                          name=f"R_{label}"))
    return it2ts(rules, **kwargs)


@dataclass
class ApproximationReport:
    """What sampling a region says about a T-S approximation.

    Attributes
    ----------
    g0 : float
        Largest ``||f(x, u) - f_TS(x, u)||`` over the samples.
    rms : float
        Root mean square of that error.
    worst : (ndarray, ndarray)
        The sample (x, u) of the largest error.
    mu : ndarray, shape (r,)
        Estimated Lipschitz constant in x of each rule's residual
        ``f - (A_i x + B_i u + a_i)``: the largest ``||df/dx - A_i||_2``.
    samples : int
    """
    g0: float
    rms: float
    worst: tuple
    mu: np.ndarray
    samples: int


def _box(box, size, argname):
    lo, hi = (finite_matrix(v, argname, shape=(size,), ndim=1) for v in box)
    if np.any(lo > hi):
        raise ValueError(f"'{argname}': lower corner exceeds upper corner")
    return lo, hi


def approximation_report(model: IT2TSSystem, sys: ct.NonlinearIOSystem,
                         x_box: tuple[ArrayLike, ArrayLike],
                         u_box: tuple[ArrayLike, ArrayLike] | None = None,
                         samples: int = 512, seed: int = 0, t: float = 0.0,
                         params: Mapping[str, Any] | None = None,
                         reference: Reference | None = None,
                         refine: int = 3) -> ApproximationReport:
    """Estimate approximation error and Lipschitz constants over a box.

    Parameters
    ----------
    model : IT2TSSystem
        The T-S approximation.
    sys : control.NonlinearIOSystem
        The nonlinear model it approximates (same inputs, in the order of
        the model's first inputs).
    x_box, u_box : (array_like, array_like)
        Lower and upper corners of the state and input region (in the
        nonlinear model's coordinates); `u_box` defaults to zero input.
    samples : int, optional
        Number of scrambled Sobol points (rounded up to a power of 2).
    seed : int, optional
        Seed of the Sobol sequence: reports are reproducible.
    t, params : optional
        Time and parameters of the evaluations.
    reference : (x_ref, u_ref), optional
        Deviation coordinates of `model` (as in `linearize`).
    refine : int, optional
        Number of best samples from which a bounded local search (Powell)
        looks for a larger error and larger Lipschitz constants; 0 keeps
        the sampled values.

    Returns
    -------
    ApproximationReport

    Examples
    --------
    >>> pend = ct.nlsys(lambda t, x, u, p: [x[1], -np.sin(x[0]) + u[0]],
    ...                 None, states=2, inputs=1)
    >>> sets = fuzzyt2.examples.paper_sets(centre=0.0)
    >>> model = fuzzyt2.it2ts([
    ...     fuzzyt2.local_rule(pend, [0, 0], [0], {0: sets[0]}, 'R0'),
    ...     fuzzyt2.local_rule(pend, [1, 0], [0], {0: sets[1]}, 'R1')])
    >>> rep = fuzzyt2.approximation_report(model, pend, ([-1, -1], [1, 1]),
    ...                                    ([-1], [1]), samples=256)
    >>> np.round(rep.mu, 2)     # 1 - cos(1) for both rules
    array([0.46, 0.46])
    """
    _check_plant(sys)
    n, m = sys.nstates, sys.ninputs
    if model.nstates != n:
        raise ct.ControlDimension(
            f"'model' has {model.nstates} states, 'sys' has {n}")
    x_lo, x_hi = _box(x_box, n, 'x_box')
    u_lo, u_hi = (np.zeros(m), np.zeros(m)) if u_box is None else \
        _box(u_box, m, 'u_box')
    x_ref, u_ref = (np.zeros(n), np.zeros(m)) if reference is None else \
        (np.asarray(reference[0], float), np.asarray(reference[1], float))
    count = int(2 ** np.ceil(np.log2(max(2, int(samples)))))
    pts = qmc.Sobol(n + m, scramble=True, seed=seed).random(count)
    lo = np.concatenate([x_lo, u_lo])
    span = np.concatenate([x_hi, u_hi]) - lo
    pts = lo + pts * span
    extra = model.ninputs - m
    A_rules = model.rule_matrices[:, :, :n]

    def error(p):
        x, u = p[:n], p[n:]
        u_model = np.concatenate([u - u_ref, np.zeros(extra)])
        f_true = np.asarray(sys.dynamics(t, x, u, params), dtype=float)
        return np.linalg.norm(f_true - model.dynamics(
            t, x - x_ref, u_model, params))

    def spread(p):
        jac = _jacobians(sys, t, p[:n], p[n:], params, 1e-6)[2]
        return np.linalg.norm(jac - A_rules, ord=2, axis=(1, 2))

    errors = np.array([error(p) for p in pts])
    spreads = np.array([spread(p) for p in pts])          # (count, r)
    rms = float(np.sqrt(np.mean(errors ** 2)))
    bounds = list(zip(lo, lo + span))

    def climb(fun, starts, best):
        best_val, best_pt = best
        for p in starts:
            res = minimize(lambda q: -fun(q), p, method='Powell',
                           bounds=bounds, options=dict(maxfev=60 * len(p),
                                                       xtol=1e-6))
            if -res.fun > best_val:
                best_val, best_pt = -res.fun, res.x
        return best_val, best_pt

    top = np.argsort(errors)[::-1][:max(0, int(refine))]
    g0, worst = climb(error, pts[top], (errors.max(), pts[errors.argmax()]))
    mu = spreads.max(axis=0)
    for i in range(model.nrules):
        top = np.argsort(spreads[:, i])[::-1][:max(0, int(refine))]
        mu[i] = climb(lambda q: spread(q)[i], pts[top],
                      (mu[i], None))[0]
    return ApproximationReport(g0=float(g0), rms=rms,
                               worst=(worst[:n], worst[n:]), mu=mu,
                               samples=count)
