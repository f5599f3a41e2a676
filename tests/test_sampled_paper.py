"""The sampled stack on the paper's loop: diagnosis equal to the
continuous (fused) loop at 1 ms and 10 ms, within stated tolerances, on a
35 s horizon (V bias from 20 s, h sinusoid from 25 s, structure from
20 s)."""

import warnings

import numpy as np
import pytest

import ftc
from ftc import hfv

HORIZON = 35.0


@pytest.fixture(scope='module')
def paper():
    sc = hfv.load_scenario('paper')
    designs = hfv.design_case(sc)
    case = hfv.build_case(sc, designs=designs, faultfree=False)
    T = np.arange(0.0, HORIZON + sc['output_step'] / 2, sc['output_step'])
    tw, w = ftc.noise_signal(T, 1, sc['noise']['std'], sc['seed'],
                             dt=sc['noise']['sample'])
    W = np.interp(T, tw, w[0])[None, :]
    params = {'switch_time': sc['structure']['switch_time']}
    loop = case.loops['ftc']
    cont = ftc.simulate(loop, T, case.X0, U=W, params=params,
                        method='fused', **hfv.integration_options(sc))
    return dict(sc=sc, case=case, T=T, W=W, params=params, loop=loop,
                cont=cont, designs=designs)


def _figures(resp, paper, decided):
    # Fault estimates are compared from 0.5 s after the continuous loop's
    # decision (before it the estimates are those of another set).
    case, sc = paper['case'], paper['sc']
    iso_set, iso_t = ftc.isolation_decision(resp, case.sensors)
    out = dict(alarm=ftc.alarm_time(resp), iso_set=iso_set, iso_t=iso_t)
    for s, items in case.faults.items():
        onset = min(f.onset for f in items)
        out[f"fault_{s}"] = ftc.rmse(
            resp, f"est_xfw_{s}", lambda t, items=items: np.array(
                [sum(f.value(tk, 0.0) for f in items)
                 for tk in np.atleast_1d(t)]), after=max(onset + 3.0,
                                                         decided + 0.5))
    for s in ('V', 'h'):
        out[f"track_{s}"] = ftc.rmse(resp, f"y_{s}", sc['desired'][
            case.sensors.index(s)], after=10.0)
    return out


@pytest.mark.parametrize('Ts', [0.001, 0.01])
def test_paper_diagnosis_equals_continuous(paper, Ts):
    # Stated tolerances: alarm within one output step and one sample, the
    # same decided set within 0.1 s, fault-estimate RMSE within 5 %,
    # tracking RMSE within 1 %.
    loop, params = paper['loop'], paper['params']
    with warnings.catch_warnings():
        # Not expected here (no block of the paper's case is unstable at
        # a rule in its own law); tested in tests/test_sampled.py.
        warnings.simplefilter('ignore', ftc.UnstableRuleWarning)
        stack = ftc.sample_stack(loop, Ts, params)
    stack = ftc.calibrate_thresholds(stack, loop, paper['T'],
                                     paper['case'].X0, U=paper['W'],
                                     params=params)
    resp = ftc.simulate_sampled(loop, paper['T'], paper['case'].X0,
                                U=paper['W'], params=params, stack=stack)
    sensors = paper['case'].sensors
    decided = max(ftc.isolation_decision(r, sensors)[1]
                  for r in (paper['cont'], resp))
    a = _figures(paper['cont'], paper, decided)
    b = _figures(resp, paper, decided)
    assert a['alarm'] is not None and \
        abs(a['alarm'] - b['alarm']) <= 0.01 + Ts + 1e-9
    assert a['iso_set'] == b['iso_set'] == ['V', 'h']
    # The decision within 0.1 s when the same observers fire.  The one
    # that ignores V and q fires on the h sinusoid only just (its score
    # for h is 0): at 10 ms it stays quiet, and the bank then waits for
    # the observer that ignores V and h to have had its response time to
    # a q ramp before it rules {V, q} out (departure D24's latency).
    M = sum(o.isolable for o in paper['case'].bank)
    fired = [tuple(bool(ftc.signal(r, f'iso_fired[{m}]')[-1])
                   for m in range(M)) for r in (paper['cont'], resp)]
    wait = max(float(np.max(t)) for t in
               paper['designs'].thresholds['response_times'].values())
    tol = 0.1 if fired[0] == fired[1] else wait + 0.1
    assert abs(a['iso_t'] - b['iso_t']) <= tol, (fired, a['iso_t'],
                                                 b['iso_t'])
    assert b['iso_t'] > paper['sc']['faults'][1]['onset']
    for key in ('fault_V', 'fault_h'):
        assert abs(a[key] - b[key]) <= 0.05 * a[key], (key, a[key], b[key])
    for key in ('track_V', 'track_h'):
        assert abs(a[key] - b[key]) <= 0.01 * a[key], (key, a[key], b[key])


def test_run_case_discrete(paper):
    # The case study's discrete execution (the command line's --execution
    # discrete) on a shortened horizon, with the designs reused.
    sc = dict(paper['sc'], final_time=HORIZON)
    results, case = hfv.run_case(sc, designs=paper['designs'],
                                 faultfree=False, execution='discrete',
                                 sample_time=0.01)
    assert results['execution']['mode'] == 'discrete'
    assert results['execution']['sample_time'] == 0.01
    assert results['isolation']['sensors'] == ['V', 'h']
    # The sampled thresholds are floored for the sampling (D33): the
    # block's own channels are not read back against them.
    assert results['isolation']['located'] is None
    # No block is unstable at a rule in its own law.  {V, alpha}, whose
    # first PI baseline was, now has both its designs at a slower decay
    # (departure D38), and neither is.  The inherited-and-listed path is
    # tested in tests/test_sampled.py.
    for name in ('theorem3[V&alpha]', 'pi_observer[V&alpha]'):
        record = results['design'][name]
        assert record['feasible'] is True, name
        assert record['decay'] < sc['diagnosis']['estimator_decay'], name
    assert results['execution']['unstable_rules'] == []
    assert abs(results['detection']['alarm_time'] -
               ftc.alarm_time(paper['cont'])) <= 0.02 + 1e-9
    with pytest.raises(ValueError, match="'execution'"):
        hfv.run_case(sc, designs=paper['designs'], execution='sampled')
