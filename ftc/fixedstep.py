"""The sampled-data loop at a fixed step, and thresholds for the sampling.

`simulate_sampled` runs an assembled loop with its diagnosis and control
blocks as a `ftc.SampledStack`: the plant (an IT2 T-S model) integrated by
RK4 from sample to sample under the held control, the static sources and
the sensors sampled, and the stack at every sample, in one compiled loop
(numba) when available, else the same code in numpy.
`create_sampled_loop` gives the same loop as one discrete-time
`control.interconnect`.  `calibrate_thresholds` floors the thresholds for
the sampling (departure D33).
"""

import math

import control as ct
import numpy as np
from scipy.signal import lfilter

import fuzzyt2

from . import _kernel
from .protocol import block_info
from .sampled import (_ROLES, SampledStack, _switch_time,
                      create_sampled_iosystem, grade_table, sample_stack)

__all__ = ['simulate_sampled', 'create_sampled_loop', 'calibrate_thresholds']


def _plant_arrays(plant, params):
    info = block_info(plant)
    model = info.model
    if not isinstance(model, fuzzyt2.IT2TSSystem):
        raise NotImplementedError(
            "simulate_sampled: the fixed-step runner integrates an IT2 T-S "
            "plant (the model of ftc.create_plant_iosystem); use "
            "ftc.simulate for other plants")
    if any(np.any(r.D) for r in model.rules) or model.nonlinear_terms:
        raise NotImplementedError("simulate_sampled: the plant model has "
                                  "feedthrough D_i or nonlinear terms g_i")
    n, m = model.nstates, model.ncontrols
    tab = grade_table(model)
    # Writable copies: the compiled kernel is typed (and cached) for
    # writable arrays, and the model's views are read-only.
    As, Bs, as_ = (np.array(a) for a in model.structure_matrices)
    ts = _switch_time(model, params)
    N = np.array(model.output_matrices)
    return dict(
        M=np.array(model.rule_matrices), Nx=N[:, :, :n], Nc=N[:, :, -1],
        table=tab['table'], grid=np.array([tab['z0'], tab['dz'],
                                           tab['index']]),
        As=As, Bs=Bs, as_=as_,
        D=info.sampled['D'], switch=np.inf if ts is None else ts), m


