"""The bank of isolation observers (eqs. 47-56) as one vectorised block.

Every isolable observer of a `design.IsolationBank` runs in the same
block: its state ``z_m = Pi_m x`` (the full state, or the observable part
for a reduced observer) is stored padded to n entries, and one numpy call
updates all of them per step, so the paper's ten observers cost one Python
call, not ten.  For observer m (eq. 48)::

    dz_m = Pi_m f_TS(t, R_m z_m, u) + sum_i h_i H_m,i (yhat_m - y_f)[kept_m]

with ``xhat_m = R_m z_m``.  Its residuals are ``r_m = ||yhat_m - y_f||``
over all outputs and ``r^r_m`` over the kept ones (eq. 49), evaluated as
in detection and compared with ``J_m`` and ``J^r_m`` (eq. 54).  The
decision (eq. 56) flags observer m when ``r^r_m <= J^r_m`` and
``r_m > J_m``; ``<prefix>_index`` is the only flagged observer, -1 when
none is and -2 when several are (not isolable).

A time-varying fault lets other observers match briefly (near its zero
crossings), so the instantaneous index flickers.  The decision is
therefore latched through evidence states, ``de_m/dt = 1`` while observer
m alone matches (and, with an ``enable`` input, once detection has
alarmed): ``<prefix>_decision`` is the observer with the most evidence
once it has reached `hold` seconds (-1 before).  It is what fixes
F for estimation and compensation, as in the paper once isolation is done.
"""

import control as ct
import numpy as np

import design as _design

from .detection import _check_model, _measurements, _premise_source
from .estimation import set_mask
from .residuals import Evaluation, residual_memo

__all__ = ['create_isolation_iosystem']


