"""The FDI/FTC stack in discrete time at a sample time Ts.

`sample_stack` turns the diagnosis and control blocks of an assembled
loop (`ftc.create_ftc_loop`: detector, isolation bank, augmented and PI
observers, nominal or FTC controller) into one `SampledStack`: arrays
only, whose `SampledStack.step` maps ``(state, y_measured, t)`` to
``(state, u, diagnosis)`` without python-control or PICOS, and which
`SampledStack.save` writes to ``.npz`` plus a JSON description of its
shapes and signal names (`load_stack` reads it back).

**One law.**  The update laws are not written again here: each block's own
state update (its ``updfcn``) is evaluated with the grades and the
variable structure pinned, and, since for fixed grades every observer and
controller update is affine in its state and inputs, those evaluations
give its matrices.  The laws are quadratic in the grades (``sum_i h_i H_i
(sum_j h_j C_j x - y)``), so they are read at every rule and every pair of
rules: ``dx = sum_{i<=j} w_ij (A_ij x + B_ij w)`` with ``w_ii = h_i^2``,
``w_ij = 2 h_i h_j`` (the usual double sum of fuzzy observers).  The
matrices are checked against the block's update at a random point and
grades.  The controller's output law is read the same way (it is quadratic
in its inputs: the gain of eq. 92 multiplies the disturbance estimate by
the error), the estimators' outputs per decided set.  What is left to this
module is what the blocks compute in their output functions: residuals
from the fuzzy model's output map, their evaluation, the threshold tests,
the evidence clocks, and the decision, which is the block's own law
(`ftc.structure_decision`, written once in ``ftc._kernel``).  Besides the
laws, a block gives what it declares for the sampled form (its model and
``sampled`` entries, `ftc.protocol`).

**Discretisation** (departure D33, docs/departures.md).  Per rule pair and
per mode (structure off/on, standby/live), exact zero-order hold of the
affine law: ``x+ = Phi_ij x + Gamma_ij w`` with ``[Phi Gamma] =
expm([[A B], [0 0]] Ts)``, blended with the grades at the sample; inputs,
grades and the structure's activation are held over the sample.  The
evaluation filters are exact for the held residual; the alarm and
evidence clocks add Ts per sample in alarm.  The bank's candidate sets
(which observers see each, how surely each would fire on it) are arrays
of the stack, and the step decides from them and the clocks as the block
does.  The grades are read from a
table over the premise variable, linearly interpolated (its largest error
is `SampledStack.grade_error`).  An exact hold keeps each observer's own
stability (a pair's ``Phi_ij`` has a spectral radius below 1 exactly when
its continuous law is stable; a law unstable at a rule is inherited and
warned, `UnstableRuleWarning`); what a too-large Ts breaks is the loop,
the plant running a sample on a held control, so `sample_stack` refuses a
Ts at which the sampled loop of the controller with its design model is
unstable at a rule, naming the rule and the spectral radius.
Thresholds meant for an exact continuous copy of the plant are floored
for the sampling by `ftc.calibrate_thresholds`.

`create_sampled_iosystem` gives the stack as a python-control system with
``dt = Ts``; `ftc.fixedstep` runs the sampled-data loop with it.
"""

import json
import math
import warnings
from pathlib import Path

import control as ct
import numpy as np
from scipy.linalg import expm

import fuzzyt2

from . import _kernel
from .isolation import candidate_sets
from .protocol import block_info

__all__ = ['sample_stack', 'SampledStack', 'load_stack',
           'create_sampled_iosystem', 'grade_table', 'SampleTimeError',
           'UnstableRuleWarning', 'HAVE_NUMBA']

#: Whether the kernel is compiled (numba installed, ``FTC_NO_NUMBA`` unset).
HAVE_NUMBA = _kernel.COMPILED

_ROLES = ('detector', 'isolation', 'estimator', 'pi_observer', 'controller')
_EVAL = {'raw': 0, 'lowpass': 1, 'rms': 2}


class SampleTimeError(ValueError):
    """A sample time at which a discretised observer is not stable."""


class UnstableRuleWarning(UserWarning):
    """A rule (pair) at which a block's own continuous law is unstable:
    its sampled form inherits it."""


# -- grades -------------------------------------------------------------------

def _premise_index(model):
    """The one state every rule's premise reads, or an error."""
    idx = set()
    for rule, premise in zip(model.rules, model.premises):
        if len(premise) != 1 or not isinstance(premise[0][0], int):
            raise NotImplementedError(
                f"sampled stack: rule {rule.name!r} of {model.name!r} has a "
                f"premise that is not one state variable; the grade table "
                f"needs every rule to read the same state")
        idx.add(premise[0][0])
    if len(idx) != 1:
        raise NotImplementedError(
            f"sampled stack: the rules of {model.name!r} read the states "
            f"{sorted(idx)}; the grade table needs one premise state")
    return idx.pop()


def grade_table(model, tol=1e-6, max_points=1 << 20):
    """Grades of a model tabulated over its premise variable.

    Parameters
    ----------
    model : IT2TSSystem
        Every rule's premise reads the same state.
    tol : float, optional
        Largest error of linear interpolation between the points
        (checked at the midpoints).
    max_points : int, optional
        Refuse a table longer than this.

    Returns
    -------
    dict
        ``index`` (the premise state), ``z0``, ``dz``, ``table`` (G, r)
        and ``error`` (the largest midpoint error).  Outside the grid the
        grades are held at the end values (the range is widened until the
        grades are flat there).

    Examples
    --------
    >>> tab = ftc.grade_table(fuzzyt2.examples.paper_two_rule_system())
    >>> tab['index'], tab['table'].shape[1], bool(tab['error'] < 1e-6)
    (1, 2, True)
    """
    if not isinstance(model, fuzzyt2.IT2TSSystem):
        raise TypeError("'model' must be an IT2TSSystem")
    j, n = _premise_index(model), model.nstates

    def h(z):
        X = np.zeros((z.size, n))
        X[:, j] = z
        return np.asarray(model.grades(X), dtype=float).reshape(z.size, -1)
    half = 1.0
    while half < 1e8:
        ends = np.array([-half, half, -2 * half, 2 * half])
        v = h(ends)
        if np.max(np.abs(v[:2] - v[2:])) < tol * 1e-3:
            break
        half *= 2
    else:
        raise NotImplementedError(f"sampled stack: the grades of "
                                  f"{model.name!r} never become flat")
    G = 1025
    while True:
        z = np.linspace(-half, half, G)
        H = h(z)
        mid = h(0.5 * (z[:-1] + z[1:]))
        err = float(np.max(np.abs(mid - 0.5 * (H[:-1] + H[1:]))))
        if err <= tol or G >= max_points:
            break
        G = 2 * G - 1
    if err > tol:
        raise ValueError(f"'tol': grades of {model.name!r} need more than "
                         f"{max_points} table points for {tol:g}")
    return dict(index=j, z0=float(z[0]), dz=float(z[1] - z[0]), table=H,
                error=err)


