"""The method's design set, keyed by faulty set: an estimator block follows
the decided set's own design, whatever failed before it."""

from types import SimpleNamespace

import numpy as np
import pytest

import design
import ftc
from ftc.examples import four_sensor_model

STATES = ['x1', 'x2', 'x3', 'x4']
#: The method's design set of the 4-sensor example, disturbance on x1.
_OPTIONS = dict(
    D=[1.0, 0.0, 0.0, 0.0], faults=2,
    nominal_options=dict(active=0.0),
    detection_options=dict(decay=0.3, active=0.0),
    bank_options=dict(decay=0.3, active=0.0),
    estimator_options=dict(decay=0.2, form='diagonal'),
    pi_options=dict(decay=0.2), ftc_options=dict(active=0.0),
    labels=STATES)


@pytest.fixture(scope='module')
def method():
    # The disturbance enters x1, so with the paper's block-diagonal form
    # of Theorem 3 (form='diagonal') it cannot be told from a fault on
    # sensor x1 in the derivative of the residual: the first sets, (0,)
    # and (0, k), have no estimator (the coupled form, D32, has one).
    model = four_sensor_model()
    return model, design.method_designs(model, **_OPTIONS)


def test_every_set_is_recorded_under_its_name(method):
    _, md = method
    assert md.sets[0] == (0,) and len(md.sets) == 10
    assert md.estimators[(0,)] is None
    assert not md.record['theorem3[x1]']['feasible']
    assert 'error' in md.record['theorem3[x1]']
    assert md.record['theorem3[x2]']['feasible']
    assert md.estimators[md.key(['x3', 'x2'])].info['faulty'] == (1, 2)
    with pytest.raises(ValueError, match="unknown sensor 'x9'"):
        md.key(['x9'])


def test_designs_in_worker_processes_are_the_serial_ones(method):
    # The faulty sets' designs solved side by side (forked workers) are
    # the serial ones to the last bit, recorded in the same order, with
    # the infeasible sets recorded as such.
    model, md = method
    par = design.method_designs(model, **_OPTIONS, workers=2)
    assert list(par.record) == list(md.record)
    for key, rec in md.record.items():
        assert par.record[key]['feasible'] == rec['feasible']
        assert par.record[key]['margin'] == rec['margin']
    for table in ('estimators', 'pi_observers', 'ftc'):
        for key, res in getattr(md, table).items():
            other = getattr(par, table)[key]
            assert (res is None) == (other is None)
            if res is not None:
                for name, val in res.variables.items():
                    assert np.array_equal(other.variables[name], val)


def test_a_decision_runs_the_design_of_the_decided_set(method):
    # Regression: designs passed by position made a decision for (1,) run
    # the design built for (0,) once (0,) had none.
    model, md = method
    blk = ftc.create_augmented_observer_iosystem(model, md.estimators,
                                                 select='iso_set')
    assert (0,) not in blk.faulty_sets
    rng = np.random.default_rng(4)
    x = rng.normal(size=blk.nstates)
    y = rng.normal(size=4)
    nu, n = model.ninputs, model.nstates
    for key in [(1,), (2, 3), (1, 3)]:
        u = np.concatenate([np.zeros(nu), y, [ftc.set_mask(key)]])
        out = blk.outfcn(0.0, x, u, blk.params)
        res = md.estimators[key]
        k = blk.faulty_sets.index(key)
        N = max(d.gains['M'][0].shape[0] for d in blk.designs)
        per = N + 1 + 4 + 1                   # xi, dhat, w, ddhat_f
        own = res.gains['M'][0].shape[0]
        xi = x[k * per:k * per + own]
        xau = xi + res.gains['V'] @ y
        np.testing.assert_allclose(out[:n], xau[:n], atol=1e-12)
        np.testing.assert_allclose(out[n:n + 4],
                                   res.gains['C_au'][:, n:] @ xau[n:],
                                   atol=1e-12)
    # A set without a design gives no estimates.
    u = np.concatenate([np.zeros(nu), y, [ftc.set_mask((0,))]])
    assert not np.any(blk.outfcn(0.0, x, u, blk.params))


def test_bad_sets_and_fault_counts_are_refused():
    model = four_sensor_model()
    with pytest.raises(ValueError, match="'faults' must be an integer"):
        design.method_designs(model, [1.0, 0, 0, 0], faults=2.5)
    with pytest.raises(ValueError, match="'faulty' must be distinct"):
        design.method_designs(model, [1.0, 0, 0, 0], sets=[(0, 0)])
    with pytest.raises(ValueError, match="'labels' must be 4 distinct"):
        design.method_designs(model, [1.0, 0, 0, 0], labels=['a', 'a'])


