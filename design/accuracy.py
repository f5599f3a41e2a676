"""Achievable accuracy of a fault estimate: a Cramer-Rao lower bound.

How well can a constant (bias) fault on a set of sensors be estimated at
all, whatever the estimator?  `estimation_bound` answers from the noise
level and the observability of the set, before any estimator is designed,
for the linear model of each rule and structure activation (the least
favourable one is reported).  Over a window ``[0, T_w]`` the sensors are
sampled every ``T_s`` (the noise's own sample time, so that the samples'
noise is independent)::

    x_{k+1} = Phi x_k (+ known inputs),   y_k = C x_k + E_S f + n_k,
    n_k ~ N(0, diag(sigma^2)),

with the state at the window's start unknown, the disturbance (``D d``,
its direction known) an unknown signal of a stated low order (an unknown
constant, or sinusoids of given frequencies with unknown amplitude and
phase: ``disturbance_modes``), and each faulty sensor's bias ``f_j``
present from its onset (``onset``; fault-free samples before it count).
The known inputs (the control) add no information.  The Fisher
information of ``(x_0, d-parameters, f)`` is the observability-Gramian
sum ``sum_k H_k' R^-1 H_k`` of that augmented system; the bound is the
``ff`` block of its inverse, which is the inverse of the Schur complement
``S = H_f' (I - P_n) H_f`` (P_n: the projection on the nuisance
regressors), per faulty sensor, in the sensor's units:

* ``bound[j] = sqrt((S^-1)_jj)``, the smallest standard deviation of an
  unbiased estimate of ``f_j`` from the window's samples;
* ``scored[j]`` (with ``scored_from``): the RMS over ``t`` in
  ``[scored_from, T_w]`` of the bound of an estimate at ``t`` from the
  samples up to ``t``, the number to set beside an RMSE measured over
  that span;
* ``conditioning``: the relative smallest singular value of the faults'
  regressors once the state and the disturbance are projected out,
  ``sqrt(lambda_min(N^-1/2 S N^-1/2))`` with ``N = diag(H_f' H_f)``.  It
  is unit-free and lies in [0, 1]: 1 when the unknown state and
  disturbance cost nothing, 0 when a combination of the set's faults is a
  state trajectory of the model over the window.  Under `tol` the set is
  "not estimable from these measurements" and its bounds are infinite.
  For a single sensor ``bound = sigma_j / (sqrt(N_samples) conditioning)``.

A channel without noise would make the information infinite and the
bound zero, which says nothing about a real sensor.  `noise_floor` states
the noise assumed there (``sigma_eff = max(sigma, floor)``); the result
lists the channels it raised (``floored``) and, per faulty sensor, the
share of the bound's variance that the floored channels carry
(``floor_share``: the elasticity of the bound to the floor, 0 when the
floor does not matter, 1 when the bound is proportional to it).

Numerics: states and outputs are divided by `state_scale` and
`output_scale` (the bound is equivariant, the scaling only conditions the
computation).  The state is split by an ordered real Schur form into the
modes that do not grow, parametrised at the window's start, and those
that grow, parametrised at its end, so that no regressor grows with the
window (an unstable mode ``e^{0.5 t}`` would otherwise swamp the others
over 30 s by 1e6).  The information is accumulated in square-root form
(a QR factor updated block by block), never as a Gram matrix, and the
conditioning is a singular value of the projected regressors: a
structurally singular set comes out at rounding level (1e-15), not at
its square root.  Nuisance directions under ``rows eps`` of the largest
(columns equilibrated) do not reach the outputs and are dropped.

Examples
--------
One state seen by two sensors, the state constant: a bias on the first
sensor is the difference of the two sensors' means, so its variance is
``(sigma_1^2 + sigma_2^2) / N`` (here N = 100 samples).

>>> sys = [(np.zeros((1, 1)), np.zeros((1, 1)), np.ones((2, 1)))]
>>> b = design.estimation_bound(sys, [0], noise_std=[0.1, 0.2],
...                             sample_time=0.1, window=9.9)
>>> round(b.bound['y0'], 5), round(float(np.sqrt(0.05 / 100)), 5)
(0.02236, 0.02236)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as la
from numpy.typing import ArrayLike

from .models import Model, vertices

__all__ = ['AccuracyBound', 'estimation_bound', 'estimation_bounds']


@dataclass
class AccuracyBound:
    """Result of `estimation_bound`: the achievable accuracy of one set.

    Attributes
    ----------
    faulty : tuple of int
        The set's sensors (output indices).
    labels : list of str
        Their names.
    estimable : bool
        Whether ``conditioning`` exceeds the tolerance.
    conditioning : float
        Least favourable (smallest) over the rules and activations.
    bound : dict
        Sensor name -> lower bound on the standard deviation of the
        bias estimate at the window's end, in the sensor's units (inf
        when not estimable); the largest over the rules and activations.
    scored : dict or None
        Sensor name -> RMS of the causal bound over the scored span
        (with `scored_from`).
    relative : dict or None
        Sensor name -> ``bound / |amplitude|`` (with `amplitude`), and
        ``scored / |amplitude|`` under ``relative_scored``.
    relative_scored : dict or None
    floor_share : dict
        Sensor name -> share of the bound's variance carried by the
        floored channels (0 to 1).
    vertex : dict
        Sensor name -> the rule and activation of its largest bound.
    noise : list of float
        The noise standard deviation used per channel (sensor units).
    floored : list of str
        Channels whose noise the floor raised.
    options : dict
        Sample time, window, samples, onsets, scored span, disturbance
        modes, scaling and tolerance.
    """
    faulty: tuple
    labels: list
    estimable: bool
    conditioning: float
    bound: dict
    scored: dict | None
    relative: dict | None
    relative_scored: dict | None
    floor_share: dict
    vertex: dict
    noise: list
    floored: list
    options: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        """The set's name, ``'V&h'``."""
        return '&'.join(self.labels)

    def to_dict(self) -> dict[str, Any]:
        """Plain types; an infinite bound becomes None."""
        fin = _finite
        return dict(set=self.name, estimable=self.estimable,
                    conditioning=self.conditioning, bound=fin(self.bound),
                    scored=fin(self.scored), relative=fin(self.relative),
                    relative_scored=fin(self.relative_scored),
                    floor_share=fin(self.floor_share), vertex=self.vertex,
                    noise=list(self.noise), floored=list(self.floored),
                    options=self.options)

    def summary(self) -> str:
        """One line per sensor: bound, scored, relative, floor share."""
        verdict = 'estimable' if self.estimable else 'not estimable'
        head = f"{self.name}: {verdict}, conditioning {self.conditioning:.3g}"
        lines = [head]
        for s in self.labels:
            part = f"  {s:8s} bound {self.bound[s]:.4g}"
            if self.scored is not None:
                part += f", scored {self.scored[s]:.4g}"
            if self.relative is not None:
                part += f", relative {self.relative[s]:.3g}"
            part += f", floor share {self.floor_share[s]:.2f} " \
                f"({self.vertex[s]})"
            lines.append(part)
        return '\n'.join(lines)