# -- reading a block's law ------------------------------------------------------

class _Pinned:
    """Within the block, the model's grades are `h` (for every copy the
    block evaluates at once) and its structure's activation is `s`."""

    def __init__(self, model):
        self.model, self.h, self.s = model, None, 0.0

    def __enter__(self):
        m = self.model
        m.grades = lambda x, t=0: np.broadcast_to(
            self.h, np.shape(x)[:-1] + self.h.shape).copy()
        m.activation = lambda t, u, params: self.s
        return self

    def __exit__(self, *exc):
        del self.model.grades, self.model.activation


class _Clock:
    """Distinct times for every probe, so the blocks' memos (keyed on the
    time and the arguments) never return a result of other grades."""

    def __init__(self):
        self.t = 0.0

    def __call__(self):
        self.t += 1.0
        return self.t


def _pairs(r):
    return [(i, j) for i in range(r) for j in range(i, r)]


def _pair_weights(h, pairs):
    return np.array([h[i] * h[i] if i == j else 2.0 * h[i] * h[j]
                     for i, j in pairs])


def _affine(fn, nx, nw):
    """[A | B | c] of an affine fn(x, w), from nx + nw + 1 evaluations."""
    base = np.asarray(fn(np.zeros(nx), np.zeros(nw)), dtype=float)
    cols = []
    for k in range(nx + nw):
        z = np.zeros(nx + nw)
        z[k] = 1.0
        cols.append(np.asarray(fn(z[:nx], z[nx:]), dtype=float) - base)
    return np.column_stack(cols + [base])


def _per_pair(read, r, pairs):
    """A law quadratic in the grades, read at vertices and midpoints."""
    vert = []
    for i in range(r):
        h = np.zeros(r)
        h[i] = 1.0
        vert.append(read(h))
    out = []
    for i, j in pairs:
        if i == j:
            out.append(vert[i])
        else:
            h = np.zeros(r)
            h[i] = h[j] = 0.5
            out.append(2.0 * read(h) - 0.5 * (vert[i] + vert[j]))
    return np.stack(out)


def _switch_time(model, params):
    st = model.structure
    if st is None:
        return None
    if st.signal is not None:
        raise NotImplementedError(
            f"sampled stack: the structure of {model.name!r} is scheduled "
            f"by the signal {st.signal!r}; only a switch time is supported")
    val = (params or {}).get('switch_time', model.params.get(
        'switch_time', st.switch_time))
    return float(val)


def _update_law(blk, model, na, modes, mode_inputs, clock, rng):
    """Per mode and rule pair, the block's update of its first `na` states
    as [A | B | c] on (states, inputs); checked at a random point."""
    r = model.nrules
    pairs = _pairs(r)
    nw = blk.ninputs
    params = dict(blk._current_params)
    rest = blk.nstates - na
    out = []
    with _Pinned(model) as pin:
        for mode in modes:
            pin.s = mode[0]

            def fn(x, w, mode=mode):
                w = w.copy()
                for k, val in zip(mode_inputs, mode[1:]):
                    w[k] = val
                return blk.updfcn(clock(), np.concatenate(
                    [x, np.zeros(rest)]), w, params)[:na]

            def read(h, fn=fn):
                pin.h = h
                return _affine(fn, na, nw)
            L = _per_pair(read, r, pairs)
            for k in mode_inputs:          # mode inputs act through modes
                L[:, :, na + k] = 0.0
            # The check: a random point, random grades.
            h = rng.dirichlet(np.ones(r))
            pin.h = h
            x, w = rng.normal(size=na), rng.normal(size=nw)
            want = fn(x, w)
            got = np.einsum('p,pab,b->a', _pair_weights(h, pairs), L,
                            np.concatenate([x, w, [1.0]]))
            if not np.allclose(got, want, rtol=1e-7, atol=1e-9 * (
                    1 + np.abs(want).max())):
                raise NotImplementedError(
                    f"sampled stack: the update of block {blk.name!r} is "
                    f"not affine in its state and inputs for fixed grades "
                    f"(largest mismatch {np.abs(got - want).max():.3g})")
            out.append(L)
    return np.stack(out), pairs                # (S, P, na, na + nw + 1)


def _blocks(L, sizes, name, labels):
    """Split a law into independent sub-blocks of the given sizes."""
    na = L.shape[2]
    A, B = L[..., :na], L[..., na:]
    starts = np.cumsum([0] + list(sizes))
    mask = np.zeros((na, na), dtype=bool)
    for a, b in zip(starts[:-1], starts[1:]):
        mask[a:b, a:b] = True
    off = np.abs(A[..., ~mask]).max() if (~mask).any() else 0.0
    if off > 1e-12 * (1 + np.abs(A).max()):
        raise NotImplementedError(f"sampled stack: the observers of block "
                                  f"{name!r} are coupled")
    ns = max(sizes)
    S, P = L.shape[:2]
    Ab = np.zeros((len(sizes), S, P, ns, ns))
    Bb = np.zeros((len(sizes), S, P, ns, B.shape[-1]))
    for k, (a, b) in enumerate(zip(starts[:-1], starts[1:])):
        Ab[k, :, :, :b - a, :b - a] = A[:, :, a:b, a:b]
        Bb[k, :, :, :b - a] = B[:, :, a:b]
    return Ab, Bb


