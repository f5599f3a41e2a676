"""The winged-cone model (`ftc.hfv.vehicle`): trims against the reference
values, the structure of its linearisation, parameters and bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import design
import fuzzyt2
import ftc
from ftc import hfv


@pytest.mark.parametrize("V, h, aero, alpha, dT, de, tol", [
    # Wang & Stengel's cruise re-solved with the Mach-15 fits.
    (4590.3, 33528.0, 'mach15', 0.03123, 0.1762, -0.00695, 1e-4),
    # The paper's start, Mach-15 fits and Mach-dependent forms.
    (3750.0, 33500.0, 'mach15', 0.0546, 0.2305, -0.0105, 2e-4),
    (3750.0, 33500.0, 'mach', 0.0522, 0.225, 0.0016, 2e-4),
])
def test_trim_reproduces_the_reference_values(V, h, aero, alpha, dT, de, tol):
    x0, u0 = hfv.trim(V, h, aero=aero)
    assert x0[3] == pytest.approx(alpha, abs=tol)
    assert u0[1] == pytest.approx(dT, abs=5 * tol)
    assert u0[0] == pytest.approx(de, abs=tol)
    f = hfv.create_hfv_iosystem(aero).dynamics(0.0, x0, u0)
    np.testing.assert_allclose(f, 0.0, atol=1e-9)


def test_trim_of_table1_alpha_zero_is_not_an_equilibrium():
    # departure D20: Table 1's alpha = 0 is not a trim at 3750 m/s.
    vehicle = hfv.create_hfv_iosystem()
    x0, u0 = hfv.trim(3750.0, 33500.0)
    x_table = np.array([3750.0, 0.0, 33500.0, 0.0, 0.0])
    assert abs(vehicle.dynamics(0.0, x_table, u0)[1]) > 1e-3


def test_linearisation_has_the_unobservable_v_h_mode():
    vehicle = hfv.create_hfv_iosystem(sensors=False)
    x0, u0 = hfv.trim(3750.0, 33500.0)
    lm = fuzzyt2.linearize(vehicle, x0, u0)
    eig, vec = np.linalg.eig(lm.A)
    k = int(np.argmin(np.abs(eig)))
    assert abs(eig[k]) < 1e-6
    v = np.real(vec[:, k])
    v = v / np.linalg.norm(v) * np.sign(v[2])
    np.testing.assert_allclose(v, [0.19, 0, 0.98, 0, 0], atol=0.02)
    info = design.observability(lm.A, lm.C[[1, 3, 4]])
    assert info['rank'] == 4 and not info['detectable']


def test_variable_structure_area_switches_on():
    vehicle = hfv.create_hfv_iosystem()
    x0, u0 = hfv.trim(3750.0, 33500.0)
    before = vehicle.dynamics(19.9, x0, u0)
    after = vehicle.dynamics(20.0, x0, u0)
    assert np.allclose(before, 0.0, atol=1e-9)
    assert not np.allclose(after, 0.0, atol=1e-6)
    # Trim with the area deployed is another equilibrium.
    xs, us = hfv.trim(3750.0, 33500.0, structure=True)
    assert us[1] != pytest.approx(u0[1], abs=1e-6)


def test_uncertainties_are_parameters():
    x0, u0 = hfv.trim(3750.0, 33500.0)
    heavy = hfv.create_hfv_iosystem(params={'dm': 0.1})
    f = heavy.dynamics(0.0, x0, u0)
    nominal = hfv.create_hfv_iosystem()
    # Heavier: same forces, less acceleration; gravity term unchanged.
    assert f[1] < 0 < nominal.dynamics(0.0, x0, u0)[1] + 1e-12
    g = nominal.dynamics(0.0, x0, u0, params={'drho': 0.06})
    # Thrust and drag both scale with qbar: denser air leaves dV at zero
    # (the root of departure D23), while the extra lift raises gamma.
    assert g[0] == pytest.approx(0.0, abs=1e-9)
    assert g[1] > 1e-4


def test_engine_dynamics_hold_the_trim_throttle():
    vehicle = hfv.create_hfv_iosystem(engine=True)
    x0, u0 = hfv.trim(3750.0, 33500.0)
    x = np.concatenate([x0, [u0[1], 0.0]])
    np.testing.assert_allclose(vehicle.dynamics(0.0, x, u0), 0.0, atol=1e-9)
    assert vehicle.nstates == 7


def test_thrust_branches_agree_below_full_throttle():
    a = hfv.hfv_coefficients(3750.0, 33500.0, 0.05, 0, 0, 0.5)
    b = hfv.hfv_coefficients(3750.0, 33500.0, 0.05, 0, 0, 0.5,
                             thrust='alternate')
    assert a == b
    c = hfv.hfv_coefficients(3750.0, 33500.0, 0.05, 0, 0, 2.0)
    d = hfv.hfv_coefficients(3750.0, 33500.0, 0.05, 0, 0, 2.0,
                             thrust='alternate')
    assert c[2] == pytest.approx(0.0224 + 0.00672)
    assert d[2] == pytest.approx(0.0448 + 0.00336)


@pytest.mark.parametrize("call, message", [
    (lambda: hfv.create_hfv_iosystem(aero='mach20'), "'aero' must be one of"),
    (lambda: hfv.create_hfv_iosystem(thrust='other'),
     "'thrust' must be one of"),
    (lambda: hfv.create_hfv_iosystem(params={'mass_kg': 1.0}),
     r"unknown HFV parameters \['mass_kg'\]"),
    (lambda: hfv.trim(-10.0, 33500.0), "trim needs V > 0"),
    (lambda: hfv.trim(3750.0, 33500.0, params={'S': 1e-3}),
     "no trim found at V = 3750.0"),
])
def test_bad_input(call, message):
    with pytest.raises(ValueError, match=message):
        call()


@pytest.mark.parametrize("premise, tol", [('paper', 0.4), ('speed', 0.25)])
def test_fuzzy_model_approximates_the_nonlinear_one_near_the_start(premise,
                                                                   tol):
    model, info = hfv.hfv_fuzzy_model(premise=premise, structure=None)
    vehicle = hfv.create_hfv_iosystem(sensors=False)
    x_ref, u_ref = info['x_ref'], info['u_ref']
    rng = np.random.default_rng(4)
    scale = np.array([20.0, 0.002, 100.0, 0.002, 0.001])
    rate = 0.1 * np.abs(model.rules[0].A) @ scale      # typical rates
    for dx in rng.uniform(-1, 1, (10, 5)) * scale:
        f_true = vehicle.dynamics(0.0, x_ref + dx, u_ref)
        f_ts = model.dynamics(0.0, dx, np.zeros(2))
        # Two linearisations blend; with the paper's premise the command's
        # model already has 79 % of the weight at the start.
        assert np.all(np.abs(f_ts - f_true) <= tol * np.abs(f_true) + rate)


def test_each_rule_is_exact_at_its_operating_point():
    model, info = hfv.hfv_fuzzy_model(structure=None)
    vehicle = hfv.create_hfv_iosystem(sensors=False)
    x_ref, u_ref = info['x_ref'], info['u_ref']
    for rule, (x_k, u_k) in zip(model.rules, info['points']):
        dx, du = x_k - x_ref, u_k - u_ref
        np.testing.assert_allclose(rule.A @ dx + rule.B @ du + rule.a,
                                   vehicle.dynamics(0.0, x_k, u_k), atol=1e-9)


def test_literal_and_derived_structures():
    lit, _ = hfv.hfv_fuzzy_model(structure='literal')
    np.testing.assert_allclose(lit.structure.A_s, np.eye(5))
    der, info = hfv.hfv_fuzzy_model(structure='derived')
    vehicle = hfv.create_hfv_iosystem(sensors=False)
    x_ref, u_ref = info['x_ref'], info['u_ref']
    # The derived terms reproduce the effect of S_s at the reference.
    jump = vehicle.dynamics(20.0, x_ref, u_ref) - vehicle.dynamics(0.0, x_ref, u_ref)
    np.testing.assert_allclose(der.structure.a_s, jump, atol=1e-12)
    # S_s = 0.1 S scales the aerodynamic entries by 10 % (drag slope dV/da,
    # pitch stiffness dq/da); the kinematic ones (dh = V sin gamma) stay.
    A1 = der.rules[0].A                 # rule 1 sits at the reference
    for i, j in ((0, 3), (4, 3)):
        assert der.structure.A_s[i, j] == pytest.approx(0.1 * A1[i, j],
                                                        rel=1e-3)
    assert der.structure.A_s[2, 1] == pytest.approx(0.0, abs=1e-9)


def test_fuzzy_model_bad_input():
    with pytest.raises(ValueError, match="'premise' must be 'paper' or"):
        hfv.hfv_fuzzy_model(premise='alpha')
    with pytest.raises(ValueError, match="'structure' must be 'literal'"):
        hfv.hfv_fuzzy_model(structure='guess')


def test_the_analysis_of_the_winged_cone_in_scaled_units():
    # In scaled units every sensor's faults are detectable and every set
    # of one or two sensors isolable and estimable, except V&h: without V
    # and h the V-h mode is unobservable (its observer is reduced) and an
    # h bias equals an altitude offset, so V&h is estimable only by dead
    # reckoning from a known start.
    model, _ = hfv.hfv_fuzzy_model(structure='derived')
    scale = np.array([100.0, 0.01, 1000.0, 0.01, 0.01])
    rep = design.diagnosability(model, faults=2, state_scale=scale,
                                output_scale=scale, active=[0.0, 1.0],
                                labels=['V', 'gamma', 'h', 'alpha', 'q'])
    assert all(v.possible for v in rep.detectable.values())
    assert all(v.possible for v in rep.isolable.values())
    assert [rep.name(k) for k, v in rep.observer.items()
            if not v.possible] == ['V&h']
    assert [rep.name(k) for k, v in rep.estimable.items()
            if not v.possible] == ['V&h']
    # With the pitch disturbance estimated as well, the sets with q stay
    # estimable: where Theorem 3 fails for them, the LMI fails, not the
    # model.
    withd = design.diagnosability(
        model, faults=2, state_scale=scale, output_scale=scale,
        disturbance=[0, 0, 0, 0, np.pi / 60], active=[0.0, 1.0],
        labels=['V', 'gamma', 'h', 'alpha', 'q'])
    assert withd.estimable[(4,)].possible and withd.estimable[(3, 4)].possible
    assert not withd.estimable[(0, 2)].possible
    # Weak but present: the slowest estimable sets are an order of
    # magnitude below the best conditioned.
    margins = [v.margin for v in rep.estimable.values() if v.possible]
    assert min(margins) < 0.1 * max(margins)


def test_every_pair_of_the_winged_cone_is_isolable():
    # departure D23: without V and h the V-h mode is unobservable, so that
    # observer is built on the observable part; the nine others are full.
    model, _ = hfv.hfv_fuzzy_model(structure='derived')
    scale = np.array([100.0, 0.01, 1000.0, 0.01, 0.01])
    bank = design.isolation_bank(model, faults=2, decay=0.05, active=0.0,
                                 state_scale=scale, output_scale=scale)
    methods = {obs.faulty: obs.method for obs in bank}
    assert len(bank.isolable) == 10
    assert methods[(0, 2)] == 'observable part'
    assert sum(m == 'full' for m in methods.values()) == 9


def test_literal_structure_makes_theorem1_infeasible_on_the_winged_cone():
    # A_s = I shifts every eigenvalue by +1: no common P_c for both rules.
    model, _ = hfv.hfv_fuzzy_model(structure='literal')
    with pytest.raises(design.InfeasibleDesignError,
                       match="no common solution"):
        design.nominal_controller(model, active=1.0)
    derived, _ = hfv.hfv_fuzzy_model(structure='derived')
    assert design.nominal_controller(derived, active=1.0).margin < 0


def test_reduced_estimator_recovers_v_and_h_faults_under_nominal_control():
    """The paper's faults on the winged cone's T-S model (derived structure):
    the V-h pair is estimated by the reduced augmented observer, and the
    nominal loop is biased as in the paper's Fig. 7 (V near 3820 m/s)."""
    model, info = hfv.hfv_fuzzy_model(structure='derived')
    S = info['sensors']
    D = np.array([0, 0, 0, 0, np.pi / 60])
    F = np.zeros((5, 2))
    F[0, 0] = F[2, 1] = 1
    nom = design.nominal_controller(model, active=1.0)
    # Output scales: the disturbance law works on comparable signals.
    est = design.augmented_observer(model, D, F=F, decay=0.01,
                                    active=[0.0, 1.0],
                                    output_scale=[100, 0.01, 1000, 0.01,
                                                  0.01])
    faults = {'V': ftc.SensorFault('bias', 20.0, 30.0),
              'h': ftc.SensorFault('sinusoid', 25.0, 100.0, omega=1.07,
                                   phase=-2.0)}
    yd = np.array([100.0, 0, 1000.0, 0, 0])
    T = np.linspace(0, 60, 1201)

    def run(tolerant):
        loop = ftc.create_ftc_loop(
            ftc.create_plant_iosystem(model, D=D, sensors=S),
            ftc.create_sensor_iosystem(S, faults),
            ftc.create_fuzzy_controller_iosystem(model, nom, ftc=tolerant,
                                                 D=D),
            disturbance=ftc.create_disturbance_iosystem(
                lambda t: 0.04 * np.sin(1.05 * t + 2.64)),
            reference=ftc.create_reference_iosystem(
                yd, [f"yd_{s}" for s in S]),
            estimator=ftc.create_augmented_observer_iosystem(model, est,
                                                             sensors=S))
        return ftc.simulate(loop, T, ftc.initial_state(loop, np.zeros(5),
                                                       yd), method='fused')
    resp, resp_ftc = run(False), run(True)
    fV = ftc.rmse(resp, 'est_xfw_V', lambda t: np.where(t >= 20, 30.0, 0),
                  after=30.0)
    fh = ftc.rmse(resp, 'est_xfw_h', lambda t: np.where(
        t >= 25, 100 * np.sin(1.07 * t - 2), 0.0), after=30.0)
    assert fV < 0.01 * 30 and fh < 0.01 * 100
    # Nominal control tracks the biased measurement: V is 30 m/s short.
    V_end = ftc.signal(resp, 'y_V')[-200:].mean()
    assert V_end == pytest.approx(100.0 - 30.0, abs=2.0)
    dhat = ftc.rmse(resp_ftc, 'est_dhat',
                    lambda t: 0.04 * np.sin(1.05 * t + 2.64), after=30.0)
    assert dhat < 0.1 * 0.04
    # FTC (y_c = y_f - xhat_fw) restores both commands.
    for name, cmd in (('y_V', 100.0), ('y_h', 1000.0)):
        assert ftc.rmse(resp_ftc, name, cmd, after=40.0) < \
            ftc.rmse(resp, name, cmd, after=40.0) / 5


