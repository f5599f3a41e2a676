"""The winged-cone hypersonic vehicle, longitudinal model (SI units).

States V (m/s), gamma (rad), h (m), alpha (rad), q (rad/s); inputs the
elevator de (rad) and the throttle dT; with ``engine=True`` the throttle
is a command to second-order engine dynamics (two more states).  The
equations are the standard ones (Wang and Stengel 2000) with the paper's
errors corrected (departures D1, D2: mu, not rho, in the gravity terms; the moment
``qbar (S + S_s) cbar [C_M(alpha) + c_q C_M(q) + C_M(de)]``)::

    r = R_E + h,   qbar = rho(h) V^2 / 2,   rho(h) = rho0 exp(-h / h_s)
    dV     = (T cos(alpha) - D) / m - mu sin(gamma) / r^2
    dgamma = (L + T sin(alpha)) / (m V) - (mu - V^2 r) cos(gamma) / (V r^2)
    dh     = V sin(gamma)
    dalpha = q - dgamma
    dq     = M_yy / I_yy

with L, D, T and M_yy on the area ``S + S_s`` once the variable structure
is deployed (``t >= switch_time``).  Aerodynamics: the Mach-15 curve fits
by default, the Mach-dependent forms with ``aero='mach'``.  The
multiplicative uncertainties of eq. (3), ``p = p0 (1 + dp)``, are the
parameters ``dm, dIyy, dS, dSs, dce, dcq, drho`` (default 0).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import control as ct
import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

import fuzzyt2

from ..protocol import attach

__all__ = ['HFV_PARAMS', 'create_hfv_iosystem', 'trim', 'hfv_coefficients',
           'hfv_fuzzy_model']

_FT = 0.3048

#: Nominal parameters (SI); override through ``params``.
HFV_PARAMS = dict(
    mass=136818.0, Iyy=9.4907e6, S=334.73, cbar=24.384, RE=6371387.0,
    mu=3.936e14, ce=0.0292, cq=1.0, rho0=1.2266, hs=7315.2,
    Ss=0.1 * 334.73, switch_time=20.0,
    dm=0.0, dIyy=0.0, dS=0.0, dSs=0.0, dce=0.0, dcq=0.0, drho=0.0,
    wn=20.0, zeta=0.7)

STATES = ['V', 'gamma', 'h', 'alpha', 'q']
AERO = ('mach15', 'mach')
THRUST = ('standard', 'alternate')


def _mach(V, h):
    h_ft = h / _FT
    a = (8.99e-9 * h_ft ** 2 - 9.16e-4 * h_ft + 996.0) * _FT
    return V / a


def _below_one(dT, below, above):
    # The thrust law's two branches, for a throttle or an array of them
    # (the model error is evaluated along whole trajectories at once).
    if np.ndim(dT) == 0:
        return below if dT < 1 else above
    return np.where(np.asarray(dT) < 1, below, above)


def hfv_coefficients(V: float, h: float, alpha: float, q: float, de: float,
                     dT: float, aero: str = 'mach15', thrust: str = 'standard',
                     cbar: float = 24.384, ce: float = 0.0292,
                     cq: float = 1.0) -> tuple[float, float, float, float]:
    """Aerodynamic and thrust coefficients (C_L, C_D, C_T, C_M).

    Parameters
    ----------
    V, h, alpha, q : float
        Speed (m/s), altitude (m), angle of attack (rad), pitch rate
        (rad/s).
    de, dT : float
        Elevator deflection (rad) and throttle setting.
    aero, thrust : str, optional
        As in `create_hfv_iosystem`.
    cbar : float, optional
        Mean aerodynamic chord (m), in the pitch-damping term.
    ce : float, optional
        Elevator effectiveness: ``C_M(de) = ce (de - alpha)``.
    cq : float, optional
        Multiplier on the pitch-damping coefficient ``C_M(q)``.

    Examples
    --------
    >>> CL, CD, CT, CM = hfv.hfv_coefficients(4590.3, 33528.0, 0.03123,
    ...                                       0.0, -0.00695, 0.1762)
    >>> round(CL, 5), round(CT, 6)
    (0.01937, 0.004539)
    """
    if aero == 'mach15':
        CL = 0.6203 * alpha
        CD = 0.6450 * alpha ** 2 + 0.0043378 * alpha + 0.003772
        CT = _below_one(dT, 0.02576 * dT, 0.0224 + 0.00336 * dT
                        if thrust == 'standard' else 0.0224 * dT + 0.00336)
        CMa = -0.035 * alpha ** 2 + 0.036617 * alpha + 5.3261e-6
        CMq = cbar / (2 * V) * q * (-6.796 * alpha ** 2 + 0.3015 * alpha
                                    - 0.2289)
    else:
        M = _mach(V, h)
        CL = alpha * (0.493 + 1.91 / M)
        CD = 0.0082 * (171 * alpha ** 2 + 1.15 * alpha + 1) * (
            0.0012 * M ** 2 - 0.054 * M + 1)
        base = 0.0105 * (1 + 17 / M)
        CT = _below_one(dT, base * 1.15 * dT, base * (1 + 0.15 * dT))
        CMa = 1e-4 * (0.06 - np.exp(-M / 3)) * (-6565 * alpha ** 2 +
                                                 6875 * alpha + 1)
        CMq = cbar / (2 * V) * q * (-0.025 * M + 1.37) * (
            -6.83 * alpha ** 2 + 0.303 * alpha - 0.23)
    CM = CMa + cq * CMq + ce * (de - alpha)
    return CL, CD, CT, CM


def _forces(t, x, de, dT, p, aero, thrust):
    V, gamma, h, alpha, q = x[:5]
    S = p['S'] * (1 + p['dS'])
    if t >= p['switch_time']:
        S = S + p['Ss'] * (1 + p['dSs'])
    rho = p['rho0'] * (1 + p['drho']) * np.exp(-h / p['hs'])
    qbar = 0.5 * rho * V ** 2
    CL, CD, CT, CM = hfv_coefficients(
        V, h, alpha, q, de, dT, aero, thrust, p['cbar'],
        p['ce'] * (1 + p['dce']), p['cq'] * (1 + p['dcq']))
    return qbar * S * CL, qbar * S * CD, qbar * S * CT, \
        qbar * S * p['cbar'] * CM


def _check(aero, thrust):
    if aero not in AERO:
        raise ValueError(f"'aero' must be one of {AERO}, got {aero!r}")
    if thrust not in THRUST:
        raise ValueError(f"'thrust' must be one of {THRUST}, got {thrust!r}")


def create_hfv_iosystem(
        aero: str = 'mach15', thrust: str = 'standard', engine: bool = False,
        sensors: bool = True, name: str = 'hfv',
        params: Mapping[str, float] | None = None) -> ct.NonlinearIOSystem:
    """Winged-cone longitudinal model as a python-control I/O system.

    Parameters
    ----------
    aero : {'mach15', 'mach'}, optional
        Mach-15 curve fits or the Mach-dependent forms.
    thrust : {'standard', 'alternate'}, optional
        Branch of C_T for throttle >= 1: ``0.0224 + 0.00336 dT`` or
        ``0.0224 dT + 0.00336`` (both readings exist in the literature).
    engine : bool, optional
        Second-order engine ``ddT'' = -2 zeta wn dT' - wn^2 dT + wn^2 dT_c``
        (states ``dT``, ``dT_rate``; parameters ``wn``, ``zeta``).
    sensors : bool, optional
        Outputs named ``y_<state>`` (the five sensors) instead of the
        state names.
    name : str, optional
    params : dict, optional
        Overrides of `HFV_PARAMS` (and the uncertainties ``d*``).

    Returns
    -------
    control.NonlinearIOSystem
        States V, gamma, h, alpha, q (then ``dT``, ``dT_rate`` with the
        engine).  It declares (``block.ftc``, `ftc.protocol`) that its
        outputs read no input and, with the area S_s, the switch time as
        an event.

    Examples
    --------
    >>> vehicle = hfv.create_hfv_iosystem()
    >>> x0, u0 = hfv.trim(4590.3, 33528.0)
    >>> bool(np.max(np.abs(vehicle.dynamics(0.0, x0, u0)[[0, 1, 4]])) < 1e-8)
    True
    """
    _check(aero, thrust)
    pars = dict(HFV_PARAMS)
    pars.update(params or {})
    unknown = set(pars) - set(HFV_PARAMS)
    if unknown:
        raise ValueError(f"unknown HFV parameters {sorted(unknown)}")

    def upd(t, x, u, p):
        de, dT = u[0], (x[5] if engine else u[1])
        L, D, T, Myy = _forces(t, x, de, dT, p, aero, thrust)
        V, gamma, h, alpha, q = x[:5]
        m = p['mass'] * (1 + p['dm'])
        r = p['RE'] + h
        dV = (T * np.cos(alpha) - D) / m - p['mu'] * np.sin(gamma) / r ** 2
        dg = (L + T * np.sin(alpha)) / (m * V) - \
            (p['mu'] - V ** 2 * r) * np.cos(gamma) / (V * r ** 2)
        dx = [dV, dg, V * np.sin(gamma), q - dg,
              Myy / (p['Iyy'] * (1 + p['dIyy']))]
        if engine:
            wn, z = p['wn'], p['zeta']
            dx += [x[6], -2 * z * wn * x[6] - wn ** 2 * x[5] +
                   wn ** 2 * u[1]]
        return np.array(dx)

    states = STATES + (['dT', 'dT_rate'] if engine else [])
    outputs = [f"y_{s}" for s in STATES] if sensors else list(STATES)
    sys = ct.nlsys(upd, lambda t, x, u, p: x[:5], inputs=['de', 'dT'],
                   states=states, outputs=outputs, name=name, params=pars)
    sys.aero, sys.thrust, sys.engine = aero, thrust, engine
    return attach(sys, feedthrough=(),
                  events=[pars['switch_time']] if pars['Ss'] else [])


def trim(
        V: float, h: float, aero: str = 'mach15', thrust: str = 'standard',
        params: Mapping[str, float] | None = None, structure: bool = False,
        guess: tuple[float, float, float] = (0.03, 0.2, 0.0)) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Trim for level flight at (V, h): alpha, throttle and elevator.

    Solves ``dV = dgamma = dq = 0`` with ``gamma = q = 0``.

    Parameters
    ----------
    V, h : float
        Speed (m/s) and altitude (m).
    aero, thrust, params
        As in `create_hfv_iosystem`.
    structure : bool, optional
        Trim with the variable-structure area deployed.
    guess : (alpha, dT, de), optional

    Returns
    -------
    x0 : ndarray
        ``[V, 0, h, alpha, 0]``.
    u0 : ndarray
        ``[de, dT]``.

    Raises
    ------
    ValueError
        When the residual of the trim stays above 1e-8.

    Examples
    --------
    >>> x0, u0 = hfv.trim(3750.0, 33500.0)
    >>> round(float(x0[3]), 4), round(float(u0[1]), 4), round(float(u0[0]), 4)
    (0.0546, 0.2305, -0.0105)
    """
    _check(aero, thrust)
    V, h = float(V), float(h)
    if not (np.isfinite(V) and V > 0 and np.isfinite(h) and h >= 0):
        raise ValueError(f"trim needs V > 0 and h >= 0, got V = {V}, "
                         f"h = {h}")
    sys = create_hfv_iosystem(aero, thrust, params=params)
    t = sys.params['switch_time'] if structure else -np.inf

    def residual(z):
        alpha, dT, de = z
        x = np.array([V, 0.0, h, alpha, 0.0])
        f = sys.dynamics(t, x, [de, dT])
        # Scale so the three equations weigh alike.
        return np.array([f[0], f[1] * V, f[4] * 100.0])

    sol = least_squares(residual, np.asarray(guess, float), xtol=1e-15,
                        ftol=1e-15, gtol=1e-15)
    if np.max(np.abs(sol.fun)) > 1e-8:
        raise ValueError(f"no trim found at V = {V}, h = {h} (residual "
                         f"{np.max(np.abs(sol.fun)):.2e})")
    alpha, dT, de = sol.x
    return np.array([V, 0.0, h, alpha, 0.0]), np.array([de, dT])


