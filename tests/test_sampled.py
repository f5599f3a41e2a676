"""The sampled stack (ftc.sampled) on the 4-sensor example: the same laws
as the continuous blocks, diagnosis equal to the continuous loop at 1 ms
and 10 ms, export, and the refusals.  The fixed-step runner's
python-control form and the threshold floors are tested in
tests/test_fixedstep.py, the exported kernel in tests/test_kernel.py."""

import copy
import json

import numpy as np
import pytest

import ftc
from ftc import sampled

HORIZON = 25.0          # x1 bias from 10 s, x3 sinusoid from 15 s


@pytest.fixture(scope='module')
def ex():
    return ftc.examples.four_sensor_example()


@pytest.fixture(scope='module')
def grid():
    return np.linspace(0.0, HORIZON, int(HORIZON * 100) + 1)


@pytest.fixture(scope='module')
def continuous(ex, grid):
    return ftc.simulate(ex.loop, grid, ex.X0, method='fused')


def _figures(resp, ex):
    """The diagnosis figures the issue compares."""
    iso_set, iso_t = ftc.isolation_decision(resp, ex.states)
    bias = ex.faults['x1']
    return dict(
        alarm=ftc.alarm_time(resp), iso_set=iso_set, iso_t=iso_t,
        fault_rmse=ftc.rmse(resp, 'est_xfw_x1',
                            lambda t: np.where(np.asarray(t) >= bias.onset,
                                               bias.magnitude, 0.0),
                            after=bias.onset + 3.0),
        tracking=ftc.rmse(resp, 'y_x1', ex.yd[0], after=5.0))


def test_step_gives_the_blocks_outputs(ex):
    # At arbitrary states the stack's control and diagnosis are the
    # continuous blocks' own outputs (up to the grade table's error).
    stack = ftc.sample_stack(ex.loop, 0.01)
    fused = ftc.FusedLoop(ex.loop)
    lab = list(ex.loop.output_labels)
    rng = np.random.default_rng(3)
    for t in (0.0, 12.0, 17.5):
        X = ex.X0 + 0.2 * rng.normal(size=ex.X0.size)
        out = fused.outputs(t, X, np.zeros(ex.loop.ninputs))
        ym = out[[lab.index(f"ym_{s}") for s in ex.states]]
        yd = out[[lab.index(f"yd_{s}") for s in ex.states]]
        _, u, diag = stack.step(stack.initial_state(X), ym, t, yd)
        want_u = out[[lab.index(s) for s in stack.control_labels]]
        want_d = out[[lab.index(s) for s in stack.diagnosis_labels]]
        assert np.allclose(u, want_u, atol=1e-6)
        assert np.allclose(diag, want_d, atol=1e-9)


