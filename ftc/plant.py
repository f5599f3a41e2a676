"""The plant with its disturbance input: ``dx = f(t, x, u) + D d``.

Any continuous-time python-control system can be the plant: the IT2 T-S
model (as the paper simulates) or a nonlinear model.  The wrapper adds the
disturbance inputs and names the true outputs ``y_<sensor>`` so that the
sensor block (`ftc.create_sensor_iosystem`) picks them up by name.
"""

from __future__ import annotations

from collections.abc import Sequence

import control as ct
import numpy as np
from numpy.typing import ArrayLike

import fuzzyt2
from fuzzyt2._check import unique_names

from .protocol import attach, block_info, matvec

__all__ = ['create_plant_iosystem', 'create_deviation_iosystem']


def create_deviation_iosystem(sys: ct.NonlinearIOSystem, x_ref: ArrayLike,
                              u_ref: ArrayLike,
                              name: str | None = None) -> ct.NonlinearIOSystem:
    """A system in deviation coordinates about an operating point.

    States, inputs and outputs become ``x - x_ref``, ``u - u_ref`` and
    ``y - y(x_ref, u_ref)``, the coordinates of a T-S model built by
    `fuzzyt2.local_rule` with ``reference=(x_ref, u_ref)``, so a nonlinear
    plant can replace that model in a loop designed for it.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        Continuous-time system in absolute coordinates.
    x_ref, u_ref : array_like
        The operating point (for example a trim).
    name : str, optional
        Default: the system's name with ``_dev`` appended.

    Returns
    -------
    control.NonlinearIOSystem
        Same signal names, states (``x - x_ref``) and parameters as `sys`;
        attribute ``reference`` holds ``(x_ref, u_ref, y_ref)``.  The
        feedthrough and events that `sys` declares (`ftc.protocol`) carry
        over.

    Examples
    --------
    >>> from ftc import hfv
    >>> x0, u0 = hfv.trim(3750.0, 33500.0)
    >>> dev = ftc.create_deviation_iosystem(hfv.create_hfv_iosystem(), x0, u0)
    >>> bool(np.allclose(dev.dynamics(0.0, np.zeros(5), np.zeros(2)), 0,
    ...                  atol=1e-8)), dev.output(0.0, np.zeros(5), [0, 0])
    (True, array([0., 0., 0., 0., 0.]))
    """
    if not isinstance(sys, ct.NonlinearIOSystem) or not sys.isctime():
        raise TypeError("'sys' must be a continuous-time "
                        "control.NonlinearIOSystem")
    xr = np.asarray(x_ref, dtype=float).reshape(-1)
    ur = np.asarray(u_ref, dtype=float).reshape(-1)
    for arg, val, size in (('x_ref', xr, sys.nstates),
                           ('u_ref', ur, sys.ninputs)):
        if val.size != size or not np.all(np.isfinite(val)):
            raise ValueError(f"'{arg}' must be {size} finite numbers, got "
                             f"{val.size}")
    yr = np.asarray(sys.outfcn(0.0, xr, ur, sys.params), dtype=float)

    def upd(t, x, u, params):
        return np.asarray(sys.updfcn(t, x + xr, u + ur, params), dtype=float)

    def out(t, x, u, params):
        return np.asarray(sys.outfcn(t, x + xr, u + ur, params),
                          dtype=float) - yr

    dev = ct.nlsys(upd, out, inputs=list(sys.input_labels),
                   states=list(sys.state_labels),
                   outputs=list(sys.output_labels),
                   name=name or f"{sys.name}_dev", params=dict(sys.params))
    dev.reference = (xr, ur, yr)
    info = block_info(sys)
    return attach(dev, feedthrough=info.feedthrough, events=info.events)


