"""The T-S model's error against the simulated plant, over a scenario's
envelope.

The residual generators run the plain IT2 T-S model; the simulated plant
differs from it, and with parameter uncertainty it differs at every corner
of the box in its own way.  A threshold that ignores this (or is tuned on
one corner) raises false alarms on the next corner.  This module gives the
model error as signals, for `design.residual_bound`'s
``model_error_signals``:

    w_c(t) = f(x(t), u(t); theta_c) - f_TS(x(t), u(t))

along the scenario's fault-free nominal run (the plant at its nominal
parameters under the nominal controller, with the scenario's commands and
disturbance, no noise), at every corner theta_c of the box ``+-box`` on
the seven uncertain parameters (departure D35, docs/departures.md).  The
plant ``f`` is the scenario's: the winged cone (``plant = 'nonlinear'``)
or the IT2 T-S model of the perturbed winged cone with its nonlinear terms
(``plant = 'fuzzy'``, `fuzzy_plant`).  The vehicle's equations are
multilinear in the perturbed factors (``1 + dS``, ``1 + drho``,
``1 / (1 + dm)``, ...), and so are their linearisations, so at each state
the error's entries are extreme at corners.  The envelope is the nominal
run: a corner's own closed-loop trajectory differs from it by the tracking
error, which the threshold's margin covers.

A bank observer must also stay quiet while the sensors it ignores are
faulty.  On the nonlinear plant such a fault moves the loop (the nominal
controller reads it) off the fault-free run, and the model error along
the run flown is then another signal.  `fault_runs` lists, for a set of
ignored sensors, the faults whose nominal runs bound it (bias, ramp and
sinusoid of both signs at the largest magnitude the bank must tolerate);
`model_error_signals` takes them as ``faults``.

Sized for those runs, the thresholds lose the faults they must see (D39).
`model_error_size` instead gives the model error's size at each instant,
from what the observer trusts: its kept sensors' measurements, the
sensors it ignores anywhere within their fault range, and the controls.
The isolation block bounds the residual it causes online
(`ftc.AdaptiveThreshold`, departure D40).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from ..assembly import create_ftc_loop, initial_state
from ..controllers import create_fuzzy_controller_iosystem
from ..plant import create_deviation_iosystem, create_plant_iosystem
from ..simulation import simulate
from ..sources import (SensorFault, create_disturbance_iosystem,
                       create_reference_iosystem, create_sensor_iosystem)
from .scenario import _UNCERTAIN, SENSORS, Scenario, integration_options
from .vehicle import create_hfv_iosystem, hfv_fuzzy_model

__all__ = ['model_error_signals', 'fuzzy_plant', 'fault_runs',
           'model_error_size']


def fuzzy_plant(sc: Scenario, info, structure, params):
    """The IT2 T-S model of the winged cone at parameters `params`.

    Linearised at the nominal operating points `info` (so the trim error
    of the perturbed vehicle sits in the rules' affine terms), with the
    scenario's nonlinear terms; the simulated plant of ``plant = 'fuzzy'``
    with parameter uncertainty.

    Parameters
    ----------
    sc : dict
        A checked scenario (its model and structure).
    info : dict
        The designs' operating points (`hfv_fuzzy_model`'s second result).
    structure : {'literal', 'derived'} or None
        The variable structure of the designs' model.
    params : dict
        Relative changes of the uncertain parameters (``dm``, ``dIyy``,
        ...), as in the scenario's ``[uncertainty]``.

    Returns
    -------
    IT2TSSystem

    Examples
    --------
    >>> sc = hfv.load_scenario('paper')
    >>> model, info = hfv.vehicle.hfv_fuzzy_model(
    ...     structure='derived', aero=sc['model']['aero'],
    ...     thrust=sc['model']['thrust'])
    >>> plant = hfv.envelope.fuzzy_plant(sc, info, 'derived', {'dce': 0.1})
    >>> bool(np.allclose(plant.rule_matrices[:, :4], model.rule_matrices[:, :4]))
    True
    """
    m = sc['model']
    plant, _ = hfv_fuzzy_model(
        reference=tuple(m['reference']), premise=m['premise'],
        structure=structure, switch_time=sc['structure']['switch_time'],
        aero=m['aero'], thrust=m['thrust'], params=params, operating=info,
        curvature=m['curvature'] or None, name='hfv_plant')
    return plant


def fault_runs(sc: Scenario, sensors: Sequence[int],
               magnitude: Sequence[float]) -> list[dict[str, SensorFault]]:
    """The sensor faults along whose nominal runs an observer ignoring
    `sensors` must stay quiet: on every ignored sensor at once, a bias, a
    ramp and a sinusoid (at the middle of ``diagnosis.fault_band``) of the
    sensor's `magnitude`, with every pattern of signs, starting at 0 and,
    with a variable structure, at its switch (the ramp reaching its
    magnitude at the end of the run).

    Parameters
    ----------
    sc : dict
        A checked scenario.
    sensors : sequence of int
        Indices of the ignored sensors.
    magnitude : sequence of float
        The largest fault per sensor (all five, sensor units).

    Returns
    -------
    list of dict
        Fault tables (sensor name -> `ftc.SensorFault`), one per run.

    Examples
    --------
    >>> sc = hfv.load_scenario('paper')
    >>> runs = hfv.envelope.fault_runs(sc, [0], [50.0, 0, 0, 0, 0])
    >>> len(runs), runs[0]['V'].kind, runs[0]['V'].magnitude
    (12, 'bias', -50.0)
    """
    sensors = [int(j) for j in sensors]
    final = sc['final_time']
    band = sc['diagnosis']['fault_band']
    omega = float(np.sqrt(band[0] * band[1]))
    onsets = [0.0]
    if sc['structure']['kind'] != 'none' and \
            0.0 < sc['structure']['switch_time'] < final:
        onsets.append(float(sc['structure']['switch_time']))
    out = []
    for kind in ('bias', 'ramp', 'sinusoid'):
        for t0 in onsets:
            for signs in itertools.product((-1.0, 1.0), repeat=len(sensors)):
                table = {}
                for j, sign in zip(sensors, signs):
                    a = sign * float(magnitude[j])
                    if kind == 'ramp':
                        a /= final - t0
                    table[SENSORS[j]] = SensorFault(kind, t0, a, omega=omega)
                out.append(table)
    return out


def _nominal_run(sc, designs, plant, step, faults=None):
    """States and controls of the nominal loop, every `step` s, with the
    sensor faults `faults` (none: the fault-free run)."""
    sensors = designs.info['sensors']
    dist = sc['disturbance']

    def d(t):
        return dist['amplitude'] * np.sin(dist['omega'] * t + dist['phase'])
    loop = create_ftc_loop(
        plant=create_plant_iosystem(plant, D=np.array(dist['D']),
                                    sensors=sensors),
        sensors=create_sensor_iosystem(sensors, faults or None),
        controller=create_fuzzy_controller_iosystem(
            designs.model, designs.method.nominal),
        disturbance=create_disturbance_iosystem(d),
        reference=create_reference_iosystem(
            np.array(sc['desired']), [f"yd_{s}" for s in sensors],
            tau=sc['command']['tau'], start=sc['initial']))
    T = np.arange(0.0, sc['final_time'] + step / 2, step)
    yd0 = loop.blocks['reference'].output(0.0, [], [])
    X0 = initial_state(loop, np.array(sc['initial']), yd0)
    # The nominal loop has no estimator, hence no stiff mode: RK45 whatever
    # the scenario's integrator (`integration.method` is for the FTC loops).
    resp = simulate(loop, T, X0, params={
        'switch_time': sc['structure']['switch_time']}, method='fused',
        **dict(integration_options(sc), solve_ivp_method='RK45'))
    n = plant.nstates
    U = np.vstack([resp.outputs[list(resp.output_labels).index(s)]
                   for s in plant.input_labels[:designs.model.ninputs]])
    return T, resp.states[:n], U


def _vehicle(sc, structure, theta=None):
    """The winged cone at relative parameter changes `theta`, in absolute
    coordinates (no variable structure when the designs have none)."""
    pars = dict(theta or {}, switch_time=sc['structure']['switch_time'])
    if structure is None:
        pars['Ss'] = 0.0
    m = sc['model']
    return create_hfv_iosystem(m['aero'], m['thrust'], sensors=False,
                               params=pars)


def _vehicle_dynamics(vehicle, T, X, U, xr, ur, switch):
    """The vehicle's right-hand side at the deviation columns of X, U, at
    times T (each side of the switch evaluated at once)."""
    Xa, Ua = X + xr[:, None], U + ur[:, None]
    f = np.empty_like(Xa)
    for part in (T < switch, T >= switch):
        if part.any():
            f[:, part] = vehicle.updfcn(float(T[part][0]), Xa[:, part],
                                        Ua[:, part], vehicle.params)
    return f


def _ts_dynamics(model, T, X, U, switch):
    """f_TS at the columns of X, U, with the model's g_i terms if any."""
    M = model.rule_matrices                          # r, n, n + m + 1
    h = model.grades(X.T)                            # N, r
    Z = np.vstack([X, U, np.ones((1, X.shape[1]))])
    dx = np.einsum('kr,rij,jk->ik', h, M, Z)
    on = T >= switch
    for i, g in model.nonlinear_terms:
        # A term may change at the switch of the variable structure.
        for part, t in ((~on, -np.inf), (on, switch)):
            if part.any():
                Xp = X[:, part].T
                gv = np.asarray(g(Xp, t), dtype=float)
                if gv.shape != Xp.shape:
                    gv = np.stack([np.asarray(g(x, t), dtype=float)
                                   for x in Xp])
                dx[:, part] += h[part, i] * gv.T
    if model.structure is not None:
        A_s, B_s, a_s = model.structure_matrices
        dx[:, on] += A_s @ X[:, on] + B_s @ U[:, on] + a_s[:, None]
    return dx