def _zoh(A, B, Ts):
    ns, nw = A.shape[0], B.shape[1]
    big = np.zeros((ns + nw, ns + nw))
    big[:ns, :ns], big[:ns, ns:] = A, B
    E = expm(big * Ts)
    return E[:ns, :ns], E[:ns, ns:]


def _linear_in_grades(Ab, Bb, pairs):
    """When the cross terms are the mean of the rules' (a law linear in
    the grades), the rule terms alone: A_i with weight h_i."""
    diag = [k for k, (i, j) in enumerate(pairs) if i == j]
    for k, (i, j) in enumerate(pairs):
        if i == j:
            continue
        for X in (Ab, Bb):
            mean = 0.5 * (X[:, :, diag[i]] + X[:, :, diag[j]])
            if not np.allclose(X[:, :, k], mean, rtol=1e-10,
                               atol=1e-12 * (1 + np.abs(X).max())):
                return Ab, Bb, pairs
    return Ab[:, :, diag], Bb[:, :, diag], [(i, -1) for i in range(
        len(diag))]


def _discretise(Ab, Bb, Ts, name, subnames, rules, pairs, modenames,
                check=True):
    # All pairs, modes and observers in one call (expm takes stacks).
    ns, nw = Ab.shape[-1], Bb.shape[-1]
    big = np.zeros(Ab.shape[:3] + (ns + nw, ns + nw))
    big[..., :ns, :ns], big[..., :ns, ns:] = Ab, Bb
    E = expm(big * Ts)
    Phi = np.ascontiguousarray(E[..., :ns, :ns])
    Gam = np.ascontiguousarray(E[..., :ns, ns:])
    worst = (0.0, None)
    for k in range(Ab.shape[0]):
        # States that never move (the padding of smaller observers: zero
        # rows in every mode) keep an eigenvalue 1 that is no instability.
        moving = np.flatnonzero(np.any(Ab[k] != 0, axis=(0, 1, 3)) |
                                np.any(Bb[k] != 0, axis=(0, 1, 3)))
        for s in range(Ab.shape[1]):
            for p_ in range(Ab.shape[2]):
                sub = Phi[k, s, p_][np.ix_(moving, moving)]
                rad = float(np.max(np.abs(np.linalg.eigvals(sub)))) \
                    if moving.size else 0.0
                if rad > worst[0]:
                    worst = (rad, (k, s, p_))
                # A continuous integrator (an estimate that only
                # integrates an error, eigenvalue 0) stays exactly on the
                # unit circle: marginal, as in continuous time.
                if not (check and rad > 1.0 + 1e-9):
                    continue
                i, j = pairs[p_]
                rr = rules[i] if i == j or j < 0 else \
                    f"{rules[i]}-{rules[j]}"
                what = (f"the discretised {name!r} observer {subnames[k]} "
                        f"for rule {rr} ({modenames[s]}) has spectral "
                        f"radius {rad:.6f} > 1")
                grow = float(np.max(np.linalg.eigvals(
                    Ab[k, s, p_][np.ix_(moving, moving)]).real))
                if grow < 0:
                    raise SampleTimeError(f"'sample_time' = {Ts:g} s: "
                                          f"{what}")
                # The block's own law is unstable there: the sampled form
                # is exactly as stable as the block, so it is kept.
                warnings.warn(f"{what}: its continuous law is unstable "
                              f"there too (eigenvalue {grow:.4g} 1/s)",
                              UnstableRuleWarning, stacklevel=4)
    return Phi, Gam, worst[0]


def _loop_check(ctrl, model, Phi, Gam, cA, cB, lin, opairs, svals, Ts):
    """Spectral radius of the sampled loop of the controller with its
    design model at each rule (the other inputs at zero): the plant held
    under the control for a sample is where a sample time can be too
    large.  Refuses a radius above 1 where the continuous loop is
    stable."""
    n, p, m = model.nstates, model.noutputs, model.ncontrols
    Mr, Nr, St = model.rule_matrices, model.output_matrices, \
        model.structure_matrices
    nxc = Phi.shape[3]
    worst = 0.0
    for si, s in enumerate(svals):
        for q, (i, _) in enumerate(opairs):
            A = Mr[i][:, :n] + s * (St.A if s else 0.0)
            B = Mr[i][:, n:n + m] + s * (St.B if s else 0.0)
            Lx, Ly = lin[si, q][:, :nxc], lin[si, q][:, nxc:nxc + p]
            Cy = Nr[i][:, :n]
            Phip, Gamp = _zoh(A, B, Ts)
            Gy = Gam[0, 0, 0][:, :p]
            cl = np.block([[Phip + Gamp @ Ly @ Cy, Gamp @ Lx],
                           [Gy @ Cy, Phi[0, 0, 0]]])
            rad = float(np.max(np.abs(np.linalg.eigvals(cl))))
            worst = max(worst, rad)
            if rad <= 1.0 + 1e-9:
                continue
            # The continuous loop, for comparison.
            cont = np.block([[A + B @ Ly @ Cy, B @ Lx],
                             [cB[:, :p] @ Cy, cA]])
            grow = float(np.max(np.linalg.eigvals(cont).real))
            what = (f"the sampled loop of controller {ctrl.name!r} with its "
                    f"design model at rule {model.rules[i].name} (structure "
                    f"{'on' if s else 'off'}) has spectral radius "
                    f"{rad:.6f} > 1")
            # Marginal modes (integrators nothing reads) count as stable.
            if grow <= 1e-9:
                raise SampleTimeError(f"'sample_time' = {Ts:g} s is too "
                                      f"large: {what}, its continuous "
                                      f"loop is stable")
            warnings.warn(f"{what}: its continuous loop is unstable there "
                          f"too (eigenvalue {grow:.4g} 1/s)",
                          UnstableRuleWarning, stacklevel=4)
    return worst


