"""One sample of the sampled FDI/FTC stack, and the fixed-step loop.

Plain numpy on arrays (`ftc.sampled` builds them), written so that numba
compiles it unchanged; without numba (or with ``FTC_NO_NUMBA=1``) the same
functions run as Python.  The step writes every signal it computes into
``bus``, the vector of the loop's outputs, at the indices the arrays give.
The isolation bank's decision (`bank_decision`, `refined_decision`) is
written here once: the isolation block, its sampled form and the exported
gains all call it.
"""

import os

import numpy as np

try:
    import numba
except ImportError:                     # pragma: no cover
    numba = None

COMPILED = numba is not None and not os.environ.get('FTC_NO_NUMBA')


def _jit(fn):
    if not COMPILED:
        return fn
    try:
        # Compiled once per machine (the cache sits beside this file, or in
        # the user's cache directory).
        return numba.njit(cache=True, error_model='numpy')(fn)
    except RuntimeError:                # no writable cache directory
        return numba.njit(error_model='numpy')(fn)


def _mv_loops(A, x):
    y = np.zeros(A.shape[0])
    for i in range(A.shape[0]):
        acc = 0.0
        for j in range(A.shape[1]):
            acc += A[i, j] * x[j]
        y[i] = acc
    return y


def _mv_numpy(A, x):
    return A @ x


# Compiled, loops beat a BLAS call on these small matrices; in Python the
# product is numpy's.
mv = _jit(_mv_loops) if COMPILED else _mv_numpy


def _mv_cols_loops(A, x, xo, c0, c1):
    y = np.zeros(A.shape[0])
    for i in range(A.shape[0]):
        acc = 0.0
        for j in range(c0, c1):
            acc += A[i, j] * x[xo + j]
        y[i] = acc
    return y


def _mv_cols_numpy(A, x, xo, c0, c1):
    return A[:, c0:c1] @ x[xo + c0:xo + c1]


#: A[:, c0:c1] x[xo + c0:xo + c1]: the columns a map reads.
mv_cols = _jit(_mv_cols_loops) if COMPILED else _mv_cols_numpy


@_jit
def grades(table, grid, z):
    """Tabulated grades at premise value z (held at the ends)."""
    G = table.shape[0]
    u = (z - grid[0]) / grid[1]
    if not u > 0.0:                     # also NaN: the first row
        return table[0].copy()
    if u >= G - 1:
        return table[G - 1].copy()
    i = int(u)
    f = u - i
    return (1.0 - f) * table[i] + f * table[i + 1]


@_jit
def pair_weights(h, pairs):
    """Weights of the rule pairs: h_i^2 and 2 h_i h_j; a pair (i, -1)
    stands for rule i alone, weight h_i (a law linear in the grades)."""
    w = np.empty(pairs.shape[0])
    for k in range(pairs.shape[0]):
        i, j = pairs[k, 0], pairs[k, 1]
        if j < 0:
            w[k] = h[i]
        elif i == j:
            w[k] = h[i] * h[i]
        else:
            w[k] = 2.0 * h[i] * h[j]
    return w


def _blend_loops(Phi, Gam, k, s, wts, x, w):
    ns, nw = Phi.shape[3], Gam.shape[4]
    out = np.zeros(ns)
    for p in range(wts.size):
        c = wts[p]
        if c == 0.0:
            continue
        for i in range(ns):
            acc = 0.0
            for j in range(ns):
                acc += Phi[k, s, p, i, j] * x[j]
            for j in range(nw):
                acc += Gam[k, s, p, i, j] * w[j]
            out[i] += c * acc
    return out


def _blend_numpy(Phi, Gam, k, s, wts, x, w):
    return np.einsum('p,pij,j->i', wts, Phi[k, s], x) + \
        np.einsum('p,pij,j->i', wts, Gam[k, s], w)


#: sum_p wts[p] (Phi[k, s, p] x + Gam[k, s, p] w).
blend_step = _jit(_blend_loops) if COMPILED else _blend_numpy


def _blend_into_loops(Phi, Gam, k, s, wts, x, xo, w, xn):
    ns, nw = Phi.shape[3], Gam.shape[4]
    xk = x[xo:xo + ns]
    for i in range(ns):
        xn[xo + i] = 0.0
    for p in range(wts.size):
        c = wts[p]
        if c == 0.0:
            continue
        # Contiguous 2-D views: the inner loops run over adjacent memory.
        A = Phi[k, s, p]
        B = Gam[k, s, p]
        for i in range(ns):
            a = 0.0
            for j in range(ns):
                a += A[i, j] * xk[j]
            for j in range(nw):
                a += B[i, j] * w[j]
            xn[xo + i] += c * a


def _blend_into_numpy(Phi, Gam, k, s, wts, x, xo, w, xn):
    ns = Phi.shape[3]
    xn[xo:xo + ns] = _blend_numpy(Phi, Gam, k, s, wts, x[xo:xo + ns], w)


#: blend_step written into xn[xo:], reading x[xo:].
blend_into = _jit(_blend_into_loops) if COMPILED else _blend_into_numpy


