"""Fault and disturbance estimation blocks: eqs. (57)-(69) and (90).

`create_augmented_observer_iosystem` runs the adaptive augmented observer
of `design.augmented_observer`::

    dxi = sum h_i [(M_i + s M_s) xi + (N_i + s N_s) y_f
                   + U ((B_i + s B_s) u + a_i + g_i(xhat)) + U D dhat]
    xhat_au = xi + V y_f,     e_y = C_au xhat_au - y_f
    ddhat = -(1 + rho) Gamma_2 (e_y + de_y)

with the activation s of the variable structure and the grades at the
state estimate.  ``de_y`` is a filtered derivative: a state w with
``tau dw/dt = e_y - w`` gives ``de_y ~ (e_y - w) / tau`` (departure D13).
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

from collections.abc import Mapping

import control as ct
import numpy as np

import design as _design

from . import _kernel
from .detection import _check_model, _measurements, _premise_source
from .protocol import attach, matvec

__all__ = ['create_augmented_observer_iosystem', 'create_pi_observer_iosystem',
           'set_mask', 'mask_set']


def set_mask(faulty):
    """The integer code of a faulty output set: bit k for output k.

    The isolation block's ``<prefix>_set`` output carries it (0: nothing
    decided) and the estimation blocks decode it to pick the design of
    that set.

    Parameters
    ----------
    faulty : iterable of int
        Indices of the faulty outputs.

    Examples
    --------
    >>> ftc.set_mask((0, 2)), ftc.mask_set(5)
    (5, (0, 2))
    """
    return int(sum(1 << int(k) for k in set(faulty)))


def mask_set(mask):
    """The faulty output set (sorted tuple) of an integer code.

    Parameters
    ----------
    mask : int
        Code of `set_mask` (0: the empty set).
    """
    mask = int(mask)
    return tuple(k for k in range(max(mask, 0).bit_length())
                 if mask >> k & 1)


def _designs(designs, model, law):
    """Designs keyed by faulty set; the slot of each set's code."""
    if isinstance(designs, _design.DesignResult):
        designs = {tuple(designs.info.get('faulty', ())): designs}
    if not isinstance(designs, Mapping):
        raise TypeError("'designs' must be a DesignResult or a mapping from "
                        "faulty sets (tuples of output indices) to designs "
                        "(design.method_designs(...).estimators)")
    keyed = {}
    for key, res in designs.items():
        key = tuple(sorted(int(k) for k in key))
        if res is not None:
            keyed[key] = res
    if not keyed:
        raise ValueError("'designs' has no design")
    need = 'Gamma2' if law == 'pd' else 'GammaI'
    for key, res in keyed.items():
        if not isinstance(res, _design.DesignResult) or need not in \
                res.gains:
            raise TypeError(f"'designs'[{key}] must be a "
                            f"{'augmented_observer' if law == 'pd' else 'pi_observer'}"
                            f" result")
        if len(res.gains['M']) != model.nrules:
            raise ValueError(f"'designs'[{key}] has {len(res.gains['M'])} "
                             f"rules, 'model' has {model.nrules}")
        if res.gains['C_au'].shape[0] != model.noutputs:
            raise ValueError(f"'designs'[{key}] is for "
                             f"{res.gains['C_au'].shape[0]} outputs, "
                             f"'model' has {model.noutputs}")
    return list(keyed.values()), {set_mask(k): j for j, k in
                                  enumerate(keyed)}, list(keyed)


def _padded(gains, N, n):
    """A design's gains with the augmented dimension padded to N."""
    def pad(a, rows, cols):
        a = np.asarray(a, dtype=float)
        out = np.zeros((N if rows else a.shape[0],
                        (N if cols == 'N' else N - n) if cols else
                        a.shape[1]))
        out[:a.shape[0], :a.shape[1]] = a
        return out
    spec = dict(M=(True, 'N'), M_s=(True, 'N'), N=(True, None),
                N_s=(True, None), U=(True, None), V=(True, None),
                C_au=(False, 'N'), GammaF=(False, 'f'))
    out = {}
    for key, val in gains.items():
        if key == 'standby':
            out[key] = _padded(val, N, n)
        elif key in spec:
            rows, cols = spec[key]
            out[key] = [pad(a, rows, cols) for a in val] if isinstance(
                val, list) else pad(val, rows, cols)
        else:
            out[key] = val
    return out