def _finite(d):
    """A per-sensor mapping as plain floats, None for an infinite one."""
    return None if d is None else {
        k: (float(v) if np.isfinite(v) else None) for k, v in d.items()}


def _per_channel(value, labels, what, default=None):
    """A scalar, a sequence over all channels or a mapping name -> value."""
    p = len(labels)
    if value is None:
        return None if default is None else np.full(p, float(default))
    if isinstance(value, Mapping):
        out = np.full(p, np.nan if default is None else float(default))
        for k, v in value.items():
            j = labels.index(k) if isinstance(k, str) and k in labels \
                else k if isinstance(k, (int, np.integer)) else None
            if j is None or not 0 <= j < p:
                raise ValueError(f"'{what}' names {k!r}, not an output "
                                 f"({', '.join(labels)})")
            out[j] = float(v)
        return out
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return np.full(p, float(arr))
    if arr.shape != (p,):
        raise ValueError(f"'{what}' must be a number, {p} numbers or a "
                         f"mapping from output names")
    return arr.copy()


def _exosystem(modes, q):
    """(S, L): the disturbance's unknown low-order signal, per channel."""
    blocks = []
    zeros = sum(1 for w in modes if w == 0.0)
    if zeros:
        # A Jordan chain at 0: a polynomial of degree zeros - 1.
        blocks.append((np.eye(zeros, k=1), np.eye(1, zeros)))
    for w in modes:
        if w > 0:
            blocks.append((np.array([[0.0, w], [-w, 0.0]]),
                           np.array([[1.0, 0.0]])))
    if not blocks:
        return np.zeros((0, 0)), np.zeros((q, 0))
    S1 = la.block_diag(*[b[0] for b in blocks])
    L1 = np.hstack([b[1] for b in blocks])
    return np.kron(np.eye(q), S1), np.kron(np.eye(q), L1)


