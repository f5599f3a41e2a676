"""The T-S model's error against the winged cone (`ftc.hfv.envelope`):
its signals against the vehicle's and the model's own right-hand sides,
the corners that bound every parameter inside the box, and the refusals."""

import itertools
from types import SimpleNamespace

import numpy as np
import pytest

import design
from ftc import hfv
from ftc.hfv import envelope
from ftc.hfv.scenario import _UNCERTAIN
from ftc.hfv.vehicle import create_hfv_iosystem, hfv_fuzzy_model


@pytest.fixture(scope='module')
def case():
    # The nonlinear scenario cut to 24 s (past the switch at 20 s), with
    # the parts of `design_case` the signals use: the models, their
    # operating points and the nominal controller.
    sc = dict(hfv.load_scenario('nonlinear'), final_time=24.0)
    m, st = sc['model'], sc['structure']
    spec = dict(reference=tuple(m['reference']),
                points=[tuple(p) for p in m['points']],
                premise=m['premise'], structure=st['kind'],
                switch_time=st['switch_time'], aero=m['aero'],
                thrust=m['thrust'])
    model, info = hfv_fuzzy_model(curvature=m['curvature'], **spec)
    plain = hfv_fuzzy_model(operating=info, **spec)[0]
    nominal = design.nominal_controller(model, active=1.0)
    designs = SimpleNamespace(model=model, plain=plain, info=info,
                              structure=st['kind'],
                              method=SimpleNamespace(nominal=nominal))
    return sc, designs


def _vehicle(sc, theta):
    m = sc['model']
    return create_hfv_iosystem(
        m['aero'], m['thrust'], sensors=False,
        params=dict(theta, switch_time=sc['structure']['switch_time']))


def test_signals_are_the_vehicle_minus_the_plain_model(case, monkeypatch):
    # On states and controls of our choosing (the run replaced), each
    # corner's signal is the winged cone's right-hand side at that corner
    # minus the plain T-S model's own right-hand side, column by column.
    sc, designs = case
    xr, ur = (np.asarray(designs.info[k], dtype=float)
              for k in ('x_ref', 'u_ref'))
    rng = np.random.default_rng(3)
    T = np.array([0.0, 5.0, 19.9, 20.0, 23.0])
    X = rng.normal(size=(5, T.size)) * np.array(
        [[5.0], [1e-3], [2e-3], [1e-3], [50.0]])
    U = rng.normal(size=(ur.size, T.size)) * 0.01
    monkeypatch.setattr(envelope, '_nominal_run',
                        lambda *a: (T, X, U))
    step, (W0, W) = envelope.model_error_signals(sc, designs, [0.0, 0.05],
                                                 step=0.25)
    assert step == 0.25
    assert W0.shape == (1, 5, T.size) and W.shape == (2 ** 7, 5, T.size)
    corners = list(itertools.product((-0.05, 0.05), repeat=len(_UNCERTAIN)))
    params = dict(switch_time=sc['structure']['switch_time'])
    for c, signs in [(0, None), (5, corners[5]), (127, corners[127])]:
        plant = _vehicle(sc, {} if signs is None else
                         dict(zip(_UNCERTAIN, signs)))
        got = W0[0] if signs is None else W[c]
        for k, t in enumerate(T):
            f = plant.updfcn(t, X[:, k] + xr, U[:, k] + ur, plant.params)
            f_ts = designs.plain.dynamics(t, X[:, k], U[:, k], params)
            assert np.allclose(got[:, k], f - f_ts, rtol=1e-9, atol=1e-12)


