"""Fault and disturbance estimation blocks: eqs. (57)-(69) and (90).

`create_augmented_observer_iosystem` runs the adaptive augmented observer
of `design.augmented_observer`::

    dxi = sum h_i [(M_i + s M_s) xi + (N_i + s N_s) y_f
                   + U ((B_i + s B_s) u + a_i + g_i(xhat)) + U D dhat]
    xhat_au = xi + V y_f,     e_y = C_au xhat_au - y_f
    ddhat = -(1 + rho) Gamma_2 (e_y + de_y)

with the activation s of the variable structure and the grades at the
state estimate.  ``de_y`` is a filtered derivative: a state w with
``tau dw/dt = e_y - w`` gives ``de_y ~ (e_y - w) / tau`` (errata item 13).
The fast adaptive compensation ``rho = clip(theta * ddhat_f)`` uses a
filtered copy of ``ddhat`` (a state, so the law has no algebraic loop),
clipped to the design's range.

One block can hold several designs, one per candidate faulty sensor set;
all of them run in parallel (the paper's "parallel fault estimation") and
the outputs follow the isolation decision: the design of the isolated set
once ``<iso>_index`` names one, zero fault estimates before.  With a
``standby`` gate (the detector's latched alarm) each design runs gains
that use every sensor until the alarm and its own gains after it, so the
states its faulty sensors measure are dead-reckoned only from the alarm.
The outputs are the state estimate, the per-sensor output perturbation ``x_fw``
(``F_au fbar``; the fault estimate of each sensor) and ``dhat``.

`create_pi_observer_iosystem` is the baseline with ``ddhat = -Gamma_I e_y``.
"""

import control as ct
import numpy as np

import design as _design

from .detection import _check_model, _measurements, _premise_source

__all__ = ['create_augmented_observer_iosystem', 'create_pi_observer_iosystem']


def _designs(designs, model, law):
    if isinstance(designs, _design.DesignResult):
        designs = [designs]
    slots = list(designs)
    designs = [d for d in slots if d is not None]
    if not designs:
        raise ValueError("'designs' has no design")
    need = 'Gamma2' if law == 'pd' else 'GammaI'
    for k, res in enumerate(designs):
        if not isinstance(res, _design.DesignResult) or need not in \
                res.gains:
            raise TypeError(f"'designs'[{k}] must be a "
                            f"{'augmented_observer' if law == 'pd' else 'pi_observer'}"
                            f" result")
        if len(res.gains['M']) != model.nrules:
            raise ValueError(f"'designs'[{k}] has {len(res.gains['M'])} "
                             f"rules, 'model' has {model.nrules}")
    shapes = {res.gains['M'][0].shape for res in designs}
    if len(shapes) != 1:
        raise ValueError("all designs must have the same augmented size")
    # Position of each candidate in the stacked designs (-1: none).
    slot, k = [], 0
    for d in slots:
        slot.append(k if d is not None else -1)
        k += d is not None
    return designs, np.array(slot)