def _split(Aa, span):
    """Ordered real Schur form: the modes that grow by less than e over
    `span` first (a threshold away from 0, where rounding would flip the
    sign of a zero eigenvalue between the sort and scipy's check of it)."""
    for grow in (1.0, 2.0, 4.0, 8.0):
        try:
            return la.schur(Aa, output='real',
                            sort=lambda re, im: re * span <= grow)
        except np.linalg.LinAlgError:
            continue
    T, Q = la.schur(Aa, output='real')
    return T, Q, 0


class _Information:
    """Square-root information of ``(z, f)`` over samples 0..e, for the
    ends e asked, from the whitened regressors of one frozen model.

    The augmented state z (the model's state and the disturbance's
    exosystem) is split by `_split` into the modes that do not grow,
    parametrised at sample 0, and those that grow, parametrised at the
    current end e (re-parametrised by the contracting ``Phi_22^-1`` as the
    end moves), so that no regressor grows with the window.  Samples are
    taken in blocks, each folded into the triangular factor R by a QR of
    ``[R; rows]``; beside it, the Gram matrix of the floored channels'
    rows (for the floor share only).
    """

    def __init__(self, Aa, Ca, Ts, K, w, present, floored, block=50):
        m, p = Aa.shape[0], Ca.shape[0]
        T, Q, n1 = _split(Aa, max(K * Ts, Ts))
        n2 = m - n1
        Phi = la.expm(T * Ts)
        P11, P12 = Phi[:n1, :n1], Phi[:n1, n1:]
        back = la.expm(-T[n1:, n1:] * Ts) if n2 else np.zeros((0, 0))
        X1 = np.eye(n1)
        Y = np.zeros((n1, n2))
        X1s = np.empty((K + 1, n1, n1))
        Ys = np.empty((K + 1, n1, n2))
        for k in range(K + 1):
            # d xi_1(t_k) / d [xi_1(0), xi_2(t_k)]
            X1s[k], Ys[k] = X1, Y
            X1 = P11 @ X1
            Y = (P11 @ Y + P12) @ back
        CQ = Ca @ Q
        self.N1 = np.einsum('pi,kij->kpj', CQ[:, :n1], X1s) * w[None, :, None]
        self.N2 = (np.einsum('pi,kij->kpj', CQ[:, :n1], Ys) +
                   CQ[None, :, n1:]) * w[None, :, None]
        self.F = np.zeros((K + 1, p, p))
        self.F[:, range(p), range(p)] = present * w[None, :]
        self.pows = [np.eye(n2)]
        for _ in range(block):
            self.pows.append(self.pows[-1] @ back)
        self.pows = np.array(self.pows)
        self.m, self.p, self.n1, self.K, self.block = m, p, n1, K, block
        self.floored = np.asarray(floored, dtype=bool)

    def run(self, ends):
        """Yield ``(e, R, G_floored, N_f)`` at each end of `ends` (sorted)."""
        m, p, n1 = self.m, self.p, self.n1
        R = np.zeros((0, m + p))
        G = np.zeros((m + p, m + p))
        Nf = np.zeros(p)
        prev = -1
        stops = sorted(set(ends) | set(range(self.block - 1, self.K + 1,
                                             self.block)))
        want = set(ends)
        for b in stops:
            if b <= prev:
                continue
            ks = np.arange(prev + 1, b + 1)
            if prev >= 0 and m > n1:
                # The growing part now parametrised at sample b.
                Tr = self.pows[b - prev]
                R[:, n1:m] = R[:, n1:m] @ Tr
                G[:, n1:m] = G[:, n1:m] @ Tr
                G[n1:m, :] = Tr.T @ G[n1:m, :]
            rows = np.concatenate([
                self.N1[ks],
                np.einsum('kpj,kji->kpi', self.N2[ks], self.pows[b - ks]),
                self.F[ks]], axis=2)
            flat = rows.reshape(-1, m + p)
            R = np.linalg.qr(np.vstack([R, flat]), mode='r')
            fl = rows[:, self.floored, :].reshape(-1, m + p)
            G += fl.T @ fl
            Nf += np.sum(self.F[ks] ** 2, axis=(0, 1))
            prev = b
            if b in want:
                yield b, R, G, Nf