def test_the_corners_bound_every_parameter_inside_the_box(case):
    # The reason corners suffice: at each state the error's entries over
    # the box are extreme at its corners.  Random interior parameters stay
    # inside the corners' range along the real nominal run.
    sc, designs = case
    box, step = 0.1, 0.5
    _, (W,) = envelope.model_error_signals(sc, designs, [box], step=step)
    assert W.shape == (2 ** 7, 5, int(24.0 / step) + 1)
    assert np.isfinite(W).all()
    lo, hi = W.min(axis=0), W.max(axis=0)
    xr, ur = (np.asarray(designs.info[k], dtype=float)
              for k in ('x_ref', 'u_ref'))
    # The run's states, as the module computes them.
    nominal = _vehicle(sc, {})
    T, X, U = envelope._nominal_run(
        sc, designs, envelope.create_deviation_iosystem(
            nominal, xr, ur, name='hfv_plant'), step)
    params = dict(switch_time=sc['structure']['switch_time'])
    rng = np.random.default_rng(7)
    for _ in range(4):
        theta = dict(zip(_UNCERTAIN, rng.uniform(-box, box, len(_UNCERTAIN))))
        plant = _vehicle(sc, theta)
        for k in (0, 20, 41, 48):
            x, u = X[:, k] + xr, U[:, k] + ur
            w = plant.updfcn(T[k], x, u, plant.params) - \
                designs.plain.dynamics(T[k], X[:, k], U[:, k], params)
            tol = 1e-9 * (1.0 + np.abs(w))
            assert np.all(w >= lo[:, k] - tol), (theta, k)
            assert np.all(w <= hi[:, k] + tol), (theta, k)


@pytest.mark.parametrize('boxes', [[-0.1], [1.0], [np.nan], [0.0, np.inf]])
def test_boxes_outside_zero_to_one_are_refused_before_any_work(boxes):
    # No scenario or design is read before the check.
    with pytest.raises(ValueError, match=r"'boxes' must be in \[0, 1\)"):
        envelope.model_error_signals(None, None, boxes)


def test_on_the_fuzzy_plant_the_signals_are_the_perturbed_model_minus_the_plain(
        case, monkeypatch):
    # The T-S plant: at the box's centre the error is the estimators'
    # model (with its alpha-curvature terms g_i) minus the plain model;
    # at a corner, the T-S model of the perturbed vehicle (with its g_i)
    # minus the plain model, column by column and on both sides of the
    # switch.
    sc, designs = case
    sc = dict(sc, plant='fuzzy')
    rng = np.random.default_rng(5)
    T = np.array([0.0, 7.0, 19.9, 20.0, 23.0])
    X = rng.normal(size=(5, T.size)) * np.array(
        [[5.0], [1e-3], [2e-3], [3e-2], [50.0]])
    U = rng.normal(size=(designs.model.ninputs, T.size)) * 0.01
    monkeypatch.setattr(envelope, '_nominal_run', lambda *a: (T, X, U))
    _, (W0, W) = envelope.model_error_signals(sc, designs, [0.0, 0.05])
    assert W0.shape == (1, 5, T.size) and W.shape == (2 ** 7, 5, T.size)
    corners = list(itertools.product((-0.05, 0.05), repeat=len(_UNCERTAIN)))
    params = dict(switch_time=sc['structure']['switch_time'])
    for got, plant in [
            (W0[0], designs.model),
            (W[9], envelope.fuzzy_plant(sc, designs.info, designs.structure,
                                        dict(zip(_UNCERTAIN, corners[9]))))]:
        for k, t in enumerate(T):
            f = plant.dynamics(t, X[:, k], U[:, k], params)
            f_ts = designs.plain.dynamics(t, X[:, k], U[:, k], params)
            assert np.allclose(got[:, k], f - f_ts, rtol=1e-9, atol=1e-12)
    # The curvature terms act on dV/dt only, and are not all zero here.
    assert np.abs(W0[0, 1:]).max() == 0 and np.abs(W0[0, 0]).max() > 0