def _controller_out(blk, model, clock, rng, svals):
    """The controller's output law per mode and rule pair: quadratic in
    z = (state, inputs): u = c + L z + sum_q Q_q z_a z_b."""
    r, pairs = model.nrules, _pairs(model.nrules)
    nz = blk.nstates + blk.ninputs
    nx = blk.nstates
    params = dict(blk._current_params)
    res = []
    with _Pinned(model) as pin:
        for s in svals:
            par = dict(params, switch_time=-np.inf if s else np.inf)

            def f(z, par=par):
                return np.asarray(blk.outfcn(clock(), z[:nx], z[nx:], par),
                                  dtype=float)

            def read(h):
                pin.h = h
                c = f(np.zeros(nz))
                E = np.eye(nz)
                fp = np.stack([f(E[a]) for a in range(nz)])
                fm = np.stack([f(-E[a]) for a in range(nz)])
                lin = 0.5 * (fp - fm)
                sq = 0.5 * (fp + fm) - c
                Q = np.zeros((nz, nz, c.size))
                for a in range(nz):
                    Q[a, a] = sq[a]
                    for b in range(a + 1, nz):
                        Q[a, b] = f(E[a] + E[b]) - c - lin[a] - lin[b] - \
                            sq[a] - sq[b]
                return np.concatenate([c[None], lin, Q.reshape(nz * nz, -1)])
            L = _per_pair(read, r, pairs)
            h = rng.dirichlet(np.ones(r))
            pin.h = h
            z = rng.normal(size=nz)
            Lb = np.einsum('p,pab->ab', _pair_weights(h, pairs), L)
            got = Lb[0] + z @ Lb[1:nz + 1] + np.outer(z, z).reshape(-1) @ \
                Lb[nz + 1:]
            want = f(z)
            if not np.allclose(got, want, rtol=1e-7, atol=1e-9 * (
                    1 + np.abs(want).max())):
                raise NotImplementedError(
                    f"sampled stack: the output of block {blk.name!r} is not "
                    f"quadratic in its state and inputs for fixed grades")
            res.append(L)
    L = np.stack(res)                        # S, P, 1 + nz + nz*nz, m
    Lr, _, pairs = _linear_in_grades(L[None], L[None], pairs)
    L = Lr[0]
    quad = L[:, :, 1 + nz:].reshape(L.shape[0], L.shape[1], nz, nz, -1)
    # Probing leaves rounding-level terms where the law has none.
    keep = np.argwhere(np.abs(quad).max(axis=(0, 1, 4)) > 1e-12 * (
        1 + np.abs(L).max()))
    Qv = np.stack([quad[:, :, a, b] for a, b in keep], axis=2) if \
        keep.size else np.zeros(L.shape[:2] + (0, L.shape[-1]))
    return (np.ascontiguousarray(L[:, :, 0]),
            np.ascontiguousarray(np.swapaxes(L[:, :, 1:1 + nz], 2, 3)),
            keep.astype(np.int64).reshape(-1, 2), np.ascontiguousarray(
                np.swapaxes(Qv, 2, 3)), np.array(pairs, dtype=np.int64))


def _estimator_out(blk, clock):
    """The estimator's outputs as a linear map of (state, inputs) per
    decided-set code: the distinct maps and the map of each code."""
    nx, nw = blk.nstates, blk.ninputs
    params = dict(blk._current_params)
    info = block_info(blk)
    select = info.sampled['select']
    sel = blk.input_labels.index(select) if select else None
    p = info.model.noutputs
    codes = range(1 << p) if sel is not None else [0]
    # The output law without its plausibility fade, which the kernel
    # applies (`ftc._kernel.plausibility`, on the exported ``limit``).
    affine = info.sampled['affine_output']

    def fn(x, w, code):
        w = w.copy()
        if sel is not None:
            w[sel] = code
        return np.asarray(affine(clock(), x, w, params), dtype=float)
    # Codes that give the same outputs at a random point share their map
    # (the decided set's design, or none): each map is read once.
    rng = np.random.default_rng(7)
    x, w = rng.normal(size=nx), rng.normal(size=nw)
    maps, index, seen = [], [], []
    for code in codes:
        val = fn(x, w, code)
        for k, other in enumerate(seen):
            if np.array_equal(other, val):
                index.append(k)
                break
        else:
            L = _affine(lambda x_, w_, c=code: fn(x_, w_, c), nx, nw)
            if sel is not None:
                L[:, nx + sel] = 0.0
            seen.append(val)
            maps.append(L)
            index.append(len(maps) - 1)
    return np.stack(maps), np.array(index, dtype=np.int64)


# -- the stack --------------------------------------------------------------------

def _threshold_law(J):
    """(epsilon, c, lambda) of J(t) = epsilon + c exp(-lambda t / 2)."""
    if hasattr(J, 'epsilon') and hasattr(J, 'J0'):
        return np.array([J.epsilon, J.beta * math.sqrt(J.cond) * J.r0,
                         J.lam])
    v0, v1 = float(J(0.0)), float(J(1e6))
    if v0 != v1:
        raise NotImplementedError("sampled stack: the detector's threshold "
                                  "is neither constant nor a Threshold")
    return np.array([v0, 0.0, 0.0])