def _iso_loops(x, off, n, y, R, Hu, tab, grid, Nx, Nc, kept, measured,
               perch, hi, ci):
    M, p = kept.shape
    r = tab.shape[1]
    j = int(grid[2])
    X = np.empty(n)
    for m in range(M):
        for a in range(n):
            acc = 0.0
            for b in range(n):
                acc += R[m, a, b] * x[off + m * n + b]
            for b in range(p):
                acc += Hu[m, a, b] * y[b]
            X[a] = acc
        zp = y[j] if measured and kept[m, j] > 0.5 else X[j]
        h = grades(tab, grid, zp)
        norm = 0.0
        for c in range(p):
            acc = -y[c]
            for i in range(r):
                if h[i] != 0.0:
                    v = Nc[i, c]
                    for b in range(n):
                        v += Nx[i, c, b] * X[b]
                    acc += h[i] * v
            if perch:
                ci[m, c] = abs(acc) * kept[m, c]
                if ci.shape[1] > p:
                    # The mean test's columns: the signed residual.
                    ci[m, p + c] = acc * kept[m, c]
            else:
                norm += acc * acc * kept[m, c]
        if not perch:
            ci[m, 0] = np.sqrt(norm)
        for i in range(r):
            hi[m, i] = h[i]


def _iso_numpy(x, off, n, y, R, Hu, tab, grid, Nx, Nc, kept, measured,
               perch, hi, ci):
    M = kept.shape[0]
    j = int(grid[2])
    X = np.einsum('mab,mb->ma', R, x[off:off + M * n].reshape(M, n)) + \
        Hu @ y
    zp = np.where(measured and True, np.where(kept[:, j] > 0.5, y[j],
                                              X[:, j]), X[:, j]) \
        if measured else X[:, j]
    hi[:] = np.stack([grades(tab, grid, float(z)) for z in zp])
    E = np.einsum('mr,rcb,mb->mc', hi, Nx, X) + hi @ Nc - y
    if perch:
        ci[:, :E.shape[1]] = np.abs(E) * kept
        if ci.shape[1] > E.shape[1]:
            ci[:, E.shape[1]:] = E * kept      # the mean test: signed
    else:
        ci[:, 0] = np.sqrt(np.sum(E * E * kept, axis=1))


#: Grades (M, r) and residual components (M, Q) of the bank, into hi, ci.
iso_components = _jit(_iso_loops) if COMPILED else _iso_numpy


def _quad_loops(c, L, qab, qv, wts, z):
    m = c.shape[1]
    zz = np.empty(qab.shape[0])
    for k in range(qab.shape[0]):
        zz[k] = z[qab[k, 0]] * z[qab[k, 1]]
    u = np.zeros(m)
    for q in range(wts.size):
        if wts[q] == 0.0:
            continue
        for i in range(m):
            acc = c[q, i]
            for a in range(z.size):
                acc += L[q, i, a] * z[a]
            for k in range(zz.size):
                acc += qv[q, i, k] * zz[k]
            u[i] += wts[q] * acc
    return u


def _quad_numpy(c, L, qab, qv, wts, z):
    zz = z[qab[:, 0]] * z[qab[:, 1]]
    return wts @ (c + L @ z + qv @ zz)


#: The controller's law: sum_q wts[q] (c_q + L_q z + Q_q (z_a z_b)).
quad_form = _jit(_quad_loops) if COMPILED else _quad_numpy


@_jit
def output_map(Nx, Nc, h, x):
    """Blended output of the fuzzy model (no feedthrough): sum_j h_j
    (C_j x + c_j)."""
    y = np.zeros(Nx.shape[1])
    for j in range(h.size):
        if h[j] != 0.0:
            y += h[j] * (mv(Nx[j], x) + Nc[j])
    return y


@_jit
def evaluate(kind, filt, c):
    if kind == 0:
        return c.copy()
    if kind == 1:
        return filt.copy()
    return np.sqrt(np.maximum(filt, 0.0))


@_jit
def target(kind, c):
    return c.copy() if kind == 1 else c * c


# -- the bank's decision ------------------------------------------------------------
# One law for the isolation block, the sampled step and the exported gains
# (`ftc.structure_decision` documents it).  The candidates are the sets
# of at most nfaults sensors: their sizes, codes, which observers see each
# (sees[c, m]), how surely each observer fires on each (weight[c, m]),
# through which of its sensors (top[c, m]) and how long it takes to
# (wait[c, m]); kept[m, j] is the structure matrix.

#: The weight from which an observer surely fires on a candidate: its
#: silence, after its response time, rules the candidate out.
SURE = 1.0 - 1e-9


@_jit
def _since_needed(c, j, fired, ages, masks, kept, youngest):
    """Time since the first firing that candidate c explains only by its
    sensor j (an observer that keeps j and none of c's other sensors):
    a fault on j began before it.  The latest firing if there is none."""
    M, p = kept.shape
    start = -1.0
    for m in range(M):
        if fired[m] and kept[m, j] > 0.5 and ages[m] > start:
            alone = True
            for i in range(p):
                if i != j and (masks[c] >> i) & 1 and kept[m, i] > 0.5:
                    alone = False
            if alone:
                start = ages[m]
    return youngest if start < 0.0 else start


@_jit
def bank_decision(fired, settled, ready, last, ages, size, masks, sees,
                  weight, wait, top, kept, full, margin):
    """(code, status) of one firing pattern; `last` is the set decided
    before (0 for none), which the decision refines while it can, and
    `ages` the time since each observer fired: a quiet observer that
    surely fires on a candidate rules it out once it has had its
    response time since the candidate's fault on that sensor began;
    until then the candidate is not admitted (it is not named alone).
    A fired observer that surely fires on a sensor within its response
    time dates that sensor's fault: a firing older than the fault can be
    is not explained by it."""
    C = sees.shape[0]
    return _bank_decision(fired, settled, ready, last, ages, size, masks,
                          sees, weight, wait, top, kept, full, margin,
                          np.empty((4, C), dtype=np.bool_),
                          np.empty(C + kept.shape[1]))