def test_fault_runs_cover_every_kind_sign_and_onset():
    # Two ignored sensors of the nonlinear scenario (80 s, switch at
    # 20 s, fault band 0.5-2 rad/s): 3 kinds x 2 onsets x 4 sign patterns,
    # both sensors faulty in every run, the ramp reaching its magnitude at
    # the end of the run, the sinusoid at sqrt(0.5 * 2) = 1 rad/s.
    sc = hfv.load_scenario('nonlinear')
    top = [50.0, 0.015, 200.0, 0.04, 0.04]
    runs = envelope.fault_runs(sc, [1, 2], top)
    assert len(runs) == 24
    seen = set()
    for table in runs:
        assert set(table) == {'gamma', 'h'}
        (kg, tg), (kh, th) = [(f.kind, f.onset) for f in table.values()]
        assert kg == kh and tg == th and tg in (0.0, 20.0)
        for name, j in (('gamma', 1), ('h', 2)):
            f = table[name]
            size = top[j] / (80.0 - f.onset) if f.kind == 'ramp' else top[j]
            assert abs(f.magnitude) == pytest.approx(size, rel=1e-12)
            if f.kind == 'sinusoid':
                assert f.omega == pytest.approx(1.0)
        seen.add((kg, tg, np.sign(table['gamma'].magnitude),
                  np.sign(table['h'].magnitude)))
    assert len(seen) == 24
    # Without a variable structure the runs start at 0 only.
    flat = dict(sc, structure=dict(sc['structure'], kind='none'))
    assert len(envelope.fault_runs(flat, [0], top)) == 6


def test_a_fault_run_leaves_the_signals_alone_until_its_onset(case):
    # The faulty run is the fault-free one until the fault begins; after,
    # the nominal controller reads the fault, the loop moves, and so does
    # the model error.  The fault-free table reproduces the default call.
    sc, designs = case
    step = 0.5
    _, (W0,) = envelope.model_error_signals(sc, designs, [0.0], step=step)
    fault = {'V': envelope.SensorFault('bias', 10.0, 30.0)}
    _, (W,) = envelope.model_error_signals(sc, designs, [0.0], step=step,
                                           faults=[{}, fault])
    assert W.shape == (2,) + W0.shape[1:]
    np.testing.assert_array_equal(W[0], W0[0])
    before = np.arange(W.shape[2]) * step < 10.0
    np.testing.assert_allclose(W[1][:, before], W0[0][:, before],
                               rtol=1e-6, atol=1e-9)
    scale = np.abs(W0[0]).max(axis=1, keepdims=True)
    assert (np.abs(W[1][:, ~before] - W0[0][:, ~before]) / scale).max() > 0.1
    with pytest.raises(ValueError, match="'faults' must list at least one"):
        envelope.model_error_signals(sc, designs, [0.0], faults=[])