def model_error_signals(sc: Scenario, designs, boxes: Sequence[float],
                        step: float = 0.05, faults=None
                        ) -> tuple[float, list[np.ndarray]]:
    """The plain T-S model's error against the scenario's plant along its
    nominal run (or runs with sensor faults), at every corner of
    uncertainty boxes.

    Parameters
    ----------
    sc : dict
        A checked scenario (its plant, model, commands, disturbance,
        structure).
    designs : types.SimpleNamespace
        `design_case`'s model, plain model, operating points and nominal
        controller (the thresholds are not needed).
    boxes : sequence of float
        Relative half-widths of boxes on the seven uncertain parameters
        (0: the nominal plant only).
    step : float, optional
        Sample time of the signals (s).
    faults : sequence of dict, optional
        Sensor fault tables (`fault_runs`; ``{}`` for the fault-free
        run), one nominal run each (default: the fault-free run alone).

    Returns
    -------
    step : float
    W : list of ndarray, shape (runs * corners, n, N)
        Per box, ``f(x, u; corner) - f_TS(x, u)`` in the designs'
        deviation coordinates, at ``t = k step``, run after run.

    Examples
    --------
    On the T-S plant the nominal model is the designs' own, so the error
    at the centre of the box is that of the nonlinear terms alone (none
    for ``paper``), and a corner's is the perturbed linearisation's:

    >>> sc = hfv.load_scenario('paper')
    >>> designs = hfv.design_case(sc)                      # doctest: +SKIP
    >>> dt, (W0, W) = hfv.envelope.model_error_signals(
    ...     sc, designs, [0.0, 0.1])                       # doctest: +SKIP
    >>> W0.shape, W.shape, float(abs(W0).max())            # doctest: +SKIP
    ((1, 5, 801), (128, 5, 801), 0.0)
    """
    for box in boxes:
        if not (np.isfinite(box) and 0.0 <= box < 1.0):
            raise ValueError(f"'boxes' must be in [0, 1), got {box}")
    ts = sc['structure']['switch_time']
    info = designs.info
    xr, ur = (np.asarray(info[k], dtype=float) for k in ('x_ref', 'u_ref'))
    structure = designs.structure
    if sc['plant'] == 'nonlinear':
        nominal = create_deviation_iosystem(_vehicle(sc, structure), xr, ur,
                                            name='hfv_plant')
    else:
        nominal = designs.model
    runs = [{}] if faults is None else list(faults)
    if not runs:
        raise ValueError("'faults' must list at least one run")

    def error(theta, T, X, U, f_ts):
        if sc['plant'] != 'nonlinear':
            plant = designs.model if not theta else fuzzy_plant(
                sc, info, structure, theta)
            return _ts_dynamics(plant, T, X, U, ts) - f_ts
        return _vehicle_dynamics(_vehicle(sc, structure, theta), T, X, U,
                                 xr, ur, ts) - f_ts
    out = [[] for _ in boxes]
    for table in runs:
        T, X, U = _nominal_run(sc, designs, nominal, step, table)
        f_ts = _ts_dynamics(designs.plain, T, X, U, ts)
        for k, box in enumerate(boxes):
            corners = [()] if box == 0 else itertools.product(
                (-box, box), repeat=len(_UNCERTAIN))
            out[k].extend(error(dict(zip(_UNCERTAIN, signs)), T, X, U, f_ts)
                          for signs in corners)
    return step, [np.array(W) for W in out]