def _build(model, designs, law, tau, theta, measurements, select, prefix,
           name, sensors, premise='estimate', standby=None):
    _check_model(model)
    if standby is not None and not isinstance(standby, str):
        raise TypeError(f"'standby' must be a signal name, got {standby!r}")
    measured = _premise_source(model, premise)
    designs, slot = _designs(designs, model, law)
    if not (np.isfinite(tau) and tau > 0):
        raise ValueError(f"'tau' must be positive, got {tau}")
    n, p, r, nu = model.nstates, model.noutputs, model.nrules, \
        model.ninputs
    K = len(designs)
    g0 = designs[0].gains
    N = g0['M'][0].shape[0]
    q = g0['D'].shape[1]
    Ms = np.stack([d.gains['M_s'] for d in designs])              # K,N,N
    Ns = np.stack([d.gains['N_s'] for d in designs])              # K,N,p
    U = np.stack([d.gains['U'] for d in designs])                 # K,N,n
    V = np.stack([d.gains['V'] for d in designs])                 # K,N,p
    Cau = np.stack([d.gains['C_au'] for d in designs])            # K,p,N
    UD = np.einsum('kan,nq->kaq', U, g0['D'])
    if law == 'pd':
        rho_lo, rho_hi = designs[0].info.get('rate_range', (0.0, 0.0))
    else:
        rho_lo = rho_hi = 0.0
    Fau = Cau[:, :, n:]                                           # K,p,k
    structure = model.structure
    Bs = model._B_s if structure is not None else np.zeros((n, nu))
    Mab = model._M[:, :, n:]                                      # r,n,nu+1
    meas = _measurements(model, measurements)
    sensors = list(sensors) if sensors is not None else [
        m[3:] if m.startswith('ym_') else m for m in meas]
    per = N + q + p + q          # xi, dhat, w (derivative filter), dhat'_f
    sel_inputs = [] if select is None else [select]
    faulty_sets = [tuple(d.info.get('faulty', ())) for d in designs]

    # For fixed grades the update is linear in X = [xi; dhat; w; ddhat_f]
    # and in [y; u; 1]: per design k and rule i, one matrix on each.  With
    # ey = C_au xi + (C_au V - I) y, dw = (ey - w) / tau and, for the PD law,
    # ddhat = -G_i ((1 + 1/tau) ey - w / tau) (PI: -G_i ey, and in standby
    # also -G_f fbar_hat with fbar_hat = P_f (xi + V y)).
    ex = N + q + p + q
    iN, iq, ip, iq2 = (slice(0, N), slice(N, N + q),
                       slice(N + q, N + q + p), slice(N + q + p, ex))
    Pf = np.hstack([np.zeros((N - n, n)), np.eye(N - n)])

    def matrices(gains):
        AA = np.zeros((K, r, ex, ex))
        BB = np.zeros((K, r, ex, p + nu + 1))
        for k in range(K):
            CV = Cau[k] @ V[k] - np.eye(p)
            for i in range(r):
                Gi = gains[k]['G'][i]
                AA[k, i, iN, iN] = gains[k]['M'][i]
                AA[k, i, iN, iq] = UD[k]
                BB[k, i, iN, :p] = gains[k]['N'][i]
                BB[k, i, iN, p:] = U[k] @ Mab[i]
                AA[k, i, ip, iN] = Cau[k] / tau
                AA[k, i, ip, ip] = -np.eye(p) / tau
                BB[k, i, ip, :p] = CV / tau
                if law == 'pd':
                    AA[k, i, iq, iN] = -(1 + 1 / tau) * Gi @ Cau[k]
                    AA[k, i, iq, ip] = Gi / tau
                    BB[k, i, iq, :p] = -(1 + 1 / tau) * Gi @ CV
                else:
                    AA[k, i, iq, iN] = -Gi @ Cau[k]
                    BB[k, i, iq, :p] = -Gi @ CV
                    if 'Gf' in gains[k]:
                        Gf = gains[k]['Gf'][i]
                        AA[k, i, iq, iN] -= Gf @ Pf
                        BB[k, i, iq, :p] -= Gf @ Pf @ V[k]
                # ddhat_f follows ddhat with time constant tau.
                AA[k, i, iq2] = AA[k, i, iq] / tau
                AA[k, i, iq2, iq2] -= np.eye(q) / tau
                BB[k, i, iq2] = BB[k, i, iq] / tau
        return AA.reshape(K, r, ex * ex), BB.reshape(K, r, ex * (p + nu + 1))

    gname = 'Gamma2' if law == 'pd' else 'GammaI'

    def per_rule(g):
        g = np.asarray(g)
        return np.broadcast_to(g, (r,) + g.shape) if g.ndim == 2 else g
    AA_f, BB_f = matrices([dict(M=d.gains['M'], N=d.gains['N'],
                                G=per_rule(d.gains[gname]))
                           for d in designs])
    if standby is not None:
        for k, d in enumerate(designs):
            if 'standby' not in d.gains:
                at = int(np.flatnonzero(slot == k)[0])   # the caller's index
                raise ValueError(f"'designs'[{at}] has no standby gains "
                                 f"(design it with standby=True)")
        sb = [d.gains['standby'] for d in designs]
        AA_0, BB_0 = matrices([dict(
            M=g['M'], N=g['N'], G=per_rule(g[gname]),
            **({'Gf': g['GammaF']} if 'GammaF' in g else {})) for g in sb])
    AS = np.zeros((K, ex, ex))
    BS = np.zeros((K, ex, p + nu + 1))
    AS[:, iN, iN] = Ms
    BS[:, iN, :p] = Ns
    BS[:, iN, p:p + nu] = U @ Bs
    if structure is not None:
        BS[:, iN, -1] = U @ structure.a_s

    def unpack(x):
        X = x.reshape(K, per)
        return X[:, :N], X[:, N:N + q], X[:, N + q:N + q + p], X[:, N + q + p:]

    def estimates(x, y):
        xi, dhat, w, dd = unpack(x)
        xau = xi + V @ y
        return xi, dhat, w, dd, xau

    def upd(t, x, u, params):
        y = u[nu:nu + p]
        X = x.reshape(K, ex)
        xhat = X[:, :n] + V[:, :n] @ y
        h = model.grades(np.broadcast_to(y, (K, p)) if measured
                         else xhat)                               # K,r
        ext = np.concatenate([y, u[:nu], [1.0]])
        # Standby gains (all sensors) until the gate input rises.
        live = standby is None or u[nu + p + len(sel_inputs)] > 0.5
        A_ = np.matmul(h[:, None, :], AA_f if live else AA_0).reshape(
            K, ex, ex)
        B_ = np.matmul(h[:, None, :], BB_f if live else BB_0).reshape(
            K, ex, p + nu + 1)
        s = model._activation(t, u, params) if structure is not None \
            else 0.0
        if s:
            A_ = A_ + s * AS
            B_ = B_ + s * BS
        dX = np.matmul(A_, X[:, :, None])[:, :, 0] + B_ @ ext
        for i, g in model._g:
            gv = np.stack([np.asarray(g(xk, t), dtype=float)
                           for xk in xhat])
            dX[:, iN] += h[:, i:i + 1] * np.matmul(U, gv[:, :, None])[:, :, 0]
        if theta and law == 'pd':
            # Fast adaptive compensation: ddhat scaled by 1 + rho.
            rho = np.clip(theta * X[:, iq2], rho_lo, rho_hi)
            extra = rho * dX[:, iq]
            dX[:, iq] += extra
            dX[:, iq2] += extra / tau
        return dX.reshape(-1)

    def out(t, x, u, params):
        y = u[nu:nu + p]
        _, dhat, _, _, xau = estimates(x, y)
        if select is None:
            k = 0
        else:
            m_ = int(round(u[nu + p]))
            k = slot[m_] if 0 <= m_ < slot.size else -1
            if k < 0:
                return np.zeros(n + p + q)
        xfw = Fau[k] @ xau[k, n:]
        return np.concatenate([xau[k, :n], xfw, dhat[k]])

    def bulk(T, Xs, Us, params):
        # The outputs at all times at once (the fused path's bulk pass).
        y = Us[nu:nu + p]
        Xr = Xs.reshape(K, per, -1)
        xau = Xr[:, :N] + np.einsum('kap,pt->kat', V, y)
        dhat = Xr[:, N:N + q]
        if select is None:
            ks = np.zeros(y.shape[1], dtype=int)
        else:
            m_ = np.rint(Us[nu + p]).astype(int)
            ok = (m_ >= 0) & (m_ < slot.size)
            ks = np.where(ok, slot[np.clip(m_, 0, slot.size - 1)], -1)
        res = np.zeros((n + p + q, y.shape[1]))
        for k in np.unique(ks[ks >= 0]):
            cols = ks == k
            res[:n, cols] = xau[k, :n][:, cols]
            res[n:n + p, cols] = Fau[k] @ xau[k, n:][:, cols]
            res[n + p:, cols] = dhat[k][:, cols]
        return res

    def initial(x0, y0=None):
        """xhat_au(0) = [x0; 0]: xi(0) = [x0; 0] - V y(0)."""
        x0 = np.asarray(x0, dtype=float)
        y0 = model.output(0.0, x0, np.zeros(model.ninputs)) if y0 is None \
            else np.asarray(y0, dtype=float)
        blocks = []
        for k in range(K):
            xau0 = np.concatenate([x0, np.zeros(N - n)])
            blocks.append(np.concatenate([xau0 - V[k] @ y0, np.zeros(q),
                                          np.zeros(p), np.zeros(q)]))
        return np.concatenate(blocks)

    dnames = ['dhat'] if q == 1 else [f"dhat[{j}]" for j in range(q)]
    outputs = [f"{prefix}_xhat_{s_}" for s_ in model.state_labels] + \
        [f"{prefix}_xfw_{s_}" for s_ in sensors] + \
        [f"{prefix}_{d}" for d in dnames]
    states = [f"{prefix}{k}_{part}[{j}]" for k in range(K)
              for part, size in (('xi', N), ('dhat', q), ('w', p),
                                 ('ddf', q)) for j in range(size)]
    gate = [standby] if standby is not None else []
    blk = ct.nlsys(upd, out, inputs=list(model.input_labels) + meas +
                   sel_inputs + gate, states=states, outputs=outputs, name=name,
                   params=dict(model.params))
    blk.initial = initial
    blk.bulk_output = bulk
    blk._feedthrough = set(meas) | set(sel_inputs)
    blk.designs = designs
    blk.faulty_sets = faulty_sets
    blk.sensor_names = sensors
    return blk


