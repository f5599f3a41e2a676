"""Detection and isolation thresholds: the paper's (eqs. 40-46 and 53-55)
and per-residual thresholds from fault-free bounds.

From an observer design with Lyapunov matrix P and decay figure
``lambda = lambda_min(Q) / lambda_max(P)`` (eq. 40), the fault-free
residual is bounded by (eqs. 43-45)::

    J_0(t) = sqrt(lambda_max(P) / lambda_min(P)) ||r(0)|| exp(-lambda t / 2)

and the threshold adds the effect of disturbances and noise (eq. 46):
``J(t) = beta J_0(t) + epsilon`` with ``beta > 1`` and ``epsilon > 0``
chosen from their magnitudes.  With the observer started at the plant's
state, ``r(0) = 0`` and J is the constant epsilon (departure D14,
docs/departures.md).

The paper's epsilon is one number for a norm over outputs in different
units.  `residual_bound` instead bounds each output channel of an
observer's residual when no fault is present, from what drives it: the
disturbance (peak bound times the channel's peak-to-peak gain, the L1
norm of its impulse response), the sensor noise (its standard deviation
after the observer, from a Lyapunov equation, times a quantile of the
evaluated RMS) and an additive model error.  `ResidualBound.threshold` is
that bound times a safety margin: a threshold per channel, in the
channel's own units, so a residual crosses it because of a fault and not
because of its units.
"""

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la
from scipy import stats

from ._options import number
from .models import vertices
from .result import DesignResult

__all__ = ['Threshold', 'threshold', 'ResidualBound', 'residual_bound',
           'peak_gain', 'fault_sensitivity', 'rms_dof']


@dataclass(frozen=True)
class Threshold:
    """The threshold ``J(t) = beta J_0(t) + epsilon`` of eq. (46).

    Attributes
    ----------
    beta, epsilon : float
    lam : float
        lambda of eq. (40).
    cond : float
        ``lambda_max(P) / lambda_min(P)``.
    r0 : float
        ``||r(0)||``.
    """
    beta: float
    epsilon: float
    lam: float
    cond: float
    r0: float

    def J0(self, t):
        """Fault-free residual bound J_0(t) of eq. (45)."""
        t = np.asarray(t, dtype=float)
        return np.sqrt(self.cond) * self.r0 * np.exp(-self.lam * t / 2)

    def __call__(self, t):
        """Threshold J(t) (eq. 46)."""
        return self.beta * self.J0(t) + self.epsilon


def threshold(observer, epsilon, beta=1.0, r0=0.0):
    """Threshold of an observer design (detection or one of the bank).

    Parameters
    ----------
    observer : DesignResult
        A `lipschitz_observer` result (``info['lambda']``,
        ``info['cond_P']``).
    epsilon : float
        Positive allowance for disturbance and noise.
    beta : float, optional
        Factor >= 1 on J_0 (the paper asks beta > 1; with r(0) = 0 its
        value does not matter).
    r0 : float, optional
        Initial residual norm ``||r(0)||``.

    Returns
    -------
    Threshold

    Examples
    --------
    >>> sys = fuzzyt2.examples.paper_two_rule_system()
    >>> obs = design.lipschitz_observer(sys, decay=0.2)
    >>> J = design.threshold(obs, epsilon=0.5, beta=1.5, r0=0.2)
    >>> bool(J(0.0) > J(10.0) > 0.5), float(J(1e6))
    (True, 0.5)
    """
    if not isinstance(observer, DesignResult) or 'lambda' not in \
            observer.info:
        raise TypeError("'observer' must be a lipschitz_observer result")
    vals = {}
    for label, val, low, strict in (('epsilon', epsilon, 0.0, True),
                                    ('beta', beta, 1.0, False),
                                    ('r0', r0, 0.0, False)):
        val = number(val, label)
        if val < low or (strict and val <= low):
            bound = 'positive' if strict else f">= {low:g}"
            raise ValueError(f"'{label}' must be {bound}, got {val}")
        vals[label] = val
    return Threshold(vals['beta'], vals['epsilon'],
                     float(observer.info['lambda']),
                     float(observer.info['cond_P']), vals['r0'])


