"""How a model error known only by its size moves an observer's residual:
an envelope of the residual's impulse response by a few decaying
exponentials, for thresholds that follow the run flown.

`residual_bound` counts the model error by its peak along one nominal run
(or several): a constant.  On a plant far from its T-S model that constant
is either too small for the runs that faults produce or, sized for them,
too large for the faults themselves (departure D39).  If instead the size
of the model error is known at each instant, ``|w_k(t)| <= W_k(t)`` (for
instance evaluated from the measurements the observer trusts, with the
sensors it ignores anywhere within their fault range), the residual it
causes is bounded at each instant.  For a frozen rule the residual channel
j obeys ``r_j = sum_k g_jk * w_k``, with ``g_jk(s) = C_j R e^{A_cl s} Pi_k``
(the error dynamics of `residual_bound`), so with ``|g_jk(s)| <= sum_l
c_jkl e^{-lambda_l s}`` at every rule::

    |r_j(t)| <= sum_kl c_jkl z_kl(t),    dz_kl/dt = -lambda_l z_kl + W_k(t),

first-order filters that a block can run online.  One exponential would
do in principle, but at the slowest mode's rate its weight is set by the
fastest mode's peak, and the bound's gain is then the ratio of the two
rates too large.  `error_envelope` takes rates from the slowest decay up
to the fastest mode, sets the weights by a linear programme (the smallest
steady-state gain ``sum_l c_jkl / lambda_l`` whose envelope covers |g| on
a grid) and checks the envelope between the grid's points;
`ErrorEnvelope.bound` runs the filters on a sampled W.  The same
frozen-rule reading as `residual_bound` (the T-S observer as the worst of
its rules) applies.
"""

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la
from scipy import optimize

from .models import vertices
from .result import DesignResult

__all__ = ['ErrorEnvelope', 'error_envelope']


@dataclass(frozen=True)
class ErrorEnvelope:
    """``|g_jk(s)| <= sum_l gain[j, k, l] exp(-rates[l] s)`` for an
    observer's residual channels j and model-error channels k, at every
    frozen rule.

    Attributes
    ----------
    outputs : tuple of int
        The residual's channels (outputs of the model).
    rates : ndarray, shape (L,)
        lambda_l (1/s).
    gain : ndarray, shape (channels, n, L)
        c, in residual units per model-error unit and second.
    """
    outputs: tuple
    rates: np.ndarray
    gain: np.ndarray

    @property
    def steady_gain(self):
        """``sum_l c_jkl / lambda_l``: the bound's gain from a constant
        W_k to channel j, at least the L1 norm of g_jk."""
        return (self.gain / self.rates).sum(axis=2)

    def bound(self, W, dt, evaluation='raw', tau=1.0):
        """Bound of the residual channels at the samples of W.

        Parameters
        ----------
        W : array_like, shape (n, N)
            Bound on the model error's size, ``|w_k(t)| <= W[k, i]`` for
            ``t`` in ``[i dt, (i + 1) dt)``.
        dt : float
            Sample time (s).
        evaluation : {'raw', 'rms', 'lowpass'}, optional
            The bound as the residual's evaluation sees it: raw, or
            through the block's moving RMS or low-pass over `tau` (both
            are monotone, so they keep a bound a bound).
        tau : float, optional

        Returns
        -------
        ndarray, shape (channels, N)
            Column i bounds the evaluated residual at ``t = i dt``, with
            the observer's error zero at t = 0.
        """
        W = np.asarray(W, dtype=float)
        if W.ndim != 2 or W.shape[0] != self.gain.shape[1] or \
                not np.all(np.isfinite(W)) or np.any(W < 0):
            raise ValueError(f"'W' must be finite and nonnegative, of shape "
                             f"({self.gain.shape[1]}, N)")
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"'dt' must be positive, got {dt}")
        if evaluation not in ('raw', 'rms', 'lowpass'):
            raise ValueError(f"'evaluation' must be 'raw', 'rms' or "
                             f"'lowpass', got {evaluation!r}")
        if not (np.isfinite(tau) and tau > 0):
            raise ValueError(f"'tau' must be positive, got {tau}")
        # z exactly for W held over each sample: z_{i+1} = a z_i + b W_i.
        a = np.exp(-self.rates * dt)[None, :]
        b = (1.0 - a) / self.rates
        z = np.zeros(W.shape[:1] + self.rates.shape + W.shape[1:])
        for i in range(1, W.shape[1]):
            z[:, :, i] = a * z[:, :, i - 1] + b * W[:, None, i - 1]
        r = np.einsum('jkl,kli->ji', self.gain, z)
        if evaluation == 'raw':
            return r
        # The block's filters, as held samples: s = e s + (1 - e) r^2.
        e = np.exp(-dt / tau)
        s = np.zeros_like(r)
        v = r ** 2 if evaluation == 'rms' else r
        for i in range(1, r.shape[1]):
            s[:, i] = e * s[:, i - 1] + (1.0 - e) * v[:, i - 1]
        return np.sqrt(s) if evaluation == 'rms' else s


