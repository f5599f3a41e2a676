"""The compensated residual of a fault estimator and its fault-free bound.

An estimator of the faulty set S (Theorem 3's augmented observer, or the
PI baseline) explains every measurement by its state estimate and its
fault estimates on S.  What it cannot explain is its innovation
``e_y = C_au xhat_au - y``: the measurements minus their compensated
prediction.  The estimator block low-passes it (its derivative filter
``w``, time constant tau) for the disturbance law, and that filtered
innovation is the *compensated residual* of the set.

On the descriptor form (``x_au = [x; f_S]``, ``U E + V C_au = I``) the
error ``eps = U E x_au - xi`` of the observer state obeys, whatever the
faults of S do (bias, ramp or sinusoid),::

    d eps = M eps + U D e_d + U w - N n,     e_y = -C_au eps + (C_au V - I) n

with ``e_d = d - dhat`` the disturbance-estimate error, w the additive
model error and n the sensor noise; with the PD law of eq. (69) as the
block runs it, ``d e_d = d' + G ((1 + 1/tau) e_y - w_f / tau)`` and
``d w_f = (e_y - w_f) / tau`` (PI law: ``d e_d = d' + G_I e_y``).  So the
compensated residual of the right set is driven by the disturbance's
rate, the model error and the noise alone: `innovation_bound` bounds it
per sensor from those, as `design.residual_bound` does for a residual
generator.  A fault on a sensor outside S is not explained, and the
compensated residual then leaves its bound: the compensation of S no
longer agrees with the measurements (the estimator block withdraws it,
`ftc.create_augmented_observer_iosystem`'s ``consistency``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg as la
from numpy.typing import ArrayLike
from scipy import stats

from ._options import number
from .models import Model, vertices
from .result import DesignResult
from .thresholds import (ResidualBound, _check_drivers, _driven_peak,
                         _signals, peak_gain)

__all__ = ['innovation_error_system', 'estimator_modes',
           'innovation_bound']


def _law(gains):
    if 'Gamma2' in gains:
        return 'pd'
    if 'GammaI' in gains:
        return 'pi'
    raise TypeError("'estimator' must be an augmented_observer or "
                    "pi_observer design")


def _checked(estimator, tau):
    """The estimator's gains and the filter's time constant, checked."""
    if not isinstance(estimator, DesignResult):
        raise TypeError("'estimator' must be an augmented_observer or "
                        "pi_observer design")
    _law(estimator.gains)
    tau = number(tau, 'tau')
    if not tau > 0:
        raise ValueError(f"'tau' must be positive, got {tau}")
    return estimator.gains, tau


def innovation_error_system(estimator: DesignResult, model: Model,
                            rule: int = 0, active: float = 0.0,
                            tau: float = 0.05):
    """Frozen error dynamics of an estimator's filtered innovation.

    Parameters
    ----------
    estimator : DesignResult
        A `design.augmented_observer` (PD law) or `design.pi_observer`
        (PI law) result, in the model's units.
    model : IT2TSSystem or sequence of local models
        The model it was designed for.
    rule : int, optional
        The frozen rule.
    active : float, optional
        The structure activation.
    tau : float, optional
        Time constant of the estimator block's innovation filter (s).

    Returns
    -------
    A : ndarray, shape (k, k)
        On ``[eps; e_d; w_f]`` (the module's notation).
    B : dict of ndarray
        Input matrices of ``'rate'`` (the disturbance's derivative, q
        columns), ``'model_error'`` (n columns, one per state equation)
        and ``'noise'`` (p columns, one per sensor).
    C : ndarray, shape (p, k)
        Reads the filtered innovation ``w_f``.
    coupling : float
        ``|U A_au - M U E - N C_au|`` relative to ``|U A_au|``: how far
        the plant's own state is from cancelling in the error (0 up to
        rounding for a full-order design).

    Examples
    --------
    >>> model = fuzzyt2.examples.paper_two_rule_system()
    >>> F = np.zeros((5, 2)); F[0, 0] = F[2, 1] = 1
    >>> est = design.augmented_observer(model, [0, 0, 0, 0, np.pi / 60],
    ...                                 F=F, decay=0.02, lipschitz=0.01)
    >>> A, B, C, coupling = design.innovation_error_system(est, model)
    >>> bool(np.max(np.linalg.eigvals(A).real) < 0), coupling < 1e-6
    (True, True)
    """
    g, tau = _checked(estimator, tau)
    v = vertices(model, float(active))
    if not 0 <= rule < v.nrules or len(g['M']) != v.nrules:
        raise ValueError(f"'rule' must be in 0..{v.nrules - 1} and the "
                         f"estimator designed for {v.nrules} rules")
    return _error_system(g, v, rule, float(active), tau)


def _error_system(g, v, rule, s, tau):
    """`innovation_error_system` for checked arguments: gains `g`, the
    model's vertices `v` at activation `s`."""
    law = _law(g)
    n, p = v.nstates, v.noutputs
    M = np.asarray(g['M'][rule]) + s * np.asarray(g['M_s'])
    Nn = np.asarray(g['N'][rule]) + s * np.asarray(g['N_s'])
    U, V, Cau, D = (np.asarray(g[k], float) for k in ('U', 'V', 'C_au',
                                                      'D'))
    D = D.reshape(n, -1)
    N, q = M.shape[0], D.shape[1]
    if U.shape != (N, n) or Cau.shape != (p, N):
        raise ValueError(f"'estimator' gains do not fit 'model' ({n} "
                         f"states, {p} outputs)")
    # The plant's state cancels from the error where U A_au = M U E +
    # N C_au on the augmented state (x_au = [x; f_S], A_au = [A 0],
    # E = [I 0]).
    UA = U @ np.hstack([v.A[rule], np.zeros((n, N - n))])
    UE = np.hstack([U, np.zeros((N, N - n))])
    coupling = float(np.linalg.norm(UA - M @ UE - Nn @ Cau) /
                     max(np.linalg.norm(UA), 1e-300))
    I_p = np.eye(p)
    CV = Cau @ V - I_p
    UD = U @ D
    Gd = np.asarray(g['Gamma2'] if law == 'pd' else g['GammaI'][rule],
                    float).reshape(q, p)
    k = N + q + p
    A = np.zeros((k, k))
    ie, id_, iw = slice(0, N), slice(N, N + q), slice(N + q, k)
    A[ie, ie] = M
    A[ie, id_] = UD
    A[iw, ie] = -Cau / tau
    A[iw, iw] = -I_p / tau
    Bn = np.zeros((k, p))
    Bn[ie] = -Nn
    Bn[iw] = CV / tau
    if law == 'pd':
        # d e_d = d' + G ((1 + 1/tau) e_y - w_f / tau).
        A[id_, ie] = -(1 + 1 / tau) * Gd @ Cau
        A[id_, iw] = -Gd / tau
        Bn[id_] = (1 + 1 / tau) * Gd @ CV
    else:
        A[id_, ie] = -Gd @ Cau
        Bn[id_] = Gd @ CV
    Br = np.zeros((k, q))
    Br[id_] = np.eye(q)
    Bw = np.zeros((k, n))
    Bw[ie] = U
    C = np.zeros((p, k))
    C[:, iw] = I_p
    return A, dict(rate=Br, model_error=Bw, noise=Bn), C, coupling