def create_plant_iosystem(sys: ct.NonlinearIOSystem,
                          D: ArrayLike | None = None,
                          sensors: Sequence[str] | None = None,
                          disturbances: Sequence[str] = ('d',),
                          name: str = 'plant') -> ct.NonlinearIOSystem:
    """Plant block with disturbance inputs and named true outputs.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        Continuous-time model (for example an `fuzzyt2.IT2TSSystem`).
    D : array_like, shape (n,) or (n, q), optional
        Disturbance input matrix (no disturbance inputs when None).
    sensors : list of str, optional
        Sensor names; outputs are named ``y_<sensor>`` (default: the
        system's output names).
    disturbances : sequence of str, optional
        Names of the q disturbance inputs.
    name : str, optional

    Returns
    -------
    control.NonlinearIOSystem
        Inputs: the system's inputs, then the disturbances; states: the
        system's; outputs: ``y_<sensor>``.  It declares (``block.ftc``,
        `ftc.protocol`) `sys` as its model, the sensors, the switch times
        of `sys` as events, which inputs its outputs read (those `sys`
        declares; for an IT2 T-S model, all of them if a rule has D_i,
        else none), its outputs over a time axis for an IT2 T-S model with
        ``y = C x``, and D for the sampled form.

    Examples
    --------
    >>> model = fuzzyt2.examples.paper_two_rule_system()
    >>> plant = ftc.create_plant_iosystem(
    ...     model, D=[0, 0, 0, 0, 1.0], sensors=['V', 'gamma', 'h', 'alpha', 'q'])
    >>> plant.input_labels[-1], plant.output_labels[0]
    ('d', 'y_V')
    """
    if not isinstance(sys, ct.InputOutputSystem) or not sys.isctime():
        raise TypeError("'sys' must be a continuous-time python-control "
                        "system")
    n, m = sys.nstates, sys.ninputs
    if D is None:
        Dm = np.zeros((n, 0))
    else:
        Dm = np.asarray(D, dtype=float)
        Dm = Dm.reshape(-1, 1) if Dm.ndim < 2 else Dm
        if Dm.shape[0] != n or not np.all(np.isfinite(Dm)):
            raise ValueError(f"'D' must be finite with {n} rows, got shape "
                             f"{Dm.shape}")
    q = Dm.shape[1]
    dist = list(disturbances)[:q] if q else []
    if len(dist) != q:
        raise ValueError(f"'disturbances' must name the {q} disturbance "
                         f"inputs")
    sensors = list(sensors) if sensors is not None else [
        s[2:] if s.startswith('y_') else s for s in sys.output_labels]
    if len(sensors) != sys.noutputs:
        raise ValueError(f"'sensors' must name the {sys.noutputs} outputs")
    unique_names(sensors, 'sensors', what='sensor')

    # The block is created with the model's parameters, so `params` (the
    # block's current ones) already holds them, merged with the loop's.
    def upd(t, x, u, params):
        dx = np.asarray(sys.updfcn(t, x, u[:m], params), dtype=float)
        return dx + Dm @ u[m:] if q else dx

    fuzzy = isinstance(sys, fuzzyt2.IT2TSSystem)
    Cc = sys.common_output_matrix if fuzzy else None
    if Cc is None:
        law = None

        def out(t, x, u, params):
            return np.asarray(sys.outfcn(t, x, u[:m], params), dtype=float)
    else:
        def law(X):
            # y = C x for every rule, over a trailing time axis (the bulk
            # pass: all times) or for one state (the output function).
            return matvec(Cc, X)

        def out(t, x, u, params):
            return law(x)

    plant = ct.nlsys(upd, out, inputs=list(sys.input_labels) + dist,
                     states=list(sys.state_labels),
                     outputs=[f"y_{s}" for s in sensors], name=name,
                     params=dict(sys.params))
    info = block_info(sys)
    # Outputs depend on u only through a feedthrough D_i; a system that
    # declares its own feedthrough inputs is trusted, any other is assumed
    # to depend on all of them.
    feedthrough = info.feedthrough
    if feedthrough is None:
        has_d = not fuzzy or any(np.any(r.D) for r in sys.rules)
        feedthrough = sys.input_labels if has_d else ()
    return attach(
        plant, feedthrough=feedthrough,
        bulk_output=None if law is None else (
            lambda T, X, U, params: law(X)),
        events=list(sys.event_times) if fuzzy else info.events,
        sensors=sensors, model=sys, sampled=dict(D=Dm))