def peak_gain(A, B, C, dt=None, horizon=None):
    """Peak-to-peak gains of ``dx = A x + B d``, ``z = C x`` per output.

    ``sup |z_j(t)| <= g_j sup |d(t)|`` for every signal d and x(0) = 0,
    with ``g_j = sum_k int_0^inf |C_j e^{A t} B_k| dt`` (the L1 norm of
    the impulse response; exact for a scalar d).  The integral is a
    trapezoid rule on a grid fine against the fastest mode, up to twelve
    time constants of the slowest.

    Parameters
    ----------
    A : array_like, shape (n, n)
        Hurwitz.
    B : array_like, shape (n, q)
    C : array_like, shape (m, n)
    dt, horizon : float, optional
        Grid step and length (defaults from the eigenvalues of A).

    Returns
    -------
    ndarray, shape (m,)

    Examples
    --------
    ``1 / (s + 2)``: the impulse response ``e^{-2t}`` has L1 norm 1/2.

    >>> g = design.peak_gain([[-2.0]], [[1.0]], [[1.0]])
    >>> bool(abs(g[0] - 0.5) < 1e-3)
    True
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.atleast_2d(np.asarray(B, dtype=float))
    C = np.atleast_2d(np.asarray(C, dtype=float))
    lam = np.linalg.eigvals(A)
    slow = -float(np.max(lam.real))
    if not slow > 0:
        raise ValueError(f"'A' must be Hurwitz (its slowest mode is at "
                         f"{-slow:.3g})")
    fast = float(np.max(np.abs(lam)))
    dt = min(0.05 / fast, 0.1 / slow) if dt is None else float(dt)
    horizon = 12.0 / slow if horizon is None else float(horizon)
    steps = int(np.ceil(horizon / dt))
    # Samples x_k = Phi^k B in chunks: x_(c+j) = Phi^j x_c for a table of
    # the first powers, one batched product per chunk.
    chunk = min(steps + 1, 512)
    powers = np.empty((chunk,) + A.shape)
    powers[0] = np.eye(A.shape[0])
    Phi = la.expm(A * dt)
    for j in range(1, chunk):
        powers[j] = powers[j - 1] @ Phi
    step = powers[-1] @ Phi
    x = B.copy()
    parts, done = [], 0
    while done <= steps:
        take = min(chunk, steps + 1 - done)
        parts.append(np.abs(np.einsum('ij,kjq->kiq', C, powers[:take] @ x))
                     .sum(axis=2))                      # take, m
        x = step @ x
        done += take
    Z = np.concatenate(parts)
    # Trapezoid rule: the end samples count half.
    return (Z.sum(axis=0) - 0.5 * (Z[0] + Z[-1])) * dt


@dataclass(frozen=True)
class ResidualBound:
    """Fault-free bound of an observer's residual, per output channel.

    Attributes
    ----------
    outputs : tuple of int
        The residual's channels (outputs of the model).
    disturbance, noise, model_error : ndarray
        Per channel: the disturbance's peak contribution, the noise's
        standard deviation and the model error's peak contribution, in
        the output's units.
    noise_factor : ndarray
        Quantile factor on the noise per channel, for the chosen
        evaluation (with the moving RMS, it depends on how slowly the
        channel's noise response varies: `rms_dof`).
    margin : float
        Safety factor of the threshold.
    evaluation : str or None
        The evaluation it bounds (`residual_bound`'s), None when not
        known.
    """
    outputs: tuple
    disturbance: np.ndarray
    noise: np.ndarray
    model_error: np.ndarray
    noise_factor: np.ndarray
    margin: float
    evaluation: str | None = None

    @property
    def bound(self):
        """Bound of the evaluated fault-free residual, per channel."""
        return self.disturbance + self.model_error + \
            self.noise_factor * self.noise

    @property
    def threshold(self):
        """``margin * bound`` per channel (a floor of 1e-12 relative to
        the largest keeps a channel that nothing drives from alarming on
        rounding)."""
        b = self.margin * self.bound
        return np.maximum(b, 1e-12 * max(float(np.max(b)), 1e-300))

    def to_dict(self):
        """Plain lists, for JSON."""
        return dict(outputs=list(self.outputs),
                    disturbance=self.disturbance.tolist(),
                    noise=self.noise.tolist(),
                    model_error=self.model_error.tolist(),
                    noise_factor=np.broadcast_to(
                        self.noise_factor, self.noise.shape).tolist(),
                    margin=self.margin,
                    threshold=self.threshold.tolist())


def residual_bound(observer, model, disturbance=None, d_bound=0.0,
                   noise_std=None, noise_sample=0.01, model_error=None,
                   model_error_signals=None, state_bound=None,
                   evaluation='rms', tau=1.0, active=(0.0, 1.0),
                   false_alarm=1e-6, margin=1.25):
    """Per-channel fault-free bound and threshold of an observer's residual.

    The residual ``yhat - y`` of an observer of `model` with gains H_i
    (a `lipschitz_observer` result, full or on a projection; the bank's
    observers included) obeys, without faults, for each frozen rule i and
    structure activation, ``de = (A_i + H_i C_i) e - D d - w + H_i n`` and
    ``r = C e - n``: d the disturbance, w the model error, n the noise of
    the used outputs.  Per channel of the used outputs this gives

    * disturbance: ``d_bound * peak_gain(A_cl, D, C_j)``;
    * model error: ``sum_k model_error_k * peak_gain(A_cl, e_k, C_j)``
      for a bound per entry; for model-error signals known along the
      run's envelope (`model_error_signals`, for instance at every corner
      of a parameter box), the peak of the evaluated residual they drive
      through the frozen error dynamics (exact hold of each sample), the
      largest over the signals;
    * noise: the standard deviation of ``C_j e - n_j`` (sample-and-hold
      noise of variance ``noise_std**2`` read as white noise of intensity
      ``noise_std**2 * noise_sample``; the direct term added by the
      triangle inequality), times a factor for the evaluation: with the
      moving RMS over `tau`, the ``1 - false_alarm`` quantile of
      ``sqrt(chi2_nu / nu)``, where nu is the window's effective number
      of independent samples (`rms_dof`): ``2 tau / noise_sample`` for
      the direct term, and for the filtered part as many as its
      correlation time leaves (a residual that the error dynamics filter
      slowly is nearly constant over the window, and its RMS fluctuates
      as one Gaussian sample does); otherwise the two-sided Gaussian
      quantile;

    * for an observer of the observable part only (``z = Pi x``,
      ``xhat = R z``), the part of the state it does not see,
      ``x_u = (I - R Pi) x``: it reaches the residual directly through
      ``C x_u`` and through the coupling ``Pi A_i x_u`` (small when the
      unobservable subspaces nearly agree), bounded with `state_bound`
      as ``|x_u| <= |I - R Pi| state_bound`` and counted with the model
      error;

    each the largest over the rules and activations.  A bound over frozen
    rules does not cover fast switching between them; the margin is there
    for that and for the quantile's approximations.

    Parameters
    ----------
    observer : DesignResult
        A `lipschitz_observer` result (``gains['H']``, ``info['outputs']``,
        ``info['projection']`` and ``info['reconstruction']``).
    model : IT2TSSystem or sequence of local models
        The model it was designed for.
    disturbance : array_like, shape (n,) or (n, q), optional
        D.
    d_bound : float, optional
        Bound on ``|d(t)|`` (every entry).
    noise_std : array_like, shape (p,), optional
        Noise standard deviation of every output (zero by default).
    noise_sample : float, optional
        Sample time of the held noise (s).
    model_error : array_like, shape (n,), optional
        Bound on each entry of the additive model error w (for a plant
        that the model does not match exactly).
    model_error_signals : (float, array_like), optional
        ``(dt, W)``: model-error trajectories W of shape (K, n, N),
        sampled every dt seconds (K cases, such as the corners of a
        parameter box, along the run's envelope).  Added to the model
        error's contribution.
    state_bound : array_like, shape (n,), optional
        Bound on each entry of the state over the run (the envelope),
        for the unobserved part of a reduced observer; without it that
        part is taken as zero.
    evaluation : {'rms', 'lowpass', 'raw', 'mean'}, optional
        The residual evaluation the threshold is used with.  ``'mean'``
        is the magnitude of each channel's signed first-order low-pass
        (time constant `tau`): the bank's mean test, which sees a small
        steady offset that the RMS of the noise hides.  Its bound is the
        same sum of parts through the filter; the noise part is then
        Gaussian, with no direct term.
    tau : float, optional
        Its time constant (s).
    active : sequence of float, optional
        Structure activations to cover.
    false_alarm : float, optional
        Tail probability of the noise quantile.
    margin : float, optional
        Safety factor (>= 1) of the threshold.

    Returns
    -------
    ResidualBound

    Examples
    --------
    >>> model = ftc.examples.four_sensor_model()
    >>> obs = design.lipschitz_observer(model, decay=0.3, active=0.0)
    >>> b = design.residual_bound(obs, model, [0, 0, 0, 1.0], d_bound=0.2,
    ...                           noise_std=[0.01] * 4, active=[0.0])
    >>> b.outputs, bool(np.all(b.threshold > b.bound))
    ((0, 1, 2, 3), True)
    """
    if not isinstance(observer, DesignResult) or 'H' not in observer.gains:
        raise TypeError("'observer' must be a lipschitz_observer result")
    acts = [float(a) for a in np.atleast_1d(active)]
    vs = [vertices(model, a) for a in acts]
    v = vs[0]
    n, p = v.nstates, v.noutputs
    rows = list(observer.info.get('outputs', range(p)))
    H = observer.gains['H']
    if len(H) != v.nrules:
        raise ValueError(f"'observer' has {len(H)} gains, 'model' has "
                         f"{v.nrules} rules")
    Pi = observer.info.get('projection', np.eye(n))
    R = observer.info.get('reconstruction', np.eye(n))
    if Pi.shape[1] != n:
        raise ValueError(f"'observer' was designed for {Pi.shape[1]} states, "
                         f"'model' has {n}")
    D = np.zeros((n, 1)) if disturbance is None else \
        np.asarray(disturbance, dtype=float).reshape(n, -1)
    sd = np.zeros(p) if noise_std is None else \
        np.asarray(noise_std, dtype=float).reshape(-1)
    w = np.zeros(n) if model_error is None else \
        np.asarray(model_error, dtype=float).reshape(-1)
    xb = np.zeros(n) if state_bound is None else \
        np.asarray(state_bound, dtype=float).reshape(-1)
    _check_drivers([('noise_std', sd, p), ('model_error', w, n),
                    ('state_bound', xb, n)],
                   [('d_bound', d_bound, 0.0), ('noise_sample', noise_sample,
                                                None),
                    ('tau', tau, None), ('margin', margin, 1.0)], false_alarm)
    if evaluation == 'rms':
        nu_held = max(2.0 * tau / noise_sample, 1.0)

        def quantile(nu):
            nu = min(max(nu, 1.0), nu_held)
            return float(np.sqrt(stats.chi2.ppf(1 - false_alarm, nu) / nu))
        factor = quantile(nu_held)
    elif evaluation in ('lowpass', 'raw', 'mean'):
        factor = float(stats.norm.ppf(1 - false_alarm / 2))

        def quantile(nu):
            return factor
    else:
        raise ValueError(f"'evaluation' must be 'rms', 'lowpass', 'raw' or "
                         f"'mean', got {evaluation!r}")
    mean = evaluation == 'mean'
    if model_error_signals is not None:
        w_dt, Ws = _signals(model_error_signals, n)
    dist, noise, werr, qnoise = (np.zeros(len(rows)) for _ in range(4))
    # An unknown-input observer (xhat = z + H_u y, dz = T f + H e) has
    # error dynamics T A_i + H_i C, no d, and reads the noise through H_u.
    Tu = observer.info.get('input_transform', np.eye(n))
    Hu = observer.info.get('input_gain', np.zeros((n, len(rows))))
    PiT = Pi @ Tu
    hidden = np.eye(n) - R @ Pi              # I - R Pi: what z does not see
    xu = np.abs(hidden) @ xb                 # bound on |x_u|
    for vv in vs:
        for i in range(vv.nrules):
            C = vv.C[i]
            A_cl = PiT @ vv.A[i] @ R + H[i] @ C[rows] @ R
            Cr = C[rows] @ R
            # The gains below are of the residual itself, or, for the
            # mean test, of its low-pass (the filter's states appended).
            A_e, C_e, lift = _evaluated_system(A_cl, Cr, tau, mean)
            into_d = PiT @ D
            if d_bound and np.any(np.abs(into_d) > 1e-12 * np.abs(D).max()):
                dist = np.maximum(dist, d_bound * peak_gain(
                    A_e, lift(into_d), C_e))
            g = np.zeros(len(rows))
            for k in np.flatnonzero(w):
                g += w[k] * peak_gain(A_e, lift(PiT[:, k:k + 1]), C_e)
            if np.any(xu > 0) and np.any(np.abs(hidden) > 1e-12):
                into = PiT @ vv.A[i]
                for k in np.flatnonzero(xu):
                    if np.any(into[:, k]):
                        g += xu[k] * peak_gain(A_e, lift(into[:, k:k + 1]),
                                               C_e)
                # The filter has unit DC gain and a positive impulse
                # response: it does not raise the bound of C x_u.
                g += np.abs(C[rows]) @ xu
            if model_error_signals is not None:
                g += _driven_peak(A_cl, PiT, Cr, Ws, w_dt, evaluation, tau)
            werr = np.maximum(werr, g)
            if np.any(sd[rows]):
                # eps = z - Pi T x: d eps = A_cl eps + (A_cl H_u - H) n,
                # r = C R eps - (I - C H_u) n.
                Bn = (A_cl @ Pi @ Hu - H[i]) * sd[rows]
                Dn = -(np.eye(len(rows)) - C[rows] @ Hu) * sd[rows]
                if mean:
                    # The low-pass of the white noise: Gaussian, all of
                    # it through the filter.
                    Bm = lift(Bn, Dn)
                    X = la.solve_continuous_lyapunov(
                        A_e, -(Bm @ Bm.T) * noise_sample)
                    filt = np.sqrt(np.maximum(np.diag(C_e @ X @ C_e.T),
                                              0.0))
                    noise = np.maximum(noise, filt)
                    qnoise = np.maximum(qnoise, factor * filt)
                    continue
                X = la.solve_continuous_lyapunov(
                    A_cl, -(Bn @ Bn.T) * noise_sample)
                filt = np.sqrt(np.maximum(np.diag(Cr @ X @ Cr.T), 0.0))
                direct = np.sqrt((Dn ** 2).sum(axis=1))
                noise = np.maximum(noise, filt + direct)
                # Each part's quantile at its own degrees of freedom.
                nu = rms_dof(A_cl, X, Cr, tau) if evaluation == 'rms' \
                    else np.ones(len(rows))
                qnoise = np.maximum(qnoise, filt * [
                    quantile(v) for v in nu] + factor * direct)
    factors = np.where(noise > 0, qnoise / np.where(noise > 0, noise, 1.0),
                       factor)
    return ResidualBound(tuple(rows), dist, noise, werr, factors,
                         float(margin), evaluation)


def rms_dof(A, X, C, tau):
    """Effective degrees of freedom of the moving RMS over `tau` of each
    output of a stationary Gaussian process ``de = A e dt + B dW``,
    ``r = C e`` with covariance X: ``nu_j = 2 E[s_j]^2 / Var[s_j]`` for
    ``s_j`` the exponentially weighted mean of ``r_j^2`` (Satterthwaite's
    chi-square approximation).  With the autocovariance ``R_j(t) = C_j
    e^{A |t|} X C_j'``, ``Var[s_j] = (2 / tau) int_0^inf R_j(t)^2
    e^{-t / tau} dt``, which is ``(2 / tau) C_j Y_j C_j'`` for Y_j the
    solution of ``(A - I / 2 tau) Y + Y (A - I / 2 tau)' = -X C_j' C_j X``.

    A residual that decays at rate a (``R(t) = R0 e^{-a t}``) has
    ``nu = 1 + 2 a tau``: many samples in the window when it is fast, one
    when it is slow.

    Parameters
    ----------
    A : array_like, shape (k, k)
        The (stable) dynamics of the process.
    X : array_like, shape (k, k)
        Its stationary covariance.
    C : array_like, shape (p, k)
        The outputs.
    tau : float
        Time constant of the moving RMS (s).

    Returns
    -------
    ndarray, shape (p,)
        Degrees of freedom per output (1 for an output without variance;
        inf where the squared residual does not fluctuate).

    Examples
    --------
    >>> a, tau = 4.0, 0.5
    >>> float(design.rms_dof(np.array([[-a]]), np.array([[1.0]]),
    ...                      np.eye(1), tau)[0])
    5.0
    """
    A, X, C = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (A, X, C))
    k = A.shape[0]
    shifted = A - np.eye(k) / (2.0 * tau)
    nu = np.ones(C.shape[0])
    for j, c in enumerate(C):
        r0 = float(c @ X @ c)
        if r0 <= 0:
            continue
        xc = X @ c
        Y = la.solve_continuous_lyapunov(shifted, -np.outer(xc, xc))
        var = float(c @ Y @ c)
        nu[j] = tau * r0 ** 2 / var if var > 0 else np.inf
    return nu


def _check_drivers(vectors, scalars, false_alarm):
    """The bounds' driver sizes, or a ValueError naming the first bad one:
    `vectors` as ``(label, array, size)``, nonnegative and finite;
    `scalars` as ``(label, value, low)``, finite and positive (low None)
    or at least low."""
    for label, arr, size in vectors:
        if arr.size != size or not np.all(np.isfinite(arr)) or \
                np.any(arr < 0):
            raise ValueError(f"'{label}' must be {size} nonnegative numbers")
    for label, val, low in scalars:
        val = float(val)
        if not np.isfinite(val) or (low is None and val <= 0) or \
                (low is not None and val < low):
            need = 'positive' if low is None else f">= {low:g}"
            raise ValueError(f"'{label}' must be {need}, got {val}")
    if not 0 < false_alarm < 0.5:
        raise ValueError(f"'false_alarm' must be in (0, 0.5), got "
                         f"{false_alarm}")


def _signals(model_error_signals, n):
    """``(dt, W)`` checked: W finite of shape (K, n, N), dt positive."""
    w_dt, Ws = model_error_signals
    w_dt = float(w_dt)
    Ws = np.asarray(Ws, dtype=float)
    if Ws.ndim != 3 or Ws.shape[1] != n or not np.all(np.isfinite(Ws)):
        raise ValueError(f"'model_error_signals' must be (dt, W) with W "
                         f"finite, of shape (K, {n}, N)")
    if not (np.isfinite(w_dt) and w_dt > 0):
        raise ValueError(f"'model_error_signals' sample time must be "
                         f"positive, got {w_dt}")
    return w_dt, Ws


def _evaluated_system(A, C, tau, mean):
    """``(A_e, C_e, lift)`` of the evaluated residual: (A, C, identity)
    as given, or, for the mean test, with the low-pass ``tau df/dt =
    C e + D v - f`` appended to the state and read at f; ``lift(B, D)``
    gives the input matrix of a drive entering as ``B v`` and with the
    direct term ``D v``."""
    if not mean:
        return A, C, lambda B, D=None: B
    k, r = A.shape[0], C.shape[0]
    A_e = np.block([[A, np.zeros((k, r))], [C / tau, -np.eye(r) / tau]])
    C_e = np.hstack([np.zeros((r, k)), np.eye(r)])

    def lift(B, D=None):
        return np.vstack([B, (np.zeros((r, B.shape[1])) if D is None else D)
                          / tau])
    return A_e, C_e, lift


def _driven_peak(A, B, C, W, dt, evaluation, tau):
    """Per output: the peak over time and cases of the evaluated response
    of ``de = A e + B w(t)``, ``r = C e`` to the held samples of W (K, n,
    N), from e = 0."""
    k = A.shape[0]
    Phi = la.expm(A * dt)
    Gam = np.linalg.solve(A, (Phi - np.eye(k)) @ B)
    a = np.exp(-dt / tau)
    e = np.zeros((k, W.shape[0]))
    s = np.zeros((C.shape[0], W.shape[0]))
    peak = np.zeros(C.shape[0])
    for j in range(W.shape[2]):
        r = np.abs(C @ e)
        if evaluation == 'mean':
            s = a * s + (1 - a) * (C @ e)
            val = np.abs(s)
        elif evaluation == 'rms':
            s = a * s + (1 - a) * r ** 2
            val = np.sqrt(s)
        elif evaluation == 'lowpass':
            s = a * s + (1 - a) * r
            val = s
        else:
            val = r
        peak = np.maximum(peak, val.max(axis=1))
        e = Phi @ e + Gam @ W[:, :, j].T
    return peak


def fault_sensitivity(observer, model, thresholds, fault_scale,
                      band=(0.5, 2.0), bias=True, ramp=None,
                      evaluation='rms', tau=1.0, hold=1.0,
                      active=(0.0, 1.0), points=41, times=False,
                      mean_thresholds=None):
    """How surely a sensor fault lifts an observer's residual over its
    thresholds: the observer's row of the fault signature, with numbers.

    A fault f on a used sensor j enters the observer as a measurement
    error: from the error equation of `residual_bound`, its transfer to
    the residual is ``G_j(s) = C R (sI - A_cl)^-1 (A_cl Pi H_u - H_i) e_j
    - (I - C H_u) e_j``.  For the smallest fault of interest of sensor j
    (`fault_scale`), two kinds of fault are scored:

    * a sinusoid of any frequency in `band`: ``|G_kj(i w)| fault_scale_j
      / J_k`` at the least favourable frequency, on the best channel k;
    * a bias (`bias`): its residual steps by the direct term and then
      settles at ``G_j(0)``, which is small for an observer whose gains
      track sensor j (it absorbs the bias into its state estimate).  The
      score is the DC ratio when that is above 1 (the residual stays
      over the threshold), otherwise the time the evaluated step
      response (`evaluation`, `tau`) spends over the threshold on any
      channel, over `hold` (the block's firing rule): above 1, the
      transient alone makes the observer fire;
    * a ramp that reaches the fault scale in `ramp` seconds and stays
      there, scored as the bias: an observer that absorbs a bias may
      absorb a slow ramp altogether, with no transient to show.

    The value is the smallest score, the least favourable over the frozen
    rules and activations.  Above 1 the observer fires on every such
    fault; below 1 it may miss it.  Ignored sensors get 0.

    With `mean_thresholds`, a channel is also over when the magnitude of
    its signed low-pass (time constant `tau`, the ``'mean'`` evaluation
    of `residual_bound`) exceeds its own threshold: the bank's mean test.
    The time above is then the time either test is over, as in the
    block.

    Parameters
    ----------
    observer : DesignResult
        A `lipschitz_observer` result.
    model : IT2TSSystem or sequence of local models
    thresholds : ResidualBound or array_like
        The observer's thresholds over its used outputs.
    fault_scale : array_like, shape (p,)
        Smallest fault of interest per sensor.
    band : (float, float) or None, optional
        Frequencies of the sinusoidal faults of interest (rad/s); None
        for none.
    bias : bool, optional
        Whether biases are faults of interest.
    ramp : float, optional
        Rise time (s) of the ramp faults of interest; None for none.
    evaluation : {'rms', 'lowpass', 'raw', 'mean'}, optional
    tau : float, optional
        The residual evaluation of the block, for the bias transient.
    hold : float, optional
        The block's firing time (s).
    active : sequence of float, optional
        Structure activations to cover.
    points : int, optional
        Frequencies sampled in the band.
    times : bool, optional
        Also return, per sensor, the observer's response time: the
        latest over the frozen rules, activations and step kinds (bias,
        ramp) of the time from the fault's onset until the block fires,
        or, where it does not, until its residual was last over the
        thresholds.  Until then the observer's silence is not evidence
        against the fault (the decision waits for it).
    mean_thresholds : ResidualBound or array_like, optional
        Thresholds of the mean test over the used outputs (a
        `residual_bound` with ``evaluation='mean'``), tested beside
        `thresholds`.

    Returns
    -------
    ndarray, shape (p,)
        The scores; with `times`, a pair (scores, response times in s).

    Examples
    --------
    >>> model = ftc.examples.four_sensor_model()
    >>> obs = design.lipschitz_observer(model, decay=0.3, active=0.0)
    >>> s = design.fault_sensitivity(obs, model, [0.05] * 4, [0.5] * 4,
    ...                              active=[0.0])
    >>> s.shape, bool(np.all(s > 0))
    ((4,), True)
    """
    acts = [float(a) for a in np.atleast_1d(active)]
    vs = [vertices(model, a) for a in acts]
    n, p = vs[0].nstates, vs[0].noutputs
    rows = list(observer.info.get('outputs', range(p)))
    def limits(th, label):
        J = th.threshold if isinstance(th, ResidualBound) \
            else np.asarray(th, dtype=float).reshape(-1)
        if J.size != len(rows) or np.any(J <= 0) or np.any(np.isnan(J)):
            raise ValueError(f"'{label}' must be {len(rows)} positive "
                             f"numbers")
        return J
    J = limits(thresholds, 'thresholds')
    Jm = None if mean_thresholds is None else \
        limits(mean_thresholds, 'mean_thresholds')
    fs = np.asarray(fault_scale, dtype=float).reshape(-1)
    if fs.size != p or np.any(fs <= 0):
        raise ValueError(f"'fault_scale' must be {p} positive numbers")
    if band is None and not bias and ramp is None:
        raise ValueError("no fault of interest: 'band' and 'ramp' are None "
                         "and 'bias' is False")
    if ramp is not None and not (np.isfinite(ramp) and ramp > 0):
        raise ValueError(f"'ramp' must be positive, got {ramp}")
    w = np.zeros(0)
    if band is not None:
        lo, hi = (float(b) for b in band)
        if not 0 <= lo <= hi:
            raise ValueError(f"'band' must satisfy 0 <= low <= high, got "
                             f"{band}")
        w = np.linspace(lo, hi, max(int(points), 2))
    for label, val in (('tau', tau), ('hold', hold)):
        if not (np.isfinite(val) and val > 0):
            raise ValueError(f"'{label}' must be positive, got {val}")
    if evaluation not in ('rms', 'lowpass', 'raw', 'mean'):
        raise ValueError(f"'evaluation' must be 'rms', 'lowpass', 'raw' or "
                         f"'mean', got {evaluation!r}")
    if evaluation == 'mean':
        # The mean test alone: its thresholds in the place of the others.
        if Jm is not None:
            raise ValueError("'mean_thresholds' is for a second test beside "
                             "'evaluation'; with evaluation 'mean' pass "
                             "its thresholds as 'thresholds'")
        J, Jm = np.zeros(0), J
    r = len(rows)
    Pi = observer.info.get('projection', np.eye(n))
    R = observer.info.get('reconstruction', np.eye(n))
    Tu = observer.info.get('input_transform', np.eye(n))
    Hu = observer.info.get('input_gain', np.zeros((n, len(rows))))
    out = np.full(len(rows), np.inf)
    steps = []
    for vv in vs:
        for i in range(vv.nrules):
            C = vv.C[i][rows]
            H = observer.gains['H'][i]
            A_cl = Pi @ Tu @ vv.A[i] @ R + H @ C @ R
            B = (A_cl @ Pi @ Hu - H) * fs[rows]
            Dd = -(np.eye(r) - C @ Hu) * fs[rows]
            k = A_cl.shape[0]
            for wk in w:
                G = C @ R @ np.linalg.solve(1j * wk * np.eye(k) - A_cl, B) \
                    + Dd
                ratio = np.abs(G[:J.size]) / J[:, None]
                if Jm is not None:
                    ratio = np.vstack([ratio, np.abs(G) / abs(
                        1 + 1j * wk * tau) / Jm[:, None]])
                out = np.minimum(out, np.max(ratio, axis=0))
            # Channels: the residual (for `evaluation`, unless the mean
            # test is alone), then, for the mean test, its low-pass (read
            # raw).
            if Jm is None:
                case = (A_cl, B, C @ R, Dd)
            else:
                A_e, C_e, lift = _evaluated_system(A_cl, C @ R, tau, True)
                Cs, Ds = [C_e], [np.zeros((r, r))]
                if J.size:
                    Cs.insert(0, np.hstack([C @ R, np.zeros((r, r))]))
                    Ds.insert(0, Dd)
                case = (A_e, lift(B, Dd), np.vstack(Cs), np.vstack(Ds))
            steps += [case + (rise,) for rise in
                      ([0.0] if bias else []) +
                      ([float(ramp)] if ramp is not None else [])]
    both = J if Jm is None else np.concatenate([J, Jm])
    scored = _step_scores(steps, both, evaluation, tau, hold, times=times,
                          evaluated=J.size)
    for score in (scored[0] if times else scored):
        out = np.minimum(out, score)
    full = np.zeros(p)
    # A threshold that nothing drives (no noise, no disturbance reaching
    # it) makes the ratio overflow; beyond _RATIO_CAP it says "fires surely"
    # just as well.
    full[rows] = np.minimum(out, _RATIO_CAP)
    if not times:
        return full
    late = np.zeros(p)
    late[rows] = np.max(scored[1], axis=0) if steps else 0.0
    return full, late


#: Sensitivities are capped here: far above 1, every value means the
#: observer surely fires.
_RATIO_CAP = 1e12

#: Steps of `_step_scores` held in memory at once.
_BLOCK = 4096


def _step_scores(cases, J, evaluation, tau, hold, times=False,
                 evaluated=None):
    """Per case (A, B, C, D, rise) and input column: for a step (`rise` 0)
    or a ramp rising to 1 in `rise` seconds, the DC ratio of the response
    to the thresholds J when it stays above them, otherwise the time the
    evaluated response spends above them (on any channel), over `hold`.
    The cases share their shapes (one observer's rules and activations).
    `evaluation` acts on the first `evaluated` outputs (all by default);
    the others are read raw (a filter already in the case's state).

    With `times`, also the response time per case and column: when the
    time above the thresholds reaches `hold` (the block fires), or, for a
    response that never fires, when it was last above them (0 if never):
    after it, the response's silence says all it will say."""
    from scipy.signal import lfilter    # slow to import: only here
    scores, live, when = [], [], []
    ne = J.size if evaluated is None else int(evaluated)
    if evaluation == 'raw':
        ne = 0
    for A, B, C, D, rise in cases:
        dc = C @ np.linalg.solve(-A, B) + D
        scores.append(np.max(np.abs(dc) / J[:, None], axis=0))
        when.append(np.zeros(B.shape[1]))
        # Above its thresholds for good: the DC ratio is the score.
        held = bool(np.all(scores[-1] >= 1))
        if held and not times:
            continue
        # Zero-order-hold steps of the error state, over long enough for
        # the rise, the slowest mode and the filter to settle.
        slow = max(-np.max(np.linalg.eigvals(A).real), 1e-6)
        dt = min(tau, hold, rise or np.inf) / 20.0
        steps = int(min(rise + max(10.0 / slow, 20.0 * tau, 10.0 * hold),
                        rise + 600.0) / dt)
        Phi = la.expm(A * dt)
        live.append(dict(
            case=len(scores) - 1, held=held, C=C, D=D, Phi=Phi, dt=dt,
            Gam=np.linalg.solve(A, (Phi - np.eye(A.shape[0])) @ B),
            level=np.minimum(1.0, (np.arange(steps) + 0.5) * dt / rise)
            if rise else np.ones(steps), a=np.exp(-dt / tau),
            s=np.zeros((ne, B.shape[1])), above=np.zeros(B.shape[1]),
            fired=np.full(B.shape[1], np.nan), last=np.zeros(B.shape[1])))
    if not live:
        return (scores, when) if times else scores
    # The error states of all cases step together (one batched product a
    # step: the same products as case by case); the residual, its
    # evaluation and the time above are then taken over a block of steps
    # at once, with the floating-point operations of a step-by-step loop
    # (lfilter's first-order recursion is a s + (1 - a) x, cumsum adds in
    # order), so every score is the same to the last bit.
    Phi = np.stack([c['Phi'] for c in live])
    Gam = np.stack([c['Gam'] for c in live])
    total = max(c['level'].size for c in live)
    levels = np.ones((total, len(live)))
    for m, c in enumerate(live):
        levels[:c['level'].size, m] = c['level']
    E = np.zeros((_BLOCK + 1,) + Gam.shape)
    for k0 in range(0, total, _BLOCK):
        E[0] = E[-1]
        GL = Gam * levels[k0:k0 + _BLOCK, :, None, None]
        for j in range(GL.shape[0]):
            np.matmul(Phi, E[j], out=E[j + 1])
            E[j + 1] += GL[j]
        for m, c in enumerate(live):
            lev = c['level'][k0:k0 + _BLOCK]
            if not lev.size:
                continue
            val = np.abs(c['C'] @ E[:lev.size, m] + c['D'] *
                         lev[:, None, None])
            if ne:
                a = c['a']
                part = lfilter([1 - a], [1.0, -a], val[:, :ne] ** 2 if
                               evaluation == 'rms' else val[:, :ne], axis=0,
                               zi=(a * c['s'])[None])[0]
                c['s'] = part[-1]
                if evaluation == 'rms':
                    part = np.sqrt(part)
                val = np.concatenate([part, val[:, ne:]], axis=1) \
                    if ne < val.shape[1] else part
            over = np.any(val > J[:, None], axis=1)
            cum = np.cumsum(np.vstack([c['above'], c['dt'] * over]), axis=0)
            if times:
                t = (k0 + 1 + np.arange(lev.size)) * c['dt']
                hit = cum[1:] >= hold - 1e-12
                first = np.argmax(hit, axis=0)
                new = np.isnan(c['fired']) & hit.any(axis=0)
                c['fired'][new] = t[first[new]]
                seen = over.any(axis=0)
                lastk = lev.size - 1 - np.argmax(over[::-1], axis=0)
                c['last'][seen] = t[lastk[seen]]
            c['above'] = cum[-1]
    for c in live:
        if not c['held']:
            scores[c['case']] = np.maximum(scores[c['case']],
                                           c['above'] / hold)
        when[c['case']] = np.where(np.isnan(c['fired']), c['last'],
                                   c['fired'])
    return (scores, when) if times else scores
