"""Run an assembled loop: through interconnect, or through the fused path.

`simulate` splits the time span at every abrupt event (fault onsets,
switching of the variable structure, reference steps) so the adaptive
integrator never steps over one (python-control issue #1152), and
returns a `control.TimeResponseData`.

``method='interconnect'`` integrates with `control.input_output_response`.
``method='fused'`` runs the same blocks through `FusedLoop`: one pass over
the blocks per right-hand side, in an order where every block's output is
computed after the outputs it depends on (the blocks declare which inputs
their outputs use, `ftc.protocol`), instead of python-control's repeated
passes until the signals stop changing; outputs at the requested times are
then computed with the same single pass, all times at once for the blocks
that declare a bulk output.  Both give the same trajectories.

``solve_ivp_method`` picks the integrator (python-control's name for it).
RK45 is the default.  A loop with one fast, well-damped mode (a
high-gain estimator) is stiff: RK45's steps are then bounded by that mode's
stability, not by accuracy.  The implicit methods ('BDF', 'Radau') step by
accuracy; on the fused path they get a sparse finite-difference Jacobian
(`ftc._jacobian`) and are restarted at every breakpoint of the external
input (the kinks of the linearly interpolated noise), where a step would
otherwise be rejected.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import bisect

import control as ct
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from fuzzyt2._check import finite_matrix, finite_scalar

from ._jacobian import SparseJacobian
from .protocol import block_info
from .sources import event_times

__all__ = ['simulate', 'FusedLoop', 'loop_events', 'SimulationError']

#: Largest state magnitude a run may reach before it is stopped as
#: diverging (`simulate`'s ``bound``).
DIVERGENCE_BOUND = 1e10

#: Integrators `simulate` accepts (`scipy.integrate.solve_ivp`'s names).
SOLVE_IVP_METHODS = ('RK45', 'BDF', 'Radau')


class SimulationError(RuntimeError):
    """A simulation that diverged or that the integrator could not
    continue; the one-line message names the time, the largest state and
    the likely cause."""


def _diverged(loop, t, x, reason):
    x = np.asarray(x, dtype=float)
    finite = np.where(np.isfinite(x), np.abs(x), np.inf)
    k = int(np.argmax(finite)) if x.size else 0
    name = loop.state_labels[k] if x.size else '-'
    size = f"{finite[k]:.3g}" if x.size else 'n/a'
    faults = [(abs(f.magnitude), s, f) for blk in loop.syslist
              for s, items in (getattr(blk, 'faults', None) or {}).items()
              for f in items]
    largest = ""
    if faults:
        mag, sensor, f = max(faults, key=lambda item: item[0])
        largest = (f"; the largest fault is the {f.kind} on {sensor!r} of "
                   f"magnitude {f.magnitude:.3g} from t = {f.onset:g} s")
    return SimulationError(
        f"simulation stopped at t = {t:.6g} s: {reason}; the largest state "
        f"is {name!r} at |x| = {size}{largest}. Likely cause: the loop "
        f"diverges or a signal jumps far beyond what the design allows (a "
        f"fault magnitude, disturbance, initial state or gain too large)")


def _check_times(T):
    try:
        T = np.asarray(T, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError("'T' must be an array of times") from exc
    if T.ndim != 1 or T.size < 2:
        raise ValueError(f"'T' must be a 1-D time grid of at least 2 "
                         f"points, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise ValueError("'T' contains NaN or Inf times")
    if np.any(np.diff(T) <= 0):
        raise ValueError("'T' must be strictly increasing")
    return T


def _direct(sys, fn):
    """Whether the fused path may call a block's own update or output
    function: plain nonlinear systems only (subclasses such as StateSpace
    have their own evaluation)."""
    return type(sys) is ct.NonlinearIOSystem and getattr(sys, fn) is not None


class FusedLoop:
    """Single-pass evaluation of an `control.InterconnectedSystem`.

    Parameters
    ----------
    loop : control.InterconnectedSystem

    Attributes
    ----------
    order : list of int
        Subsystem indices in evaluation order.

    Examples
    --------
    >>> sys = ct.rss(3, 1, 1, strictly_proper=True, name='P')
    >>> k = ct.nlsys(None, lambda t, x, u, p: -u, inputs='y', outputs='u',
    ...              name='K')
    >>> P = ct.ss(sys, inputs='u', outputs='y', name='P')
    >>> loop = ct.interconnect([P, k], inplist=[], outlist='y')
    >>> fused = ftc.FusedLoop(loop)
    >>> x = np.ones(3)
    >>> bool(np.allclose(fused.rhs(0.0, x, np.zeros(0)),
    ...                  loop._rhs(0.0, x, np.zeros(0))))
    True
    """

    def __init__(self, loop: ct.InterconnectedSystem) -> None:
        if not isinstance(loop, ct.InterconnectedSystem):
            raise TypeError("'loop' must be a control.InterconnectedSystem")
        self.loop = loop
        subs = loop.syslist
        self.C = np.asarray(loop.connect_map, dtype=float)
        self.I = np.asarray(loop.input_map, dtype=float)
        self.O = np.asarray(loop.output_map, dtype=float)
        self.xs, self.us, self.ys = [], [], []
        xi = ui = yi = 0
        for sys in subs:
            self.xs.append(slice(xi, xi + sys.nstates))
            self.us.append(slice(ui, ui + sys.ninputs))
            self.ys.append(slice(yi, yi + sys.noutputs))
            xi += sys.nstates
            ui += sys.ninputs
            yi += sys.noutputs
        self.nu_total, self.ny_total = ui, yi
        self.order = self._order(subs)
        # Where every input is one output with weight 1 (the usual case),
        # a gather gives bitwise what the product C @ y gives (the other
        # terms are exact zeros), at a fraction of the cost; index ny
        # points at an appended zero for inputs fed by no output.
        nz = self.C != 0
        self.gather = None
        if np.all(nz.sum(axis=1) <= 1) and np.all(self.C[nz] == 1.0):
            src = np.full(ui, yi)
            rows, cols = np.nonzero(nz)
            src[rows] = cols
            self.gather = [src[sl] for sl in self.us]
            self._out_plan = [
                (subs[k], _direct(subs[k], 'outfcn'), self.xs[k],
                 self.us[k], self.ys[k], self.gather[k])
                for k in (self.order or [])]
        self._rhs_plan = [(sys, _direct(sys, 'updfcn'), self.xs[k],
                           self.us[k])
                          for k, sys in enumerate(subs) if sys.nstates]

    def _depends(self, k, sys):
        """Blocks whose outputs feed the inputs block k's output uses."""
        ft = block_info(sys).feedthrough
        used = list(range(sys.ninputs)) if ft is None else \
            [j for j, lab in enumerate(sys.input_labels) if lab in ft]
        rows = self.C[self.us[k]][used]
        deps = set()
        for j, sl in enumerate(self.ys):
            if np.any(rows[:, sl] != 0):
                deps.add(j)
        return deps

    def _order(self, subs):
        deps = {k: self._depends(k, s) for k, s in enumerate(subs)}
        order, done = [], set()
        while len(order) < len(subs):
            ready = [k for k in range(len(subs))
                     if k not in done and deps[k] <= done]
            if not ready:
                return None          # a feedthrough cycle: fall back
            for k in ready:
                order.append(k)
                done.add(k)
        return order

    def signals(
            self, t: float, x: ArrayLike,
            u: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """All subsystem outputs and inputs at (t, x, u)."""
        if self.order is None:
            ulist, ylist = self.loop._compute_static_io(t, x, u)
            return ylist[:self.ny_total], ulist
        subs = self.loop.syslist
        Iu = self.I @ u
        if self.gather is not None:
            ye = np.zeros(self.ny_total + 1)
            for sys, direct, xs, us, ys, src in self._out_plan:
                uk = ye[src] + Iu[us]
                # The user function itself: python-control's _out adds
                # only asarray/reshape, which the slice assignment does.
                ye[ys] = sys.outfcn(t, x[xs], uk, sys._current_params) \
                    if direct else sys._out(t, x[xs], uk)
            y = ye[:-1]
            return y, self.C @ y + Iu
        y = np.zeros(self.ny_total)
        for k in self.order:
            # The whole product, as python-control forms it, so that both
            # paths see bitwise the same inputs (and take the same steps).
            uk = (self.C @ y + Iu)[self.us[k]]
            y[self.ys[k]] = subs[k]._out(t, x[self.xs[k]], uk)
        return y, self.C @ y + Iu

    def rhs(self, t: float, x: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
        """State derivative of the loop."""
        _, ulist = self.signals(t, x, u)
        dx = np.empty_like(x)
        for sys, direct, xs, us in self._rhs_plan:
            dx[xs] = sys.updfcn(t, x[xs], ulist[us], sys._current_params) \
                if direct else sys._rhs(t, x[xs], ulist[us])
        return dx

    def outputs(self, t: float, x: ArrayLike,
                u: ArrayLike) -> NDArray[np.float64]:
        """Loop outputs at (t, x, u)."""
        y, ulist = self.signals(t, x, u)
        return self.O @ np.concatenate([y, ulist])

    def bulk_outputs(self, T: ArrayLike, X: ArrayLike,
                     U: ArrayLike) -> NDArray[np.float64]:
        """Loop outputs at all times T at once (states X, inputs U with one
        column per time).

        Blocks that declare a ``bulk_output(T, X, U, params)``
        (`ftc.protocol`) evaluate all times in one call; the others are
        called time by time.  The results equal `outputs` at each time up
        to rounding.

        Examples
        --------
        >>> P = ct.nlsys(lambda t, x, u, p: -x + u, None, inputs='u',
        ...              outputs='y', states=1, name='P')
        >>> K = ct.nlsys(None, lambda t, x, u, p: [np.sin(t)], inputs=0,
        ...              outputs='u', name='K')
        >>> fused = ftc.FusedLoop(ct.interconnect([P, K], inplist=[],
        ...                                        outlist='y'))
        >>> T, X = np.array([0.0, 1.0]), np.array([[1.0, 2.0]])
        >>> fused.bulk_outputs(T, X, np.zeros((0, 2)))
        array([[1., 2.]])
        """
        if self.order is None:
            return np.stack([self.outputs(t, X[:, j], U[:, j])
                             for j, t in enumerate(T)], axis=1)
        nT = len(T)
        Y = np.zeros((self.ny_total, nT))
        IU = self.I @ U
        subs = self.loop.syslist
        for k in self.order:
            blk = subs[k]
            Uk = (self.C[self.us[k]] @ Y) + IU[self.us[k]]
            Xk = X[self.xs[k]]
            bulk = block_info(blk).bulk_output
            if bulk is not None:
                Y[self.ys[k]] = bulk(T, Xk, Uk, blk._current_params)
            else:
                Y[self.ys[k]] = np.stack(
                    [blk._out(t, Xk[:, j], Uk[:, j]) for j, t in
                     enumerate(T)], axis=1).reshape(blk.noutputs, nT)
        return self.O @ np.vstack([Y, self.C @ Y + IU])


def loop_events(loop: ct.InterconnectedSystem, t_final: float) -> list[float]:
    """Event times of all blocks of a loop within [0, t_final].

    Parameters
    ----------
    loop : control.InterconnectedSystem
        An assembled loop (`ftc.create_ftc_loop`).
    t_final : float
        End of the time span.
    """
    return event_times(*loop.syslist, t_final=t_final)


def _segments(T, events):
    cuts = [T[0]] + [e for e in events if T[0] < e < T[-1]] + [T[-1]]
    return list(zip(cuts[:-1], cuts[1:]))


def _input_breaks(T, U):
    """Times of T where the linearly interpolated input changes slope."""
    if U.shape[0] == 0 or T.size < 3:
        return np.zeros(0)
    slope = np.diff(U, axis=1) / np.diff(T)
    scale = np.max(np.abs(slope), axis=1, keepdims=True)
    kink = np.abs(np.diff(slope, axis=1)) > 1e-9 * np.maximum(scale, 1e-300)
    return T[1:-1][np.any(kink, axis=0)]


def _solve(loop, rhs, a, x, grid, too_large, bound, fallback=None,
           **kwargs):
    """solve_ivp over [grid[0], grid[-1]]: the states at the grid, or the
    divergence as a SimulationError.

    With ``fallback`` (a method), a run the first method cannot continue
    is done again with it: an implicit method can stall on a switch that
    depends on the state (a latch whose condition the Newton iterates
    cross back and forth), which an explicit step passes.
    """
    sol = solve_ivp(rhs, (grid[0], grid[-1]), x, t_eval=grid,
                    events=too_large, **kwargs)
    if sol.status == -1 and fallback is not None:
        kwargs.pop('jac', None)
        kwargs['method'] = fallback
        sol = solve_ivp(rhs, (grid[0], grid[-1]), x, t_eval=grid,
                        events=too_large, **kwargs)
    if sol.status == 1:
        raise _diverged(loop, sol.t_events[0][0], sol.y_events[0][0],
                        f"a state left the bound {bound:g}")
    if not sol.success:
        raise _diverged(loop, sol.t[-1] if sol.t.size else a,
                        sol.y[:, -1] if sol.t.size else x,
                        f"integration failed ({sol.message})")
    return sol.y


def simulate(loop: ct.InterconnectedSystem, T: ArrayLike, X0: ArrayLike,
             U: ArrayLike | None = None,
             params: Mapping[str, Any] | None = None,
             method: str = 'interconnect', rtol: float = 1e-06,
             atol: float = 1e-08, max_step: float = np.inf,
             events: Sequence[float] | None = None,
             bound: float = DIVERGENCE_BOUND,
             solve_ivp_method: str = 'RK45') -> ct.TimeResponseData:
    """Simulate an assembled loop, split at its events.

    Parameters
    ----------
    loop : control.InterconnectedSystem
    T : array_like
        Output times (increasing).
    X0 : array_like
        Initial state (see `initial_state`).
    U : array_like, shape (ninputs, len(T)), optional
        External inputs (noise) sampled on T, interpolated linearly.
    params : dict, optional
        Parameters for every block (for example ``switch_time``).
    method : {'interconnect', 'fused'}, optional
    rtol, atol, max_step : float, optional
        Integrator settings.
    events : list of float, optional
        Split times; by default those of the blocks.
    bound : float, optional
        Largest state magnitude before the run is stopped as diverging
        (``method='fused'``: at once; ``'interconnect'``: checked per
        segment).
    solve_ivp_method : {'RK45', 'BDF', 'Radau'}, optional
        The integrator.  Use an implicit one ('BDF') for a stiff loop: one
        with a fast, damped mode that the outputs do not need resolved.

    Returns
    -------
    control.TimeResponseData

    Raises
    ------
    ValueError, TypeError
        For a time grid, initial state, input or option that is malformed
        (NaN times or states, wrong sizes), before any integration.
    SimulationError
        When the loop diverges (beyond `bound`) or the integrator fails.

    Examples
    --------
    >>> P = ct.ss([[-1.0]], [[1.0]], [[1.0]], 0, inputs='u', outputs='y',
    ...           name='P')
    >>> K = ct.nlsys(None, lambda t, x, u, p: [1.0 if t >= 1 else 0.0],
    ...              inputs=0, outputs='u', name='step')
    >>> loop = ct.interconnect([P, K], inplist=[], outlist='y')
    >>> T = np.linspace(0, 3, 31)
    >>> a = ftc.simulate(loop, T, [0.0], events=[1.0])
    >>> b = ftc.simulate(loop, T, [0.0], events=[1.0], method='fused')
    >>> bool(np.allclose(a.outputs, 1 - np.exp(-np.maximum(T - 1, 0)),
    ...                  atol=1e-5)), bool(np.allclose(a.outputs, b.outputs))
    (True, True)
    >>> c = ftc.simulate(loop, T, [0.0], events=[1.0], method='fused',
    ...                  solve_ivp_method='BDF')
    >>> bool(np.allclose(c.outputs, b.outputs, atol=1e-4))
    True
    """
    if method not in ('interconnect', 'fused'):
        raise ValueError(f"'method' must be 'interconnect' or 'fused', got "
                         f"{method!r}")
    if solve_ivp_method not in SOLVE_IVP_METHODS:
        raise ValueError(f"'solve_ivp_method' must be one of "
                         f"{', '.join(SOLVE_IVP_METHODS)}, got "
                         f"{solve_ivp_method!r}")
    if not isinstance(loop, ct.InterconnectedSystem):
        raise TypeError("'loop' must be a control.InterconnectedSystem "
                        "(ftc.create_ftc_loop)")
    T = _check_times(T)
    X0 = finite_matrix(X0, 'X0', ndim=1).reshape(-1)
    if X0.size != loop.nstates:
        raise ValueError(f"'X0' has {X0.size} entries, the loop has "
                         f"{loop.nstates} states")
    nin = loop.ninputs
    if U is None:
        U = np.zeros((nin, T.size))
    else:
        U = finite_matrix(U, 'U', ndim=2 if np.ndim(U) > 1 else 1)
        if U.size != nin * T.size:
            raise ValueError(f"'U' has shape {U.shape}, expected ({nin}, "
                             f"{T.size}): one row per loop input, one "
                             f"column per time")
        U = U.reshape(nin, T.size)
    for label, val in (('rtol', rtol), ('atol', atol)):
        finite_scalar(val, label, positive=True)
    if not (isinstance(max_step, (int, float, np.number)) and
            not isinstance(max_step, bool) and max_step > 0):
        raise ValueError(f"'max_step' must be a positive number, got "
                         f"{max_step!r}")
    if not (isinstance(bound, (int, float, np.number)) and bound > 0):
        raise ValueError(f"'bound' must be a positive number, got "
                         f"{bound!r}")
    if events is None:
        events = loop_events(loop, T[-1])
    else:
        events = sorted(finite_matrix(events, 'events', ndim=1).tolist()) \
            if len(events) else []
    if params is not None and not isinstance(params, dict):
        raise TypeError(f"'params' must be a dict, got "
                        f"{type(params).__name__}")
    loop._update_params(params)
    kwargs = dict(rtol=rtol, atol=atol, max_step=max_step)

    Tlist, last = T.tolist(), len(T) - 1

    def u_at(t):
        # python-control's interpolation formula, for identical inputs
        # (bisect_left is searchsorted(side='left') on a Python list).
        idx = min(max(bisect.bisect_left(Tlist, t), 1), last)
        frac = (t - Tlist[idx - 1]) / (Tlist[idx] - Tlist[idx - 1])
        return U[:, idx - 1] * (1.0 - frac) + U[:, idx] * frac

    states = np.zeros((loop.nstates, T.size))
    outputs = np.zeros((loop.noutputs, T.size))
    x = X0.copy()
    fused = FusedLoop(loop) if method == 'fused' else None
    implicit = solve_ivp_method != 'RK45'

    def rhs(t, z):
        return fused.rhs(t, z, u_at(t))

    def too_large(t, z):
        return bound - np.max(np.abs(z))
    too_large.terminal = True
    if fused is not None and implicit:
        jac = SparseJacobian(rhs, loop.nstates)
        breaks = _input_breaks(T, U)
    for a, b in _segments(T, events):
        inside = (T >= a) & ((T < b) | (b == T[-1]))
        grid = np.unique(np.concatenate([[a], T[inside], [b]]))
        if method == 'interconnect':
            Useg = np.stack([u_at(t) for t in grid], axis=1) if nin else \
                np.zeros((0, grid.size))
            try:
                resp = ct.input_output_response(
                    loop, grid, Useg, X0=x, params=params,
                    solve_ivp_kwargs=dict(kwargs, method=solve_ivp_method))
            except RuntimeError as exc:
                raise _diverged(loop, a, x, f"integration failed "
                                f"({exc})") from exc
            seg_x, seg_y = resp.states, resp.outputs
            if not np.all(np.abs(seg_x) < bound):
                bad = int(np.argmax(~np.all(np.abs(seg_x) < bound,
                                            axis=0)))
                raise _diverged(loop, grid[bad], seg_x[:, bad],
                                f"a state left the bound {bound:g}")
            seg_x = seg_x.reshape(loop.nstates, -1)
            seg_y = seg_y.reshape(loop.noutputs, -1)
        elif not implicit:
            seg_x = _solve(loop, rhs, a, x, grid, too_large, bound,
                           method='RK45', **kwargs)
        else:
            # The pattern is probed again after each event (a switch or a
            # fault onset can open a path); between the input's breakpoints
            # each piece starts at order one with the last piece's
            # Jacobian.
            jac.probe(a, x)
            cuts = [a] + [c for c in breaks if a < c < b] + [b]
            pieces, xp = [], x
            for lo, hi in zip(cuts[:-1], cuts[1:]):
                sub = grid[(grid >= lo) & (grid <= hi)]
                sub = np.unique(np.concatenate([[lo], sub, [hi]]))
                jac.reuse_once()
                sol_x = _solve(loop, rhs, lo, xp, sub, too_large, bound,
                               method=solve_ivp_method, jac=jac,
                               fallback='RK45', **kwargs)
                keep = np.isin(sub, grid)
                if pieces:
                    keep &= sub > lo
                pieces.append(sol_x[:, keep])
                xp = sol_x[:, -1]
            seg_x = np.concatenate(pieces, axis=1)
        if method == 'fused':
            Useg = np.stack([u_at(t) for t in grid], axis=1) if nin else \
                np.zeros((0, grid.size))
            seg_y = fused.bulk_outputs(grid, seg_x, Useg)
        pick = np.isin(grid, T[inside])
        states[:, inside] = seg_x[:, pick]
        outputs[:, inside] = seg_y[:, pick]
        x = seg_x[:, -1]
    return ct.TimeResponseData(
        T, outputs, states, U, output_labels=loop.output_labels,
        state_labels=loop.state_labels, input_labels=loop.input_labels,
        sysname=loop.name, title=f"Response of {loop.name}", issiso=False)
