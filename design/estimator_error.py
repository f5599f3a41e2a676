"""How accurately a designed fault estimator follows its faults, predicted
from its frozen error dynamics before any simulation.

An estimator of the faulty set S (Theorem 3's augmented observer or the PI
baseline) runs on ``x_au = [x; f_S]``, and its state ``xi`` has the error
``eps = U E x_au - xi``.  Since ``U E + V C_au = I``, the estimate
``xhat_au = xi + V y`` has the error::

    e_au = x_au - xhat_au = eps - V n

with n the sensor noise.  The block's error dynamics, frozen at a rule and
an activation and with the innovation filter the block runs
(`innovation_error_system`), are driven by the disturbance's rate and the
noise, whatever the faults of S do.  So, for a disturbance ``a sin(w t)``
on its direction D and white sensor noise:

- the disturbance's share of each error is the sinusoid's steady state,
  ``|T(j w)| a / sqrt(2)`` RMS, with ``T(s) = s (s I - A)^-1 B_rate``;
- the noise's share is the stationary RMS from the Lyapunov equation
  ``A X + X A' + B_n W B_n' = 0`` with ``W = diag(sigma^2 T_s)`` (noise of
  standard deviation sigma held over samples of T_s: its low-frequency
  power), plus the direct term ``V n``.

The figure is the worst over the frozen rules and activations.  It is a
prediction, not a bound: the blending of the rules, the switch and the
model error are not in it.  Its use is to compare designs of one set,
such as Theorem 3's adaptation bound ``||Gamma_2||``, which trades how fast
the disturbance estimate follows (and with it every state the disturbance
moves) against how much noise it lets in.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg as la
from numpy.typing import ArrayLike

from ._options import number
from .innovation import _checked, _error_system
from .models import Model, vertices
from .result import DesignResult

__all__ = ['estimator_error']


def estimator_error(estimator: DesignResult, model: Model, omega: float,
                    amplitude: float | ArrayLike,
                    noise_std: ArrayLike | None = None,
                    noise_sample: float | None = None,
                    active: float | Sequence[float] | None = None,
                    tau: float = 0.05) -> dict[str, np.ndarray]:
    """Predicted RMS error of an estimator's fault and disturbance estimates.

    Parameters
    ----------
    estimator : DesignResult
        A `design.augmented_observer` or `design.pi_observer` result, in
        the model's units.
    model : IT2TSSystem or sequence of local models
        The model it was designed for.
    omega : float
        Frequency of the disturbance (rad/s); 0 for a constant one, which
        the estimators follow without steady-state error.
    amplitude : float or array_like, shape (q,)
        Amplitude of the disturbance, per column of D.
    noise_std : array_like, shape (p,), optional
        Standard deviation of each sensor's noise (none by default).
    noise_sample : float, optional
        Time over which a noise sample is held (s); needed with
        `noise_std`.
    active : float or sequence of float, optional
        Structure activations to take the worst over; the design's by
        default.
    tau : float, optional
        Time constant of the block's innovation filter (s).

    Returns
    -------
    dict
        ``faults`` (shape (k,): one RMS error per fault of the set, in
        its sensor's units), ``disturbance`` (shape (q,)), and the two
        shares of each: ``faults_from_disturbance``,
        ``faults_from_noise``, ``disturbance_from_disturbance``,
        ``disturbance_from_noise``.  Each is the worst over the frozen
        rules and activations; ``inf`` where a frozen error system is not
        stable (a mode at rest, such as the one the observable-part
        reduction leaves, has no stationary error).

    Raises
    ------
    TypeError
        When `estimator` is not an estimator design.
    ValueError
        For a negative frequency or amplitude, noise levels of the wrong
        size, negative or not finite, or noise without a sample time.

    Examples
    --------
    V and h faulty on the teaching model, a 0.04 disturbance at 1 rad/s
    and noise on every sensor: the faster disturbance law follows the
    disturbance better and lets in more noise.

    >>> model = fuzzyt2.examples.paper_two_rule_system()
    >>> D = [0, 0, 0, 0, np.pi / 60]
    >>> F = np.zeros((5, 2)); F[0, 0] = F[2, 1] = 1
    >>> noise = [0.1, 1e-4, 0.3, 1e-4, 1e-4]
    >>> errs = [design.estimator_error(
    ...     design.augmented_observer(model, D, F=F, decay=0.02,
    ...                               lipschitz=0.01, gamma_bound=g),
    ...     model, 1.0, 0.04, noise, 0.05) for g in (1.0, 10.0)]
    >>> [e['faults'].shape for e in errs]
    [(2,), (2,)]
    >>> slow, fast = (e['disturbance_from_disturbance'][0] for e in errs)
    >>> bool(fast < slow)
    True
    >>> slow, fast = (e['disturbance_from_noise'][0] for e in errs)
    >>> bool(fast > slow)
    True
    """
    g, tau = _checked(estimator, tau)
    w = number(omega, 'omega')
    if not (np.isfinite(w) and w >= 0):
        raise ValueError(f"'omega' must be a non-negative frequency, got "
                         f"{omega!r}")
    q = np.asarray(g['D'], float).reshape(np.shape(g['U'])[1], -1).shape[1]
    amp = np.broadcast_to(np.asarray(amplitude, float), (q,)) \
        if np.ndim(amplitude) == 0 else np.asarray(amplitude, float)
    if amp.shape != (q,) or not np.all(np.isfinite(amp)) or np.any(amp < 0):
        raise ValueError(f"'amplitude' must be {q} non-negative finite "
                         f"number(s), got {amplitude!r}")
    p = np.shape(g['C_au'])[0]
    if noise_std is None:
        sigma = np.zeros(p)
    else:
        sigma = np.asarray(noise_std, float)
        if sigma.shape != (p,) or not np.all(np.isfinite(sigma)) or \
                np.any(sigma < 0):
            raise ValueError(f"'noise_std' must be {p} non-negative finite "
                             f"numbers (one per sensor), got {noise_std!r}")
        if np.any(sigma > 0) and not (
                noise_sample is not None and
                np.isfinite(number(noise_sample, 'noise_sample')) and
                noise_sample > 0):
            raise ValueError(f"'noise_sample' must be a positive time with "
                             f"'noise_std', got {noise_sample!r}")
    acts = [float(a) for a in (estimator.info.get('activations', [0.0])
                               if active is None else np.atleast_1d(active))]
    n = np.shape(g['U'])[1]
    N = np.shape(g['M'][0])[0]
    V = np.asarray(g['V'], float)
    rows = np.r_[n:N, N:N + q]          # the fault and disturbance errors
    direct = np.r_[np.sqrt((V[n:N] ** 2) @ sigma ** 2), np.zeros(q)]
    W = np.diag(sigma ** 2 * (noise_sample or 0.0))
    from_d = np.zeros(rows.size)
    from_n = np.zeros(rows.size)
    for s in acts:
        v = vertices(model, s)
        for i in range(v.nrules):
            A, B, _, _ = _error_system(g, v, i, s, tau)
            lam = np.linalg.eigvals(A)
            # A mode at rest (the reduction's unobservable one) has no
            # stationary error: relative to the fastest mode.
            if np.max(lam.real) >= -1e-9 * np.abs(lam).max():
                from_d[:] = from_n[:] = np.inf
                continue
            if w > 0 and np.any(amp > 0):
                T = 1j * w * np.linalg.solve(1j * w * np.eye(A.shape[0]) - A,
                                             B['rate'] * amp)
                from_d = np.maximum(from_d, np.linalg.norm(
                    T[rows], axis=1) / np.sqrt(2))
            if np.any(sigma > 0):
                X = la.solve_continuous_lyapunov(
                    A, -B['noise'] @ W @ B['noise'].T)
                from_n = np.maximum(from_n, np.sqrt(
                    np.maximum(np.diag(X)[rows], 0.0) + direct ** 2))
    total = np.hypot(from_d, from_n)
    k = N - n
    return dict(faults=total[:k], disturbance=total[k:],
                faults_from_disturbance=from_d[:k],
                faults_from_noise=from_n[:k],
                disturbance_from_disturbance=from_d[k:],
                disturbance_from_noise=from_n[k:])