def _source_values(blk, times, params):
    """Outputs of a static source at all times: one vectorised call where
    the source allows it (checked at three times), else time by time."""
    fn = blk.outfcn
    try:
        with np.errstate(all='ignore'):
            vals = np.asarray(fn(times[:, None], None, np.zeros(0), params),
                              dtype=float)
        vals = np.broadcast_to(vals, (times.size, blk.noutputs)).copy()
        for k in (0, times.size // 2, times.size - 1):
            ok = np.allclose(vals[k], np.asarray(
                fn(times[k], None, np.zeros(0), params), float).reshape(-1),
                rtol=1e-12, atol=1e-14)
            if not ok:
                raise ValueError
        return vals
    except (ValueError, TypeError, IndexError):
        return np.array([np.asarray(fn(t, None, np.zeros(0), params),
                                    float).reshape(-1) for t in times])


def _sensor_tables(sens, times, faults=True):
    """ym = gain * y + offset + F_w w at the sample times, from the fault
    table (every fault is additive, stuck-at replaces y)."""
    names = block_info(sens).sensors
    p = len(names)
    params = dict(sens._current_params)
    gain, off = np.ones((times.size, p)), np.zeros((times.size, p))
    for name, items in (sens.faults if faults else {}).items():
        j = names.index(name)
        for f in items:
            v0 = np.array([f.value(t, 0.0) for t in times])
            off[:, j] += v0
            if f.kind == 'stuck':
                gain[:, j] += np.array([f.value(t, 1.0) for t in times]) - v0
    q = sens.ninputs - p
    base = sens.outfcn(-1.0, None, np.zeros(p + q), params)
    Fw = np.column_stack([sens.outfcn(-1.0, None, np.eye(p + q)[p + j],
                                      params) - base for j in range(q)]) \
        if q else np.zeros((p, 0))
    return gain, off, Fw


def simulate_sampled(loop, T, X0, U=None, params=None, sample_time=0.001,
                     stack=None, faults=True):
    """Run the sampled-data loop at a fixed step.

    The diagnosis and control blocks run as their `SampledStack` at every
    sample; the plant (an IT2 T-S model) is integrated from sample to
    sample by one RK4 step under the held control, the sources are
    sampled (the disturbance also at the half steps, for RK4) and the
    sensors read the plant at each sample.

    Parameters
    ----------
    loop : control.InterconnectedSystem
        From `ftc.create_ftc_loop`.
    T : array_like
        Output times, each a sample time ``T[0] + k Ts``.
    X0 : array_like
        Initial state of the loop (`ftc.initial_state`).
    U : array_like, shape (ninputs, len(T)), optional
        External inputs (noise) on T, interpolated linearly at the
        samples.
    params : dict, optional
        Loop parameters (``switch_time``).
    sample_time : float, optional
        Ts (s).
    stack : SampledStack, optional
        The loop's stack at this sample time (built if not given).
    faults : bool, optional
        False: run without the sensors' faults (the fault-free loop).

    Returns
    -------
    control.TimeResponseData
        The loop's outputs and states at T, with the loop's labels, so the
        functions of `ftc.metrics` read it as a continuous response.

    Examples
    --------
    >>> ex = ftc.examples.four_sensor_example()
    >>> T = np.linspace(0.0, 12.0, 121)
    >>> resp = ftc.simulate_sampled(ex.loop, T, ex.X0, sample_time=0.01)
    >>> ftc.alarm_time(resp) is not None, resp.outputs.shape[1]
    (True, 121)
    """
    if not isinstance(loop, ct.InterconnectedSystem) or not hasattr(
            loop, 'blocks'):
        raise TypeError("'loop' must be an assembled loop "
                        "(ftc.create_ftc_loop)")
    if stack is None:
        stack = sample_stack(loop, sample_time, params)
    elif not isinstance(stack, SampledStack):
        raise TypeError("'stack' must be a SampledStack")
    Ts = stack.sample_time
    if stack.bus_labels != list(loop.output_labels):
        raise ValueError("'stack' was sampled from another loop")
    T = np.asarray(T, dtype=float).reshape(-1)
    if T.size < 2 or not np.all(np.isfinite(T)) or np.any(np.diff(T) <= 0):
        raise ValueError("'T' must be a strictly increasing grid of at "
                         "least 2 finite times")
    ks = np.rint((T - T[0]) / Ts).astype(np.int64)
    if np.any(np.abs(T[0] + ks * Ts - T) > 1e-9 * np.maximum(1.0,
                                                             np.abs(T))):
        raise ValueError(f"'T' must be sample times T[0] + k Ts (Ts = "
                         f"{Ts:g} s)")
    X0 = np.asarray(X0, dtype=float).reshape(-1)
    if X0.size != loop.nstates:
        raise ValueError(f"'X0' has {X0.size} entries, the loop has "
                         f"{loop.nstates} states")
    loop._update_params(params)
    K = int(ks[-1])
    times = T[0] + Ts * np.arange(K + 1)
    half = T[0] + 0.5 * Ts * np.arange(2 * K + 3)
    nin = loop.ninputs
    if U is None:
        W = np.zeros((K + 1, nin))
    else:
        U = np.asarray(U, dtype=float)
        if U.size != nin * T.size:
            raise ValueError(f"'U' has shape {U.shape}, expected ({nin}, "
                             f"{T.size}): one row per loop input, one "
                             f"column per time")
        U = U.reshape(nin, T.size)
        W = np.column_stack([np.interp(times, T, U[j]) for j in range(nin)]) \
            if nin else np.zeros((K + 1, 0))
    plant, sens = loop.blocks['plant'], loop.blocks['sensors']
    pa, m = _plant_arrays(plant, params or loop.params)
    pos = {s: k for k, s in enumerate(stack.bus_labels)}
    stacked = set(id(loop.blocks[r]) for r in _ROLES if r in loop.blocks)
    sources, src_idx = [], []
    for blk in loop.syslist:
        if blk is plant or blk is sens or id(blk) in stacked:
            continue
        if blk.nstates or blk.ninputs:
            raise NotImplementedError(
                f"simulate_sampled: block {blk.name!r} is neither a static "
                f"source nor one of the stack's blocks")
        sources.append(_source_values(blk, half, dict(blk._current_params)))
        src_idx += [pos[s] for s in blk.output_labels]
    src = np.hstack(sources) if sources else np.zeros((half.size, 0))
    src_idx = np.array(src_idx, dtype=np.int64)
    dsrc = []
    for lab in plant.input_labels[m:]:
        if pos[lab] not in src_idx:
            raise NotImplementedError(f"simulate_sampled: plant input "
                                      f"{lab!r} is not fed by a source")
        dsrc.append(int(np.flatnonzero(src_idx == pos[lab])[0]))
    gain, off, Fw = _sensor_tables(sens, times, faults)
    if W.shape[1] != Fw.shape[1]:
        raise ValueError("the loop's external inputs must be the sensors' "
                         "noise channels")
    # Where the plant's and the stack's states sit in the loop's state.
    k0, pidx = 0, None
    for blk in loop.syslist:
        if blk is plant:
            pidx = np.arange(k0, k0 + blk.nstates)
        k0 += blk.nstates
    xs = stack.initial_state(X0)
    xp = X0[pidx].copy()
    rec = np.full(K + 1, -1, dtype=np.int64)
    rec[ks] = np.arange(T.size)
    outs = np.zeros((len(stack.bus_labels), T.size))
    srec = np.zeros((xs.size, T.size))
    prec = np.zeros((xp.size, T.size))
    bus = np.zeros(len(stack.bus_labels))
    P = stack._pack
    head = (rec, xs, xp, bus, outs, srec, prec, pa['M'], pa['Nx'],
            pa['Nc'], pa['table'], pa['grid'], pa['As'], pa['Bs'],
            pa['as_'], pa['D'], np.array([pos[s] for s in
                                          plant.input_labels[:m]],
                                         dtype=np.int64),
            np.array(dsrc, dtype=np.int64),
            np.array([pos[s] for s in plant.output_labels], dtype=np.int64),
            float(pa['switch']), gain, off, Fw, W,
            np.array([pos[s] for s in sens.output_labels], dtype=np.int64),
            src_idx, src)
    _kernel.run(K, float(T[0]), *head, P['ints'], P['floats'],
                *P['arrays'])
    states = np.zeros((loop.nstates, T.size))
    states[pidx] = prec
    states[stack.arrays['stack.loop_state_idx']] = srec
    return ct.TimeResponseData(
        T, outs, states, U if U is not None else np.zeros((nin, T.size)),
        output_labels=loop.output_labels, state_labels=loop.state_labels,
        input_labels=loop.input_labels, sysname=loop.name,
        title=f"Sampled response of {loop.name} (Ts = {Ts:g} s)",
        issiso=False)


def create_sampled_loop(loop, sample_time, params=None, stack=None,
                        name=None):
    """The sampled-data loop as one discrete-time `control.interconnect`.

    The plant advances by one RK4 step per sample under the held inputs
    (`SampledStack` and `simulate_sampled` hold the control too, and
    sample the disturbance also at the half steps), the static blocks are
    sampled, and the stack is `create_sampled_iosystem`.

    Parameters
    ----------
    loop : control.InterconnectedSystem
        From `ftc.create_ftc_loop`.
    sample_time : float
        Ts (s).
    params : dict, optional
        Loop parameters (``switch_time``).
    stack : SampledStack, optional
        Built by `sample_stack` if not given.
    name : str, optional
        Default: the loop's name with ``_sampled``.

    Returns
    -------
    control.InterconnectedSystem
        ``dt = Ts``; its states are the plant's, then the stack's; method
        ``initial_state(X0)`` maps an initial state of `loop` to them (as
        `SampledStack.initial_state` does for the stack's).

    Examples
    --------
    >>> ex = ftc.examples.four_sensor_example()
    >>> sl = ftc.create_sampled_loop(ex.loop, 0.01)
    >>> T = np.arange(0.0, 0.1, 0.01)
    >>> resp = ct.input_output_response(sl, T, 0.0,
    ...                                X0=sl.initial_state(ex.X0))
    >>> sl.dt, resp.outputs.shape[1]
    (0.01, 10)
    """
    stack = sample_stack(loop, sample_time, params) if stack is None else \
        stack
    Ts = stack.sample_time
    plant = loop.blocks['plant']
    pars = dict(plant._current_params, **(params or {}))

    def f(t, x, u):
        return np.asarray(plant.updfcn(t, x, u, pars), dtype=float)

    def upd(t, x, u, params):
        k1 = f(t, x, u)
        k2 = f(t + Ts / 2, x + Ts / 2 * k1, u)
        k3 = f(t + Ts / 2, x + Ts / 2 * k2, u)
        k4 = f(t + Ts, x + Ts * k3, u)
        return x + Ts / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    sampled = [ct.nlsys(upd, lambda t, x, u, params: plant.outfcn(
        t, x, u, pars), inputs=plant.input_labels, states=plant.state_labels,
        outputs=plant.output_labels, dt=Ts, name=plant.name)]
    stacked = [loop.blocks[r] for r in _ROLES if r in loop.blocks]
    for blk in loop.syslist:
        if blk is plant or any(blk is b for b in stacked):
            continue
        if blk.nstates:
            raise NotImplementedError(f"create_sampled_loop: block "
                                      f"{blk.name!r} has states")
        sampled.append(ct.nlsys(
            None, lambda t, x, u, params, blk=blk: blk.outfcn(
                t, x, u, blk._current_params), inputs=blk.input_labels,
            outputs=blk.output_labels, dt=Ts, name=blk.name))
    sampled.append(create_sampled_iosystem(stack))
    outs = [s for s in loop.output_labels]
    sl = ct.interconnect(sampled, inplist=loop.external, outlist=outs,
                         inputs=loop.external, outputs=outs,
                         name=name or f"{loop.name}_sampled",
                         check_unused=False)
    k0, pidx = 0, None
    for blk in loop.syslist:
        if blk is plant:
            pidx = np.arange(k0, k0 + blk.nstates)
        k0 += blk.nstates

    def initial_state(X0):
        """The sampled loop's state from an initial state of `loop`."""
        X0 = np.asarray(X0, dtype=float).reshape(-1)
        return np.concatenate([X0[pidx], stack.initial_state(X0)])
    sl.initial_state = initial_state
    sl.stack = stack
    return sl


def _evaluated(ev, Ts, E, dt):
    """The evaluation filter (kind and factor of `SampledStack`) applied
    to residual components E (..., time) on a grid of step dt."""
    kind = int(ev[0])
    if kind == 0:
        return E
    tau = -Ts / math.log(ev[1])
    a = math.exp(-dt / tau)
    target = E if kind == 1 else E * E
    out = lfilter([1.0 - a], [1.0, -a], target, axis=-1)
    return out if kind == 1 else np.sqrt(np.maximum(out, 0.0))


def _grades_many(tab, grid, z):
    """`ftc._kernel.grades` at many premise values at once."""
    G = tab.shape[0]
    u = np.clip((z - grid[0]) / grid[1], 0.0, G - 1)
    i = np.minimum(np.floor(u).astype(int), G - 2)
    f = (u - i)[:, None]
    return (1.0 - f) * tab[i] + f * tab[i + 1]


def _residual_channels(stack, resp):
    """The evaluated residuals of a response of the sampled loop, per
    component: the detector's (Q,) and each isolation observer's (M, Q),
    their largest values over time."""
    a, lab = stack.arrays, list(resp.output_labels)
    X = np.asarray(resp.states)[stack.arrays['stack.loop_state_idx']]
    ints, Ts = stack.meta['ints'], stack.sample_time
    dt = float(resp.time[1] - resp.time[0])

    def rows(names):
        return np.asarray(resp.outputs)[[lab.index(s) for s in names]]

    def residual(pre, Xh, y, zp):
        tab, grid = a[f"{pre}.table"], a[f"{pre}.grid"]
        H = _grades_many(tab, grid, np.asarray(zp, dtype=float))
        return np.einsum('tr,rpn,nt->pt', H, a[f"{pre}.Nx"], Xh) + \
            (H @ a[f"{pre}.Nc"]).T - y
    out = {}
    if ints.get('det_on'):
        n, off, nu = ints['det_n'], ints['det_off'], ints['det_nu']
        y = rows([stack.bus_labels[k] for k in a['det.in_idx'][nu:]])
        xhat = X[off:off + n] + a['det.Hu'] @ y
        j = int(a['det.grid'][2])
        e = residual('det', xhat, y, y[j] if ints['det_measured'] else
                     xhat[j])
        c = np.abs(e) if a['det.Jc'].size else np.sqrt(
            np.sum(e * e, axis=0, keepdims=True))
        out['det'] = _evaluated(a['det.ev'], Ts, c, dt).max(axis=-1)
    if ints.get('iso_on'):
        n, off, nu = ints['iso_n'], ints['iso_off'], ints['iso_nu']
        kept = a['iso.kept']
        M, p = kept.shape
        y = rows([stack.bus_labels[k] for k in a['iso.in_idx'][nu:nu + p]])
        j = int(a['iso.grid'][2])
        C, S = [], []
        for m in range(M):
            Xm = a['iso.R'][m] @ X[off + m * n:off + (m + 1) * n] + \
                a['iso.Hu'][m] @ y
            zp = y[j] if ints['iso_measured'] and kept[m, j] > 0.5 else \
                Xm[j]
            e = residual('iso', Xm, y, zp) * kept[m][:, None]
            C.append(np.abs(e) if ints['iso_perch'] else np.sqrt(
                np.sum(e * e, axis=0, keepdims=True)))
            S.append(e)
        out['iso'] = _evaluated(a['iso.ev'], Ts, np.stack(C), dt).max(
            axis=-1)
        if a['iso.J'].shape[1] == 2 * p:
            # The mean test's columns: the signed residual's low-pass.
            mean = np.array([1.0, a['iso.ev'][1]])
            out['iso'] = np.hstack([out['iso'], np.abs(_evaluated(
                mean, Ts, np.stack(S), dt)).max(axis=-1)])
    return out


def calibrate_thresholds(stack, loop, T, X0, U=None, params=None,
                         factor=2.0):
    """The stack with thresholds that allow for the sampling.

    A continuous observer that runs the plant's own model reproduces it
    exactly on a channel without noise, and a fault-free bound there is
    nearly zero; a sampled observer, which holds the measurements over a
    sample, leaves a small residual on every channel.  Each threshold is
    raised, where needed, to `factor` times the largest evaluated residual
    of its channel in a fault-free run of the sampled loop (departure
    D33); thresholds above that are kept.

    Parameters
    ----------
    stack : SampledStack
    loop : control.InterconnectedSystem
        The loop the stack was sampled from.
    T, X0, U, params
        As in `simulate_sampled`: the run's output times, initial state,
        noise and parameters (the faults are left out).
    factor : float, optional
        Margin on the largest fault-free evaluated residual.

    Returns
    -------
    SampledStack
        A new stack; ``meta['floor']`` records the floors applied.

    Examples
    --------
    >>> ex = ftc.examples.four_sensor_example()
    >>> stack = ftc.sample_stack(ex.loop, 0.01)
    >>> cal = ftc.calibrate_thresholds(stack, ex.loop, np.linspace(0, 2, 21),
    ...                                ex.X0)
    >>> bool(np.all(cal.arrays['det.Jc'] >= stack.arrays['det.Jc']))
    True
    """
    if not isinstance(stack, SampledStack):
        raise TypeError("'stack' must be a SampledStack")
    if not (np.isfinite(factor) and factor >= 0):
        raise ValueError(f"'factor' must be a number >= 0, got {factor}")
    resp = simulate_sampled(loop, T, X0, U=U, params=params, stack=stack,
                            faults=False)
    chans = _residual_channels(stack, resp)
    arrays = {k: v.copy() for k, v in stack.arrays.items()}
    floor = {}
    if 'det' in chans:
        e = factor * chans['det']
        if arrays['det.Jc'].size:
            arrays['det.Jc'] = np.maximum(arrays['det.Jc'], e)
        elif arrays['det.J'][1] == 0.0:
            arrays['det.J'][0] = max(arrays['det.J'][0], float(e[0]))
        else:
            raise NotImplementedError("calibrate_thresholds: a decaying "
                                      "threshold J(t) is not calibrated")
        floor['detector'] = e.tolist()
    if 'iso' in chans:
        e = factor * chans['iso']
        J = arrays['iso.J']
        J = np.where(np.isfinite(J), np.maximum(J, e), J)
        arrays['iso.J'] = J
        arrays['iso.Jinv'] = np.where(np.isfinite(J), 1.0 / J, 0.0)
        floor['isolation'] = e.tolist()
    meta = dict(stack.meta, floor=floor)
    return SampledStack(arrays, meta)
