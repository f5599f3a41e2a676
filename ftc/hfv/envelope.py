"""The T-S model's error against the winged cone, over a scenario's envelope.

The residual generators run the plain IT2 T-S model; the nonlinear plant
differs from it, and with parameter uncertainty it differs at every corner
of the box in its own way.  A threshold that ignores this (or is tuned on
one corner) raises false alarms on the next corner.  This module gives the
model error as signals, for `design.residual_bound`'s
``model_error_signals``:

    w_c(t) = f(x(t), u(t); theta_c) - f_TS(x(t), u(t))

along the scenario's fault-free nominal run (the winged cone at its
nominal parameters under the nominal controller, with the scenario's
commands and disturbance, no noise), at every corner theta_c of the box
``+-box`` on the seven uncertain parameters (departure D35,
docs/departures.md).  The vehicle's equations are multilinear in the
perturbed factors (``1 + dS``, ``1 + drho``, ``1 / (1 + dm)``, ...), so at
each state the error's entries are extreme at corners.  The envelope is
the nominal run: a corner's own closed-loop trajectory differs from it by
the tracking error, which the threshold's margin covers.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from ..assembly import create_ftc_loop, initial_state
from ..controllers import create_fuzzy_controller_iosystem
from ..plant import create_deviation_iosystem, create_plant_iosystem
from ..simulation import simulate
from ..sources import (create_disturbance_iosystem, create_reference_iosystem,
                       create_sensor_iosystem)
from .scenario import _UNCERTAIN, Scenario
from .vehicle import create_hfv_iosystem

__all__ = ['model_error_signals']


def _nominal_run(sc, designs, plant, step):
    """States and controls of the fault-free nominal loop, every `step` s."""
    sensors = designs.info['sensors']
    dist = sc['disturbance']

    def d(t):
        return dist['amplitude'] * np.sin(dist['omega'] * t + dist['phase'])
    loop = create_ftc_loop(
        plant=create_plant_iosystem(plant, D=np.array(dist['D']),
                                    sensors=sensors),
        sensors=create_sensor_iosystem(sensors),
        controller=create_fuzzy_controller_iosystem(
            designs.model, designs.method.nominal),
        disturbance=create_disturbance_iosystem(d),
        reference=create_reference_iosystem(
            np.array(sc['desired']), [f"yd_{s}" for s in sensors],
            tau=sc['command']['tau'], start=sc['initial']))
    T = np.arange(0.0, sc['final_time'] + step / 2, step)
    yd0 = loop.blocks['reference'].output(0.0, [], [])
    X0 = initial_state(loop, np.array(sc['initial']), yd0)
    resp = simulate(loop, T, X0, params={
        'switch_time': sc['structure']['switch_time']}, method='fused',
        **sc['integration'])
    n = plant.nstates
    U = np.vstack([resp.outputs[list(resp.output_labels).index(s)]
                   for s in plant.input_labels[:designs.model.ninputs]])
    return T, resp.states[:n], U


def _ts_dynamics(model, T, X, U, switch):
    """f_TS at the columns of X, U (the plain model: no g_i terms)."""
    M = model.rule_matrices                          # r, n, n + m + 1
    h = model.grades(X.T)                            # N, r
    Z = np.vstack([X, U, np.ones((1, X.shape[1]))])
    dx = np.einsum('kr,rij,jk->ik', h, M, Z)
    if model.structure is not None:
        A_s, B_s, a_s = model.structure_matrices
        on = T >= switch
        dx[:, on] += A_s @ X[:, on] + B_s @ U[:, on] + a_s[:, None]
    return dx


def model_error_signals(sc: Scenario, designs, boxes: Sequence[float],
                        step: float = 0.05
                        ) -> tuple[float, list[np.ndarray]]:
    """The plain T-S model's error against the winged cone along the
    scenario's nominal run, at every corner of uncertainty boxes.

    Parameters
    ----------
    sc : dict
        A checked scenario (its model, commands, disturbance, structure).
    designs : types.SimpleNamespace
        `design_case`'s model, plain model, operating points and nominal
        controller (the thresholds are not needed).
    boxes : sequence of float
        Relative half-widths of boxes on the seven uncertain parameters
        (0: the nominal vehicle only).
    step : float, optional
        Sample time of the signals (s).

    Returns
    -------
    step : float
    W : list of ndarray, shape (corners, n, N)
        Per box, ``f(x, u; corner) - f_TS(x, u)`` in the designs'
        deviation coordinates, at ``t = k step``.

    Examples
    --------
    >>> sc = hfv.load_scenario('nonlinear')
    >>> designs = hfv.design_case(sc)                      # doctest: +SKIP
    >>> dt, (W0, W) = hfv.envelope.model_error_signals(
    ...     sc, designs, [0.0, 0.1])                       # doctest: +SKIP
    >>> W0.shape, W.shape                                  # doctest: +SKIP
    ((1, 5, 1601), (128, 5, 1601))
    """
    for box in boxes:
        if not (np.isfinite(box) and 0.0 <= box < 1.0):
            raise ValueError(f"'boxes' must be in [0, 1), got {box}")
    m, ts = sc['model'], sc['structure']['switch_time']
    info = designs.info
    xr, ur = (np.asarray(info[k], dtype=float) for k in ('x_ref', 'u_ref'))
    structure = designs.structure

    def vehicle(theta):
        pars = dict(theta, switch_time=ts)
        if structure is None:
            pars['Ss'] = 0.0
        return create_hfv_iosystem(m['aero'], m['thrust'], sensors=False,
                                   params=pars)
    nominal = create_deviation_iosystem(vehicle({}), xr, ur,
                                        name='hfv_plant')
    T, X, U = _nominal_run(sc, designs, nominal, step)
    f_ts = _ts_dynamics(designs.plain, T, X, U, ts)
    Xa, Ua = X + xr[:, None], U + ur[:, None]

    def error(theta):
        plant = vehicle(theta)
        f = np.empty_like(X)
        # The switch of the variable structure splits the run in two.
        for part in (T < ts, T >= ts):
            if part.any():
                f[:, part] = plant.updfcn(float(T[part][0]), Xa[:, part],
                                          Ua[:, part], plant.params)
        return f - f_ts
    out = []
    for box in boxes:
        corners = [()] if box == 0 else itertools.product(
            (-box, box), repeat=len(_UNCERTAIN))
        out.append(np.array([error(dict(zip(_UNCERTAIN, signs)))
                             for signs in corners]))
    return step, out