def model_error_size(sc: Scenario, designs, faulty_sets,
                     magnitude: Sequence[float], box: float = 0.0):
    """The size of the plain T-S model's error against the scenario's
    plant at each instant, per bank observer, from the measurements and
    controls.

    For the observer ignoring the sensors S (the states are measured,
    C = I): the largest ``|f(x, u; theta) - f_TS(x, u)|`` per state over
    the points ``x = y`` and ``x = y + sum_{j in S} +-magnitude_j e_j``
    (every pattern of signs), so that a fault of up to `magnitude` on the
    sensors it ignores, which puts the measurement there, still leaves the
    vehicle's state among the points, and over the corners theta of the
    box ``+-box`` on the seven uncertain parameters (the nominal plant
    for ``box = 0``), since the plant's own corner is not known.  The
    plant f is the scenario's: the winged cone, or on the T-S plant the
    T-S model of the perturbed vehicle (`fuzzy_plant`), whose error is
    the box's alone.  The corners sample these boxes; they do not bound
    the error over them (which is not multilinear in the states), and the
    threshold's margin covers the rest.

    Parameters
    ----------
    sc : dict
        A checked scenario.
    designs : types.SimpleNamespace
        `design_case`'s plain model and operating points.
    faulty_sets : sequence of tuple of int
        The bank's observers' ignored sets, in the block's order.
    magnitude : sequence of float
        The largest fault per sensor (``diagnosis.isolation_faults``).
    box : float, optional
        Relative half-width of the box on the uncertain parameters
        (``diagnosis.isolation_box``); on the T-S plant it must be
        positive, since the plain model is the nominal plant.

    Returns
    -------
    callable
        ``size(t, y, u)`` -> ndarray (observers, n), y and u in the
        designs' deviation coordinates.

    Examples
    --------
    At the trim the T-S model is exact, so only the fault range of the
    ignored sensors leaves an error: none without one, and with V off by
    50 m/s and h by 200 m, an error on dV/dt of 7.8e-4 m/s^2:

    >>> from types import SimpleNamespace
    >>> sc = hfv.load_scenario('nonlinear')
    >>> m = sc['model']
    >>> plain, info = hfv.vehicle.hfv_fuzzy_model(
    ...     reference=tuple(m['reference']),
    ...     points=[tuple(p) for p in m['points']], premise=m['premise'],
    ...     structure='derived', aero=m['aero'], thrust=m['thrust'])
    >>> designs = SimpleNamespace(plain=plain, info=info,
    ...                           structure='derived')
    >>> y, u = np.zeros(5), np.zeros(plain.ninputs)
    >>> none = hfv.envelope.model_error_size(sc, designs, [(0, 2)], [0.0] * 5)
    >>> bool(np.all(none(0.0, y, u) == 0.0))
    True
    >>> size = hfv.envelope.model_error_size(
    ...     sc, designs, [(0, 2)], [50.0, 0.015, 200.0, 0.04, 0.04])
    >>> float(size(0.0, y, u)[0, 0]).__round__(6)
    0.000778
    """
    mag = np.asarray(magnitude, dtype=float).reshape(-1)
    ts = sc['structure']['switch_time']
    info = designs.info
    xr, ur = (np.asarray(info[k], dtype=float) for k in ('x_ref', 'u_ref'))
    n = xr.size
    if mag.size != n or not np.all(np.isfinite(mag)) or np.any(mag < 0):
        raise ValueError(f"'magnitude' must be {n} nonnegative numbers")
    if not (np.isfinite(box) and 0.0 <= box < 1.0):
        raise ValueError(f"'box' must be in [0, 1), got {box}")
    fuzzy = sc['plant'] != 'nonlinear'
    if fuzzy and box == 0.0:
        raise ValueError("model_error_size: on the T-S plant the plain "
                         "model is the nominal plant; give the box of "
                         "the plant's uncertainty ('box' > 0)")
    plain = designs.plain
    corners = [dict(zip(_UNCERTAIN, signs)) for signs in (
        [()] if box == 0.0 else itertools.product((-box, box),
                                                  repeat=len(_UNCERTAIN)))]
    offsets, owner = [], []
    for k, S in enumerate(faulty_sets):
        S = [int(j) for j in S]
        offsets.append(np.zeros(n))
        owner.append(k)
        for signs in itertools.product((-1.0, 1.0), repeat=len(S)):
            o = np.zeros(n)
            o[S] = np.asarray(signs) * mag[S]
            offsets.append(o)
            owner.append(k)
    offsets = np.array(offsets).T                      # n, K
    owner = np.array(owner)
    M = len(faulty_sets)
    if fuzzy:
        plants = [fuzzy_plant(sc, info, designs.structure, theta)
                  for theta in corners]
        error = _fuzzy_error(plants, plain, ts)
    else:
        vehicles = [_vehicle(sc, designs.structure, theta)
                    for theta in corners]

        def error(T, X, U):
            f_ts = _ts_dynamics(plain, T, X, U, ts)
            return np.max([np.abs(_vehicle_dynamics(v, T, X, U, xr, ur, ts)
                                  - f_ts) for v in vehicles], axis=0)

    def size(t, y, u):
        X = np.asarray(y, dtype=float)[:, None] + offsets
        U = np.repeat(np.asarray(u, dtype=float)[:, None], X.shape[1], 1)
        w = error(np.full(X.shape[1], float(t)), X, U)
        out = np.zeros((M, n))
        np.maximum.at(out, owner, w.T)
        return out
    return size