@_jit
def _bank_decision(fired, settled, ready, last, ages, size, masks, sees,
                   weight, wait, top, kept, full, margin, flags, work):
    """`bank_decision` in the work arrays flags (4, C) and work (C + p),
    which a replay allocates once."""
    C, M = sees.shape
    p = kept.shape[1]
    against, newest = work[:C], work[C:]
    some_fired = False
    pending = False
    youngest = np.inf
    for m in range(M):
        if fired[m]:
            some_fired = True
            if ages[m] < youngest:
                youngest = ages[m]
            if not settled[m]:
                pending = True
    if not ready or not some_fired:
        return 0, 0
    consistent, ruled, early, pool = flags[0], flags[1], flags[2], flags[3]
    # The order of events: an observer sure to fire on sensor j within its
    # response time fired ages[s] ago, so a fault on j is at most
    # ages[s] + wait old (newest[j]), and an older firing is not j's.
    # Each single-sensor candidate carries its sensor's weights and waits;
    # a wait of 0 is not known and bounds nothing.
    for j in range(p):
        newest[j] = np.inf
    for c in range(C):
        if size[c] == 1:
            for j in range(p):
                if (masks[c] >> j) & 1:
                    for s in range(M):
                        if fired[s] and weight[c, s] >= SURE and \
                                wait[c, s] > 0.0 and \
                                ages[s] + wait[c, s] < newest[j]:
                            newest[j] = ages[s] + wait[c, s]
    some = False
    for c in range(C):
        ruled[c] = False
        early[c] = False
        against[c] = 0.0
        ok = True
        for m in range(M):
            if fired[m]:
                # Some sensor of c that m keeps, faulty by the time m fired.
                seen = False
                if sees[c, m]:
                    for j in range(p):
                        if (masks[c] >> j) & 1 and kept[m, j] > 0.5 and \
                                ages[m] <= newest[j] + 1e-9:
                            seen = True
                if not seen:
                    ok = False
            else:
                against[c] += weight[c, m]
                if weight[c, m] >= SURE:
                    # Every start is at least the latest firing's age, so
                    # the search is needed only for a longer wait.
                    if wait[c, m] <= youngest or _since_needed(
                            c, top[c, m], fired, ages, masks, kept,
                            youngest) >= wait[c, m]:
                        ruled[c] = True
                    else:
                        early[c] = True
        consistent[c] = ok
        some = some or ok
    if not some:
        return 0, 2
    if last != 0:
        keep = False
        for c in range(C):
            if consistent[c] and not ruled[c] and (masks[c] & last) == last:
                keep = True
        if keep:
            for c in range(C):
                consistent[c] = consistent[c] and (masks[c] & last) == last
    # While an observer has just fired, the quiet ones are no evidence
    # yet; afterwards a quiet one that surely fires on a candidate rules
    # it out, once the candidate's observers have had time to react.
    left = False
    for c in range(C):
        pool[c] = consistent[c] and (pending or not ruled[c])
        left = left or pool[c]
    if not left:
        for c in range(C):
            pool[c] = consistent[c]
    big = size.max() + 1
    least = big
    for c in range(C):
        if pool[c] and size[c] < least:
            least = size[c]
    unripe = False
    for c in range(C):
        if pool[c] and size[c] == least and early[c]:
            unripe = True
    if pending or unripe:
        # Named: what every smallest explanation shares, or, while one of
        # them is not yet admitted, what every explanation shares.
        core = full
        for c in range(C):
            if pool[c] and (unripe or size[c] == least):
                core &= masks[c]
        return core, 4
    best = np.inf
    for c in range(C):
        if pool[c] and size[c] == least and against[c] < best:
            best = against[c]
    chosen = 0
    common = full
    for c in range(C):
        if pool[c] and size[c] == least and \
                against[c] < best + max(margin, 1e-9):
            chosen += 1
            common &= masks[c]
    return common, (1 if chosen == 1 else 3)


def response_delays(weight, wait):
    """The distinct positive response times of a bank's candidates
    (`wait`) to the observers that surely fire on them (`weight`; the
    decision reads no other), ascending: the delays after each firing at
    which the replay of `refined_decision` decides again.  Computed once
    per bank.

    Examples
    --------
    >>> from ftc import _kernel
    >>> weight = np.array([[1.0, 0.4], [1.0, 1.0]])
    >>> wait = np.array([[2.0, 5.0], [0.0, 2.0]])
    >>> _kernel.response_delays(weight, wait)
    array([2.])
    """
    wait = np.asarray(wait, dtype=float)
    sure = np.asarray(weight, dtype=float) >= SURE
    return np.ascontiguousarray(np.unique(wait[sure & (wait > 0.0)]))


