"""What a linear fault estimator can reach when it assumes nothing about
the faults' shape: the stationary Kalman filter of the healthy sensors.

The Cramer-Rao bound of `estimation_bound` is for bias faults: a bias
lets the faulty sensor's own samples tell the state's variations apart,
and the bound is often far below any estimator that makes no assumption
on the fault.  Theorem 3 and the PI baseline make none (the fault is an
algebraic part of the augmented state), so their fair reference is the
best such estimator.  A fault of unknown shape on sensor j makes ``y_j``
useless for the state, so the estimate is ``f_j = y_j - C_j x_hat`` with
``x_hat`` from the healthy sensors H alone::

    dx = A x + D d,   y_H = C_H x + n_H,   e_f = C_S e_x - n_S.

The best linear ``x_hat`` is the stationary Kalman filter of each frozen
rule with the disturbance as a random walk (the model behind the PI
baseline and Theorem 3's disturbance law: no assumption on its form),
``d-dot`` white of intensity ``q_d``, and the healthy sensors' noise
white of intensity ``sigma^2 T_s`` (held samples, floored as in
`estimation_bound`).  Its error on the scenario's disturbance
``a sin(w t)`` and noise is then exact:

* from the disturbance, the steady state ``|T(j w)| a / sqrt(2)`` RMS of
  ``T(s) = s C_S (s I - A_e)^-1 [0; I]`` (the error is driven by d-dot);
* from the noise, the stationary RMS from a Lyapunov equation with the
  sensors' actual noise (held samples taken as white noise of their
  low-frequency power), plus the faulty sensor's own noise ``n_S``.

``q_d`` is the filter's one free choice: a fast law follows the
disturbance and lets in noise.  It is searched on a grid, and the value
whose fault errors (each over its scale) have the smallest root sum of
squares is kept.  The figure is what that family reaches, not a lower
bound: an estimator that knew the disturbance's frequency (an internal
model) would do better, and so would one that knew the faults were
biases (which is what `estimation_bound` assumes).

Examples
--------
A state driven by the disturbance, ``dx = d``, seen by a healthy sensor
and a faulty one.  The filter of ``[x; d]`` from ``y_0`` is that of a
double integrator: with intensities q and r its gains are ``L_1 =
sqrt(2) (q / r)^(1/4)`` and ``L_2 = sqrt(q / r)``, so the error of the
fault estimate from the disturbance is ``a w / |L_2 - w^2 + j L_1 w|``
in amplitude (here q = 1, r = 0.1^2 0.01 and w = 2).

>>> sys = [(np.zeros((1, 1)), np.zeros((1, 1)), np.ones((2, 1)))]
>>> r = design.estimation_reach(sys, [1], [1.0], omega=2.0, amplitude=1.0,
...                             noise_std=[0.1, 0.0], noise_sample=0.01,
...                             intensities=[1.0])
>>> L1, L2 = np.sqrt(2) * 1e4 ** 0.25, 1e2
>>> bool(np.isclose(r.from_disturbance['y1'] * np.sqrt(2),
...                 2 / abs(L2 - 4 + 2j * L1)))
True
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as la
from numpy.typing import ArrayLike

from ._options import number
from .accuracy import _finite, _per_channel
from .models import Model, vertices

__all__ = ['EstimationReach', 'estimation_reach']

#: The grid of d-dot intensities searched, relative to the disturbance's
#: rate power ``(a w)^2 / 2``.
INTENSITIES = np.logspace(-6, 6, 25)


@dataclass
class EstimationReach:
    """Result of `estimation_reach` for one faulty set.

    Attributes
    ----------
    faulty : tuple of int
    labels : list of str
        The set's sensors.
    estimable : bool
        Whether a stationary filter exists at every frozen rule for some
        intensity of the grid: the healthy sensors detect ``[x; d]``, and
        no mode the noise does not drive sits on the imaginary axis.
    error : dict
        Sensor name -> RMS error of the fault estimate (sensor units),
        the largest over the rules and activations (inf: not estimable).
    from_disturbance, from_noise : dict
        Its two parts (the noise part includes the sensor's own noise).
    relative : dict or None
        ``error / scale`` with `scale`.
    disturbance_error : float
        RMS error of the filter's disturbance estimate, its own largest
        over the rules and activations.
    intensity : float
        The d-dot intensity kept (of `INTENSITIES` times ``(a w)^2 / 2``).
    vertex : dict
        Sensor name -> the rule and activation of its largest error.
    options : dict
        Frequency, amplitude, noise, sample time, floors and scales.
    """
    faulty: tuple
    labels: list
    estimable: bool
    error: dict
    from_disturbance: dict
    from_noise: dict
    relative: dict | None
    disturbance_error: float
    intensity: float
    vertex: dict
    options: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The set's name, ``'alpha&q'``."""
        return '&'.join(self.labels)

    def to_dict(self) -> dict[str, Any]:
        """Plain types; an infinite error becomes None."""
        fin = _finite
        return dict(set=self.name, estimable=self.estimable,
                    error=fin(self.error),
                    from_disturbance=fin(self.from_disturbance),
                    from_noise=fin(self.from_noise),
                    relative=fin(self.relative),
                    disturbance_error=float(self.disturbance_error)
                    if np.isfinite(self.disturbance_error) else None,
                    intensity=float(self.intensity)
                    if np.isfinite(self.intensity) else None,
                    vertex=self.vertex,
                    options=self.options)


def _faulty(faulty, labels):
    """Output indices of the faulty set, checked."""
    out = []
    for s in faulty:
        if isinstance(s, str):
            if s not in labels:
                raise ValueError(f"'faulty' names {s!r}, not an output "
                                 f"({', '.join(labels)})")
            out.append(labels.index(s))
        elif isinstance(s, (int, np.integer)) and 0 <= s < len(labels):
            out.append(int(s))
        else:
            raise ValueError(f"'faulty' has {s!r}, not an output index "
                             f"(0 to {len(labels) - 1})")
    if not out or len(set(out)) != len(out) or len(out) == len(labels):
        raise ValueError(f"'faulty' must name distinct outputs and leave "
                         f"at least one healthy, got {list(faulty)!r}")
    return tuple(sorted(out))


def _frozen(A, D, C, S, H, sd_design, sd_true, ts, a, w, qd, sx):
    """Errors of the stationary filter of one frozen rule (None when the
    healthy sensors do not detect ``[x; d]``): per faulty sensor from the
    disturbance and from the noise, and the disturbance estimate's."""
    n, q = D.shape
    Ti = np.diag(np.concatenate([1.0 / sx, np.ones(q)]))    # scaled states
    Ab = np.block([[A, D], [np.zeros((q, n + q))]])
    Cb = np.hstack([C[list(H)], np.zeros((len(H), q))])
    As = Ti @ Ab @ np.linalg.inv(Ti)
    Cs = Cb @ np.linalg.inv(Ti)
    Q = np.zeros((n + q, n + q))
    Q[n:, n:] = qd * np.eye(q)
    R = np.diag(sd_design[list(H)] ** 2 * ts)
    try:
        P = la.solve_continuous_are(As.T, Cs.T, Q, R)
    except (np.linalg.LinAlgError, ValueError):
        return None
    L = P @ Cs.T @ np.linalg.inv(R)
    Ae = As - L @ Cs
    if not np.all(np.isfinite(Ae)) or np.max(np.linalg.eigvals(Ae).real) \
            >= -1e-9 * max(1.0, np.abs(Ae).max()):
        return None
    # Outputs: the faulty sensors' C_S x error and the disturbance's.
    Z = np.vstack([np.hstack([C[list(S)], np.zeros((len(S), q))]),
                   np.hstack([np.zeros((q, n)), np.eye(q)])]) @ \
        np.linalg.inv(Ti)
    Bd = np.vstack([np.zeros((n, q)), np.eye(q)])
    T = Z @ np.linalg.solve(1j * w * np.eye(n + q) - Ae, Bd) * (1j * w)
    from_d = np.linalg.norm(T, axis=1) * a / np.sqrt(2)
    W = L @ np.diag(sd_true[list(H)] ** 2 * ts) @ L.T
    X = la.solve_continuous_lyapunov(Ae, -W)
    from_n = np.sqrt(np.maximum(np.diag(Z @ X @ Z.T), 0.0))
    # The fault estimate y_S - C_S x_hat carries the sensor's own noise.
    own = np.concatenate([sd_true[list(S)], np.zeros(q)])
    return from_d, np.sqrt(from_n ** 2 + own ** 2)


def estimation_reach(
        model: Model, faulty: Sequence[int | str], disturbance: ArrayLike,
        omega: float, amplitude: float, noise_std: ArrayLike,
        noise_sample: float,
        noise_floor: ArrayLike | Mapping | None = None,
        scale: ArrayLike | Mapping | None = None,
        state_scale: ArrayLike | None = None,
        active: Sequence[float] = (0.0,),
        labels: Sequence[str] | None = None,
        intensities: ArrayLike | None = None) -> EstimationReach:
    """Error of the best stationary linear estimator of a faulty set's
    faults of unknown shape (see the module's description).

    Parameters
    ----------
    model : IT2TSSystem or sequence of local models
        Its rules' ``(A, C)`` at each activation of `active`.
    faulty : sequence of int or str
        The faulty set: output indices or names; at least one output
        stays healthy.
    disturbance : array_like, shape (n,) or (n, q)
        D.
    omega, amplitude : float
        The disturbance ``a sin(w t)`` the error is evaluated on (rad/s;
        the disturbance's units); omega positive.
    noise_std : float, sequence or mapping
        Each output's noise standard deviation (sensor units), held over
        `noise_sample`: what the error is evaluated with.
    noise_sample : float
        The noise's hold time (s).
    noise_floor : float, sequence or mapping, optional
        The noise the filter is designed for where `noise_std` is below
        it: a noise-free channel would take an unbounded gain.  Every
        healthy channel needs noise or a floor.
    scale : float, sequence or mapping, optional
        Each sensor's fault scale: the intensity is chosen on the fault
        errors over it (1 by default) and ``relative`` is given.
    state_scale : array_like, optional
        Typical state sizes: the Riccati equations are solved in scaled
        coordinates (the result does not depend on them).
    active : sequence of float, optional
        Structure activations to cover.
    labels : sequence of str, optional
        Output names (the model's by default).
    intensities : array_like, optional
        d-dot intensities to search (absolute); `INTENSITIES` times
        ``(a w)^2 / 2`` by default.

    Returns
    -------
    EstimationReach

    Raises
    ------
    ValueError
        A malformed argument, or a healthy channel with neither noise nor
        floor.

    Examples
    --------
    Two integrators, each seen by its own sensor, the disturbance on the
    first: with the second sensor faulty nothing healthy sees its state,
    so the set is not estimable.

    >>> two = [(np.zeros((2, 2)), np.zeros((2, 1)), np.eye(2))]
    >>> r = design.estimation_reach(two, ['y1'], [1.0, 0.0], 1.0, 1.0,
    ...                             [0.1, 0.1], 0.01)
    >>> r.estimable, r.error
    (False, {'y1': inf})

    A state seen by two sensors: the fault on the second is estimated from
    the first, to a fraction of the disturbance's unit amplitude.

    >>> twin = [(np.zeros((1, 1)), np.zeros((1, 1)), np.ones((2, 1)))]
    >>> r = design.estimation_reach(twin, [1], [1.0], 1.0, 1.0,
    ...                             [0.1, 0.0], 0.01, scale=[1.0, 0.5])
    >>> rel = r.relative['y1'] / r.error['y1']
    >>> r.estimable, bool(r.error['y1'] < 0.1), round(float(rel), 6)
    (True, True, 2.0)
    """
    active = [number(s, 'active') for s in np.atleast_1d(active)]
    if not active:
        raise ValueError("'active' must hold at least one activation")
    verts = [vertices(model, active=s) for s in active]
    v0 = verts[0]
    if v0.C is None or any(c is None for c in v0.C):
        raise ValueError("'model' must give each rule's output matrix C")
    n, p = v0.nstates, np.atleast_2d(v0.C[0]).shape[0]
    if labels is None:
        labels = list(v0.output_labels or [f"y{j}" for j in range(p)])
    labels = list(labels)
    if len(labels) != p:
        raise ValueError(f"'labels' must name the {p} outputs")
    S = _faulty(faulty, labels)
    H = tuple(j for j in range(p) if j not in S)
    D = np.asarray(disturbance, dtype=float)
    D = D.reshape(-1, 1) if D.ndim == 1 else D
    if D.shape[0] != n or not np.all(np.isfinite(D)):
        raise ValueError(f"'disturbance' must be finite with {n} rows, got "
                         f"shape {D.shape}")
    w, a, ts = (number(x, k) for k, x in (('omega', omega),
                                          ('amplitude', amplitude),
                                          ('noise_sample', noise_sample)))
    for key, val in (('omega', w), ('noise_sample', ts)):
        if not (np.isfinite(val) and val > 0):
            raise ValueError(f"{key!r} must be positive, got {val!r}")
    if not (np.isfinite(a) and a >= 0):
        raise ValueError(f"'amplitude' must be a non-negative number, got "
                         f"{amplitude!r}")
    sd = _per_channel(noise_std, labels, 'noise_std')
    if np.any(~np.isfinite(sd)) or np.any(sd < 0):
        raise ValueError("'noise_std' must be finite and non-negative")
    floor = _per_channel(noise_floor, labels, 'noise_floor', default=0.0)
    if np.any(~np.isfinite(floor)) or np.any(floor < 0):
        raise ValueError("'noise_floor' must be finite and non-negative")
    sd_design = np.maximum(sd, floor)
    bare = [labels[j] for j in H if not sd_design[j] > 0]
    if bare:
        raise ValueError(f"healthy channel {bare[0]!r} has neither noise nor "
                         f"'noise_floor': its gain would grow without bound")
    sc = _per_channel(scale, labels, 'scale', default=1.0)
    if np.any(~np.isfinite(sc)) or np.any(sc <= 0):
        raise ValueError("'scale' must be positive")
    sx = np.ones(n) if state_scale is None else np.asarray(state_scale,
                                                           dtype=float)
    if sx.shape != (n,) or not np.all(np.isfinite(sx)) or \
            not np.all(sx > 0):
        raise ValueError(f"'state_scale' must be {n} positive finite "
                         f"numbers")
    try:
        grid = INTENSITIES * max((a * w) ** 2 / 2, 1e-300) if \
            intensities is None else np.atleast_1d(np.asarray(
                intensities, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"'intensities' must be positive numbers, got "
                         f"{intensities!r}") from None
    if grid.size == 0 or np.any(~(grid > 0)) or not np.all(
            np.isfinite(grid)):
        raise ValueError("'intensities' must be positive numbers")
    names = [f"{labels[j]}" for j in S]
    cases = []
    for s, v in zip(active, verts):
        for i in range(v.nrules):
            cases.append((f"{v.names[i]}@{float(s):g}", v.A[i],
                          np.atleast_2d(v.C[i])))
    best = None
    for qd in grid:
        worst = None
        for lab, A, C in cases:
            got = _frozen(A, D, C, S, H, sd_design, sd, ts, a, w, qd, sx)
            if got is None:
                worst = None
                break
            fd, fn = got
            tot = np.sqrt(fd ** 2 + fn ** 2)
            if worst is None:
                worst = dict(fd=fd.copy(), fn=fn.copy(), tot=tot.copy(),
                             at=[lab] * tot.size)
            else:
                for k in range(tot.size):
                    if tot[k] > worst['tot'][k]:
                        worst['fd'][k], worst['fn'][k] = fd[k], fn[k]
                        worst['tot'][k], worst['at'][k] = tot[k], lab
        if worst is None:
            continue
        cost = float(np.sqrt(np.sum((worst['tot'][:len(S)] /
                                     sc[list(S)]) ** 2)))
        if best is None or cost < best[0]:
            best = (cost, float(qd), worst)
    options = dict(omega=w, amplitude=a, noise_sample=ts,
                   noise=sd.tolist(), design_noise=sd_design.tolist(),
                   scale=sc.tolist(), active=[float(s) for s in active])
    if best is None:
        inf = {s: np.inf for s in names}
        return EstimationReach(S, names, False, inf, dict(inf), dict(inf),
                               dict(inf), np.inf, np.nan,
                               {s: None for s in names}, options)
    _, qd, wst = best
    k = len(S)
    err = dict(zip(names, wst['tot'][:k]))
    return EstimationReach(
        S, names, True, err, dict(zip(names, wst['fd'][:k])),
        dict(zip(names, wst['fn'][:k])),
        {s: err[s] / sc[j] for s, j in zip(names, S)},
        float(np.max(wst['tot'][k:])), qd,
        dict(zip(names, wst['at'][:k])), options)