def error_envelope(observer, model, active=(0.0, 1.0), shrink=0.9,
                   ratio=10 ** 0.5, points=2000):
    """An envelope of an observer's residual response to a model error by
    decaying exponentials, at every frozen rule and activation.

    The rates start at `shrink` times the slowest decay rate of the error
    dynamics over the rules (so that the envelope outlasts every mode) and
    grow by `ratio` up to the fastest mode's modulus.  For each residual
    channel j and model-error channel k the weights ``c_jkl >= 0`` minimise
    ``sum_l c_jkl / lambda_l`` subject to the envelope covering ``|g_jk|``
    of every rule on a grid (dense against the fastest mode, then
    geometric to where the slowest mode has decayed); the envelope is then
    checked at the grid's midpoints and widened by what that finds, and by
    0.1 %.

    Parameters
    ----------
    observer : DesignResult
        A `lipschitz_observer` result (full or on a projection; the bank's
        observers included).
    model : IT2TSSystem
        Its design model.
    active : sequence of float, optional
        Activations of the variable structure to cover.
    shrink : float, optional
        The slowest rate over the slowest decay rate, in (0, 1).
    ratio : float, optional
        Ratio of successive rates (> 1).
    points : int, optional
        Grid points of the geometric part.

    Returns
    -------
    ErrorEnvelope

    Raises
    ------
    ValueError
        If a frozen error matrix is not Hurwitz (no envelope exists).

    Examples
    --------
    Model errors of size 0.1 on every state of the 4-sensor example: after
    200 s the bound on each residual channel is its steady state, and at
    least the constant bound of `residual_bound` (the L1 norm of g, which
    the worst sign pattern of a constant-size error reaches):

    >>> model = ftc.examples.four_sensor_model()
    >>> obs = design.lipschitz_observer(model, decay=0.3, active=0.0)
    >>> env = design.error_envelope(obs, model, active=[0.0])
    >>> bool(env.rates[0] < 0.3 < env.rates[-1])
    True
    >>> b = env.bound(np.full((4, 20001), 0.1), 0.01)[:, -1]
    >>> bool(np.allclose(b, 0.1 * env.steady_gain.sum(axis=1), rtol=1e-6))
    True
    >>> l1 = design.residual_bound(obs, model, model_error=[0.1] * 4,
    ...                            active=[0.0]).model_error
    >>> bool(np.all(l1 <= b) and np.all(b < 2 * l1))
    True
    """
    if not isinstance(observer, DesignResult) or 'H' not in observer.gains:
        raise TypeError("'observer' must be a lipschitz_observer result")
    if not 0.0 < shrink < 1.0:
        raise ValueError(f"'shrink' must be in (0, 1), got {shrink}")
    if not ratio > 1.0:
        raise ValueError(f"'ratio' must exceed 1, got {ratio}")
    if int(points) < 100:
        raise ValueError(f"'points' must be at least 100, got {points}")
    acts = [float(a) for a in np.atleast_1d(active)]
    vs = [vertices(model, a) for a in acts]
    n, p = vs[0].nstates, vs[0].noutputs
    rows = list(observer.info.get('outputs', range(p)))
    Pi = observer.info.get('projection', np.eye(n))
    R = observer.info.get('reconstruction', np.eye(n))
    PiT = Pi @ observer.info.get('input_transform', np.eye(n))
    H = observer.gains['H']
    if len(H) != vs[0].nrules:
        raise ValueError(f"'observer' has {len(H)} gains, 'model' has "
                         f"{vs[0].nrules} rules")
    systems = []
    for a, vv in zip(acts, vs):
        for i in range(vv.nrules):
            C = vv.C[i][rows]
            A_cl = PiT @ vv.A[i] @ R + H[i] @ C @ R
            eig = np.linalg.eigvals(A_cl)
            if np.max(eig.real) >= 0:
                worst = eig[np.argmax(eig.real)]
                raise ValueError(f"the error matrix of rule {i} at "
                                 f"activation {a:g} is not Hurwitz "
                                 f"(eigenvalue {worst:.3g})")
            systems.append((A_cl, C @ R, eig))
    slowest = min(-np.max(e.real) for _, _, e in systems)
    fastest = max(np.max(np.abs(e)) for _, _, e in systems)
    count = 1 + int(np.ceil(np.log(fastest / (shrink * slowest)) /
                            np.log(ratio)))
    rates = shrink * slowest * ratio ** np.arange(max(count, 1))
    # Dense over the fastest mode's first 20 time constants, then
    # geometric until the slowest has decayed by e^-30.
    early = 20.0 / fastest
    late = max(30.0 / slowest, 2.0 * early)
    grid = np.concatenate([np.linspace(0.0, early, 401)[:-1],
                           np.geomspace(early, late, int(points))])
    mid = 0.5 * (grid[1:] + grid[:-1])

    def responses(s):
        G = np.zeros((s.size, len(rows), n))
        for A_cl, Cr, _ in systems:
            lam, V = np.linalg.eig(A_cl)
            if np.linalg.cond(V) < 1e8:
                # Diagonalisable: C e^{As} B = (C V) e^{Lambda s} (V^-1 B).
                left, right = Cr @ V, np.linalg.solve(V, PiT)
                g = np.einsum('ja,sa,ak->sjk', left,
                              np.exp(np.outer(s, lam)), right).real
            else:
                g = Cr @ la.expm(A_cl[None] * s[:, None, None]) @ PiT
            G = np.maximum(G, np.abs(g))
        return G
    G, Gm = responses(grid), responses(mid)
    basis = np.exp(-np.outer(grid, rates))           # points x L
    basis_m = np.exp(-np.outer(mid, rates))
    gain = np.zeros((len(rows), n, rates.size))
    for j in range(len(rows)):
        for k in range(n):
            g = G[:, j, k]
            if g.max() <= 1e-300:
                continue
            scale = g.max()
            fit = optimize.linprog(1.0 / rates, A_ub=-basis, b_ub=-g / scale,
                                   bounds=[(0, None)] * rates.size,
                                   method='highs')
            if fit.status != 0:
                raise RuntimeError(f"the envelope of channel {rows[j]} from "
                                   f"state {k} has no fit: {fit.message}")
            c = fit.x * scale
            # Between grid points the response may rise above the fit: by
            # what the midpoints show, and 0.1 % for what lies between
            # them (the grid resolves every mode, so the rest is of the
            # order of its step squared).
            # Where the response has decayed to rounding (1e-10 of its
            # peak) the ratio says nothing.
            live = Gm[:, j, k] > 1e-10 * scale
            over = Gm[live, j, k] / np.maximum(basis_m[live] @ c, 1e-300)
            c *= max(1.0, float(over.max(initial=1.0))) * (1.0 + 1e-3)
            gain[j, k] = c
    return ErrorEnvelope(tuple(rows), rates, gain)