@_jit
def refined_decision(evidence, age, enabled, hold, settle, refine, size,
                     masks, sees, weight, wait, top, delays, kept, full,
                     margin):
    """(code, status) from the bank's clocks: observer m fired when its
    evidence reached `hold`, `age[m]` seconds ago, and settled `settle`
    seconds later; the bank became ready `enabled - hold` seconds ago.
    With `refine`, the patterns since the alarm are replayed in order,
    each decision refining the last one decided (the clocks hold the
    whole history, so the block needs no memory state); the replay stops
    at every firing, settling and response time after a firing (`delays`,
    `response_delays`): between two such instants the decision's inputs
    are the same, and a pattern decided again gives the same decision."""
    M = evidence.size
    # Nothing fired: no pattern decides anything (bank_decision's first
    # return at every instant), and nothing needs to be replayed.
    some_fired = False
    for m in range(M):
        if evidence[m] >= hold:
            some_fired = True
    if not some_fired:
        return 0, 0
    fired = evidence >= hold
    settled = fired & (age >= settle)
    ready = enabled >= hold
    flags = np.empty((4, size.size), dtype=np.bool_)
    work = np.empty(size.size + kept.shape[1])
    if not refine:
        return _bank_decision(fired, settled, ready, 0, age, size, masks,
                              sees, weight, wait, top, kept, full, margin,
                              flags, work)
    ago = np.empty(M * (delays.size + 2) + 1)
    k = 0
    for m in range(M):
        if fired[m]:
            ago[k] = age[m]
            k += 1
            if age[m] >= settle:
                ago[k] = age[m] - settle
                k += 1
            for j in range(delays.size):
                if age[m] >= delays[j]:
                    ago[k] = age[m] - delays[j]
                    k += 1
    if ready:
        ago[k] = enabled - hold
        k += 1
    if k == 0:
        return 0, 0
    order = np.sort(ago[:k])[::-1]           # oldest first
    tol = 1e-9
    last = 0
    code, status = 0, 0
    prev = np.inf
    f = np.empty(M, dtype=np.bool_)
    s = np.empty(M, dtype=np.bool_)
    ages = np.empty(M)
    seen = -1                                # fired observers counted
    explained = False
    for j in range(k):
        d = order[j]
        if prev - d <= tol:                  # the same instant
            continue
        prev = d
        nf = 0
        pending = False
        for m in range(M):
            f[m] = fired[m] and age[m] >= d - tol
            s[m] = f[m] and age[m] - settle >= d - tol
            ages[m] = age[m] - d + tol
            if f[m]:
                nf += 1
            pending = pending or (f[m] and not s[m])
        # Only a set decided (status 1, or 3 with sensors named: the bank
        # ready, some observer fired, all fired ones settled, some
        # candidate explaining them) is refined later: a pattern that
        # cannot give one is decided only at the present instant.
        if prev - order[k - 1] > tol:
            if nf == 0 or pending or not enabled - hold >= d - tol:
                continue
            if nf != seen:
                # The fired set only grows along the replay: whether a
                # candidate explains it changes only when it does.
                seen = nf
                explained = False
                for c in range(size.size):
                    ok = True
                    for m in range(M):
                        if f[m] and not sees[c, m]:
                            ok = False
                    explained = explained or ok
            if not explained:
                continue
        code, status = _bank_decision(f, s, enabled - hold >= d - tol, last,
                                      ages, size, masks, sees, weight, wait,
                                      top, kept, full, margin, flags,
                                      work)
        # The sensors an ambiguous decision names are in every candidate
        # left, and those a confirming one names in every explanation not
        # ruled out: they are refined like a decided set's (D24).
        if status == 1 or (status >= 3 and code != 0):
            last = code
    return code, status


@_jit
def plausibility(xfw, limit):
    """The weight of a decided set's compensation, one per time (column
    of `xfw`, the set's estimates: its state estimate, then its fault
    estimates per sensor): 1 while every estimate is within its `limit`,
    fading linearly to 0 at twice it, where the estimator puts the plant
    where it cannot be and compensating its estimates could only harm.
    Continuous, so the loop gets no switch; `limit` inf leaves an entry
    unchecked.

    Examples
    --------
    >>> from ftc import _kernel
    >>> xfw = np.array([[0.5, 1.5, 3.0], [0.0, 0.0, 0.0]])
    >>> _kernel.plausibility(xfw, np.array([1.0, np.inf]))
    array([1. , 0.5, 0. ])
    """
    p, nt = xfw.shape
    g = np.ones(nt)
    for t in range(nt):
        r = 0.0
        for j in range(p):
            v = abs(xfw[j, t]) / limit[j]
            if v > r or v != v:         # NaN: no estimate to trust
                r = np.inf if v != v else v
        g[t] = min(1.0, max(0.0, 2.0 - r))
    return g


@_jit
def _with_one(v):
    out = np.empty(v.size + 1)
    out[:-1] = v
    out[-1] = 1.0
    return out