def estimator_modes(estimator: DesignResult, model: Model,
                    tau: float = 0.05) -> dict[str, np.ndarray]:
    """Frozen modes of an estimator block as it runs, per rule and
    activation, for its gains and (PD law) for its standby gains.

    The block low-passes the innovation for the PD law's derivative (time
    constant `tau`), and that filter closes a loop through the
    disturbance estimate that the design's own error dynamics do not
    have: with a large ``Gamma_2 C_au U D`` it has a mode far faster than
    any of the design's (the continuous execution's integrator then takes
    steps to match it).  These are the eigenvalues of
    `innovation_error_system`'s ``A``.

    Parameters
    ----------
    estimator : DesignResult
        A `design.augmented_observer` or `design.pi_observer` result.
    model : IT2TSSystem or sequence of local models
        The model it was designed for.
    tau : float, optional
        Time constant of the block's innovation filter (s).

    Returns
    -------
    dict
        ``'<rule>@<activation>'`` (and ``'standby: <rule>@<activation>'``
        for standby gains) -> eigenvalues.

    Examples
    --------
    >>> model = fuzzyt2.examples.paper_two_rule_system()
    >>> F = np.zeros((5, 2)); F[0, 0] = F[2, 1] = 1
    >>> est = design.augmented_observer(model, [0, 0, 0, 0, np.pi / 60],
    ...                                 F=F, decay=0.02, lipschitz=0.01)
    >>> modes = design.estimator_modes(est, model)
    >>> sorted(modes), bool(max(abs(m).max() for m in modes.values()) < 25)
    (['R1@0', 'R2@0'], True)
    """
    g, tau = _checked(estimator, tau)
    acts = [float(a) for a in estimator.info.get('activations', [0.0])]
    sets = [('', g)]
    if 'standby' in g and 'Gamma2' in g:
        sets.append(('standby: ', dict(g, **g['standby'])))
    out = {}
    for tag, gains in sets:
        for s in acts:
            v = vertices(model, s)
            if len(gains['M']) != v.nrules:
                raise ValueError(f"'estimator' was designed for "
                                 f"{len(gains['M'])} rules, 'model' has "
                                 f"{v.nrules}")
            for i, name in enumerate(v.names):
                A = _error_system(gains, v, i, s, tau)[0]
                out[f"{tag}{name}@{s:g}"] = np.linalg.eigvals(A)
    return out


