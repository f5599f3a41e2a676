"""The detection observer of eq. (30) as an I/O block.

``dxhat = f_TS(t, xhat, u) + sum_i h_i(xhat) H_i (yhat - y_f)``, where
``f_TS`` is the fuzzy model's own right-hand side (variable structure and
g_i included) and ``yhat`` its output at xhat.  In the paper's form the
residual ``r = ||yhat - y_f||`` (eq. 37) is evaluated (`ftc.Evaluation`)
and compared with the threshold ``J(t)`` (eq. 46).  With a threshold per
output (`design.residual_bound`), each output channel of the residual is
evaluated on its own and compared with its own threshold, in its own
units: an alpha bias of 0.01 rad is then not drowned by the noise of a
velocity measured in m/s.  The alarm output is 1 where an evaluated
residual exceeds its threshold.
"""

from __future__ import annotations

from collections.abc import Sequence

import control as ct
import numpy as np
from numpy.typing import ArrayLike

import design as _design
import fuzzyt2

from .protocol import attach, matvec
from .residuals import Evaluation, residual_memo

__all__ = ['create_detection_iosystem']


def _check_model(model):
    if not isinstance(model, fuzzyt2.IT2TSSystem):
        raise TypeError("'model' must be an IT2TSSystem (the observer runs "
                        "the fuzzy model)")


def _premise_source(model, premise):
    """Check the premise option: 'estimate' or 'measurement'."""
    if premise not in ('estimate', 'measurement'):
        raise ValueError(f"'premise' must be 'estimate' or 'measurement', "
                         f"got {premise!r}")
    if premise == 'measurement' and not (
            model.noutputs == model.nstates and all(
                np.allclose(r.C, np.eye(model.nstates)) for r in model.rules)):
        raise ValueError("'premise' = 'measurement' needs outputs that "
                         "measure the states (C = I)")
    return premise == 'measurement'


def _measurements(model, measurements):
    names = list(measurements) if measurements is not None else [
        f"ym_{s[2:] if s.startswith('y_') else s}"
        for s in model.output_labels]
    if len(names) != model.noutputs:
        raise ValueError(f"'measurements' must name the {model.noutputs} "
                         f"measured outputs")
    return names