def create_isolation_iosystem(model, bank, epsilon, beta=1.0,
                              epsilon_reduced=None, evaluation='rms',
                              tau=1.0, hold=1.0, measurements=None,
                              premise='estimate', enable=None, prefix='iso',
                              name='isolation'):
    """Isolation bank block: residuals, thresholds and the decision.

    Parameters
    ----------
    model : IT2TSSystem
    bank : design.IsolationBank
        Only its isolable observers are run.
    epsilon : float
        epsilon_m of ``J_m = beta_m J_0m + epsilon_m`` (all observers).
    beta : float, optional
    epsilon_reduced : float, optional
        epsilon of ``J^r_m`` (default `epsilon`).
    evaluation, tau, measurements
        As in `create_detection_iosystem`.
    hold : float, optional
        Seconds of unique matching an observer needs before the decision
        latches on it.
    premise : {'estimate', 'measurement'}, optional
        As in `create_detection_iosystem`; with measurements, the premise
        sensors must be among those every observer trusts (healthy).
    enable : str, optional
        Name of an extra input (for example the detector's ``det_latch``)
        that gates the evidence: it accumulates only while that input is
        above 0.5, so the bank decides after a detected fault, not on a
        model-error transient of its own before any alarm.
    prefix : str, optional
        Outputs: ``<prefix>_r[m]``, ``<prefix>_rr[m]``, ``<prefix>_J[m]``,
        ``<prefix>_Jr[m]``, ``<prefix>_match[m]``, ``<prefix>_index``,
        ``<prefix>_decision`` and ``<prefix>_set``, the decided set's
        code (`ftc.set_mask`, 0 before a decision), which the estimation
        blocks read.
    name : str, optional

    Returns
    -------
    control.NonlinearIOSystem
        Attributes ``observers`` (the isolable `IsolationObserver` list, in
        the order of the outputs) and ``faulty_sets``.

    Examples
    --------
    >>> model = fuzzyt2.examples.paper_two_rule_system()
    >>> bank = design.isolation_bank(model, faults=2, decay=0.02,
    ...                              lipschitz=0.01, active=0.0)
    >>> iso = ftc.create_isolation_iosystem(model, bank, epsilon=0.5)
    >>> iso.nstates, len(iso.faulty_sets), iso.output_labels[-1]
    (80, 10, 'iso_set')
    """
    _check_model(model)
    if enable is not None and not isinstance(enable, str):
        raise TypeError(f"'enable' must be a signal name, got {enable!r}")
    if not isinstance(bank, _design.IsolationBank):
        raise TypeError("'bank' must be a design.IsolationBank")
    observers = [o for o in bank if o.isolable]
    if not observers:
        raise ValueError("'bank' has no isolable observer")
    n, p, r, nu = model.nstates, model.noutputs, model.nrules, \
        model.ninputs
    M = len(observers)
    thresholds = []
    eps_r = epsilon if epsilon_reduced is None else epsilon_reduced
    for obs in observers:
        res = obs.result
        if len(res.gains['H']) != r:
            raise ValueError(f"observer {obs.name} has "
                             f"{len(res.gains['H'])} gains, 'model' has {r} "
                             f"rules")
        thresholds.append((_design.threshold(res, epsilon, beta),
                           _design.threshold(res, eps_r, beta)))
    Pi = np.zeros((M, n, n))
    R = np.zeros((M, n, n))
    H = np.zeros((M, r, n, p))
    kept = np.zeros((M, p), dtype=bool)
    for m, obs in enumerate(observers):
        res = obs.result
        P_, R_ = res.info['projection'], res.info['reconstruction']
        k = P_.shape[0]
        Pi[m, :k] = P_
        R[m, :, :k] = R_
        cols = list(obs.kept)
        kept[m, cols] = True
        for i, Hi in enumerate(res.gains['H']):
            H[m, i, :k][:, cols] = Hi
    meas = _measurements(model, measurements)
    measured = _premise_source(model, premise)
    ev = evaluation if isinstance(evaluation, Evaluation) else \
        Evaluation(evaluation, tau)
    nev = ev.nstates(2 * M)
    if not (np.isfinite(hold) and hold > 0):
        raise ValueError(f"'hold' must be positive, got {hold}")
    base = M * n + nev          # start of the evidence states

    # Composite per-observer, per-rule matrices on w_m = [z_m; u; 1]:
    # dz_m = sum_i h_mi (Pi_m [A_i R_m | B_i | a_i] w_m + H_mi K_m E_m) and
    # E_m = sum_i h_mi [C_i R_m | D_i | c_i] w_m - y_f (K_m: kept sensors).
    W = n + nu + 1
    P1 = np.zeros((M, r, n, W))
    Qc = np.zeros((M, r, p, W))
    for i in range(r):
        Mi, Ni = model._M[i], model._N[i]
        P1[:, i] = np.concatenate([
            np.matmul(Pi, np.matmul(Mi[:, :n], R)),
            np.broadcast_to(np.matmul(Pi, Mi[:, n:]), (M, n, nu + 1))],
            axis=2)
        Qc[:, i] = np.concatenate([
            np.matmul(Ni[:, :n], R),
            np.broadcast_to(Ni[:, n:], (M, p, nu + 1))], axis=2)
    HK = H * kept[:, None, None, :]
    P1f, Qf = P1.reshape(M, r, n * W), Qc.reshape(M, r, p * W)
    HKf = HK.reshape(M, r, n * p)
    if model.structure is not None:
        PiAsR = np.matmul(Pi, np.matmul(model._A_s, R))
        PiBs = np.matmul(Pi, model._B_s)
        Pias = Pi @ model.structure.a_s
    # J = beta sqrt(cond) r0 exp(-lambda t / 2) + epsilon, all at once
    # (rows: J_m, then J^r_m).
    th = [pair[0] for pair in thresholds] + [pair[1] for pair in thresholds]
    th_amp = np.array([t_.beta * np.sqrt(t_.cond) * t_.r0 for t_ in th])
    th_lam = np.array([t_.lam for t_ in th])
    th_eps = np.array([t_.epsilon for t_ in th])

    def threshold_values(t):
        # Rows J_m then J^r_m; a column per time when t is an array.
        if np.ndim(t):
            t = np.asarray(t, dtype=float)[None, :]
            return th_amp[:, None] * np.exp(-th_lam[:, None] * t / 2.0) + \
                th_eps[:, None]
        if not th_amp.any():
            return th_eps
        return th_amp * np.exp(-th_lam * t / 2.0) + th_eps

    def verdict(val, Jall):
        # Eq. (56) per column: observer m matches when its reduced
        # residual stays under J^r_m and its full one exceeds J_m; the
        # index is the only match, -1 for none, -2 for several.
        rr, rrr, J, Jr = val[:M], val[M:], Jall[:M], Jall[M:]
        match = (rrr <= Jr) & (rr > J)
        count = match.sum(axis=0)
        index = np.where(count == 1, np.argmax(match, axis=0),
                         np.where(count == 0, -1, -2))
        return rr, rrr, J, Jr, match, index

    def _errors(t, x, u):
        Z = x[:M * n].reshape(M, n)
        X = np.matmul(R, Z[:, :, None])[:, :, 0]
        h = model.grades(np.broadcast_to(u[nu:], (M, p)) if measured else X)
        if Cc is not None:
            # One output map y = C x for every rule: no blending.
            E = X @ Cc.T - u[nu:]
        else:
            w = np.concatenate([Z, np.broadcast_to(
                np.concatenate([u[:nu], [1.0]]), (M, nu + 1))], axis=1)
            Qb = np.matmul(h[:, None, :], Qf).reshape(M, p, W)
            E = np.matmul(Qb, w[:, :, None])[:, :, 0] - u[nu:]
        return Z, X, h, E, decide(t, x, E)

    Cc = model._C_common
    memo = residual_memo(_errors, model, nu)
    ny = nu + p                 # an `enable` input comes after these

    def errors(t, x, u, params):
        return memo(t, x, u[:ny])

    def decide(t, x, E):
        E2 = E * E
        raw = np.sqrt(np.concatenate([E2.sum(axis=1),
                                      (E2 * kept).sum(axis=1)]))
        rr, rrr, J, Jr, match, index = verdict(
            ev.value(x[M * n:base], raw), threshold_values(t))
        return raw, rr, rrr, J, Jr, match, int(index)

    def upd(t, x, u, params):
        Z, X, h, E, decided = errors(t, x, u, params)
        # The memo ignores the control input (E does not depend on it
        # without D_i); the state update does, so w is formed here.
        w = np.concatenate([Z, np.broadcast_to(
            np.concatenate([u[:nu], [1.0]]), (M, nu + 1))], axis=1)
        P1b = np.matmul(h[:, None, :], P1f).reshape(M, n, W)
        HKb = np.matmul(h[:, None, :], HKf).reshape(M, n, p)
        dZ = np.matmul(P1b, w[:, :, None])[:, :, 0] + \
            np.matmul(HKb, E[:, :, None])[:, :, 0]
        if model.structure is not None:
            s = model._activation(t, u, params)
            if s:
                dZ = dZ + s * (np.matmul(PiAsR, w[:, :n, None])[:, :, 0] +
                               PiBs @ u[:nu] + Pias)
        for i, g in model._g:
            gv = np.asarray(g(X, t), dtype=float)
            if gv.shape != X.shape:
                gv = np.stack([np.asarray(g(xm, t), dtype=float)
                               for xm in X])
            dZ = dZ + h[:, i:i + 1] * np.matmul(Pi, gv[:, :, None])[:, :, 0]
        raw, _, _, _, _, _, index = decided
        evidence = np.zeros(M)
        if index >= 0 and (enable is None or u[ny] > 0.5):
            evidence[index] = 1.0
        parts = [dZ.reshape(-1)]
        if nev:
            parts.append(ev.derivative(x[M * n:base], raw))
        parts.append(evidence)
        return np.concatenate(parts)

    def out(t, x, u, params):
        _, rr, rrr, J, Jr, match, index = errors(t, x, u, params)[4]
        votes = x[base:]
        decided = int(np.argmax(votes)) if votes.max() >= hold else -1
        return np.concatenate([rr, rrr, J, Jr, match.astype(float),
                               [float(index), float(decided),
                                masks[decided] if decided >= 0 else 0.0]])

    def bulk(T, Xs, Us, params):
        # The outputs at all times at once (the fused path's bulk pass).
        if Cc is None:
            return np.stack([out(t, Xs[:, j], Us[:, j], params)
                             for j, t in enumerate(T)], axis=1)
        Z = Xs[:M * n].reshape(M, n, -1)
        E = np.einsum('ij,mjt->mit', Cc, np.einsum('mab,mbt->mat', R, Z)) \
            - Us[None, nu:nu + p]
        E2 = E * E
        raw = np.sqrt(np.concatenate([E2.sum(axis=1),
                                      (E2 * kept[:, :, None]).sum(axis=1)]))
        rr, rrr, J, Jr, match, index = verdict(
            ev.value(Xs[M * n:base], raw), threshold_values(T))
        votes = Xs[base:]
        decision = np.where(votes.max(axis=0) >= hold,
                            np.argmax(votes, axis=0), -1)
        return np.vstack([rr, rrr, J, Jr, match.astype(float),
                          index[None].astype(float),
                          decision[None].astype(float),
                          np.where(decision >= 0, masks[decision], 0.0)[None]])

    labels = []
    for key in ('r', 'rr', 'J', 'Jr', 'match'):
        labels += [f"{prefix}_{key}[{m}]" for m in range(M)]
    labels += [f"{prefix}_index", f"{prefix}_decision", f"{prefix}_set"]
    masks = np.array([float(set_mask(o.faulty)) for o in observers])
    states = [f"{prefix}_z{m}[{j}]" for m in range(M) for j in range(n)]
    states += [f"{prefix}_filter[{j}]" for j in range(nev)]
    states += [f"{prefix}_evidence[{m}]" for m in range(M)]
    gate = [enable] if enable is not None else []
    blk = ct.nlsys(upd, out, inputs=list(model.input_labels) + meas + gate,
                   states=states, outputs=labels, name=name,
                   params=dict(model.params))
    has_d = any(np.any(rule.D) for rule in model.rules)
    blk._feedthrough = set(meas) | (set(model.input_labels) if has_d
                                    else set())
    blk.bulk_output = bulk
    blk.observers = observers
    blk.faulty_sets = [o.faulty for o in observers]
    blk.projections = Pi
    blk.state_count = M * n
    blk.sensor_labels = bank.labels
    blk.initial = lambda x0: np.concatenate([
        np.einsum('mab,b->ma', Pi, np.asarray(x0, float)).reshape(-1),
        np.zeros(nev + M)])
    blk.hold = hold
    return blk