def _modes(A, B, C, rel_tol, label):
    """The modes of A that C sees and B drives: eigenvalues, output and
    input coefficients (None for a nearly defective A)."""
    lam, T = np.linalg.eig(A)
    if np.linalg.cond(T) > 1e8:
        return None
    CT, TiB = C @ T, np.linalg.solve(T, B)
    size = np.abs(CT).max(axis=0) * np.abs(TiB).max(axis=1)
    keep = size > rel_tol * max(size.max(), 1e-300)
    if np.any(lam[keep].real >= 0):
        worst = float(lam[keep].real.max())
        raise ValueError(f"{label}: the error has a mode at {worst:.3g} "
                         f"(not stable) that the compensated residual sees")
    return lam[keep], CT[:, keep], TiB[keep]


def _modal_std(A, B, C, rel_tol=1e-9, label='the error'):
    """Stationary standard deviation of each output of ``dx = A x dt +
    B dW``, ``z = C x``, over the modes C sees and B drives."""
    modes = _modes(A, B, C, rel_tol, label)
    if modes is None:
        X = la.solve_continuous_lyapunov(A, -(B @ B.T))
        return np.sqrt(np.maximum(np.diag(C @ X @ C.T), 0.0))
    lam, CT, TiB = modes
    Z = -(TiB @ TiB.conj().T) / (lam[:, None] + lam.conj()[None, :])
    return np.sqrt(np.maximum(np.einsum('jm,ml,jl->j', CT, Z,
                                        CT.conj()).real, 0.0))


def _modal_l1(A, B, C, rel_tol=1e-9, label='the error'):
    """``int_0^inf |C_j e^{A t} B_k| dt`` summed over k, per output j, from
    the modes of A (``h(t) = sum_m r_m e^{lambda_m t}``) on a grid that
    follows the modes still alive: fine while a fast mode lasts, coarse
    once only slow ones remain (a uniform grid fine against the fastest
    mode and long against the slowest takes 1e5-1e6 steps here).  Modes
    that no output sees or no input drives (relative residue under
    `rel_tol`) are left out, so an unobservable mode at the origin (an
    observable-part design) does not count.  Falls back to
    `design.peak_gain` for a nearly defective A."""
    modes = _modes(A, B, C, rel_tol, label)
    if modes is None:
        return peak_gain(A, B, C)
    lam, CT, TiB = modes
    if lam.size == 0:
        return np.zeros(C.shape[0])
    # Residues per mode: (modes, outputs, inputs).
    res = np.einsum('jm,mk->mjk', CT, TiB)
    size = np.abs(res).max(axis=(1, 2))
    rate = -lam.real
    horizon = 40.0 / rate.min()
    total = np.zeros(C.shape[0])
    t = 0.0
    # Segments of 256 steps, each with the step the live modes need.
    while t < horizon:
        alive = size * np.exp(-rate * t) > 1e-13 * size.max()
        if not alive.any():
            break
        dt = 0.05 / float(np.abs(lam[alive]).max())
        grid = t + dt * np.arange(257)
        h = np.einsum('mjk,mt->tjk', res[alive],
                      np.exp(np.outer(lam[alive], grid))).real
        z = np.abs(h).sum(axis=2)                               # t, outputs
        total += (z.sum(axis=0) - 0.5 * (z[0] + z[-1])) * dt
        t = grid[-1]
    return total


