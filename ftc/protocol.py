"""The block protocol: what the toolbox reads from a block, in one place.

Every block of `ftc` is a plain `control.NonlinearIOSystem`, so it
simulates and interconnects like any other.  What the toolbox needs to
know beyond its update and output functions, each block declares once, as
one attribute ``block.ftc``: a `BlockInfo`, set by `attach`.  Readers call
`block_info`, which gives the defaults below for a system without one, so
any python-control system can take part in a loop.

feedthrough
    The names of the inputs the block's *outputs* read, or None: all of
    them.  `ftc.FusedLoop` evaluates a block's outputs after those of the
    blocks that feed these inputs, in one pass.  An observer without
    feedthrough terms D_i declares only its measurements, so the
    controller that reads the observer's outputs can come after it.
bulk_output
    ``bulk_output(T, X, U, params) -> Y``: the outputs at all times T at
    once, with one column of X (states), U (inputs) and Y per time; equal
    to the output function at each time up to rounding
    (`ftc.FusedLoop.bulk_outputs`).  None: time by time.  The blocks of
    `ftc` write their output law once, over arrays with a trailing time
    axis: the output function calls it with one time, the bulk output
    with all of them (`matvec` keeps each time's matrix products those of
    one time).  Where that costs the output function, which runs at every
    evaluation of a loop, too much (the controller), it keeps a one-time
    form of the law that the block's tests hold to it.
initial_state
    ``initial_state(x0, y0=None, yd=None) -> state``: the block's initial
    state from the plant's initial state x0, the plant's output y0 there
    and the initial reference yd (`ftc.initial_state` passes all three);
    a block reads what it needs: the observers start at x0, the
    controller's derivative filter at ``y0 - yd``.  None: zeros.
events
    ``events(t_final) -> list of float``: the times at which the block
    changes abruptly (fault onsets and ends, reference steps, the switch
    of the variable structure), so that `ftc.simulate` integrates up to
    each of them and restarts there (`ftc.event_times`).  None: none.
sensors
    The sensor names of the block's per-sensor signals: the plant's true
    outputs ``y_<sensor>``, the sensor block's, the estimator's
    ``<prefix>_xfw_<sensor>``, the sensors of the isolation bank.
model
    The model the block runs: the `fuzzyt2.IT2TSSystem` of an observer or
    controller, the system a plant block wraps.
sampled
    What the sampled form (`ftc.sample_stack`, `ftc.simulate_sampled`)
    reads besides `model` and the block's own update law, by block:

    * plant: ``D``, the disturbance matrix;
    * detector: ``premise`` (``'estimate'`` or ``'measurement'``),
      ``evaluation`` (an `ftc.Evaluation`), ``threshold`` (J(t), or an
      array of one threshold per output) and ``input_gain`` (H_u of an
      unknown-input observer, or None);
    * isolation bank: ``premise``, ``evaluation``, ``observers`` (the
      isolable `design.IsolationObserver` list), ``reconstruction`` (R_m,
      M x n x n), ``input_gain`` (H_u, M x n x p), ``kept`` (M x p, the
      sensors each observer keeps), ``thresholds`` (M x Q), ``expected``
      (the fault signatures, M x p, or None), ``times`` (the observers'
      response times, M x p, or None), ``nfaults``, ``margin``,
      ``refine``, ``hold``, ``settle``, ``per_channel`` and ``enable`` (the gate
      input's name, or None);
    * augmented and PI observers: ``premise``, ``faulty_sets``, ``layout``
      (K designs of ``per`` states each), ``V`` (K x N x p), ``theta``,
      ``select`` and ``standby`` (input names, or None);
    * controller: ``fault_tolerant`` (whether it reads the compensation
      inputs).

Every factory documents its block's state layout (the order of its
states) in its docstring.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import control as ct
import numpy as np
from numpy.typing import NDArray

__all__ = ['BlockInfo', 'attach', 'block_info']


@dataclass(frozen=True, eq=False)
class BlockInfo:
    """A block's declarations (see the module docstring).

    Attributes
    ----------
    feedthrough : frozenset of str or None
        Inputs the outputs read (None: all).
    bulk_output : callable or None
        ``bulk_output(T, X, U, params) -> Y``.
    initial_state : callable or None
        ``initial_state(x0, y0=None, yd=None) -> state``.
    events : callable or None
        ``events(t_final) -> list of float``.
    sensors : tuple of str or None
        Sensor names of the block's per-sensor signals.
    model : control.InputOutputSystem or None
        The model the block runs or wraps.
    sampled : dict
        What the sampled form reads.

    Examples
    --------
    >>> ftc.BlockInfo().feedthrough is None
    True
    """
    feedthrough: frozenset[str] | None = None
    bulk_output: Callable[..., Any] | None = None
    initial_state: Callable[..., Any] | None = None
    events: Callable[[float], Sequence[float]] | None = None
    sensors: tuple[str, ...] | None = None
    model: Any = None
    sampled: Mapping[str, Any] = field(default_factory=dict)


_UNDECLARED = BlockInfo()


def _fixed_times(times):
    times = [float(t) for t in times]

    def events(t_final):
        return [t for t in times if t <= t_final]
    return events


def attach(block: ct.InputOutputSystem, *,
           feedthrough: Iterable[str] | None = None,
           bulk_output: Callable[..., Any] | None = None,
           initial_state: Callable[..., Any] | None = None,
           events: Callable[[float], Sequence[float]] | Sequence[float]
           | None = None,
           sensors: Sequence[str] | None = None, model: Any = None,
           sampled: Mapping[str, Any] | None = None) -> ct.InputOutputSystem:
    """Declare what the toolbox reads from a block: sets ``block.ftc``.

    Parameters
    ----------
    block : control.InputOutputSystem
    feedthrough : iterable of str, optional
        Names of the inputs the outputs read (default: all inputs).
    bulk_output : callable, optional
        ``bulk_output(T, X, U, params) -> Y``.
    initial_state : callable, optional
        ``initial_state(x0, y0=None, yd=None) -> state``.
    events : callable or sequence of float, optional
        ``events(t_final) -> list of float``, or fixed times.
    sensors : sequence of str, optional
    model : control.InputOutputSystem, optional
    sampled : mapping, optional
        See the module docstring.

    Returns
    -------
    control.InputOutputSystem
        `block` itself.

    Raises
    ------
    ValueError
        When `feedthrough` names a signal that is not an input of `block`.

    Examples
    --------
    >>> K = ct.nlsys(None, lambda t, x, u, p: -u[:1], inputs=['y', 'r'],
    ...              outputs='u', name='K')
    >>> K = ftc.attach(K, feedthrough=['y'], events=[2.0])
    >>> sorted(ftc.block_info(K).feedthrough), ftc.event_times(K)
    (['y'], [2.0])
    """
    if not isinstance(block, ct.InputOutputSystem):
        raise TypeError(f"'block' must be a python-control system, got "
                        f"{type(block).__name__}")
    if feedthrough is not None:
        feedthrough = frozenset(feedthrough)
        unknown = sorted(feedthrough - set(block.input_labels))
        if unknown:
            raise ValueError(f"'feedthrough' names {unknown}, which are not "
                             f"inputs of block {block.name!r}")
    if events is not None and not callable(events):
        events = _fixed_times(events)
    block.ftc = BlockInfo(
        feedthrough=feedthrough, bulk_output=bulk_output,
        initial_state=initial_state, events=events,
        sensors=None if sensors is None else tuple(sensors), model=model,
        sampled=dict(sampled or {}))
    return block


def block_info(block: ct.InputOutputSystem) -> BlockInfo:
    """A block's `BlockInfo`, or the defaults for a block without one.

    Parameters
    ----------
    block : control.InputOutputSystem

    Examples
    --------
    >>> P = ct.rss(2, 1, 1, name='P')
    >>> ftc.block_info(P).initial_state is None
    True
    """
    info = getattr(block, 'ftc', None)
    return info if isinstance(info, BlockInfo) else _UNDECLARED


def matvec(M: NDArray[np.float64],
           V: NDArray[np.float64]) -> NDArray[np.float64]:
    """``M v`` at every time of a trailing time axis, each as for one time.

    A law written once over a trailing time axis (see `BlockInfo`) serves
    the output function with one time and the bulk output with many.  One
    matrix product over all times (``M @ V``) rounds differently from the
    product at each time alone (``M @ V[:, t]``); this one computes a
    matrix-vector product per time, so the law gives at every time the
    bits it gives for that time alone.

    Parameters
    ----------
    M : ndarray, shape (a, b) or (T, a, b)
        One matrix, or one per time.
    V : ndarray, shape (b, T) or (b,)
        One vector per time (or one vector, without a time axis: then
        ``M @ V``).

    Returns
    -------
    ndarray, shape (a, T) or (a,)

    Examples
    --------
    >>> M = np.array([[1.0, 2.0, 3.0], [0.5, -1.0, 0.25]])
    >>> V = np.random.default_rng(0).normal(size=(3, 4))
    >>> Y = ftc.protocol.matvec(M, V)
    >>> Y.shape, all(np.array_equal(Y[:, t], M @ V[:, t]) for t in range(4))
    ((2, 4), True)
    """
    if V.ndim == 1:
        return M @ V
    if V.shape[1] == 1:
        # One time (the output function's call): the product itself.
        return (M.reshape(M.shape[-2:]) @ V[:, 0])[:, None]
    # Each time's vector (and matrix) contiguous, as one time's are: BLAS
    # rounds a strided product differently.
    return np.matmul(np.ascontiguousarray(M),
                     np.ascontiguousarray(V.T)[:, :, None])[..., 0].T