def _limit(value, size, label, per):
    """A plausible size per entry (inf: unchecked)."""
    if value is None:
        return np.full(size, np.inf)
    lim = np.asarray(value, dtype=float)
    if lim.shape != (size,):
        raise ValueError(f"'{label}' must have one entry per {per} "
                         f"({size}), got shape {lim.shape}")
    if np.isnan(lim).any() or not (lim > 0).all():
        raise ValueError(f"'{label}' must be positive (inf: no "
                         f"limit), got {lim.tolist()}")
    return lim


def _limits(state_limit, fault_limit, disturbance_limit, n, p, q):
    """What the plausibility check reads, ``[xhat (n); x_fw (p); dhat
    (q)]`` against one limit each."""
    if disturbance_limit is not None and np.ndim(disturbance_limit) == 0:
        disturbance_limit = [disturbance_limit]
    return np.concatenate([
        _limit(state_limit, n, 'state_limit', 'state'),
        _limit(fault_limit, p, 'fault_limit', 'output'),
        _limit(disturbance_limit, q, 'disturbance_limit', 'disturbance')])


def _consistency(consistency, hold, faulty_sets, p, fallback='zero'):
    """Per stacked design, 1 / the thresholds of its compensated residual
    (0 where unchecked), the hold and whether the fault estimates fall
    back to held values; None without the check."""
    if fallback not in ('zero', 'hold'):
        raise ValueError(f"'consistency_fallback' must be 'zero' or "
                         f"'hold', got {fallback!r}")
    if consistency is None:
        return None
    if not isinstance(consistency, Mapping):
        raise TypeError("'consistency' must map faulty sets to thresholds")
    hold = float(hold)
    if not (np.isfinite(hold) and hold > 0):
        raise ValueError(f"'consistency_hold' must be positive, got {hold}")
    Jinv = np.zeros((len(faulty_sets), p))
    index = {tuple(fs): k for k, fs in enumerate(faulty_sets)}
    for key, J in consistency.items():
        k = index.get(tuple(key) if not isinstance(key, int) else (key,))
        if k is None:
            raise ValueError(f"'consistency' has the set {key!r}, which has "
                             f"no design")
        J = np.asarray(getattr(J, 'threshold', J), dtype=float).reshape(-1)
        if J.size != p or np.any(np.isnan(J)) or np.any(J <= 0):
            raise ValueError(f"'consistency'[{key!r}] must be {p} positive "
                             f"thresholds (inf: unchecked)")
        Jinv[k] = np.where(np.isfinite(J), 1.0 / J, 0.0)
    return Jinv, hold, fallback == 'hold'


def _handover(handover, nheld):
    """The handover's time constant (s), None without one."""
    if handover is None:
        return None
    ho = float(handover)
    if not (np.isfinite(ho) and ho > 0):
        raise ValueError(f"'handover' must be a positive time (s), got "
                         f"{handover!r}")
    if nheld:
        raise ValueError("'handover' fades a withdrawn set's compensation "
                         "to zero; it does not combine with "
                         "consistency_fallback='hold'")
    return ho