@_jit
def step(t, bus, x, xn, ints, floats,
         dPhi, dGam, dpairs, din, dout, dNx, dNc, dtab, dgrid, dHu, dJc, dJ, dev,
         iPhi, iGam, ipairs, iin, iout, iNx, iNc, itab, igrid, iR, iHu, ikept, iJ,
         iJinv, iev, ien, icsize, icmask, icsees, icweight, icwait, ictop,
         icdelays,
         ePhi, eGam, epairs, ein, eout, etab, egrid, eCx, eCw, eC0, ecols,
         eslot, eV,
         egate, esel, elimit,
         pPhi, pGam, ppairs, pin, pout, ptab, pgrid, pCx, pCw, pC0, pcols,
         pslot, pV,
         pgate, psel, plimit,
         cPhi, cGam, cc, cL, cqab, cqv, cpairs, cin, cout, ctab, cgrid):
    """One sample: outputs into bus, the next state into xn."""
    Ts, switch = floats[0], floats[1]
    son = 1 if t >= switch else 0
    # Values the updates reuse (defined on every path for the compiler).
    hd = np.zeros(1)
    cd = np.zeros(1)
    alarm = 0.0
    nevd = 0
    kd = 0
    hi = np.zeros((1, 1))
    ci = np.zeros((1, 1))
    vali = np.zeros((1, 1))
    # -- detector outputs
    if ints[0]:
        n, nu, off = ints[3], ints[4], ints[2]
        p = dHu.shape[1]
        z = x[off:off + n].copy()
        y = bus[din[nu:nu + p]]
        xhat = z + mv(dHu, y)
        j = int(dgrid[2])
        hd = grades(dtab, dgrid, y[j] if ints[1] else xhat[j])
        e = output_map(dNx, dNc, hd, xhat) - y
        r = np.sqrt(np.sum(e * e))
        if dJc.size:
            cd = np.abs(e)
        else:
            cd = np.array([r])
        kd = int(dev[0])
        nevd = 0 if kd == 0 else cd.size
        val = evaluate(kd, x[off + n:off + n + nevd], cd)
        ratio = np.max(val / dJc) if dJc.size else val[0]
        Jt = dJ[0] + dJ[1] * np.exp(-dJ[2] * t / 2.0)
        alarm = 1.0 if ratio > Jt else 0.0
        bus[dout[0]] = r
        bus[dout[1]] = ratio
        bus[dout[2]] = Jt
        bus[dout[3]] = alarm
        bus[dout[4]] = 1.0 if x[off + n + nevd] > 0.0 else 0.0
        for k in range(n):
            bus[dout[5 + k]] = xhat[k]
    # -- isolation outputs and decision
    if ints[5]:
        n, nu, off = ints[8], ints[9], ints[7]
        M, p = ikept.shape
        Q = iJ.shape[1]
        y = bus[iin[nu:nu + p]]
        hi = np.empty((M, itab.shape[1]))
        ci = np.empty((M, Q))
        iso_components(x, off, n, y, iR, iHu, itab, igrid, iNx, iNc, ikept,
                       ints[6] != 0, ints[10] != 0, hi, ci)
        kind = int(iev[0])
        nev = 0 if kind == 0 else M * Q
        base = off + M * n + nev
        # Columns from qm on are the mean test's (signed low-pass).
        qm = p if Q == 2 * p else Q
        vali = np.empty((M, Q))
        for m in range(M):
            best = -np.inf
            for q in range(Q):
                v = ci[m, q]
                if q >= qm:
                    v = abs(x[off + M * n + m * Q + q])
                elif kind == 1:
                    v = x[off + M * n + m * Q + q]
                elif kind == 2:
                    v = np.sqrt(max(x[off + M * n + m * Q + q], 0.0))
                vali[m, q] = v
                if v * iJinv[m, q] > best:
                    best = v * iJinv[m, q]
            bus[iout[m]] = best
            bus[iout[M + m]] = 1.0 if x[base + m] >= iev[2] else 0.0
        code, status = refined_decision(
            x[base:base + M], x[base + M:base + 2 * M], x[base + 2 * M],
            iev[2], iev[3], iev[5] > 0.5, icsize, icmask, icsees, icweight,
            icwait, ictop, icdelays, ikept, (1 << p) - 1, iev[4])
        bus[iout[2 * M]] = code
        bus[iout[2 * M + 1]] = status
    # -- estimator and PI observer outputs (per decided set)
    if ints[11]:
        _estimator_out(ints[12], bus, x, ePhi, ein, eout, eCx, eCw, eC0,
                       ecols, eslot, esel, eV, elimit)
    if ints[16]:
        _estimator_out(ints[17], bus, x, pPhi, pin, pout, pCx, pCw, pC0,
                       pcols, pslot, psel, pV, plimit)
    # -- controller output
    off = ints[20]
    pc = ints[22]
    nxc = cPhi.shape[3]
    wc = bus[cin]
    zc = np.empty(nxc + wc.size)
    zc[:nxc] = x[off:off + nxc]
    zc[nxc:] = wc
    yc = wc[:pc].copy()
    if ints[21]:
        yc -= wc[2 * pc:3 * pc]
    hc = grades(ctab, cgrid, yc[int(cgrid[2])])
    wts = pair_weights(hc, cpairs)
    sc = min(son, cc.shape[0] - 1)
    u = quad_form(cc[sc], cL[sc], cqab, cqv[sc], wts, zc)
    for k in range(u.size):
        bus[cout[k]] = u[k]
    # -- updates (the control is known now)
    if ints[0]:
        n, nu, off = ints[3], ints[4], ints[2]
        w = _with_one(bus[din])
        s = min(son, dPhi.shape[1] - 1)
        blend_into(dPhi, dGam, 0, s, pair_weights(hd, dpairs), x, off, w,
                   xn)
        if nevd:
            a = dev[1]
            xn[off + n:off + n + nevd] = a * x[off + n:off + n + nevd] + \
                (1.0 - a) * target(kd, cd)
        xn[off + n + nevd] = x[off + n + nevd] + Ts * alarm
    if ints[5]:
        n, nu, off = ints[8], ints[9], ints[7]
        M, p = ikept.shape
        Q = iJ.shape[1]
        w = _with_one(bus[iin])
        s = min(son, iPhi.shape[1] - 1)
        kind = int(iev[0])
        nev = 0 if kind == 0 else M * Q
        base = off + M * n + nev
        qm = p if Q == 2 * p else Q
        on = ien[0] < 0 or bus[ien[0]] > 0.5
        for m in range(M):
            blend_into(iPhi, iGam, m, s, pair_weights(hi[m], ipairs), x,
                       off + m * n, w, xn)
            if nev:
                for q in range(Q):
                    fq = off + M * n + m * Q + q
                    c = ci[m, q] if kind == 1 or q >= qm else \
                        ci[m, q] * ci[m, q]
                    xn[fq] = iev[1] * x[fq] + (1.0 - iev[1]) * c
            above = False
            if on:
                for q in range(Q):
                    if vali[m, q] > iJ[m, q]:
                        above = True
            xn[base + m] = x[base + m] + (Ts if above else 0.0)
            xn[base + M + m] = x[base + M + m] + (
                Ts if x[base + m] >= iev[2] else 0.0)
        xn[base + 2 * M] = x[base + 2 * M] + (Ts if on else 0.0)
    if ints[11]:
        _estimator_upd(ints[12], ints[13], ints[14], son, bus, x, xn, ePhi,
                       eGam, epairs, ein, etab, egrid, eV, egate, esel)
    if ints[16]:
        _estimator_upd(ints[17], ints[18], ints[19], son, bus, x, xn, pPhi,
                       pGam, ppairs, pin, ptab, pgrid, pV, pgate, psel)
    off = ints[20]
    xn[off:off + nxc] = mv(cPhi[0, 0, 0], x[off:off + nxc]) + \
        mv(cGam[0, 0, 0], _with_one(wc))