def innovation_bound(estimator: DesignResult, model: Model,
                     d_rate: float = 0.0,
                     noise_std: ArrayLike | None = None,
                     noise_sample: float = 0.01,
                     model_error: ArrayLike | None = None,
                     model_error_signals=None, tau: float = 0.05,
                     active: Sequence[float] = (0.0, 1.0),
                     false_alarm: float = 1e-6, margin: float = 1.25,
                     coupling_tol: float = 1e-6) -> ResidualBound:
    """Fault-free bound of an estimator's compensated residual per sensor.

    The filtered innovation ``w_f`` of the estimator block (the module's
    notation) is bounded, for each frozen rule and structure activation,
    by

    * the disturbance's rate: ``d_rate * peak_gain(A, B_rate, C)``;
    * the model error: ``sum_k model_error_k * peak_gain(A, e_k, C)``,
      plus the peak driven by `model_error_signals` as in
      `design.residual_bound`;
    * the noise: its stationary standard deviation (held noise of
      variance ``noise_std**2`` read as white noise of intensity
      ``noise_std**2 * noise_sample``) times the two-sided Gaussian
      quantile of `false_alarm` (the filter is the evaluation);

    each the largest over the rules and activations.  The faults of the
    estimator's own set do not enter (the descriptor form), so the bound
    holds for any fault shape on S and is left by a fault outside S.

    Parameters
    ----------
    estimator : DesignResult
        A `design.augmented_observer` or `design.pi_observer` result.
    model : IT2TSSystem or sequence of local models
        The model it was designed for.
    d_rate : float, optional
        Bound on ``|d'(t)|`` (every entry).
    noise_std : array_like, shape (p,), optional
        Noise standard deviation per sensor.
    noise_sample : float, optional
        Sample time of the held noise (s).
    model_error : array_like, shape (n,), optional
        Bound on each entry of the additive model error.
    model_error_signals : (float, array_like), optional
        ``(dt, W)`` with W of shape (K, n, N): model-error trajectories
        (`design.residual_bound`).
    tau : float, optional
        The estimator block's innovation filter (its ``tau``).
    active : sequence of float, optional
        Structure activations to cover.
    false_alarm : float, optional
        Two-sided tail probability of the noise quantile.
    margin : float, optional
        Safety factor (>= 1) of the threshold.
    coupling_tol : float, optional
        Largest relative coupling of the plant's state into the error
        (`innovation_error_system`) for which the bound is valid.

    Returns
    -------
    ResidualBound
        Over all the model's outputs (``outputs = (0, ..., p - 1)``).

    Raises
    ------
    ValueError
        On bad arguments, or when the plant's state does not cancel from
        the error (a design of another model), naming the rule.

    Examples
    --------
    >>> model = fuzzyt2.examples.paper_two_rule_system()
    >>> F = np.zeros((5, 2)); F[0, 0] = F[2, 1] = 1
    >>> est = design.augmented_observer(model, [0, 0, 0, 0, np.pi / 60],
    ...                                 F=F, decay=0.02, lipschitz=0.01)
    >>> b = design.innovation_bound(est, model, d_rate=0.05,
    ...                             noise_std=[1e-3] * 5, active=[0.0])
    >>> b.outputs, bool(np.all(b.threshold > b.bound))
    ((0, 1, 2, 3, 4), True)
    """
    if not isinstance(estimator, DesignResult):
        raise TypeError("'estimator' must be an augmented_observer or "
                        "pi_observer design")
    _law(estimator.gains)
    acts = [number(a, 'active') for a in np.atleast_1d(active)]
    v = vertices(model, acts[0])
    n, p = v.nstates, v.noutputs
    sd = np.zeros(p) if noise_std is None else \
        np.asarray(noise_std, dtype=float).reshape(-1)
    w = np.zeros(n) if model_error is None else \
        np.asarray(model_error, dtype=float).reshape(-1)
    _check_drivers([('noise_std', sd, p), ('model_error', w, n)],
                   [('d_rate', d_rate, 0.0), ('noise_sample', noise_sample,
                                              None),
                    ('tau', tau, None), ('margin', margin, 1.0)], false_alarm)
    if model_error_signals is not None:
        w_dt, Ws = _signals(model_error_signals, n)
    factor = float(stats.norm.ppf(1 - false_alarm / 2))
    dist, noise, werr = (np.zeros(p) for _ in range(3))
    for s in acts:
        for i in range(v.nrules):
            A, B, C, coupling = innovation_error_system(
                estimator, model, rule=i, active=s, tau=tau)
            where = f"rule {i} at activation {s:g}"
            if coupling > coupling_tol:
                raise ValueError(
                    f"{where}: the plant's state does "
                    f"not cancel from the estimator's error (relative "
                    f"coupling {coupling:.2g} > coupling_tol "
                    f"{coupling_tol:g}); was it designed for this model?")
            if d_rate:
                dist = np.maximum(dist, d_rate * _modal_l1(
                    A, B['rate'], C, label=where))
            g = np.zeros(p)
            for k in np.flatnonzero(w):
                g += w[k] * _modal_l1(A, B['model_error'][:, k:k + 1], C,
                                      label=where)
            if model_error_signals is not None:
                g += _driven_peak(A, B['model_error'], C, Ws, w_dt, 'raw',
                                  1.0)
            werr = np.maximum(werr, g)
            if np.any(sd):
                noise = np.maximum(noise, _modal_std(
                    A, B['noise'] * sd * np.sqrt(noise_sample), C,
                    label=where))
    return ResidualBound(tuple(range(p)), dist, noise, werr,
                         np.full(p, factor), number(margin, 'margin'))