@dataclass
class _Worst:
    """A set's least favourable figures over the frozen models so far."""
    cond: float
    var: np.ndarray
    share: np.ndarray
    vertex: list
    scored: np.ndarray

    @classmethod
    def of(cls, size):
        return cls(np.inf, np.zeros(size), np.zeros(size), [''] * size,
                   np.zeros(size))


def _fault_information(R, G, m):
    """From the factor R of ``[H_n, H_f]``: the faults' regressors with the
    nuisance projected out, Res = (I - P_n) R_f (the information is
    ``S = Res' Res``), and the
    projection's coefficients M (``P_n H_f = H_n M``), for the floored
    rows' share.  Nuisance directions under ``rows eps`` of the largest
    (after equilibrating the columns) do not reach the outputs: dropped.
    """
    Rn, Rf = R[:, :m], R[:, m:]
    scale = np.linalg.norm(Rn, axis=0)
    scale[scale == 0] = 1.0
    U, sv, Vt = np.linalg.svd(Rn / scale, full_matrices=False)
    if sv.size == 0 or sv[0] == 0:
        r = 0
    else:
        r = int(np.sum(sv > max(Rn.shape) * np.finfo(float).eps * sv[0]))
    U, sv, Vt = U[:, :r], sv[:r], Vt[:r]
    UtRf = U.T @ Rf
    Res = Rf - U @ UtRf
    M = (Vt.T / sv) @ UtRf / scale[:, None]
    return Res, M