def _curvature_term(hfv, x_k, u_k, x_ref, span, switched):
    """g, its Lipschitz constant and structure: the alpha-curvature of
    dV/dt at the trim (x_k, u_k), in deviation coordinates."""
    span = float(span)
    if not (np.isfinite(span) and span > 0):
        raise ValueError(f"'curvature' must be a positive angle (rad), got "
                         f"{span!r}")
    p = hfv.params
    step = 1e-3

    def dv(da):
        x = np.array(x_k, dtype=float)
        x[3] += da
        return hfv.updfcn(-np.inf, x, u_k, p)[0]
    k2 = (dv(step) - 2 * dv(0.0) + dv(-step)) / step ** 2
    S = p['S'] * (1 + p['dS'])
    ratio = (S + p['Ss'] * (1 + p['dSs'])) / S if switched else 1.0
    a_k, t_on = x_k[3] - x_ref[3], p['switch_time']

    def g(x, t):
        x = np.asarray(x, dtype=float)
        out = np.zeros_like(x)
        da = np.clip(x[..., 3] - a_k, -span, span)
        out[..., 0] = 0.5 * k2 * da ** 2 * (ratio if t >= t_on else 1.0)
        return out
    E, G = np.eye(5)[:, [0]], np.eye(5)[[3]]
    return dict(g=g, lipschitz=abs(k2) * span * ratio,
                lipschitz_map=(E, G))