class SampledStack:
    """The diagnosis and control blocks as arrays at one sample time.

    Built by `sample_stack` (or `load_stack`); see the module docstring.

    Parameters
    ----------
    arrays : dict of ndarray
        The gains and tables (`save` writes them to the ``.npz``).
    meta : dict
        Sample time, shapes and signal names (the JSON description).

    Attributes
    ----------
    sample_time : float
    state_labels, bus_labels, input_labels, control_labels : list of str
        The stack's state (as the blocks', in the loop's order), the
        signals it computes and reads (``bus``), its inputs (the
        measurements and references) and its control outputs.
    diagnosis_labels : list of str
        The diagnosis outputs `step` returns.
    spectral_radius : dict
        Per block, the largest spectral radius of its rule-pair transition
        matrices, and under ``'loop'`` that of the sampled loop of the
        controller with its design model.
    grade_error : float
        Largest interpolation error of the grade tables.

    Examples
    --------
    >>> ex = ftc.examples.four_sensor_example()
    >>> stack = ftc.sample_stack(ex.loop, 0.01)
    >>> x = stack.initial_state(ex.X0)
    >>> x, u, diag = stack.step(x, np.zeros(4), 0.0, reference=ex.yd)
    >>> u.shape, stack.control_labels
    ((2,), ['u1', 'u2'])
    """

    def __init__(self, arrays, meta):
        self.arrays = {k: np.ascontiguousarray(v) for k, v in arrays.items()}
        self.meta = meta
        self.sample_time = float(meta['sample_time'])
        self.state_labels = list(meta['state_labels'])
        self.bus_labels = list(meta['bus_labels'])
        self.input_labels = list(meta['input_labels'])
        self.control_labels = list(meta['control_labels'])
        self.diagnosis_labels = list(meta['diagnosis_labels'])
        self.spectral_radius = dict(meta['spectral_radius'])
        self.grade_error = float(meta['grade_error'])
        a = self.arrays
        self._in_idx = a['stack.input_idx']
        self._u_idx = a['stack.control_idx']
        self._diag_idx = a['stack.diagnosis_idx']
        self._pack = _kernel.pack(a, meta)

    def initial_state(self, X0):
        """The stack's state from an initial state of its loop.

        Parameters
        ----------
        X0 : array_like
            Initial state of the loop (`ftc.initial_state`): the stack
            keeps the blocks' states as they are.
        """
        X0 = np.asarray(X0, dtype=float).reshape(-1)
        idx = self.arrays['stack.loop_state_idx']
        if idx.size and X0.size <= idx.max():
            raise ValueError(f"'X0' has {X0.size} entries, the loop has "
                             f"more than {idx.max()}")
        return X0[idx].copy()

    def step(self, state, y_measured, t, reference=None):
        """One sample of the stack.

        Parameters
        ----------
        state : array_like
            The stack's state at t (`initial_state`).
        y_measured : array_like
            The measurements at t.
        t : float
            Sample time instant.
        reference : array_like, optional
            The references at t (needed by a controller).

        Returns
        -------
        state : ndarray
            The state at t + Ts.
        u : ndarray
            Control, held until the next sample.
        diagnosis : ndarray
            Values of `diagnosis_labels` at t.
        """
        x = np.array(state, dtype=float).reshape(-1)
        if x.size != len(self.state_labels):
            raise ValueError(f"'state' has {x.size} entries, the stack has "
                             f"{len(self.state_labels)}")
        y = np.asarray(y_measured, dtype=float).reshape(-1)
        p = int(self.meta['nmeasured'])
        if y.size != p:
            raise ValueError(f"'y_measured' has {y.size} entries, the stack "
                             f"reads {p}")
        ins = y
        if len(self.input_labels) > p:
            if reference is None:
                raise ValueError("'reference' is needed: the controller "
                                 "reads " + ", ".join(self.input_labels[p:]))
            ins = np.concatenate([y, np.asarray(reference, float).reshape(
                -1)])
            if ins.size != len(self.input_labels):
                raise ValueError(f"'reference' must have "
                                 f"{len(self.input_labels) - p} entries")
        return _kernel.step_once(self._pack, self._in_idx, self._u_idx,
                                 self._diag_idx, len(self.bus_labels), x,
                                 ins, t)

    def run(self, y_measured, t0=0.0, reference=None, state=None):
        """Many samples of the stack at once (one compiled loop).

        Parameters
        ----------
        y_measured : array_like, shape (N, p)
            The measurements at ``t0 + k Ts``.
        t0 : float, optional
            Time of the first sample.
        reference : array_like, shape (N, p) or (p,), optional
            The references at each sample (or constant).
        state : array_like, optional
            Initial state (`initial_state`); zeros by default.

        Returns
        -------
        state : ndarray
            The state after the last sample.
        u : ndarray, shape (N, m)
        diagnosis : ndarray, shape (N, len(diagnosis_labels))

        Examples
        --------
        >>> ex = ftc.examples.four_sensor_example()
        >>> stack = ftc.sample_stack(ex.loop, 0.01)
        >>> x0 = stack.initial_state(ex.X0)
        >>> x, u, d = stack.run(np.zeros((3, 4)), 0.0, ex.yd, x0)
        >>> y = x0
        >>> for k in range(3):
        ...     y, uk, dk = stack.step(y, np.zeros(4), 0.01 * k, ex.yd)
        >>> bool(np.allclose(x, y)), bool(np.allclose(u[-1], uk))
        (True, True)
        """
        Y = np.asarray(y_measured, dtype=float)
        p = int(self.meta['nmeasured'])
        if Y.ndim != 2 or Y.shape[1] != p:
            raise ValueError(f"'y_measured' must have shape (N, {p})")
        N = Y.shape[0]
        ins = Y
        if len(self.input_labels) > p:
            if reference is None:
                raise ValueError("'reference' is needed: the controller "
                                 "reads " + ", ".join(self.input_labels[p:]))
            R = np.broadcast_to(np.asarray(reference, dtype=float),
                                (N, len(self.input_labels) - p))
            ins = np.hstack([Y, R])
        ins = np.ascontiguousarray(ins)
        x = np.zeros(len(self.state_labels)) if state is None else \
            np.array(state, dtype=float).reshape(-1)
        if x.size != len(self.state_labels):
            raise ValueError(f"'state' has {x.size} entries, the stack has "
                             f"{len(self.state_labels)}")
        out_idx = np.concatenate([self._u_idx, self._diag_idx])
        outs = np.zeros((N, out_idx.size))
        bus = np.zeros(len(self.bus_labels))
        P = self._pack
        _kernel.run_stack(float(t0), ins, self._in_idx, out_idx, outs, x,
                          bus, P['ints'], P['floats'], *P['arrays'])
        m = self._u_idx.size
        return x, outs[:, :m], outs[:, m:]

    def save(self, path):
        """Write the gains to ``<path>.npz`` and their description to
        ``<path>.json``.

        The arrays are named ``<block>.<name>`` (``det``, ``iso``,
        ``est``, ``pio``, ``ctl``, and ``stack`` for the stack's own
        indices): per rule pair and mode the transition matrices ``Phi``
        (observer, mode, pair, state, state) and input matrices ``Gam``
        (on the block's inputs and a trailing 1), the rule ``pairs``
        (``(i, -1)``: rule i with weight h_i), the grade ``table`` over
        the premise ``grid`` (first value, step, state index), the
        output maps ``Nx``, ``Nc``, the thresholds, the bank's distinct
        response times (``cdelays``, `ftc._kernel.response_delays`) and candidate
        sets (``csize``, ``cmask``, ``csees``, ``cweight``, ``cwait``, ``ctop``), the
        estimators' output maps per decided-set code with the plausible
        size of each state and fault estimate (``limit``,
        `ftc._kernel.plausibility`), the controller's
        law (``c``, ``L``, quadratic terms ``qab``, ``qv``); ``in_idx``
        and ``out_idx`` place each block's inputs and outputs on the bus
        of signals ``bus_labels``.  The JSON holds the sample time, the
        signal and state names, the integer options (``ints``) and every
        array's shape and dtype; ``ftc/_kernel.py:step`` is the reference
        implementation of one sample.

        Parameters
        ----------
        path : str or pathlib.Path
            Stem of the two files (a ``.npz`` suffix is dropped).

        Returns
        -------
        npz, json : pathlib.Path
        """
        path = Path(path)
        if path.suffix == '.npz':
            path = path.with_suffix('')
        npz, js = path.with_suffix('.npz'), path.with_suffix('.json')
        np.savez(npz, **self.arrays)
        desc = dict(self.meta, arrays={k: dict(shape=list(v.shape),
                                               dtype=str(v.dtype))
                                       for k, v in self.arrays.items()})
        js.write_text(json.dumps(desc, indent=1, sort_keys=True))
        return npz, js