def estimation_bounds(
        model: Model, sets: Sequence[Sequence[int | str]],
        noise_std: ArrayLike, sample_time: float, window: float,
        disturbance: ArrayLike | None = None,
        disturbance_modes: Sequence[float] = (0.0,),
        noise_floor: ArrayLike | Mapping | None = None,
        onset: float | Mapping | None = None,
        scored_from: float | Mapping | None = None,
        amplitude: ArrayLike | Mapping | None = None,
        state_scale: ArrayLike | None = None,
        output_scale: ArrayLike | None = None,
        active: Sequence[float] = (0.0,),
        labels: Sequence[str] | None = None, points: int = 9,
        tol: float = 1e-9) -> dict[tuple, AccuracyBound]:
    """`estimation_bound` for several faulty sets, sharing the work.

    Parameters
    ----------
    model, noise_std, sample_time, window, disturbance, disturbance_modes,
    noise_floor, onset, scored_from, amplitude, state_scale, output_scale,
    active, labels, points, tol
        As for `estimation_bound`.
    sets : sequence of sequences of int or str
        The faulty sets (output indices or names).

    Returns
    -------
    dict
        Set (sorted tuple of output indices) -> `AccuracyBound`.

    Examples
    --------
    >>> sys = [(np.zeros((1, 1)), np.zeros((1, 1)), np.ones((2, 1)))]
    >>> out = design.estimation_bounds(sys, [[0], [1], [0, 1]],
    ...                                noise_std=0.1, sample_time=0.1,
    ...                                window=9.9)
    >>> [out[k].estimable for k in sorted(out)]
    [True, False, True]

    The pair is not estimable: a common bias on both sensors is the
    state.
    """
    acts = [float(a) for a in np.atleast_1d(active)]
    vs = [vertices(model, a) for a in acts]
    v0 = vs[0]
    if v0.C[0] is None:
        raise ValueError("'model' must give its output matrices C")
    n, p = v0.nstates, v0.C[0].shape[0]
    if labels is None:
        labels = list(v0.output_labels or [f"y{j}" for j in range(p)])
    labels = [str(s) for s in labels]
    if len(labels) != p:
        raise ValueError(f"'labels' must name the {p} outputs")
    keys = []
    for c in sets:
        idx = []
        for s in c:
            j = labels.index(s) if isinstance(s, str) and s in labels \
                else s if isinstance(s, (int, np.integer)) else None
            if j is None or not 0 <= j < p:
                raise ValueError(f"faulty set {list(c)!r} names {s!r}, not "
                                 f"an output ({', '.join(labels)})")
            idx.append(int(j))
        if not idx or len(set(idx)) != len(idx):
            raise ValueError(f"faulty set {list(c)!r} must name distinct "
                             f"outputs")
        keys.append(tuple(sorted(idx)))
    if not keys:
        return {}
    Ts = float(sample_time)
    Tw = float(window)
    if not (np.isfinite(Ts) and Ts > 0):
        raise ValueError("'sample_time' must be positive")
    if not (np.isfinite(Tw) and Tw >= Ts):
        raise ValueError("'window' must be at least 'sample_time'")
    K = int(np.floor(Tw / Ts + 1e-9))
    sigma = _per_channel(noise_std, labels, 'noise_std')
    floor = _per_channel(noise_floor, labels, 'noise_floor', 0.0)
    for what, arr in (('noise_std', sigma), ('noise_floor', floor)):
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise ValueError(f"'{what}' must be finite and nonnegative")
    eff = np.maximum(sigma, floor)
    floored = [labels[j] for j in range(p) if floor[j] > sigma[j]]
    if np.any(eff == 0):
        silent = [labels[j] for j in range(p) if eff[j] == 0]
        raise ValueError(
            f"channels {', '.join(silent)} have no noise: their exact "
            f"samples would make the bound zero; give 'noise_floor' (the "
            f"noise a real sensor would have there)")
    t_on = _per_channel(onset, labels, 'onset', 0.0)
    t_sc = None if scored_from is None else \
        _per_channel(scored_from, labels, 'scored_from', 0.0)
    amp = None if amplitude is None else \
        _per_channel(amplitude, labels, 'amplitude')
    for what, arr in (('onset', t_on), ('scored_from', t_sc)):
        if arr is not None and (not np.all(np.isfinite(arr)) or
                                np.any(arr < 0) or np.any(arr >= Tw)):
            raise ValueError(f"'{what}' must lie in [0, window)")
    sx = np.ones(n) if state_scale is None else \
        np.asarray(state_scale, dtype=float).reshape(-1)
    sy = np.ones(p) if output_scale is None else \
        np.asarray(output_scale, dtype=float).reshape(-1)
    for what, arr, size in (('state_scale', sx, n),
                            ('output_scale', sy, p)):
        if arr.size != size or not np.all(np.isfinite(arr)) or \
                np.any(arr <= 0):
            raise ValueError(f"'{what}' must be {size} positive numbers")
    Dd = np.zeros((n, 0)) if disturbance is None else \
        np.asarray(disturbance, dtype=float).reshape(n, -1) / sx[:, None]
    if not np.all(np.isfinite(Dd)):
        raise ValueError("'disturbance' must be finite")
    modes = [float(w) for w in disturbance_modes]
    if any(not np.isfinite(w) or w < 0 for w in modes):
        raise ValueError("'disturbance_modes' must be nonnegative "
                         "frequencies (rad/s)")
    S, L = _exosystem(modes, Dd.shape[1])
    nq = S.shape[0]
    w = sy / eff                     # whitening, in scaled outputs
    tk = np.arange(K + 1) * Ts
    # Evaluation times: the window's end, and with a scored span `points`
    # samples over it (each sensor's start among them).
    grid = {K}
    if t_sc is not None:
        k0 = int(np.ceil(t_sc[[j for c in keys for j in c]].min() / Ts
                         - 1e-9))
        grid.update(int(k) for k in np.linspace(k0, K, max(int(points), 2))
                    .round())
        grid.update(int(np.ceil(t_sc[j] / Ts - 1e-9))
                    for c in keys for j in c)
    ends = sorted(e for e in grid if 0 <= e <= K)
    # Fault regressors of every sensor: e_j from its onset, whitened.
    present = tk[:, None] >= t_on[None, :] - 1e-9 * Ts       # (K+1, p)
    fl = np.array([floor[j] > sigma[j] for j in range(p)])
    m = n + nq
    # Per set, the least favourable over the frozen models: conditioning,
    # variance at the window's end (with its floor share and model), and
    # the mean variance over the scored span.
    worst = {c: _Worst.of(len(c)) for c in keys}
    for a, v in zip(acts, vs):
        for i, (A, C) in enumerate(zip(v.A, v.C)):
            As = A * sx[None, :] / sx[:, None]
            Cs = C * sx[None, :] / sy[:, None]
            Aa = np.block([[As, Dd @ L], [np.zeros((nq, n)), S]])
            Ca = np.hstack([Cs, np.zeros((p, nq))])
            vname = f"{v.names[i]}, active {a:g}"
            var_t: dict[tuple, dict[int, tuple]] = {c: {} for c in keys}
            info = _Information(Aa, Ca, Ts, K, w, present, fl)
            for e, R, G, Nf in info.run(ends):
                Res, M = _fault_information(R, G, m)
                # The floored rows' part of the residual regressors' Gram.
                Z = np.vstack([-M, np.eye(p)])
                Gfl = Z.T @ G @ Z
                for c in keys:
                    cols = list(c)
                    nrm = np.sqrt(Nf[cols])
                    cond = 0.0
                    if np.all(nrm > 0) and Res.shape[0] >= len(cols):
                        # The singular values of the normalised residual
                        # regressors, not the eigenvalues of their Gram:
                        # resolved to rounding, not to its square root.
                        _, sv, Vt = np.linalg.svd(Res[:, cols] / nrm,
                                                  full_matrices=False)
                        cond = float(sv[-1])
                    if cond > tol:
                        Si = (Vt.T / sv ** 2) @ Vt / np.outer(nrm, nrm)
                        var = np.diag(Si) * sy[cols] ** 2
                        share = np.diag(Si @ Gfl[np.ix_(cols, cols)] @ Si) \
                            / np.diag(Si)
                    else:
                        var = np.full(len(c), np.inf)
                        share = np.full(len(c), np.nan)
                    var_t[c][e] = (var, cond, np.clip(share, 0.0, 1.0))
            for c in keys:
                var, cond, share = var_t[c][K]
                W = worst[c]
                W.cond = min(W.cond, cond)
                for m_, j in enumerate(c):
                    if not var[m_] <= W.var[m_]:
                        W.var[m_] = var[m_]
                        W.share[m_] = share[m_]
                        W.vertex[m_] = vname
                if t_sc is not None:
                    for m_, j in enumerate(c):
                        k0 = int(np.ceil(t_sc[j] / Ts - 1e-9))
                        es = [e for e in ends if e >= k0]
                        vals = np.array([var_t[c][e][0][m_] for e in es])
                        if not np.all(np.isfinite(vals)):
                            ms = np.inf
                        elif len(es) == 1:
                            ms = vals[-1]
                        else:
                            x = tk[es]
                            ms = np.trapezoid(vals, x) / (x[-1] - x[0])
                        W.scored[m_] = max(W.scored[m_], ms)
    out = {}
    opts = dict(sample_time=Ts, window=Tw, samples=K + 1,
                onset=t_on.tolist(),
                scored_from=None if t_sc is None else t_sc.tolist(),
                disturbance_modes=modes if Dd.shape[1] else None,
                noise_floor=floor.tolist(), active=acts,
                state_scale=sx.tolist(), output_scale=sy.tolist(),
                points=int(points), tol=tol)
    for c in keys:
        W = worst[c]
        names = [labels[j] for j in c]
        ok = bool(W.cond > tol)
        bound = {s: float(np.sqrt(W.var[m_]) if ok else np.inf)
                 for m_, s in enumerate(names)}
        scored = None if t_sc is None else {
            s: float(np.sqrt(W.scored[m_]) if ok else np.inf)
            for m_, s in enumerate(names)}
        rel = rel_sc = None
        if amp is not None:
            rel = {s: bound[s] / abs(amp[j]) if np.isfinite(amp[j]) and
                   amp[j] else np.nan for s, j in zip(names, c)}
            if scored is not None:
                rel_sc = {s: scored[s] / abs(amp[j]) if np.isfinite(amp[j])
                          and amp[j] else np.nan for s, j in zip(names, c)}
        out[c] = AccuracyBound(
            faulty=c, labels=names, estimable=ok,
            conditioning=float(W.cond), bound=bound, scored=scored,
            relative=rel, relative_scored=rel_sc,
            floor_share={s: float(W.share[m_]) for m_, s in
                         enumerate(names)},
            vertex={s: W.vertex[m_] for m_, s in enumerate(names)},
            noise=eff.tolist(), floored=floored, options=opts)
    return out