@_jit
def _estimator_out(off, bus, x, Phi, ind, outd, Cx, Cw, C0, cols, slot,
                   sel, V, limit):
    code = 0
    if sel[0] >= 0:
        code = int(np.floor(bus[sel[0]] + 0.5))
    if code < 0 or code >= slot.size:
        vals = np.zeros(outd.size)
    else:
        k = slot[code]
        # Each map reads one design's states (its columns).
        vals = mv_cols(Cx[k], x, off, cols[k, 0], cols[k, 1]) + \
            mv(Cw[k], bus[ind]) + C0[k]
        # [xhat (n); x_fw (p); dhat]: the estimates the controller
        # compensates fade where an estimate is implausible (`limit`
        # covers the first n + p, or all three in newer gains).
        n = V.shape[1]
        g = plausibility(vals[:limit.size].copy().reshape(limit.size, 1),
                         limit)[0]
        if g < 1.0:
            vals[n:] *= g
    for k in range(outd.size):
        bus[outd[k]] = vals[k]


@_jit
def _estimator_upd(off, measured, nlive, son, bus, x, xn, Phi, Gam, pairs,
                   ind, tab, grid, V, gate, sel):
    K, ns = Phi.shape[0], Phi.shape[3]
    p = V.shape[2]
    nu = ind.size - p - (1 if sel[0] >= 0 else 0) - \
        (1 if gate[0] >= 0 else 0)
    w = _with_one(bus[ind])
    y = bus[ind[nu:nu + p]]
    # Modes are (structure, gate) pairs, the gate's fastest.
    live = 0
    if nlive == 2 and bus[gate[0]] > 0.5:
        live = 1
    mode = min(son, Phi.shape[1] // nlive - 1) * nlive + live
    j = int(grid[2])
    wts = pair_weights(grades(tab, grid, y[j]), pairs)
    for k in range(K):
        if not measured:
            wts = pair_weights(grades(tab, grid, x[off + k * ns + j] +
                                      np.sum(V[k, j] * y)), pairs)
        blend_into(Phi, Gam, k, mode, wts, x, off + k * ns, w, xn)


@_jit
def plant_rhs(M, As, Bs, as_, D, tab, grid, x, u, d, s):
    h = grades(tab, grid, x[int(grid[2])])
    z = np.empty(x.size + u.size + 1)
    z[:x.size] = x
    z[x.size:x.size + u.size] = u
    z[-1] = 1.0
    dx = np.zeros(x.size)
    for i in range(h.size):
        if h[i] != 0.0:
            dx += h[i] * (mv(M[i], z))
    if s:
        dx += mv(As, x) + mv(Bs, u) + as_
    if d.size:
        dx += mv(D, d)
    return dx


def _rhs_into(M, As, Bs, as_, D, tab, grid, x, u, d, s, z, h, dx):
    # plant_rhs into dx, element by element in its order of operations
    # (z and h are scratch).
    n, m, G = x.size, u.size, tab.shape[0]
    v = (x[int(grid[2])] - grid[0]) / grid[1]
    if not v > 0.0:
        for c in range(h.size):
            h[c] = tab[0, c]
    elif v >= G - 1:
        for c in range(h.size):
            h[c] = tab[G - 1, c]
    else:
        i = int(v)
        f = v - i
        for c in range(h.size):
            h[c] = (1.0 - f) * tab[i, c] + f * tab[i + 1, c]
    for a in range(n):
        z[a] = x[a]
    for a in range(m):
        z[n + a] = u[a]
    z[n + m] = 1.0
    for r in range(n):
        dx[r] = 0.0
    for i in range(h.size):
        if h[i] != 0.0:
            for r in range(n):
                acc = 0.0
                for j in range(z.size):
                    acc += M[i, r, j] * z[j]
                dx[r] += h[i] * acc
    if s:
        for r in range(n):
            a1 = 0.0
            for j in range(n):
                a1 += As[r, j] * x[j]
            a2 = 0.0
            for j in range(m):
                a2 += Bs[r, j] * u[j]
            dx[r] += (a1 + a2) + as_[r]
    if d.size:
        for r in range(n):
            acc = 0.0
            for j in range(d.size):
                acc += D[r, j] * d[j]
            dx[r] += acc


def _rk4_loops(M, As, Bs, as_, D, tab, grid, xp, u, d1, d2, d3, s1, s2, s3,
               Ts, wk, z, h):
    # The operations of _rk4_numpy element by element, in preallocated
    # rows of wk: the same numbers without some sixty small arrays a step.
    k1, k2, k3, k4, xs = wk[0], wk[1], wk[2], wk[3], wk[4]
    n, h2 = xp.size, 0.5 * Ts
    _rhs_into(M, As, Bs, as_, D, tab, grid, xp, u, d1, s1, z, h, k1)
    for r in range(n):
        xs[r] = xp[r] + h2 * k1[r]
    _rhs_into(M, As, Bs, as_, D, tab, grid, xs, u, d2, s2, z, h, k2)
    for r in range(n):
        xs[r] = xp[r] + h2 * k2[r]
    _rhs_into(M, As, Bs, as_, D, tab, grid, xs, u, d2, s2, z, h, k3)
    for r in range(n):
        xs[r] = xp[r] + Ts * k3[r]
    _rhs_into(M, As, Bs, as_, D, tab, grid, xs, u, d3, s3, z, h, k4)
    c = Ts / 6.0
    for r in range(n):
        xp[r] = xp[r] + c * (k1[r] + 2.0 * k2[r] + 2.0 * k3[r] + k4[r])


def _rk4_numpy(M, As, Bs, as_, D, tab, grid, xp, u, d1, d2, d3, s1, s2, s3,
               Ts, wk, z, h):
    k1 = plant_rhs(M, As, Bs, as_, D, tab, grid, xp, u, d1, s1)
    k2 = plant_rhs(M, As, Bs, as_, D, tab, grid, xp + 0.5 * Ts * k1, u, d2,
                   s2)
    k3 = plant_rhs(M, As, Bs, as_, D, tab, grid, xp + 0.5 * Ts * k2, u, d2,
                   s2)
    k4 = plant_rhs(M, As, Bs, as_, D, tab, grid, xp + Ts * k3, u, d3, s3)
    xp[:] = xp + (Ts / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


if COMPILED:
    _rhs_into = _jit(_rhs_into)
#: One RK4 step of the plant, xp in place.
rk4_step = _jit(_rk4_loops) if COMPILED else _rk4_numpy


@_jit
def run(K, t0, rec, xs, xp, bus, outs, srec, prec,
        pM, pNx, pNc, ptab, pgrid, pAs, pBs, pas, pD, pu, pdsrc, py,
        pswitch, gain, off, Fw, W, sy, src_idx, src, *stack):
    """Steps 0..K of the sampled-data loop (plant by RK4 between
    samples)."""
    Ts = stack[1][0]
    xn = np.empty_like(xs)
    wk = np.empty((5, xp.size))
    zk = np.empty(pM.shape[2])
    hk = np.empty(ptab.shape[1])
    for k in range(K + 1):
        t = t0 + k * Ts
        hp = grades(ptab, pgrid, xp[int(pgrid[2])])
        y = output_map(pNx, pNc, hp, xp)
        for j in range(py.size):
            bus[py[j]] = y[j]
        ym = gain[k] * y + off[k] + mv(Fw, W[k])
        for j in range(sy.size):
            bus[sy[j]] = ym[j]
        for j in range(src_idx.size):
            bus[src_idx[j]] = src[2 * k, j]
        step(t, bus, xs, xn, *stack)
        if rec[k] >= 0:
            outs[:, rec[k]] = bus
            srec[:, rec[k]] = xs
            prec[:, rec[k]] = xp
        if k == K:
            break
        u = bus[pu]
        d1 = np.empty(pdsrc.size)
        d2 = np.empty(pdsrc.size)
        d3 = np.empty(pdsrc.size)
        for j in range(pdsrc.size):
            d1[j] = src[2 * k, pdsrc[j]]
            d2[j] = src[2 * k + 1, pdsrc[j]]
            d3[j] = src[2 * k + 2, pdsrc[j]]
        s1 = t >= pswitch
        s2 = t + 0.5 * Ts >= pswitch
        s3 = t + Ts >= pswitch
        rk4_step(pM, pAs, pBs, pas, pD, ptab, pgrid, xp, u, d1, d2, d3, s1,
                 s2, s3, Ts, wk, zk, hk)
        xs[:] = xn


@_jit
def run_stack(t0, inputs, in_idx, out_idx, outs, xs, bus, *stack):
    """The stack alone over rows of inputs (measurements, references),
    the bus entries out_idx of each step into the rows of outs."""
    Ts = stack[1][0]
    xn = np.empty_like(xs)
    for k in range(inputs.shape[0]):
        for j in range(in_idx.size):
            bus[in_idx[j]] = inputs[k, j]
        step(t0 + k * Ts, bus, xs, xn, *stack)
        for j in range(out_idx.size):
            outs[k, j] = bus[out_idx[j]]
        xs[:] = xn



# -- the arguments, and a step without the toolbox ---------------------------------------

_F, _I = np.float64, np.int64
#: The arrays of each block, in the kernel's argument order.
SPEC = {
    'det': [('Phi', 5, _F), ('Gam', 5, _F), ('pairs', 2, _I),
            ('in_idx', 1, _I), ('out_idx', 1, _I), ('Nx', 3, _F),
            ('Nc', 2, _F), ('table', 2, _F), ('grid', 1, _F), ('Hu', 2, _F),
            ('Jc', 1, _F), ('J', 1, _F), ('ev', 1, _F)],
    'iso': [('Phi', 5, _F), ('Gam', 5, _F), ('pairs', 2, _I),
            ('in_idx', 1, _I), ('out_idx', 1, _I), ('Nx', 3, _F),
            ('Nc', 2, _F), ('table', 2, _F), ('grid', 1, _F), ('R', 3, _F),
            ('Hu', 3, _F), ('kept', 2, _F), ('J', 2, _F), ('Jinv', 2, _F),
            ('ev', 1, _F), ('enable_idx', 1, _I), ('csize', 1, _I),
            ('cmask', 1, _I), ('csees', 2, _I), ('cweight', 2, _F),
            ('cwait', 2, _F), ('ctop', 2, _I), ('cdelays', 1, _F)],
    'est': [('Phi', 5, _F), ('Gam', 5, _F), ('pairs', 2, _I),
            ('in_idx', 1, _I), ('out_idx', 1, _I), ('table', 2, _F),
            ('grid', 1, _F), ('Cx', 3, _F), ('Cw', 3, _F), ('C0', 2, _F),
            ('cols', 2, _I), ('slot', 1, _I), ('V', 3, _F), ('gate_idx', 1, _I),
            ('sel_idx', 1, _I), ('limit', 1, _F)],
    'ctl': [('Phi', 5, _F), ('Gam', 5, _F), ('c', 3, _F), ('L', 4, _F),
            ('qab', 2, _I), ('qv', 4, _F), ('opairs', 2, _I),
            ('in_idx', 1, _I), ('out_idx', 1, _I), ('table', 2, _F),
            ('grid', 1, _F)],
}
SPEC['pio'] = SPEC['est']
#: The integer options, in the order of ``ints``.
INTS = ['det_on', 'det_measured', 'det_off', 'det_n', 'det_nu', 'iso_on',
         'iso_measured', 'iso_off', 'iso_n', 'iso_nu', 'iso_perch', 'est_on',
         'est_off', 'est_measured', 'est_nlive', 'unused', 'pio_on',
         'pio_off', 'pio_measured', 'pio_nlive', 'ctl_off', 'ctl_ftc',
         'ctl_p']


def pack(arrays, meta):
    """The kernel's positional arguments; absent blocks get empty arrays
    of the same types, so that one compiled kernel serves every stack."""
    if 'iso.cwait' in arrays and 'iso.cdelays' not in arrays:
        # Gains saved before the bank's response delays were exported.
        arrays = dict(arrays)
        arrays['iso.cdelays'] = response_delays(arrays['iso.cweight'],
                                                arrays['iso.cwait'])
    for pre in ('est', 'pio'):
        lim, V = arrays.get(f"{pre}.limit"), arrays.get(f"{pre}.V")
        if lim is not None and V is not None and lim.size == V.shape[2]:
            # Gains saved when only the fault estimates were checked: the
            # states go unchecked.
            arrays = dict(arrays)
            arrays[f"{pre}.limit"] = np.concatenate(
                [np.full(V.shape[1], np.inf), lim])
    args = []
    for pre in ('det', 'iso', 'est', 'pio', 'ctl'):
        for key, ndim, dt in SPEC[pre]:
            val = arrays.get(f"{pre}.{key}")
            args.append(np.ascontiguousarray(val, dtype=dt) if val is not None
                        else np.zeros((0,) * ndim, dtype=dt))
    ints = np.array([int(meta['ints'].get(k, 0)) for k in INTS],
                    dtype=np.int64)
    st = meta.get('switch_time')
    floats = np.array([meta['sample_time'], np.inf if st is None else st])
    return dict(ints=ints, floats=floats, arrays=args)


def step_once(P, in_idx, u_idx, diag_idx, nbus, x, ins, t):
    """One sample from packed arrays: (next state, control, diagnosis)."""
    bus = np.zeros(nbus)
    bus[in_idx] = ins
    xn = np.empty_like(x)
    step(float(t), bus, x, xn, P['ints'], P['floats'], *P['arrays'])
    return xn, bus[u_idx].copy(), bus[diag_idx].copy()


class Gains:
    """Exported gains (``<stem>.npz``, ``<stem>.json``) and their step,
    with numpy (and numba) only: this file needs nothing else of the
    toolbox, so it can be loaded by path on a target.

    Parameters
    ----------
    stem : str or pathlib.Path
        The files' path without suffix.
    """

    def __init__(self, stem):
        import json
        stem = str(stem)
        for suffix in ('.npz', '.json'):
            if stem.endswith(suffix):
                stem = stem[:-len(suffix)]
        with open(stem + '.json', encoding='utf-8') as fh:
            self.meta = json.load(fh)
        with np.load(stem + '.npz') as data:
            self.arrays = {k: data[k] for k in data.files}
        self.pack = pack(self.arrays, self.meta)
        self.state_labels = self.meta['state_labels']
        self.input_labels = self.meta['input_labels']
        self.control_labels = self.meta['control_labels']
        self.diagnosis_labels = self.meta['diagnosis_labels']

    def step(self, state, y_measured, t, reference=()):
        """(state, y_measured, t) -> (state, u, diagnosis); `reference`
        holds the controller's references."""
        a = self.arrays
        ins = np.concatenate([np.asarray(y_measured, float).reshape(-1),
                              np.asarray(reference, float).reshape(-1)])
        if ins.size != len(self.input_labels):
            raise ValueError(f"'y_measured' and 'reference' must give the "
                             f"{len(self.input_labels)} inputs "
                             f"{self.input_labels}")
        return step_once(self.pack, a['stack.input_idx'],
                         a['stack.control_idx'], a['stack.diagnosis_idx'],
                         len(self.meta['bus_labels']),
                         np.array(state, dtype=float).reshape(-1), ins, t)