def test_deviation_plant_is_the_winged_cone_about_the_trim():
    x0, u0 = hfv.trim(3750.0, 33500.0)
    vehicle = hfv.create_hfv_iosystem()
    dev = ftc.create_deviation_iosystem(vehicle, x0, u0)
    dx, du = np.array([5.0, 1e-3, 20.0, 2e-3, 1e-3]), np.array([1e-3, 0.01])
    assert np.allclose(dev.dynamics(25.0, dx, du, dev.params),
                       vehicle.dynamics(25.0, x0 + dx, u0 + du,
                                        vehicle.params))
    assert np.allclose(dev.output(0.0, dx, du), dx)
    assert ftc.event_times(dev) == ftc.event_times(vehicle) == [20.0]
    assert dev.ftc.feedthrough == frozenset()
    with pytest.raises(ValueError, match="'u_ref' must be 2 finite"):
        ftc.create_deviation_iosystem(vehicle, x0, [0.0, np.nan])


def test_uncertain_fuzzy_plant_keeps_the_nominal_coordinates():
    model, info = hfv.hfv_fuzzy_model(structure='derived')
    pert, _ = hfv.hfv_fuzzy_model(structure='derived',
                                  params={'dm': 0.1, 'dS': -0.1},
                                  operating=info)
    # At the nominal trim the perturbed vehicle is no longer in
    # equilibrium: its affine terms carry the trim error.
    vehicle = hfv.create_hfv_iosystem(params={'dm': 0.1, 'dS': -0.1})
    f = vehicle.dynamics(0.0, info['x_ref'], info['u_ref'])
    assert np.allclose(pert.rules[0].a, f, rtol=1e-6, atol=1e-9)
    assert abs(f[1]) > 1e-5          # lift no longer balances weight
    assert np.allclose(model.rules[0].a, 0, atol=1e-9)