def estimation_bound(
        model: Model, faulty: Sequence[int | str], noise_std: ArrayLike,
        sample_time: float, window: float,
        disturbance: ArrayLike | None = None,
        disturbance_modes: Sequence[float] = (0.0,),
        noise_floor: ArrayLike | Mapping | None = None,
        onset: float | Mapping | None = None,
        scored_from: float | Mapping | None = None,
        amplitude: ArrayLike | Mapping | None = None,
        state_scale: ArrayLike | None = None,
        output_scale: ArrayLike | None = None,
        active: Sequence[float] = (0.0,),
        labels: Sequence[str] | None = None, points: int = 9,
        tol: float = 1e-9) -> AccuracyBound:
    """Lower bound on the error of a bias-fault estimate (Cramer-Rao).

    Parameters
    ----------
    model : IT2TSSystem or sequence of local models
        Its rules' ``(A, C)`` at each activation of `active` are the
        frozen linear models; the largest bound over them is reported.
    faulty : sequence of int or str
        The faulty set: output indices or names.
    noise_std : float, sequence or mapping
        Standard deviation of each output's noise samples (sensor units);
        a mapping gives it by output name.
    sample_time : float
        T_s: the samples' spacing (s); the noise samples are independent
        at it (the scenario's noise sample time).
    window : float
        T_w: the data span ``[0, T_w]`` (s); samples at ``k T_s``.
    disturbance : array_like, shape (n,) or (n, q), optional
        D.  Without it the disturbance is taken as known (no nuisance).
    disturbance_modes : sequence of float, optional
        The disturbance's unknown low-order signal: 0 an unknown constant
        (repeated: a ramp, a parabola, ...), ``w > 0`` a sinusoid of
        frequency w (rad/s) with unknown amplitude and phase.
    noise_floor : float, sequence or mapping, optional
        The noise assumed on a channel whose `noise_std` is below it
        (sensor units): ``sigma_eff = max(noise_std, noise_floor)``.
        Required where `noise_std` is zero.
    onset : float or mapping, optional
        Time (s, in the window) from which each faulty sensor's bias is
        present (0 by default); the samples before it are fault-free and
        inform the state.
    scored_from : float or mapping, optional
        Also give ``scored``: the RMS over ``[scored_from, window]`` of the
        bound of an estimate at each time from the samples up to it
        (trapezoidal in time over `points` evaluations).
    amplitude : float, sequence or mapping, optional
        The fault amplitude per sensor, for ``relative`` and
        ``relative_scored``.
    state_scale, output_scale : array_like, optional
        Typical sizes of the states and outputs: the computation is done
        in scaled coordinates (the bound itself does not depend on them).
    active : sequence of float, optional
        Structure activations to cover.
    labels : sequence of str, optional
        Output names (the model's by default).
    points : int, optional
        Evaluations of the causal bound over the scored span.
    tol : float, optional
        Conditioning under which the set is not estimable.

    Returns
    -------
    AccuracyBound

    Raises
    ------
    ValueError
        A channel without noise and no floor, or a malformed argument.

    Examples
    --------
    A constant state is measured by two sensors, the second without
    noise but floored at the first one's level; the first one's bias
    appears at 5 s, in the last 50 of 100 samples.  The 150 fault-free
    samples inform the state, and the information on the bias is its
    Schur complement ``(50 - 50^2 / 200) / sigma^2``.

    >>> sys = [(np.zeros((1, 1)), np.zeros((1, 1)), np.ones((2, 1)))]
    >>> b = design.estimation_bound(sys, ['y0'], noise_std=[0.1, 0.0],
    ...                             noise_floor=0.1, sample_time=0.1,
    ...                             window=9.95, onset=5.0)
    >>> b.floored, round(b.bound['y0'], 4)
    (['y1'], 0.0163)

    A single sensor's bias on an integrator's state is the state itself:
    not estimable, whatever the noise.

    >>> one = [(np.zeros((1, 1)), np.zeros((1, 1)), np.ones((1, 1)))]
    >>> b = design.estimation_bound(one, [0], noise_std=0.1,
    ...                             sample_time=0.1, window=10.0)
    >>> b.estimable, b.bound['y0']
    (False, inf)
    """
    res = estimation_bounds(
        model, [faulty], noise_std, sample_time, window,
        disturbance=disturbance, disturbance_modes=disturbance_modes,
        noise_floor=noise_floor, onset=onset, scored_from=scored_from,
        amplitude=amplitude, state_scale=state_scale,
        output_scale=output_scale, active=active, labels=labels,
        points=points, tol=tol)
    return next(iter(res.values()))