def create_augmented_observer_iosystem(model, designs, tau=0.05, theta=0.0,
                                       measurements=None, select=None,
                                       sensors=None, premise='estimate',
                                       standby=None, prefix='est',
                                       name='estimator'):
    """Adaptive augmented observer block (Theorem 3, eqs. 61, 69, 90).

    Parameters
    ----------
    model : IT2TSSystem
    designs : DesignResult or list of DesignResult or None
        `design.augmented_observer` results (same augmented size), one per
        candidate faulty set, in the order of the isolation block's
        observers when `select` is given; None where a set has no design
        (its isolation then gives no estimates).
    tau : float, optional
        Time constant of the filtered derivatives (s).
    theta : float, optional
        theta_1 theta_2 of the fast adaptive compensation
        ``rho = theta * ddhat``, clipped to the design's ``rate_range``.
    measurements : list of str, optional
    select : str, optional
        Name of the isolation decision input (``'iso_index'``); without it
        the first design is always used.
    sensors : list of str, optional
        Sensor names of the ``<prefix>_xfw_<sensor>`` outputs.
    premise : {'estimate', 'measurement'}, optional
        As in `create_detection_iosystem`.
    standby : str, optional
        Name of a gate input (the detector's ``'det_latch'``): while it is
        below 0.5 every design runs its standby gains (all sensors, see
        `design.augmented_observer`), from then on its own.  The state
        carries over, so the estimates of the faulty sensors' states are
        dead-reckoned from the alarm on, not from t = 0.  Without it the
        designs run as designed from the start (the paper).
    prefix, name : str, optional

    Returns
    -------
    control.NonlinearIOSystem
        Outputs ``<prefix>_xhat_<state>``, ``<prefix>_xfw_<sensor>``,
        ``<prefix>_dhat``; method ``initial(x0)`` for the initial state.

    Examples
    --------
    >>> model = fuzzyt2.examples.paper_two_rule_system()
    >>> F = np.zeros((5, 2)); F[0, 0] = F[2, 1] = 1
    >>> est = design.augmented_observer(model, [0, 0, 0, 0, 1.0], F=F,
    ...                                 decay=0.02, lipschitz=0.01)
    >>> blk = ftc.create_augmented_observer_iosystem(model, est)
    >>> blk.noutputs, blk.nstates
    (11, 14)
    """
    return _build(model, designs, 'pd', float(tau), float(theta),
                  measurements, select, prefix, name, sensors, premise,
                  standby)


def create_pi_observer_iosystem(model, designs, tau=0.05, measurements=None,
                                select=None, sensors=None,
                                premise='estimate', standby=None,
                                prefix='pi', name='pi_observer'):
    """PI observer block (constant-disturbance baseline, `design.pi_observer`).

    Same signals and options as `create_augmented_observer_iosystem`, with
    ``ddhat = -Gamma_I e_y`` (in standby also ``- Gamma_F fbar_hat``).

    Examples
    --------
    >>> model = fuzzyt2.examples.paper_two_rule_system()
    >>> F = np.zeros((5, 2)); F[0, 0] = F[2, 1] = 1
    >>> res = design.pi_observer(model, [0, 0, 0, 0, 1.0], F=F, decay=0.02,
    ...                          lipschitz=0.01)
    >>> ftc.create_pi_observer_iosystem(model, res).output_labels[-1]
    'pi_dhat'
    """
    return _build(model, designs, 'pi', float(tau), 0.0, measurements,
                  select, prefix, name, sensors, premise, standby)