def load_stack(path):
    """A `SampledStack` from the files of `SampledStack.save`.

    Parameters
    ----------
    path : str or pathlib.Path
        Stem (or the ``.npz``) of the saved files.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> ex = ftc.examples.four_sensor_example()
    >>> stack = ftc.sample_stack(ex.loop, 0.01)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     files = stack.save(pathlib.Path(tmp) / 'gains')
    ...     again = ftc.load_stack(files[0])
    >>> x = stack.initial_state(ex.X0)
    >>> a = stack.step(x, np.ones(4), 1.0, ex.yd)
    >>> b = again.step(x, np.ones(4), 1.0, ex.yd)
    >>> all(bool(np.array_equal(p, q)) for p, q in zip(a, b))
    True
    """
    path = Path(path)
    if path.suffix in ('.npz', '.json'):
        path = path.with_suffix('')
    meta = json.loads(path.with_suffix('.json').read_text())
    meta.pop('arrays', None)
    with np.load(path.with_suffix('.npz')) as data:
        arrays = {k: data[k] for k in data.files}
    return SampledStack(arrays, meta)


def sample_stack(loop, sample_time, params=None, grade_tol=1e-6, seed=0):
    """The discrete-time stack of a loop's diagnosis and control blocks.

    Parameters
    ----------
    loop : control.InterconnectedSystem
        From `ftc.create_ftc_loop`; its detector, isolation bank,
        estimator, PI observer and controller (those present) are sampled.
    sample_time : float
        Ts (s).
    params : dict, optional
        Loop parameters (``switch_time``), as for `ftc.simulate`.
    grade_tol : float, optional
        Largest interpolation error of the grade tables.
    seed : int, optional
        Seed of the random points at which each block's law is checked.

    Returns
    -------
    SampledStack

    Raises
    ------
    SampleTimeError
        When Ts is too large: the sampled loop of the controller with its
        design model has a spectral radius above 1 at a rule where the
        continuous loop is stable (or a discretised observer is unstable
        where its continuous law is not).
    NotImplementedError
        For blocks outside what the sampled form supports (premises on
        several states, a signal-scheduled structure, the fast adaptive
        compensation, feedthrough terms D_i).

    Examples
    --------
    >>> ex = ftc.examples.four_sensor_example()
    >>> stack = ftc.sample_stack(ex.loop, 0.001)
    >>> sorted(stack.spectral_radius), stack.sample_time
    (['controller', 'detector', 'estimator', 'isolation', 'loop', 'pi_observer'], 0.001)
    """
    if not isinstance(loop, ct.InterconnectedSystem) or not hasattr(
            loop, 'blocks'):
        raise TypeError("'loop' must be an assembled loop "
                        "(ftc.create_ftc_loop)")
    try:
        Ts = float(sample_time)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"'sample_time' must be a number, got "
                        f"{sample_time!r}") from exc
    if not (np.isfinite(Ts) and Ts > 0):
        raise ValueError(f"'sample_time' must be positive, got {sample_time}")
    if params is not None and not isinstance(params, dict):
        raise TypeError(f"'params' must be a dict, got "
                        f"{type(params).__name__}")
    loop._update_params(params)
    rng = np.random.default_rng(seed)
    clock = _Clock()
    blocks = {k: loop.blocks[k] for k in _ROLES if k in loop.blocks}
    if 'controller' not in blocks:
        raise ValueError("'loop' has no controller")
    bus = list(loop.output_labels)
    pos = {s: k for k, s in enumerate(bus)}
    arrays, meta = {}, dict(sample_time=Ts, roles=list(blocks))
    # The stack's state: the blocks' states, in the loop's order.
    offsets, k0, sidx = {}, 0, []
    for blk in loop.syslist:
        if blk in blocks.values():
            role = [r for r, b in blocks.items() if b is blk][0]
            offsets[role] = len(sidx)
            sidx += list(range(k0, k0 + blk.nstates))
        k0 += blk.nstates
    arrays['stack.loop_state_idx'] = np.array(sidx, dtype=np.int64)
    meta['state_labels'] = [loop.state_labels[k] for k in sidx]
    meta['bus_labels'] = bus
    radius, gerr, switch = {}, 0.0, None
    tables = {}

    def table(model):
        nonlocal gerr
        if id(model) not in tables:
            tables[id(model)] = grade_table(model, grade_tol)
            gerr = max(gerr, tables[id(model)]['error'])
        return tables[id(model)]

    def put_table(prefix, model):
        tab = table(model)
        arrays[f"{prefix}.table"] = tab['table']
        arrays[f"{prefix}.grid"] = np.array([tab['z0'], tab['dz'],
                                             tab['index']], dtype=float)

    def inputs_of(blk):
        return np.array([pos[s] for s in blk.input_labels], dtype=np.int64)

    def outputs_of(blk):
        return np.array([pos[s] for s in blk.output_labels], dtype=np.int64)

    def structure_modes(model):
        nonlocal switch
        ts = _switch_time(model, params or loop.params)
        if ts is not None:
            if switch is not None and switch != ts:
                raise ValueError("the blocks' models switch at different "
                                 "times")
            switch = ts
            return [0.0, 1.0]
        return [0.0]

    def check_model(blk, model):
        if any(np.any(r.D) for r in model.rules):
            raise NotImplementedError(f"sampled stack: the model of block "
                                      f"{blk.name!r} has feedthrough D_i")
        if model.nonlinear_terms:
            raise NotImplementedError(f"sampled stack: the model of block "
                                      f"{blk.name!r} has nonlinear terms "
                                      f"g_i")

    def observer(role, blk, sizes, subnames, modes, mode_inputs, modenames):
        model = block_info(blk).model
        check_model(blk, model)
        na = sum(sizes)
        L, pairs = _update_law(blk, model, na, modes, mode_inputs, clock,
                               rng)
        Ab, Bb = _blocks(L, sizes, blk.name, subnames)
        Ab, Bb, pairs = _linear_in_grades(Ab, Bb, pairs)
        Phi, Gam, rad = _discretise(Ab, Bb, Ts, blk.name, subnames,
                                    [r.name for r in model.rules], pairs,
                                    modenames)
        radius[role] = rad
        pre = role[:3] if role != 'pi_observer' else 'pio'
        arrays[f"{pre}.Phi"], arrays[f"{pre}.Gam"] = Phi, Gam
        arrays[f"{pre}.pairs"] = np.array(pairs, dtype=np.int64)
        arrays[f"{pre}.in_idx"] = inputs_of(blk)
        arrays[f"{pre}.out_idx"] = outputs_of(blk)
        if pre in ('det', 'iso'):
            Nr = model.output_matrices
            arrays[f"{pre}.Nx"] = Nr[:, :, :model.nstates]
            arrays[f"{pre}.Nc"] = Nr[:, :, -1]
        put_table(pre, model)
        return pre

    ints = {}
    if 'detector' in blocks:
        det = blocks['detector']
        model, sd = block_info(det).model, block_info(det).sampled
        smodes = structure_modes(model)
        n = model.nstates
        observer('detector', det, [n], ['detector'],
                 [(s,) for s in smodes], [],
                 [f"structure {'on' if s else 'off'}" for s in smodes])
        ev, J = sd['evaluation'], sd['threshold']
        Jc = J if isinstance(J, np.ndarray) else None
        arrays['det.Hu'] = np.zeros((n, model.noutputs)) if \
            sd['input_gain'] is None else sd['input_gain']
        arrays['det.Jc'] = np.zeros(0) if Jc is None else Jc
        arrays['det.J'] = np.array([1.0, 0.0, 0.0]) if Jc is not None else \
            _threshold_law(J)
        arrays['det.ev'] = np.array([_EVAL[ev.kind], math.exp(-Ts / ev.tau)])
        ints.update(det_on=1, det_measured=int(sd['premise'] == 'measurement'),
                    det_off=offsets['detector'], det_n=n,
                    det_nu=model.ninputs)
    if 'isolation' in blocks:
        iso = blocks['isolation']
        model, sd = block_info(iso).model, block_info(iso).sampled
        smodes = structure_modes(model)
        n = model.nstates
        M = len(sd['observers'])
        observer('isolation', iso, [n] * M,
                 [f"{o.name} (ignores {o.faulty})" for o in sd['observers']],
                 [(s,) for s in smodes], [],
                 [f"structure {'on' if s else 'off'}" for s in smodes])
        if sd.get('adaptive'):
            raise NotImplementedError(
                "the isolation block's adaptive thresholds run in the "
                "continuous execution only")
        ev, J, kept = sd['evaluation'], sd['thresholds'], sd['kept']
        expected, enable = sd['expected'], sd['enable']
        arrays['iso.R'], arrays['iso.Hu'] = sd['reconstruction'], \
            sd['input_gain']
        arrays['iso.kept'] = kept.astype(float)
        arrays['iso.J'] = J
        arrays['iso.Jinv'] = np.where(np.isfinite(J), 1.0 / J, 0.0)
        arrays['iso.expected'] = np.zeros((0, 0)) if expected is None \
            else expected
        arrays['iso.ev'] = np.array([_EVAL[ev.kind], math.exp(-Ts / ev.tau),
                                     sd['hold'], sd['settle'], sd['margin'],
                                     float(sd['refine'])])
        arrays['iso.enable_idx'] = np.array(
            [pos[enable] if enable else -1], dtype=np.int64)
        meta.update(nfaults=int(sd['nfaults']), margin=float(sd['margin']),
                    refine=bool(sd['refine']))
        size, masks, sees, weight, wait, top = candidate_sets(
            kept, sd['nfaults'], expected, sd.get('times'))
        arrays['iso.csize'], arrays['iso.cmask'] = size, masks
        arrays['iso.csees'], arrays['iso.cweight'] = sees.astype(np.int64), \
            weight
        arrays['iso.cwait'], arrays['iso.ctop'] = wait, top
        arrays['iso.cdelays'] = _kernel.response_delays(weight, wait)
        ints.update(iso_on=1, iso_measured=int(sd['premise'] == 'measurement'),
                    iso_off=offsets['isolation'], iso_n=n,
                    iso_nu=model.ninputs, iso_perch=int(sd['per_channel']))
    for role in ('estimator', 'pi_observer'):
        if role not in blocks:
            continue
        blk = blocks[role]
        model, sd = block_info(blk).model, block_info(blk).sampled
        standby, select = sd['standby'], sd['select']
        if sd.get('consistency') is not None:
            raise NotImplementedError(
                f"sampled stack: block {blk.name!r} checks its compensated "
                f"residual ('consistency'), which runs in the continuous "
                f"execution only")
        if sd.get('handover'):
            raise NotImplementedError(
                f"sampled stack: block {blk.name!r} hands its compensation "
                f"over ('handover'), which runs in the continuous execution "
                f"only")
        if sd['theta']:
            raise NotImplementedError(
                f"sampled stack: block {blk.name!r} uses the fast adaptive "
                f"compensation (theta = {sd['theta']}), not sampled yet")
        smodes = structure_modes(model)
        K, per = sd['layout']
        gate = blk.input_labels.index(standby) if standby else None
        # Modes are (structure, gate) pairs, the gate's fastest (the
        # kernel's index).
        lives = [0.0, 1.0] if gate is not None else [1.0]
        modes = [(s, lv) for s in smodes for lv in lives]
        pre = observer(role, blk, [per] * K,
                       [f"for {fs}" for fs in sd['faulty_sets']],
                       modes if gate is not None else [m[:1] for m in modes],
                       [gate] if gate is not None else [],
                       [f"structure {'on' if s else 'off'}, "
                        f"{'live' if lv else 'standby'}" for s, lv in modes])
        maps, index = _estimator_out(blk, clock)
        nx = blk.nstates
        arrays[f"{pre}.Cx"] = maps[:, :, :nx]
        arrays[f"{pre}.Cw"] = maps[:, :, nx:-1]
        arrays[f"{pre}.C0"] = maps[:, :, -1]
        # The state columns each map reads (one design's block).
        used = np.any(maps[:, :, :nx] != 0, axis=1)
        arrays[f"{pre}.cols"] = np.array(
            [[np.argmax(u), nx - np.argmax(u[::-1])] if u.any() else [0, 0]
             for u in used], dtype=np.int64)
        arrays[f"{pre}.slot"] = index
        arrays[f"{pre}.V"] = np.ascontiguousarray(sd['V'][:, :model.nstates])
        arrays[f"{pre}.gate_idx"] = np.array(
            [pos[standby] if standby else -1], dtype=np.int64)
        arrays[f"{pre}.limit"] = np.asarray(sd['limit'], float)
        arrays[f"{pre}.sel_idx"] = np.array(
            [pos[select] if select else -1], dtype=np.int64)
        ints.update({f"{pre}_on": 1, f"{pre}_off": offsets[role],
                     f"{pre}_measured": int(sd['premise'] == 'measurement'),
                     f"{pre}_nlive": len(lives)})
    ctrl = blocks['controller']
    model, sd = block_info(ctrl).model, block_info(ctrl).sampled
    check_model(ctrl, model)
    smodes = structure_modes(model)
    L, _ = _update_law(ctrl, model, ctrl.nstates, [(0.0,)], [], clock, rng)
    Ab, Bb = _blocks(L[:, :1], [ctrl.nstates], ctrl.name, ['controller'])
    Phi, Gam, rad = _discretise(Ab, Bb, Ts, ctrl.name, ['controller'],
                                ['-'], [(0, 0)], ['-'], check=False)
    radius['controller'] = rad
    arrays['ctl.Phi'], arrays['ctl.Gam'] = Phi, Gam
    arrays['ctl.pairs'] = np.zeros((1, 2), dtype=np.int64)
    c0, lin, qab, qv, opairs = _controller_out(ctrl, model, clock, rng,
                                               smodes)
    arrays['ctl.c'], arrays['ctl.L'] = c0, lin
    arrays['ctl.qab'], arrays['ctl.qv'] = qab, qv
    arrays['ctl.opairs'] = opairs
    radius['loop'] = _loop_check(ctrl, model, Phi, Gam, Ab[0, 0, 0],
                                 Bb[0, 0, 0], lin, opairs, smodes, Ts)
    arrays['ctl.in_idx'] = inputs_of(ctrl)
    arrays['ctl.out_idx'] = outputs_of(ctrl)
    put_table('ctl', model)
    ints.update(ctl_off=offsets['controller'],
                ctl_ftc=int(sd['fault_tolerant']), ctl_p=model.noutputs)
    meta['switch_time'] = switch
    meta['spectral_radius'] = radius
    meta['grade_error'] = gerr
    meta['ints'] = ints
    # The stack's inputs: the measurements and references it reads.
    meas = list(ctrl.input_labels[:model.noutputs])
    refs = list(ctrl.input_labels[model.noutputs:2 * model.noutputs])
    meta['nmeasured'] = len(meas)
    meta['input_labels'] = meas + refs
    arrays['stack.input_idx'] = np.array([pos[s] for s in meas + refs],
                                         dtype=np.int64)
    meta['control_labels'] = list(ctrl.output_labels)
    arrays['stack.control_idx'] = outputs_of(ctrl)
    diag = [s for role in _ROLES[:-1] if role in blocks
            for s in blocks[role].output_labels]
    meta['diagnosis_labels'] = diag
    arrays['stack.diagnosis_idx'] = np.array([pos[s] for s in diag],
                                             dtype=np.int64)
    return SampledStack(arrays, meta)