@pytest.fixture(scope='module')
def curved():
    return hfv.hfv_fuzzy_model(structure='derived', premise='speed',
                               curvature=0.1)


def test_curvature_term_removes_the_second_order_error_in_dv(curved):
    model, info = curved
    plain, _ = hfv.hfv_fuzzy_model(structure='derived', premise='speed')
    vehicle = hfv.create_hfv_iosystem(sensors=False)
    x_ref, u_ref = info['x_ref'], info['u_ref']
    for da in (-0.04, 0.02, 0.05):
        x = np.zeros(5)
        x[3] = da
        truth = vehicle.dynamics(0.0, x_ref + x, u_ref)[0]
        err_plain = plain.dynamics(0.0, x, np.zeros(2))[0] - truth
        err = model.dynamics(0.0, x, np.zeros(2))[0] - truth
        # The plain model misses ~k/2 da^2 (0.3 m/s^2 at 0.047 rad); the
        # curvature term leaves the blend's third-order remainder.
        assert abs(err_plain) > 0.1 * da ** 2 / 0.047 ** 2 * 0.3
        assert abs(err) < 0.15 * abs(err_plain)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-0.3, 0.3), min_size=2, max_size=2),
       st.floats(0.0, 40.0))
def test_curvature_term_honours_its_declared_lipschitz_map(curved, alphas, t):
    model, _ = curved
    for rule in model.rules:
        E, G = rule.lipschitz_map
        a, b = np.zeros(5), np.zeros(5)
        a[3], b[3] = alphas
        a[0], b[1] = 50.0, -0.01          # states g does not read
        diff = rule.g(a, t) - rule.g(b, t)
        assert np.allclose(diff, E @ (E.T @ diff))   # enters dV/dt only
        assert np.linalg.norm(diff) <= rule.lipschitz * np.linalg.norm(
            G @ (a - b)) * (1 + 1e-9) + 1e-12


def test_curvature_must_be_a_positive_angle():
    with pytest.raises(ValueError, match="'curvature' must be a positive"):
        hfv.hfv_fuzzy_model(curvature=-0.1)
