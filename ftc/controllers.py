"""The fuzzy variable-structure controllers: nominal (13)-(14) and FTC (91)-(94).

Both laws read::

    u   = -sum_i h_i { (K_i + Gamma_3 dhat Gamma_4) e
                       + (B_i + s B_s)^+ [nu + (A_i + s A_s) y_d + D dhat] }
    dnu = Gamma_1 P (e + de)

with ``e = y_c - y_d``.  The nominal controller uses the measurement,
``y_c = y_f``, and no disturbance terms; the FTC controller uses the
compensated output ``y_c = y_f - xhat_fw`` (eq. 91) and the disturbance
estimate.  ``de`` is a filtered derivative (time constant ``tau``); the
grades are evaluated at ``y_c``, which requires the outputs to measure the
full state (C = I), as in the paper.  The paper writes one adaptive term
nu_i per rule with the same law; they stay equal, so one is kept.
"""

from __future__ import annotations

from collections.abc import Sequence

import control as ct
import numpy as np
from numpy.typing import ArrayLike

import design as _design
import fuzzyt2

from .detection import _check_model, _measurements
from .protocol import attach, matvec

__all__ = ['create_fuzzy_controller_iosystem']


def create_fuzzy_controller_iosystem(
        model: fuzzyt2.IT2TSSystem, nominal: _design.DesignResult,
        ftc: bool = False, P: ArrayLike | None = None,
        Gamma1: ArrayLike | None = None, Gamma3: ArrayLike | None = None,
        Gamma4: ArrayLike | None = None, D: ArrayLike | None = None,
        tau: float = 0.05, measurements: Sequence[str] | None = None,
        references: Sequence[str] | None = None,
        compensation: Sequence[str] | None = None,
        disturbance: str = 'est_dhat', prefix: str = 'ctrl',
        name: str = 'controller') -> ct.NonlinearIOSystem:
    """Nominal or fault-tolerant fuzzy controller block.

    Parameters
    ----------
    model : IT2TSSystem
        The design model (C = I); its inputs name the control outputs.
    nominal : DesignResult
        `design.nominal_controller` result (gains K_i, P_c).
    ftc : bool, optional
        Build the FTC law (91)-(94) instead of the nominal one (13)-(14).
    P : array_like, optional
        P of the adaptive law (P_c in eq. 14, P_f1 in eq. 93); by default
        the nominal design's P_c, for the FTC law too (departure D28).
    Gamma1 : array_like, optional
        Adaptation gain (default: the design's, the identity).
    Gamma3, Gamma4 : array_like, optional
        Disturbance-dependent gain of eq. (92) (FTC only).
    D : array_like, optional
        Disturbance matrix (FTC only; compensated through ``B^+ D dhat``).
    tau : float, optional
        Time constant of the filtered derivative.
    measurements, references : list of str, optional
        Names of y_f and y_d (defaults ``ym_<sensor>``, ``yd_<sensor>``).
    compensation : list of str, optional
        Names of ``xhat_fw`` (default ``est_xfw_<sensor>``; FTC only).
    disturbance : str, optional
        Name of the disturbance estimate input (FTC only).
    prefix, name : str, optional

    Returns
    -------
    control.NonlinearIOSystem
        Inputs: the measurements, the references, then (FTC) the
        compensation and the disturbance estimate (and a structure's
        scheduling signal); outputs: the model's controls.  States
        ``<prefix>_nu[j]`` (the adaptive term nu, n) and
        ``<prefix>_w[j]`` (the derivative filter of e, n).  It declares
        (``block.ftc``, `ftc.protocol`) its model, its outputs over a time
        axis and its initial state: nu(0) = 0 and the filter at the
        initial error ``y0 - yd``.

    Examples
    --------
    >>> model = fuzzyt2.examples.paper_two_rule_system()
    >>> nom = design.nominal_controller(model, active=0.0)
    >>> ctrl = ftc.create_fuzzy_controller_iosystem(model, nom)
    >>> ctrl.output_labels, ctrl.ninputs
    (['de', 'dT'], 10)
    """
    _check_model(model)
    if not isinstance(nominal, _design.DesignResult) or 'K' not in \
            nominal.gains:
        raise TypeError("'nominal' must be a nominal_controller result")
    n, p, r = model.nstates, model.noutputs, model.nrules
    m = model.ncontrols
    if p != n or not all(np.allclose(rule.C, np.eye(n))
                         for rule in model.rules):
        raise ValueError("the fuzzy controller needs outputs that measure "
                         "the full state (C = I)")
    if len(nominal.gains['K']) != r:
        raise ValueError(f"'nominal' has {len(nominal.gains['K'])} gains, "
                         f"'model' has {r} rules: it was designed for "
                         f"another model")
    K = np.stack(nominal.gains['K'])
    if K.shape != (r, m, n):
        raise ValueError(f"'nominal' gains have shape {K.shape[1:]}, "
                         f"expected ({m}, {n}) for {r} rules")
    P = np.asarray(nominal.variables['P_c'] if P is None else P, float)
    Gamma1 = np.asarray(nominal.info.get('Gamma1', np.eye(n))
                        if Gamma1 is None else Gamma1, float)
    if P.shape != (n, n) or Gamma1.shape != (n, n):
        raise ValueError(f"'P' and 'Gamma1' must be ({n}, {n})")
    if not (np.isfinite(tau) and tau > 0):
        raise ValueError(f"'tau' must be positive, got {tau}")
    A = np.stack([rule.A for rule in model.rules])
    B = np.stack([rule.B for rule in model.rules])
    structure = model.structure
    A_s, B_s, _ = model.structure_matrices
    pinv = {s: np.stack([np.linalg.pinv(B[i] + s * B_s) for i in range(r)])
            for s in (0.0, 1.0)}
    G = Gamma1 @ P
    meas = _measurements(model, measurements)
    sensors = [s[3:] if s.startswith('ym_') else s for s in meas]
    refs = list(references) if references is not None else [
        f"yd_{s}" for s in sensors]
    inputs = meas + refs
    if ftc:
        q = 1
        Dm = np.zeros((n, q)) if D is None else np.asarray(D, float).reshape(
            n, -1)
        q = Dm.shape[1]
        Gamma3 = np.zeros((m, q)) if Gamma3 is None else np.asarray(
            Gamma3, float).reshape(m, q)
        Gamma4 = np.zeros((q, n)) if Gamma4 is None else np.asarray(
            Gamma4, float).reshape(q, n)
        comp = list(compensation) if compensation is not None else [
            f"est_xfw_{s}" for s in sensors]
        dist = [disturbance] if q == 1 else [f"{disturbance}[{j}]"
                                             for j in range(q)]
        inputs = inputs + comp + dist
    if structure is not None and structure.signal is not None:
        inputs = inputs + [structure.signal]
    npar = len(inputs)

    def parts(t, x, u, params):
        yf, yd = u[:p], u[p:2 * p]
        if ftc:
            yc = yf - u[2 * p:3 * p]
            dhat = u[3 * p:3 * p + q]
        else:
            yc, dhat = yf, None
        e = yc - yd
        de = (e - x[n:]) / tau
        return yc, yd, e, de, dhat

    def activation(t, u, params):
        if structure is None:
            return 0.0
        if structure.signal is not None:
            return float(u[npar - 1])
        return structure.activation(t, switch_time=params.get('switch_time'))

    def upd(t, x, u, params):
        _, _, e, de, _ = parts(t, x, u, params)
        return np.concatenate([G @ (e + de), de])

    # Blended once per time: since the grades sum to one, sum_i h_i
    # [K_i e + B_i^+ (nu + A_i yd + ...)] = K(h) e + B^+(h) (nu + ...) +
    # (B^+ A)(h) yd, with the per-rule products B_i^+ A_i precomputed.
    Kf = np.asarray(K, float).reshape(r, -1)

    def blends(s):
        Bp = pinv[s] if s in pinv else np.stack(
            [np.linalg.pinv(B[i] + s * B_s) for i in range(r)])
        return Bp.reshape(r, -1), np.matmul(Bp, A).reshape(r, -1)
    cached = {s: blends(s) for s in pinv}

    def blend(h, flat):
        # The blended matrix at each time: (T, m, n) from grades (T, r).
        return (h[:, None, :] @ flat).reshape(-1, m, n)

    def law(T, X, U, params):
        # The block's output law over a trailing time axis (times T,
        # states X, inputs U), each time's products as the output function
        # forms them.
        nt = X.shape[-1]
        yf, yd = U[:p], U[p:2 * p]
        yc = yf - U[2 * p:3 * p] if ftc else yf
        e = yc - yd
        h = model.grades(yc.T)                            # (T, r)
        gain = blend(h, Kf)
        if ftc:
            dhat = U[3 * p:3 * p + q]
            gain = gain + (Gamma3 * dhat.T[:, None, :]) @ Gamma4  # eq. (92)
        s_t = [activation(t, U[:, j], params) for j, t in enumerate(T)]
        res = np.empty((m, nt))
        for s in set(s_t):
            cols = slice(None) if len(s_t) == 1 else \
                np.array([v == s for v in s_t])
            Bpf, BpAf = cached[s] if s in cached else blends(s)
            ff = X[:n, cols] + s * matvec(A_s, yd[:, cols])
            if ftc:
                ff = ff + matvec(Dm, dhat[:, cols])
            res[:, cols] = -(matvec(gain[cols], e[:, cols]) +
                             matvec(blend(h[cols], Bpf), ff) +
                             matvec(blend(h[cols], BpAf), yd[:, cols]))
        return res

    def out(t, x, u, params):
        # The law at one time, on vectors (the output function runs at
        # every evaluation of the loop; through the law's time axis it
        # costs half as much again, 3 % of the 4-sensor loop's right-hand
        # side).  tests/test_controllers.py holds the two to 1e-12.
        yc, yd, e, de, dhat = parts(t, x, u, params)
        h = model.grades(yc)
        s = activation(t, u, params)
        Bpf, BpAf = cached[s] if s in cached else blends(s)
        ff = x[:n] + s * (A_s @ yd)
        gain = (h @ Kf).reshape(m, n)
        if ftc:
            ff = ff + Dm @ dhat
            gain = gain + (Gamma3 * dhat) @ Gamma4          # eq. (92)
        return -(gain @ e + (h @ Bpf).reshape(m, n) @ ff +
                 (h @ BpAf).reshape(m, n) @ yd)

    def bulk(T, X, U, params):
        # The outputs at all times at once (the fused path's bulk pass).
        return law(T, X, U, params)

    states = [f"{prefix}_nu[{j}]" for j in range(n)] + \
        [f"{prefix}_w[{j}]" for j in range(n)]
    blk = ct.nlsys(upd, out, inputs=inputs, states=states,
                   outputs=list(model.input_labels[:m]), name=name,
                   params=dict(model.params))

    def initial_state(x0, y0=None, yd=None):
        """nu(0) = 0 and the derivative filter at e(0) = y0 - yd (no
        initial kick)."""
        w0 = np.zeros(n)
        if y0 is not None and yd is not None:
            w0 = np.asarray(y0, float) - np.asarray(yd, float)
        return np.concatenate([np.zeros(n), w0])
    return attach(blk, bulk_output=bulk, initial_state=initial_state,
                  model=model, sampled=dict(fault_tolerant=bool(ftc)))