def _fuzzy_error(plants, plain, switch):
    """``(T, X, U) -> max_c |f_c - f_TS|`` over the T-S models `plants`
    against `plain`.  Where they share its premise and have no nonlinear
    terms, the error is linear in (x, u, 1) per rule: the differences of
    the rule (and structure) matrices are stacked once, and each call is
    two contractions instead of one model evaluation per corner."""
    # States of every size, both signs, to compare the premises on.
    probe = np.outer(np.concatenate([-np.logspace(-4, 3, 15),
                                     np.logspace(-4, 3, 15)]),
                     np.ones(plain.nstates))
    same = all(not p.nonlinear_terms and (p.structure is None) == (
        plain.structure is None) and p.rule_matrices.shape ==
        plain.rule_matrices.shape and np.allclose(
            p.grades(probe), plain.grades(probe), rtol=0, atol=1e-12)
        for p in plants) and not plain.nonlinear_terms
    if not same:
        def error(T, X, U):
            f_ts = _ts_dynamics(plain, T, X, U, switch)
            return np.max([np.abs(_ts_dynamics(p, T, X, U, switch) - f_ts)
                           for p in plants], axis=0)
        return error
    dM = np.stack([p.rule_matrices - plain.rule_matrices for p in plants])
    def structure(model):
        A_s, B_s, a_s = model.structure_matrices
        return np.hstack([A_s, B_s, a_s[:, None]])
    dS = None if plain.structure is None else np.stack(
        [structure(p) - structure(plain) for p in plants])

    def error(T, X, U):
        Z = np.vstack([X, U, np.ones((1, X.shape[1]))])      # q, K
        h = plain.grades(X.T)                                # K, r
        W = np.einsum('kr,crik->cik', h, np.einsum('crij,jk->crik', dM, Z))
        if dS is not None:
            on = T >= switch
            W[:, :, on] += np.einsum('cij,jk->cik', dS, Z[:, on])
        return np.abs(W).max(axis=0)
    return error