def test_model_error_size_is_the_largest_error_over_the_fault_box(case):
    # For the observer ignoring V and h: the largest |f - f_TS| over the
    # measured state and the four corners V +- 50, h +- 200 about it, per
    # state, from the vehicle's and the plain model's own right-hand
    # sides; the observer ignoring gamma and q reads its own corners.
    sc, designs = case
    top = [50.0, 0.015, 200.0, 0.04, 0.04]
    size = envelope.model_error_size(sc, designs, [(0, 2), (1, 4)], top)
    xr, ur = (np.asarray(designs.info[k], dtype=float)
              for k in ('x_ref', 'u_ref'))
    rng = np.random.default_rng(11)
    params = dict(switch_time=sc['structure']['switch_time'])
    plant = _vehicle(sc, {})
    for t in (3.0, 21.0):
        y = rng.normal(size=5) * np.array([5.0, 1e-3, 30.0, 2e-3, 1e-3])
        u = rng.normal(size=ur.size) * 0.01
        got = size(t, y, u)
        assert got.shape == (2, 5)
        for row, (S, signs) in enumerate((((0, 2), itertools.product(
                (-1, 1), repeat=2)), ((1, 4), itertools.product(
                    (-1, 1), repeat=2)))):
            want = np.zeros(5)
            for sg in [(0, 0)] + list(signs):
                x = y.copy()
                x[list(S)] += np.asarray(sg) * np.asarray(top)[list(S)]
                w = plant.updfcn(t, x + xr, u + ur, plant.params) - \
                    designs.plain.dynamics(t, x, u, params)
                want = np.maximum(want, np.abs(w))
            np.testing.assert_allclose(got[row], want, rtol=1e-9,
                                       atol=1e-12)
    # With a box, the vehicle's corner is not known: the largest over
    # the corners.
    boxed = envelope.model_error_size(sc, designs, [(1, 4)], top, box=0.05)
    want = np.zeros(5)
    for theta in itertools.product((-0.05, 0.05), repeat=len(_UNCERTAIN)):
        v = _vehicle(sc, dict(zip(_UNCERTAIN, theta)))
        for sg in [(0, 0)] + list(itertools.product((-1, 1), repeat=2)):
            x = y.copy()
            x[[1, 4]] += np.asarray(sg) * np.asarray(top)[[1, 4]]
            want = np.maximum(want, np.abs(
                v.updfcn(t, x + xr, u + ur, v.params) -
                designs.plain.dynamics(t, x, u, params)))
    np.testing.assert_allclose(boxed(t, y, u)[0], want, rtol=1e-9,
                               atol=1e-12)
    with pytest.raises(ValueError, match="'magnitude' must be 5 "
                                         "nonnegative"):
        envelope.model_error_size(sc, designs, [(0, 2)], [1.0, -1.0])
    with pytest.raises(ValueError, match="on the T-S plant the plain "
                                         "model is the nominal plant"):
        envelope.model_error_size(dict(sc, plant='fuzzy'), designs,
                                  [(0, 2)], top)
    with pytest.raises(ValueError, match="'box' must be in"):
        envelope.model_error_size(sc, designs, [(0, 2)], top, box=1.0)


@pytest.mark.parametrize('curvature', [0.0, None])
def test_on_the_fuzzy_plant_the_size_is_the_largest_over_the_box(
        case, curvature):
    # The T-S plant at an unknown corner of the box: the size is the
    # largest |f_c - f_TS| over the corners' perturbed T-S models and the
    # fault box of the ignored sensors, from each model's own right-hand
    # side.  Without curvature terms the block stacks the rule matrices'
    # differences; with them it evaluates each corner's model.
    sc, designs = case
    sc = dict(sc, plant='fuzzy')
    if curvature is not None:
        sc['model'] = dict(sc['model'], curvature=curvature)
    box, top = 0.05, [50.0, 0.015, 200.0, 0.04, 0.04]
    size = envelope.model_error_size(sc, designs, [(0, 2)], top, box=box)
    plants = [envelope.fuzzy_plant(sc, designs.info, designs.structure,
                                   dict(zip(_UNCERTAIN, signs)))
              for signs in itertools.product((-box, box),
                                             repeat=len(_UNCERTAIN))]
    assert bool(plants[0].nonlinear_terms) == (curvature is None)
    params = dict(switch_time=sc['structure']['switch_time'])
    rng = np.random.default_rng(12)
    for t in (3.0, 21.0):
        y = rng.normal(size=5) * np.array([5.0, 1e-3, 30.0, 2e-3, 1e-3])
        u = rng.normal(size=designs.plain.ninputs) * 0.01
        want = np.zeros(5)
        for sg in [(0, 0)] + list(itertools.product((-1, 1), repeat=2)):
            x = y.copy()
            x[[0, 2]] += np.asarray(sg) * np.asarray(top)[[0, 2]]
            f_ts = designs.plain.dynamics(t, x, u, params)
            for plant in plants:
                want = np.maximum(want, np.abs(
                    plant.dynamics(t, x, u, params) - f_ts))
        np.testing.assert_allclose(size(t, y, u)[0], want, rtol=1e-9,
                                   atol=1e-12)
        assert want.max() > 0