def test_update_is_the_blocks_law(ex):
    # The update matrices read from a block reproduce its own updfcn at a
    # point and grades other than those they were read and checked at.
    blk = ex.isolation
    model = blk.ftc.model
    na = len(blk.observers) * model.nstates       # the observers' states
    L, pairs = sampled._update_law(blk, model, na, [(0.0,)],
                                   [], sampled._Clock(),
                                   np.random.default_rng(0))
    rng = np.random.default_rng(11)
    x, w = rng.normal(size=na), rng.normal(size=blk.ninputs)
    h = np.array([0.3, 0.7])
    with sampled._Pinned(model) as pin:
        pin.h = h
        want = blk.updfcn(-5.0, np.concatenate(
            [x, np.zeros(blk.nstates - na)]), w,
            blk._current_params)[:na]
    got = np.einsum('p,pab,b->a', sampled._pair_weights(h, pairs), L[0],
                    np.concatenate([x, w, [1.0]]))
    assert np.allclose(got, want, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize('Ts', [0.001, 0.01])
def test_diagnosis_equals_continuous(ex, grid, continuous, Ts):
    # Stated tolerances: the alarm within one output step and one sample,
    # the same decided set within 0.05 s, fault-estimate and tracking RMSE
    # within 5 % (plus a small absolute floor).
    resp = ftc.simulate_sampled(ex.loop, grid, ex.X0, sample_time=Ts)
    a, b = _figures(continuous, ex), _figures(resp, ex)
    assert a['alarm'] is not None and \
        abs(a['alarm'] - b['alarm']) <= 0.01 + Ts + 1e-9
    assert a['iso_set'] == b['iso_set'] == ['x1', 'x3']
    assert abs(a['iso_t'] - b['iso_t']) <= 0.05
    for key in ('fault_rmse', 'tracking'):
        assert abs(a[key] - b[key]) <= 0.05 * a[key] + 2e-3, key


def test_the_plausibility_fade_is_the_same_sampled(ex, grid):
    # x1's bias (1.0 from 10 s) limited at 0.6: once {x1, x3} is decided
    # the compensated estimate is e (2 - e / 0.6), 0.2-0.45 for an
    # estimate e of 0.9-1.1, in both forms (the kernel fades the affine
    # output map it exports, with the block's own `plausibility`).
    est = ftc.create_augmented_observer_iosystem(
        ex.model, dict(zip(ex.estimator.faulty_sets,
                           ex.estimator.designs)), select='iso_set',
        fault_limit=[0.6, np.inf, np.inf, np.inf])
    loop = ftc.create_ftc_loop(
        ex.plant, ex.sensors, ex.controller, disturbance=ex.disturbance_block,
        reference=ex.reference, detector=ex.detector,
        isolation=ex.isolation, estimator=est, pi_observer=ex.pi_observer)
    tail = grid >= HORIZON - 2.0
    means = []
    for resp in (ftc.simulate(loop, grid, ex.X0, method='fused'),
                 ftc.simulate_sampled(loop, grid, ex.X0, sample_time=0.01)):
        assert ftc.isolation_decision(resp, ex.states)[0] == ['x1', 'x3']
        means.append(np.mean(ftc.signal(resp, 'est_xfw_x1')[tail]))
    assert 0.2 <= means[0] <= 0.45
    assert abs(means[0] - means[1]) <= 0.02


def test_a_rule_unstable_in_its_own_law_is_inherited_and_warned(ex):
    # A PI baseline whose first rule's error dynamics grow (M + I): the
    # sampled form keeps it, as stable as the block, and says so.  (The
    # paper's case no longer has such a block: its {V, alpha} baseline
    # was one, now refused at design, departure D37.)
    designs = {}
    for key, res in zip(ex.pi_observer.faulty_sets, ex.pi_observer.designs):
        bad = copy.deepcopy(res)
        bad.gains['M'][0] = bad.gains['M'][0] + np.eye(len(bad.gains['M'][0]))
        designs[key] = bad
    pio = ftc.create_pi_observer_iosystem(ex.model, designs,
                                          select='iso_set')
    loop = ftc.create_ftc_loop(
        ex.plant, ex.sensors, ex.controller, disturbance=ex.disturbance_block,
        reference=ex.reference, detector=ex.detector,
        isolation=ex.isolation, estimator=ex.estimator, pi_observer=pio)
    with pytest.warns(ftc.UnstableRuleWarning, match="'pi_observer'"):
        ftc.sample_stack(loop, 0.01)


def test_export_and_load(ex, tmp_path):
    stack = ftc.sample_stack(ex.loop, 0.01)
    npz, js = stack.save(tmp_path / 'gains')
    desc = json.loads(js.read_text())
    assert desc['sample_time'] == 0.01
    assert desc['input_labels'][:4] == [f"ym_{s}" for s in ex.states]
    assert desc['arrays']['det.Phi']['shape'] == \
        list(stack.arrays['det.Phi'].shape)
    again = ftc.load_stack(npz)
    x = stack.initial_state(ex.X0)
    rng = np.random.default_rng(0)
    for k in range(5):
        y = rng.normal(size=4)
        a = stack.step(x, y, 0.01 * k, ex.yd)
        b = again.step(x, y, 0.01 * k, ex.yd)
        assert all(np.array_equal(p, q) for p, q in zip(a, b))
        x = a[0]


def test_too_large_sample_time_is_refused(ex):
    with pytest.raises(ftc.SampleTimeError, match=r"rule R\d .*spectral "
                       r"radius \d+\.\d+ > 1"):
        ftc.sample_stack(ex.loop, 5.0)


def test_arguments_are_named(ex):
    with pytest.raises(ValueError, match="'sample_time'"):
        ftc.sample_stack(ex.loop, -1.0)
    with pytest.raises(TypeError, match="'loop'"):
        ftc.sample_stack(ex.plant, 0.01)
    stack = ftc.sample_stack(ex.loop, 0.01)
    with pytest.raises(ValueError, match="'T'"):
        ftc.simulate_sampled(ex.loop, [0.0, 0.015], ex.X0, stack=stack)
    with pytest.raises(ValueError, match="'reference'"):
        stack.step(stack.initial_state(ex.X0), np.zeros(4), 0.0)
    with pytest.raises(ValueError, match="'y_measured'"):
        stack.step(stack.initial_state(ex.X0), np.zeros(3), 0.0, ex.yd)