def create_detection_iosystem(
        model: fuzzyt2.IT2TSSystem, observer: _design.DesignResult,
        threshold: _design.Threshold | _design.ResidualBound | ArrayLike,
        evaluation: str | Evaluation = 'rms', tau: float = 1.0,
        measurements: Sequence[str] | None = None, premise: str = 'estimate',
        prefix: str = 'det', name: str = 'detector') -> ct.NonlinearIOSystem:
    """Detection observer block with residual, threshold and alarm.

    Parameters
    ----------
    model : IT2TSSystem
        The fuzzy model the observer runs (inputs named as the plant's).
    observer : DesignResult
        A `design.lipschitz_observer` design using all outputs.
    threshold : design.Threshold, float, design.ResidualBound or array_like
        J(t) or a constant threshold of the residual norm (the paper); or
        a threshold per output (a `design.ResidualBound` of this observer,
        or p positive numbers in the outputs' units): each channel is then
        evaluated and tested on its own.
    evaluation : {'raw', 'lowpass', 'rms'} or Evaluation, optional
    tau : float, optional
        Time constant of the evaluation filter.
    measurements : list of str, optional
        Names of the measured outputs (default ``ym_<sensor>``).
    premise : {'estimate', 'measurement'}, optional
        Grades from the state estimate, or from the measurements (C = I):
        with measured premise variables the observer blends exactly as the
        plant does (eqs. 8 and 30 write the grades of x(t)), so the
        estimation error does not excite a grade mismatch.
    prefix : str, optional
        Prefix of the output names: ``<prefix>_r`` (the residual norm),
        ``<prefix>_reval`` (the evaluated norm; per channel, the largest
        ratio of evaluated residual to threshold), ``<prefix>_J`` (the
        threshold; 1 per channel), ``<prefix>_alarm``, ``<prefix>_latch``
        (1 from the first alarm on), then the state estimate
        ``<prefix>_xhat_<state>``.
    name : str, optional

    Returns
    -------
    control.NonlinearIOSystem
        States ``<prefix>_xhat_<state>`` (``<prefix>_z_<state>``, with
        ``xhat = z + H_u y``, for an unknown-input observer), the
        evaluation filter (if any)
        and ``<prefix>_alarmed`` (time spent in alarm);
        inputs: the model's inputs, then the measurements.  It declares
        (``block.ftc``, `ftc.protocol`) its model, that its outputs read
        the measurements only (the control too if a rule has D_i), its
        outputs over a time axis, and its initial state: the estimate at
        the plant's state x0 (``r(0) = 0``), the filter and clock at 0.

    Examples
    --------
    >>> model = fuzzyt2.examples.paper_two_rule_system()
    >>> obs = design.lipschitz_observer(model, decay=0.2, active=0.0)
    >>> det = ftc.create_detection_iosystem(model, obs, 0.5)
    >>> det.output_labels[:5], det.output_labels[-1]
    (['det_r', 'det_reval', 'det_J', 'det_alarm', 'det_latch'], 'det_xhat_q')
    """
    _check_model(model)
    if not isinstance(observer, _design.DesignResult) or 'H' not in \
            observer.gains:
        raise TypeError("'observer' must be a lipschitz_observer result")
    p, n = model.noutputs, model.nstates
    if list(observer.info.get('outputs', [])) != list(range(p)) or \
            observer.gains['H'][0].shape != (n, p):
        raise ValueError("'observer' must use all outputs of 'model' and "
                         "estimate its full state")
    if len(observer.gains['H']) != model.nrules:
        raise ValueError(f"'observer' has {len(observer.gains['H'])} gains, "
                         f"'model' has {model.nrules} rules")
    Jc = None                   # per-channel thresholds
    if isinstance(threshold, _design.Threshold):
        J = threshold
    elif isinstance(threshold, _design.ResidualBound) or np.ndim(
            threshold) == 1:
        if isinstance(threshold, _design.ResidualBound):
            if tuple(threshold.outputs) != tuple(range(p)):
                raise ValueError("'threshold' bounds the outputs "
                                 f"{threshold.outputs}, the detector uses "
                                 f"all {p}")
            threshold = threshold.threshold
        Jc = np.asarray(threshold, dtype=float)
        if Jc.size != p or not np.all(np.isfinite(Jc)) or np.any(Jc <= 0):
            raise ValueError(f"'threshold' must be {p} positive numbers, "
                             f"one per output")
        J = (lambda t: 1.0)
    else:
        val = float(threshold)
        if not (np.isfinite(val) and val > 0):
            raise ValueError(f"'threshold' must be positive, got {threshold}")
        J = (lambda t, v=val: v)
    ev = evaluation if isinstance(evaluation, Evaluation) else \
        Evaluation(evaluation, tau)
    comps = p if Jc is not None else 1

    def components(e):
        # What is evaluated: each channel's magnitude, or the norm.
        return np.abs(e) if Jc is not None else \
            np.sqrt((e * e).sum(axis=0, keepdims=True))

    Jcol = None if Jc is None else Jc[:, None]

    def ratio(val):
        # Largest evaluated component over its threshold (per channel),
        # over a trailing time axis.
        return np.max(val / Jcol, axis=0) if Jc is not None else val[0]
    H = np.stack(observer.gains['H'])                   # (r, n, p)
    meas = _measurements(model, measurements)
    nu = model.ninputs
    nev = ev.nstates(comps)
    measured = _premise_source(model, premise)

    Hflat = H.reshape(H.shape[0], -1)
    # An unknown-input observer (`design.lipschitz_observer` decoupled the
    # disturbance): state z, xhat = z + H_u y, dz = T f_TS(xhat) + H e.
    Hu = observer.info.get('input_gain')
    Tu = observer.info.get('input_transform')

    def estimate(x, y):
        return x[:n] if Hu is None else x[:n] + Hu @ y

    def _residual(t, x, u):
        xhat = estimate(x, u[nu:])
        h = model.grades(u[nu:] if measured else xhat)
        yhat = model.fast_output(t, xhat, u[:nu], None, h=h)
        return h, yhat - u[nu:], xhat

    memo = residual_memo(_residual, model, nu)

    def residual(t, x, u, params):
        return memo(t, x, u)

    def alarm(t, filt, c):
        # Evaluated residual (per channel: the largest ratio to its
        # threshold), the threshold and the alarm, over a trailing time
        # axis: the state update (one time) and the outputs share it.
        rev = ratio(ev.value(filt, c))
        # A Threshold takes arrays; a constant one returns its value
        # (broadcast against the times).
        Jt = J(t)
        return rev, Jt, rev > Jt

    def upd(t, x, u, params):
        h, e, xhat = residual(t, x, u, params)
        f = model.fast_dynamics(t, xhat, u[:nu], params, h=h)
        dx = (f if Tu is None else Tu @ f) + (h @ Hflat).reshape(n, p) @ e
        c = components(e)
        parts = [dx, ev.derivative(x[n:n + nev], c)]
        # Time spent in alarm: zero until the first alarm, then latched.
        parts.append(alarm(t, x[n:n + nev, None], c[:, None])[2].astype(
            float))
        return np.concatenate(parts)

    def law(t, e, xhat, x):
        # The block's output law over a trailing time axis (times t, or
        # one time; residuals e, estimates xhat, the block's states x):
        # the output function (one time) and the bulk pass (all times)
        # call it.
        rev, Jt, on = alarm(t, x[n:n + nev], components(e))
        res = np.empty((5 + n, e.shape[-1]))
        res[0] = np.sqrt(matvec(e.T[:, None, :], e)[0])       # |e|
        res[1], res[2], res[3] = rev, Jt, on
        res[4] = x[-1] > 0
        res[5:] = xhat
        return res

    def out(t, x, u, params):
        _, e, xhat = residual(t, x, u, params)
        return law(t, e[:, None], xhat[:, None], x[:, None])[:, 0]

    Cc = model.common_output_matrix

    def bulk(T, X, U, params):
        # The outputs at all times at once (the fused path's bulk pass).
        Y = U[nu:nu + p]
        Xh = X[:n] if Hu is None else X[:n] + matvec(Hu, Y)
        if Cc is None:
            # Output maps that differ by rule: the residuals time by time
            # (with the grades at each time), the law at once.
            e = np.stack([residual(t, X[:, j], U[:, j], params)[1]
                          for j, t in enumerate(T)], axis=1)
        else:
            e = matvec(Cc, Xh) - Y
        return law(np.asarray(T, dtype=float), e, Xh, X)

    kind = 'xhat' if Hu is None else 'z'
    states = [f"{prefix}_{kind}_{s}" for s in model.state_labels] + \
        ([f"{prefix}_filter"] if nev == 1 else
         [f"{prefix}_filter[{j}]" for j in range(nev)]) + \
        [f"{prefix}_alarmed"]
    blk = ct.nlsys(upd, out, inputs=list(model.input_labels) + meas,
                   states=states,
                   outputs=[f"{prefix}_{k}" for k in ('r', 'reval', 'J',
                                                       'alarm', 'latch')] +
                   [f"{prefix}_xhat_{s}" for s in model.state_labels],
                   name=name, params=dict(model.params))

    def initial_state(x0, y0=None, yd=None):
        """Started at the plant's state x0, as in the paper (r(0) = 0:
        with the model's own output there)."""
        x0 = np.asarray(x0, dtype=float)
        z0 = x0 if Hu is None else \
            x0 - Hu @ model.output(0.0, x0, np.zeros(nu))
        return np.concatenate([z0, np.zeros(nev + 1)])
    has_d = any(np.any(rule.D) for rule in model.rules)
    return attach(
        blk, feedthrough=meas + (list(model.input_labels) if has_d else []),
        bulk_output=bulk, initial_state=initial_state, model=model,
        sampled=dict(premise=premise, evaluation=ev,
                     threshold=J if Jc is None else Jc, input_gain=Hu))