def _build(model, designs, law, tau, theta, measurements, select, prefix,
           name, sensors, premise='estimate', standby=None,
           state_limit=None, fault_limit=None, disturbance_limit=None,
           consistency=None, consistency_hold=0.5,
           consistency_fallback='zero', handover=None):
    _check_model(model)
    if standby is not None and not isinstance(standby, str):
        raise TypeError(f"'standby' must be a signal name, got {standby!r}")
    measured = _premise_source(model, premise)
    designs, slots, faulty_sets = _designs(designs, model, law)
    if not (np.isfinite(tau) and tau > 0):
        raise ValueError(f"'tau' must be positive, got {tau}")
    n, p, r, nu = model.nstates, model.noutputs, model.nrules, \
        model.ninputs
    K = len(designs)
    # Sets of different sizes have augmented states of different sizes:
    # each design is padded to the largest with zero rows and columns, so
    # its extra states stay at zero and read nothing.
    N = max(d.gains['M'][0].shape[0] for d in designs)
    gains = [_padded(d.gains, N, n) for d in designs]
    g0 = gains[0]
    q = g0['D'].shape[1]
    limit = _limits(state_limit, fault_limit, disturbance_limit, n, p, q)
    Ms = np.stack([g['M_s'] for g in gains])                      # K,N,N
    Ns = np.stack([g['N_s'] for g in gains])                      # K,N,p
    U = np.stack([g['U'] for g in gains])                         # K,N,n
    V = np.stack([g['V'] for g in gains])                         # K,N,p
    Cau = np.stack([g['C_au'] for g in gains])                    # K,p,N
    UD = np.einsum('kan,nq->kaq', U, g0['D'])
    if law == 'pd':
        rho_lo, rho_hi = designs[0].info.get('rate_range', (0.0, 0.0))
    else:
        rho_lo = rho_hi = 0.0
    Fau = Cau[:, :, n:]                                           # K,p,k
    structure = model.structure
    Bs = model.structure_matrices.B
    Mab = model.rule_matrices[:, :, n:]                           # r,n,nu+1
    meas = _measurements(model, measurements)
    sensors = list(sensors) if sensors is not None else [
        m[3:] if m.startswith('ym_') else m for m in meas]
    per = N + q + p + q          # xi, dhat, w (derivative filter), dhat'_f
    check = _consistency(consistency, consistency_hold, faulty_sets, p,
                         consistency_fallback)
    if check is not None and select is None:
        raise ValueError("'consistency' needs 'select' (the decided set)")
    nclock = 0 if check is None else K
    # With the 'hold' fallback, per design the fault estimates it gave
    # while decided and never in disagreement (zero if it never was).
    nheld = K * p if check is not None and check[2] else 0
    iheld = K * per + nclock
    ho = _handover(handover, nheld)
    # With a handover, per design the weight of its compensation, then
    # its copy of the estimates it compensates.
    nweight = K if ho else 0
    iweight = iheld + nheld
    ncopy = K * (p + q) if ho else 0
    icopy = iweight + nweight
    # Design of each set code (-1: the decided set has no design).
    slot = np.full(1 << p, -1)
    for mask, k in slots.items():
        slot[mask] = k
    slots_ = np.append(slot, -1)
    sel_inputs = [] if select is None else [select]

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
    AA_f, BB_f = matrices([dict(M=g['M'], N=g['N'], G=per_rule(g[gname]))
                           for g in gains])
    if standby is not None:
        for key, g in zip(faulty_sets, gains):
            if 'standby' not in g:
                raise ValueError(f"'designs'[{key}] has no standby gains "
                                 f"(design it with standby=True)")
        sb = [g['standby'] for g in gains]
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

    def designs_of(code):
        # The stacked design of each decided set's code (-1: none); a code
        # outside the table reads the slot past its end, -1.
        m_ = np.rint(code).astype(int)
        return slots_[np.where((m_ >= 0) & (m_ < slot.size), m_, slot.size)]

    def upd(t, x, u, params):
        y = u[nu:nu + p]
        X = x[:K * ex].reshape(K, ex)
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
        s = model.activation(t, u, params) if structure is not None \
            else 0.0
        if s:
            A_ = A_ + s * AS
            B_ = B_ + s * BS
        dX = np.matmul(A_, X[:, :, None])[:, :, 0] + B_ @ ext
        for i, g in model.nonlinear_terms:
            # One call on the K estimates where the term takes a stack of
            # states (the winged cone's do), one per estimate otherwise.
            gv = np.asarray(g(xhat, t), dtype=float)
            if gv.shape != xhat.shape:
                gv = np.stack([np.asarray(g(xk, t), dtype=float)
                               for xk in xhat])
            dX[:, iN] += h[:, i:i + 1] * np.matmul(U, gv[:, :, None])[:, :, 0]
        if theta and law == 'pd':
            # Fast adaptive compensation: ddhat scaled by 1 + rho.
            rho = np.clip(theta * X[:, iq2], rho_lo, rho_hi)
            extra = rho * dX[:, iq]
            dX[:, iq] += extra
            dX[:, iq2] += extra / tau
        if check is None and not ho:
            return dX.reshape(-1)
        parts = [dX.reshape(-1)]
        k = int(designs_of(u[nu + p])) if select is not None else 0
        if check is not None:
            # The decided set's clock: time its compensated residual (the
            # filtered innovation w) has been above its thresholds.
            clocks = np.zeros(K)
            if k >= 0 and np.max(np.abs(X[k, ip]) * check[0][k]) > 1.0:
                clocks[k] = 1.0
            parts.append(clocks)
        if nheld:
            # The held copy follows the set's fault estimates (as
            # compensated) until its clock first runs, then stays.
            dH = np.zeros((K, p))
            if k >= 0 and x[K * per + k] <= 0.0:
                live = law(x[:, None], y[:, None], u[nu + p:nu + p + 1])
                dH[k] = (live[n:n + p, 0] - x[iheld + k * p:
                                             iheld + (k + 1) * p]) / tau
            parts.append(dH.reshape(-1))
        if ho:
            # Each design's weight follows what its compensation would be
            # without the handover: the decided set's plausibility and
            # trust, every other set's nothing.
            target = np.zeros(K)
            if k >= 0:
                est = estimates(k, x[k * per:(k + 1) * per, None],
                                y[:, None])
                target[k] = weight_of(k, est, x[:, None])[0]
            parts.append((target - x[iweight:iweight + K]) / ho)
            # Its copy follows the decided set's estimates as fast as
            # they are worth (time constant tau when fully): a withdrawn
            # set's copy stays where its estimates last deserved it.
            H = x[icopy:icopy + ncopy].reshape(K, p + q)
            dC = np.zeros((K, p + q))
            if k >= 0 and target[k] > 0.0:
                live = np.clip(np.nan_to_num(est[n:, 0], nan=0.0),
                               -2 * limit[n:], 2 * limit[n:])
                dC[k] = target[k] * (live - H[k]) / tau
            parts.append(dC.reshape(-1))
        return np.concatenate(parts)

    def estimates(k, Xk, y):
        # Design k's [xhat (n); x_fw (p); dhat (q)] over a time axis.
        xau = Xk[:N] + matvec(V[k], y)
        return np.concatenate([xau[:n], matvec(Fau[k], xau[n:]),
                               Xk[N:N + q]])

    def weight_of(k, est, X):
        # What design k's compensation is worth: its plausibility, then
        # with the consistency check its trust.
        g = np.ones(est.shape[1])
        if np.isfinite(limit).any():
            g = _kernel.plausibility(np.ascontiguousarray(est), limit)
        if check is not None:
            g = g * trust_of(k, X)
        return g

    def trust_of(k, X):
        # A set whose compensated residual has disagreed for `hold`
        # seconds is withdrawn, fully after twice that: continuous, and
        # latched (the clock only grows).
        return np.clip(2.0 - X[K * per + k] / check[1], 0.0, 1.0)

    def law(X, y, code, fade=True):
        # The block's output law over a trailing time axis (states X,
        # measurements y, the decided set's code or None): the output
        # function (one time) and the bulk pass (all times) call it.  The
        # sampled form reads the affine part (fade False) and fades in
        # its kernel (the same `plausibility`).
        nt = X.shape[-1]
        Xr = X[:K * per].reshape(K, per, nt)
        if select is None:
            ks = np.zeros(nt, dtype=int)
        else:
            ks = designs_of(code)
        it = n + p + q                  # the trust's row, if any
        res = np.zeros((it + (check is not None) + (p + q if ho else 0), nt))
        if check is not None:
            res[it] = 1.0
        which = set(ks.tolist())
        for k in which - {-1}:
            cols = slice(None) if len(which) == 1 else ks == k
            res[:n + p + q, cols] = estimates(k, Xr[k][:, cols], y[:, cols])
            if check is not None:
                res[it, cols] = trust_of(k, X[:, cols])
            if fade:
                # An implausible estimate or a set that its compensated
                # residual contradicts withdraws the set's fault and
                # disturbance estimates (what the controller compensates);
                # the state estimate itself is left as it is.
                res[n:n + p + q, cols] *= weight_of(
                    k, res[:n + p + q, cols], X[:, cols])
            elif check is not None:
                res[n:n + p + q, cols] *= res[it, cols]
            if nheld:
                # Its fault estimates fade to their held values.
                res[n:n + p, cols] += (1.0 - res[it, cols]) * X[
                    iheld + k * p:iheld + (k + 1) * p, cols]
        if ho:
            # The compensation is every design's copy at its weight (both
            # states): a decision, a refinement or a withdrawal hands it
            # over within `handover` seconds instead of at once, and a
            # withdrawn set's part decays from what it was.
            W = X[iweight:iweight + K]
            H = X[icopy:icopy + ncopy].reshape(K, p + q, nt)
            res[res.shape[0] - p - q:] = np.einsum('kt,kjt->jt', W, H)
        return res

    def out(t, x, u, params, fade=True):
        return law(x[:, None], u[nu:nu + p, None],
                   None if select is None else u[nu + p:nu + p + 1],
                   fade)[:, 0]

    def bulk(T, Xs, Us, params):
        # The outputs at all times at once (the fused path's bulk pass).
        return law(Xs, Us[nu:nu + p], None if select is None else
                   Us[nu + p])

    def initial_state(x0, y0=None, yd=None):
        """xhat_au(0) = [x0; 0]: xi(0) = [x0; 0] - V y(0)."""
        x0 = np.asarray(x0, dtype=float)
        y0 = model.output(0.0, x0, np.zeros(model.ninputs)) if y0 is None \
            else np.asarray(y0, dtype=float)
        blocks = []
        for k in range(K):
            xau0 = np.concatenate([x0, np.zeros(N - n)])
            blocks.append(np.concatenate([xau0 - V[k] @ y0, np.zeros(q),
                                          np.zeros(p), np.zeros(q)]))
        return np.concatenate(blocks + [np.zeros(nclock + nheld +
                                                 nweight + ncopy)])

    dnames = ['dhat'] if q == 1 else [f"dhat[{j}]" for j in range(q)]
    outputs = [f"{prefix}_xhat_{s_}" for s_ in model.state_labels] + \
        [f"{prefix}_xfw_{s_}" for s_ in sensors] + \
        [f"{prefix}_{d}" for d in dnames] + \
        ([f"{prefix}_trust"] if check is not None else []) + \
        ([f"{prefix}_comp_{s_}" for s_ in sensors] +
         [f"{prefix}_comp_{d}" for d in dnames] if ho else [])
    states = [f"{prefix}{k}_{part}[{j}]" for k in range(K)
              for part, size in (('xi', N), ('dhat', q), ('w', p),
                                 ('ddf', q)) for j in range(size)] + \
        [f"{prefix}_inconsistent[{k}]" for k in range(nclock)] + \
        [f"{prefix}{k}_held[{j}]" for k in range(nheld // max(p, 1))
         for j in range(p)] + \
        [f"{prefix}{k}_weight" for k in range(nweight)] + \
        [f"{prefix}{k}_comp[{j}]" for k in range(K if ho else 0)
         for j in range(p + q)]
    gate = [standby] if standby is not None else []
    blk = ct.nlsys(upd, out, inputs=list(model.input_labels) + meas +
                   sel_inputs + gate, states=states, outputs=outputs, name=name,
                   params=dict(model.params))
    blk.designs = designs
    blk.faulty_sets = faulty_sets
    return attach(
        blk, feedthrough=meas + sel_inputs, bulk_output=bulk,
        initial_state=initial_state, sensors=sensors, model=model,
        sampled=dict(premise=premise, faulty_sets=faulty_sets,
                     layout=(K, per), V=V, theta=theta, select=select,
                     standby=standby, limit=limit,
                     consistency=None if check is None else check[0],
                     handover=ho,
                     affine_output=lambda t, x, u, params: out(
                         t, x, u, params, fade=False)))


def create_augmented_observer_iosystem(model, designs, tau=0.05, theta=0.0,
                                       measurements=None, select=None,
                                       sensors=None, premise='estimate',
                                       standby=None, state_limit=None,
                                       fault_limit=None,
                                       disturbance_limit=None,
                                       consistency=None,
                                       consistency_hold=0.5,
                                       consistency_fallback='zero',
                                       handover=None,
                                       prefix='est', name='estimator'):
    """Adaptive augmented observer block (Theorem 3, eqs. 61, 69, 90).

    Parameters
    ----------
    model : IT2TSSystem
    designs : DesignResult or mapping
        `design.augmented_observer` results keyed by their faulty set (a
        tuple of output indices, as `design.method_designs` returns them);
        a set whose value is None, or that is missing, has no design and
        its decision gives no estimates.  A single result is keyed by its
        ``info['faulty']``.
    tau : float, optional
        Time constant of the filtered derivatives (s).
    theta : float, optional
        theta_1 theta_2 of the fast adaptive compensation
        ``rho = theta * ddhat``, clipped to the design's ``rate_range``.
    measurements : list of str, optional
    select : str, optional
        Name of the input that carries the decided set's code
        (`set_mask`; the isolation block's ``'iso_set'``): the outputs are
        those of that set's design, zero while no decided set has one.
        Without it the first design is always used.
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
    state_limit : array_like, optional
        The largest plausible state per state entry, in its units (inf: no
        limit): the envelope the vehicle can be in at all.  While the
        decided set's state estimate leaves it, that set's fault and
        disturbance estimates (what the FTC controller compensates) fade
        linearly to zero at twice the limit (`ftc._kernel.plausibility`):
        an estimator that puts the plant where it cannot be has been
        handed the wrong set, and compensating its estimates can only
        harm.  A real fault, however large, leaves the state estimate
        where the plant is.  The fade is continuous and memoryless: it
        gives way again if the estimate comes back.  The state estimate
        itself is not faded.  Default: no limit (the paper).
    fault_limit : array_like, optional
        The same check on the fault estimates, per output (inf: no
        limit), for a user who knows how large a sensor's fault can be.
        Default: no limit.
    disturbance_limit : array_like, optional
        The same check on the disturbance estimates, one per disturbance
        input (a number when there is one; inf: no limit).  Unlike a
        fault, the disturbance has a bound the designs and thresholds
        already assume: an estimator whose ``dhat`` leaves several times
        it explains something else through d (a fault outside its set)
        and its compensation can only harm.  Default: no limit.
    consistency : mapping, optional
        Faulty set -> thresholds of that design's compensated residual,
        its filtered innovation ``w`` per sensor (a
        `design.innovation_bound` result or p numbers, inf: unchecked).
        The right set's compensated residual stays under its fault-free
        bound whatever its faults do; a fault outside the set, or an
        estimator that has lost the plant, takes it out.  While the
        decided set's residual is above a threshold, its clock
        ``<prefix>_inconsistent[k]`` runs; from `consistency_hold` seconds
        on, the set's fault and disturbance estimates fade, and are gone
        at twice that.  The clock never runs back, so a withdrawn set
        stays withdrawn (a refined decision's set has its own clock).
        The output ``<prefix>_trust`` is the factor (1: compensated, 0:
        withdrawn).  Needs `select`; the sampled execution does not run
        it.  The thresholds must be for this block's `tau` (the filter's
        time constant).  Default: no check (the paper).
    consistency_hold : float, optional
        Seconds of disagreement before the withdrawal starts.
    consistency_fallback : {'zero', 'hold'}, optional
        What a withdrawn set's fault estimates fade to.  ``'zero'``
        (default): nothing is compensated.  ``'hold'``: the values they
        had, as compensated, when the set's compensated residual first
        left its bound; a set that disagreed from its decision on holds
        zero.  A compensated residual that leaves its bound says the set
        is incomplete (a later fault outside it) or wrong, not which: the
        first keeps the estimates of the faults it has right, the second
        gets nothing.  The disturbance estimate fades to zero either way.
        States ``<prefix><k>_held[j]`` (p per design) follow the estimates
        (time constant `tau`) until the clock first runs.
    handover : float, optional
        Time constant (s) of a bumpless handover of the compensation.
        Without it (the paper), a decision, a refinement or a withdrawal
        changes the fault and disturbance estimates the controller
        compensates at once, which the loop sees as a step in its
        measured outputs: on a plant whose commands must be filtered, a
        withdrawn 1 km altitude estimate is a 1 km step.  With it, each
        design k has a weight ``<prefix><k>_weight`` (a state, from 0)
        that follows, with this time constant, what its compensation
        would be worth without the handover (1 for the decided set,
        times its plausibility and trust; 0 for the others), and a copy
        ``<prefix><k>_comp[j]`` of its fault and disturbance estimates
        (each clipped at twice its limit) that follows them with time
        constant `tau` times that worth, so that it freezes as the set
        is withdrawn.  The compensation is the sum of every design's
        copy at its weight: a withdrawn set's part decays from what it
        was, never from a live estimate that is losing the plant, and
        the decided set's copy follows its estimates within `tau`, so a
        compensated fault keeps its bandwidth.  The handed-over compensation is in the outputs
        ``<prefix>_comp_<sensor>`` and ``<prefix>_comp_dhat``, for the
        controller's `compensation` and `disturbance`; the estimate
        outputs stay the decided set's.  Not with
        ``consistency_fallback='hold'``; the sampled execution does not
        run it.
    prefix, name : str, optional

    Returns
    -------
    control.NonlinearIOSystem
        Outputs ``<prefix>_xhat_<state>``, ``<prefix>_xfw_<sensor>``,
        ``<prefix>_dhat``.  States: for each stacked design k, in the
        order of the attribute ``faulty_sets``, ``<prefix><k>_xi[j]`` (xi,
        N entries: the largest design's augmented size, zero-padded),
        ``<prefix><k>_dhat[j]`` (q), ``<prefix><k>_w[j]`` (the derivative
        filter of e_y, p) and ``<prefix><k>_ddf[j]`` (the filtered ddhat,
        q), then with `consistency` one clock per design (and with the
        ``'hold'`` fallback p held fault estimates per design).  Attribute
        ``designs``.  It declares (``block.ftc``,
        `ftc.protocol`) its model, the sensors, that its outputs read the
        measurements and the decided set only, its outputs over a time
        axis and its initial state (``xhat_au(0) = [x0; 0]``, from the
        plant's state and output).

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
                  standby, state_limit, fault_limit, disturbance_limit,
                  consistency, consistency_hold, consistency_fallback,
                  handover)


def create_pi_observer_iosystem(model, designs, tau=0.05, measurements=None,
                                select=None, sensors=None,
                                premise='estimate', standby=None,
                                state_limit=None, fault_limit=None,
                                disturbance_limit=None, prefix='pi',
                                name='pi_observer'):
    """PI observer block (constant-disturbance baseline, `design.pi_observer`).

    Same signals and options as `create_augmented_observer_iosystem`, with
    ``ddhat = -Gamma_I e_y`` (in standby also ``- Gamma_F fbar_hat``).

    Parameters
    ----------
    model, designs, tau, measurements, select, sensors, premise, standby
        As in `create_augmented_observer_iosystem`, with
        `design.pi_observer` results as `designs`.
    state_limit, fault_limit, disturbance_limit : array_like, optional
        As in `create_augmented_observer_iosystem`.
    prefix, name : str, optional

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
                  select, prefix, name, sensors, premise, standby,
                  state_limit, fault_limit, disturbance_limit)