# -- python-control forms ----------------------------------------------------------------

def create_sampled_iosystem(stack, name='stack'):
    """The stack as a discrete-time python-control system (``dt = Ts``).

    Parameters
    ----------
    stack : SampledStack
    name : str, optional

    Returns
    -------
    control.NonlinearIOSystem
        Inputs `SampledStack.input_labels`, outputs the control and then
        the diagnosis signals, states `SampledStack.state_labels`; one
        update is one `SampledStack.step`.

    Examples
    --------
    >>> ex = ftc.examples.four_sensor_example()
    >>> sys = ftc.create_sampled_iosystem(ftc.sample_stack(ex.loop, 0.01))
    >>> sys.dt, sys.output_labels[:2]
    (0.01, ['u1', 'u2'])
    """
    if not isinstance(stack, SampledStack):
        raise TypeError("'stack' must be a SampledStack")
    p = int(stack.meta['nmeasured'])
    last = {}

    def run(t, x, u):
        # Update and output of one sample share one step.
        key = (float(t), np.asarray(x, float).tobytes(),
               np.asarray(u, float).tobytes())
        if last.get('key') != key:
            u = np.asarray(u, dtype=float)
            last['key'] = key
            last['val'] = stack.step(x, u[:p], t, u[p:] if u.size > p
                                     else None)
        return last['val']

    def upd(t, x, u, params):
        return run(t, x, u)[0]

    def out(t, x, u, params):
        _, uc, diag = run(t, x, u)
        return np.concatenate([uc, diag])

    sys = ct.nlsys(upd, out, inputs=stack.input_labels,
                   outputs=stack.control_labels + stack.diagnosis_labels,
                   states=stack.state_labels, dt=stack.sample_time,
                   name=name)
    sys.stack = stack
    return sys