def hfv_fuzzy_model(
        reference: tuple[float, float] = (3750.0, 33500.0),
        points: Sequence[tuple[float, float]] = ((3750.0, 33500.0), (3850.0, 34500.0)),
        premise: str = 'paper', structure: str | None = 'literal',
        switch_time: float = 20.0, aero: str = 'mach15',
        thrust: str = 'standard', params: Mapping[str, float] | None = None,
        operating: Mapping[str, Any] | None = None,
        curvature: float | None = None,
        name: str = 'hfv_ts') -> tuple[fuzzyt2.IT2TSSystem, dict[str, Any]]:
    """IT2 T-S model of the winged cone in deviation coordinates.

    Each rule is the linearisation (`fuzzyt2.local_rule`) at the trim of
    one operating point, expressed about the trim at `reference`: states
    ``x - x_ref``, inputs ``u - u_ref``, outputs ``y - y_ref``.  A rule
    whose point is not the reference carries the affine term that makes
    its model exact there (departure D15, docs/departures.md).

    Parameters
    ----------
    reference : (V, h), optional
        Trim point of the deviation coordinates (the paper's start).
    points : sequence of (V, h), optional
        Operating points of the rules (two: the start and the command).
    premise : {'paper', 'speed'}, optional
        ``'paper'``: the paper's sets on gamma (`fuzzyt2.examples.
        paper_sets`, valid order; both rules fire at cruise, since the sets
        are centred at -0.5 rad); ``'speed'``: a Gaussian on the speed
        deviation centred at the first point and its complement, which
        moves the blend from one operating point to the other as V changes.
    structure : {'literal', 'derived', None}, optional
        ``'literal'``: the paper's ``A_s = I`` and ``B_s`` (departure D19;
        reproduces the paper, not physics: it shifts every eigenvalue by
        +1); ``'derived'``: the difference of the linearisations with and
        without the area S_s at the reference (with its affine term);
        None: no variable structure.
    switch_time : float, optional
    aero, thrust, params
        As in `create_hfv_iosystem`.
    operating : dict, optional
        The ``info`` of another call (``x_ref``, ``u_ref``, ``points``):
        linearise at those states and inputs instead of trimming this
        model.  With perturbed `params` this gives the uncertain plant in
        the nominal model's coordinates (its affine terms then carry the
        trim error).
    curvature : float, optional
        Give each rule the nonlinear term g_i of the paper's eq. (6) for
        the error that matters most on a climb: the curvature of dV/dt in
        alpha that linearisation drops (mostly the drag's ``0.645
        alpha^2``), ``g_i = e_V k_i sat(alpha - alpha_i)^2 / 2`` with
        ``k_i`` the second derivative at the rule's trim, and
        ``|alpha - alpha_i|`` saturated at `curvature` (rad), which makes
        it Lipschitz with ``mu_i = |k_i| curvature`` (times the area ratio
        once the structure is deployed) and the structure
        ``lipschitz_map = (e_V, e_alpha')``.  None: no g_i (the paper).
    name : str, optional

    Returns
    -------
    model : fuzzyt2.IT2TSSystem
        States V, gamma, h, alpha, q; inputs de, dT; outputs ``y_<state>``.
    info : dict
        ``x_ref``, ``u_ref``, ``points`` (trims), ``sensors``.

    Examples
    --------
    >>> model, info = hfv.hfv_fuzzy_model(structure='derived')
    >>> model.nrules, model.structure.A_s.shape
    (2, (5, 5))
    >>> bool(np.allclose(model.dynamics(0.0, np.zeros(5), np.zeros(2)) -
    ...      model.grades(np.zeros(5))[1] * model.rules[1].a, 0, atol=1e-9))
    True

    With the curvature terms each rule declares its mu_i on (e_V, e_alpha'):

    >>> model, _ = hfv.hfv_fuzzy_model(curvature=0.1)
    >>> [round(r.lipschitz, 1) for r in model.rules]
    [30.9, 28.4]
    """
    if premise not in ('paper', 'speed'):
        raise ValueError(f"'premise' must be 'paper' or 'speed', got "
                         f"{premise!r}")
    if structure not in ('literal', 'derived', None):
        raise ValueError(f"'structure' must be 'literal', 'derived' or "
                         f"None, got {structure!r}")
    import fuzzyt2
    pars = dict(params or {}, switch_time=switch_time)
    hfv = create_hfv_iosystem(aero, thrust, sensors=False, params=pars)
    if operating is not None:
        x_ref, u_ref = operating['x_ref'], operating['u_ref']
        trims = list(operating['points'])
    else:
        x_ref, u_ref = trim(*reference, aero=aero, thrust=thrust,
                            params=pars)
        trims = [trim(V, h, aero=aero, thrust=thrust, params=pars)
                 for V, h in points]
    if len(trims) != 2:
        raise ValueError("'points' must hold two operating points")
    if premise == 'paper':
        near, far = fuzzyt2.examples.paper_sets()
        var = 'gamma'
    else:
        spread = max(1.0, abs(trims[1][0][0] - trims[0][0][0]))
        near = fuzzyt2.GaussianUncertainStd(
            trims[0][0][0] - x_ref[0], 0.4 * spread, 0.6 * spread,
            name='near start')
        far = fuzzyt2.Complement(near, name='near command')
        var = 'V'
    terms = [{} for _ in trims] if curvature is None else [
        _curvature_term(hfv, x_k, u_k, x_ref, curvature, structure is not None)
        for x_k, u_k in trims]
    rules = [fuzzyt2.local_rule(hfv, x_k, u_k, {var: fset}, name=f"R{k + 1}",
                                reference=(x_ref, u_ref), **term)
             for k, ((x_k, u_k), fset, term) in enumerate(
                 zip(trims, (near, far), terms))]
    if structure == 'literal':
        vs = fuzzyt2.examples.paper_structure(switch_time)
    elif structure == 'derived':
        off = fuzzyt2.linearize(hfv, x_ref, u_ref, t=-np.inf,
                                reference=(x_ref, u_ref))
        on = fuzzyt2.linearize(hfv, x_ref, u_ref, t=switch_time,
                               reference=(x_ref, u_ref))
        vs = fuzzyt2.VariableStructure(on.A - off.A, on.B - off.B,
                                       switch_time=switch_time,
                                       a_s=on.a - off.a)
    else:
        vs = None
    model = fuzzyt2.it2ts(rules, structure=vs, states=list(STATES),
                          inputs=['de', 'dT'],
                          outputs=[f"y_{s}" for s in STATES], name=name,
                          params={'switch_time': switch_time})
    return model, dict(x_ref=x_ref, u_ref=u_ref, points=trims,
                       sensors=list(STATES))