def test_a_set_that_cannot_meet_the_rate_is_designed_at_the_fastest_it_can():
    # The case study's ladder of decays: the requested rate, then down by
    # factors of sqrt(10) to the floor; none without a floor.
    from ftc.hfv.casestudy import _decay_ladder
    assert np.allclose(_decay_ladder(0.5, 0.003),
                       [0.5, 0.5 / 10 ** 0.5, 0.05, 0.05 / 10 ** 0.5, 0.005,
                        0.003])
    assert _decay_ladder(0.01, None) == [0.01]
    assert _decay_ladder(0.01, 0.01) == [0.01]
    # The record names the decay of the variant that won, and why the
    # faster ones were rejected.
    def fn(decay):
        if decay > 0.1:
            raise design.InfeasibleDesignError('demo', 'PrimalInfeasible')
        return SimpleNamespace(margin=-1e-7, info={})
    record = {}
    design.method._recorded(record, 'theorem3[V&q]', fn,
                            [dict(decay=r) for r in _decay_ladder(0.5, 0.01)])
    rec = record['theorem3[V&q]']
    assert rec['feasible'] and rec['variant'] == 2
    assert rec['decay'] == pytest.approx(0.05)
    assert len(rec['rejected']) == 2 and 'PrimalInfeasible' in rec['rejected'][0]


def test_an_observer_own_bound_options_change_only_its_thresholds(method):
    # observer_options give one bank observer its own model error (as the
    # case study gives each its runs with faults on its ignored sensors):
    # that observer's bound is the one residual_bound computes with them,
    # every other observer's is the common one.
    model, md = method
    D = _OPTIONS['D']
    common = dict(model_error=[0.0, 0.0, 0.0, 0.0], d_bound=0.1)
    _, base = md.residual_bounds(model, D, **common)
    own = dict(model_error=[0.0, 0.0, 0.0, 0.5])
    _, bank = md.residual_bounds(model, D, observer_options={
        ('x1', 'x2'): own}, **common)
    target = md.key(('x1', 'x2'))
    expected = design.residual_bound(
        next(o.result for o in md.bank if o.faulty == target), model, D,
        **dict(common, **own))
    np.testing.assert_allclose(bank[target].model_error,
                               expected.model_error, rtol=1e-12)
    assert bank[target].model_error.max() > 0.0
    for k, b in bank.items():
        if k != target:
            np.testing.assert_array_equal(b.model_error, base[k].model_error)
    # The bank's hypotheses are the pairs: a triple has no observer.
    with pytest.raises(ValueError,
                       match="names the set x1&x2&x3, which has no"):
        md.residual_bounds(model, D, observer_options={(0, 1, 2): own},
                           **common)


def test_a_pi_baseline_worse_than_no_estimate_goes_on_to_slower_disks(
        monkeypatch):
    # The PI baseline's group (departure D37): its members are solved in
    # order until one beats no estimate (score below 1), and the best of
    # those solved wins.  Here on the 4-sensor example, the disk of radius
    # 4 is scored 3 (worse than no estimate), radius 2 is infeasible,
    # radius 1 scores 0.5: radius 1 is kept and radius 0.5 is never solved.
    model = four_sensor_model()
    solved = []
    fake = {4.0: 3.0, 1.0: 0.5, 0.5: 0.1}

    def score(res, faulty):
        return fake[res.info['max_modulus']]
    radii = [4.0, 2.0, 1.0, 0.5]
    opts = dict(_OPTIONS, sets=[(1, 2)], pi_options=[[
        dict(decay=0.2, objective='disturbance', max_modulus=r)
        for r in radii]])
    real = design.method.pi_observer

    def pi(*args, **kw):
        solved.append(kw['max_modulus'])
        if kw['max_modulus'] == 2.0:
            raise design.InfeasibleDesignError('PI observer', 'demo')
        return real(*args, **kw)
    monkeypatch.setattr(design.method, 'pi_observer', pi)
    md = design.method_designs(model, **opts, pi_score=score)
    rec = md.record['pi_observer[x2&x3]']
    assert solved == [4.0, 2.0, 1.0]
    assert rec['max_modulus'] == 1.0 and rec['choice'] == 2
    assert rec['scores'] == [3.0, None, 0.5, None]
    assert md.pi_observers[(1, 2)].info['max_modulus'] == 1.0
