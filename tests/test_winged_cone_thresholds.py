"""Thresholds on the nonlinear winged cone: the bank's model-error term
counts the runs its observers fly with faults on the sensors they ignore
(``diagnosis.isolation_faults``), and the online bound of the model error
(departure D40) isolates V and h where constant thresholds did not.
"""

import re

import numpy as np
import pytest

from ftc import hfv
from ftc.simulation import FusedLoop


def test_isolation_faults_size_each_observer_for_the_runs_they_fly():
    # On the winged cone a fault on the sensors an observer ignores moves
    # the loop: with diagnosis.isolation_faults each observer's model
    # error term also counts the nominal runs with those faults, so it is
    # at least the fault-free one everywhere and larger somewhere; the
    # detector's is unchanged.  (Cut to 30 s: past the switch at 20 s.)
    base = dict(hfv.load_scenario('nonlinear'), final_time=30.0)
    base['diagnosis'] = dict(base['diagnosis'], thresholds='bounds')
    plain = hfv.design_case(base)
    robust = hfv.design_case(dict(base, diagnosis=dict(
        base['diagnosis'],
        isolation_faults=[50.0, 0.015, 200.0, 0.04, 0.04])))
    assert hfv.design_key(base) != hfv.design_key(dict(
        base, diagnosis=dict(base['diagnosis'],
                             isolation_faults=[1.0] * 5)))
    np.testing.assert_array_equal(
        robust.thresholds['detector'].model_error,
        plain.thresholds['detector'].model_error)
    grew = []
    for k, b in plain.thresholds['bank'].items():
        r = robust.thresholds['bank'][k]
        assert np.all(r.model_error >= b.model_error * (1 - 1e-12)), k
        grew.append(float((r.model_error / np.maximum(
            b.model_error, 1e-300)).max()))
    assert len(grew) == 10 and min(grew) > 1.0


def _estimator_jacobian_modes(case):
    """The largest |eigenvalue| of the FTC loop's Jacobian (finite
    differences at the initial state) on each estimator block's states."""
    loop = case.loops['ftc']
    fused = FusedLoop(loop)
    loop._update_params({'switch_time': 1e9})
    x, u = case.X0.copy(), np.zeros(loop.ninputs)
    f0 = fused.rhs(1.0, x, u)
    groups = {}
    for i, label in enumerate(loop.state_labels):
        m = re.match(r'estimator_(est\d+)_', label)
        if m:
            groups.setdefault(m.group(1), []).append(i)
    fastest = []
    for idx in groups.values():
        J = np.empty((len(idx), len(idx)))
        for a, j in enumerate(idx):
            xp = x.copy()
            xp[j] += 1e-6
            J[:, a] = (fused.rhs(1.0, xp, u) - f0)[idx] / 1e-6
        fastest.append(float(np.abs(np.linalg.eigvals(J)).max()))
    return fastest


def test_adaptive_thresholds_isolate_v_and_h_on_the_winged_cone():
    # With thresholds from bounds the bank on the winged cone named alpha
    # and q and ended with nothing (D35): the observer ignoring V and h
    # fired once the faulty V steered the vehicle off the nominal run.
    # With the model error bounded online (D40) it stays quiet, and the
    # decision is {V} after the V bias, {V, h} after the h sinusoid.
    # The estimators' mode bound (D42) leaves every set's design but
    # alpha&q's as it is, and alpha&q is not decided here; without it
    # that estimator's block makes the run stiff (30 min against 3 with
    # RK45).  With the bound nothing is stiff, and RK45, the explicit
    # method, is the faster one.
    table, _ = hfv.scenario_table('nonlinear')
    for s in ('diagnosis.thresholds="bounds"', 'diagnosis.uncertainty_box=0.1',
              'diagnosis.estimator_decay_floor=0.003',
              'diagnosis.isolation_faults=[50.0, 0.015, 200.0, 0.04, 0.04]',
              'diagnosis.adaptive_thresholds=true',
              'diagnosis.estimator_max_rate=100.0',
              'integration.method="RK45"'):
        hfv.apply_setting(table, s)
    sc = hfv.parse_scenario(table)
    with pytest.raises(ValueError, match="'execution' = 'discrete' does "
                                         "not run"):
        hfv.run_case(sc, execution='discrete')
    res, case = hfv.run_case(sc, faultfree=False)
    iso = res['isolation']
    assert iso['sensors'] == ['V', 'h']
    assert iso['timeline'][0]['sensors'] == ['V']
    assert 20.0 < iso['timeline'][0]['time'] < 22.0
    assert 25.0 < iso['decision_time'] < 40.0
    assert iso['named_before_onset'] == []
    assert res['detection']['false_alarms'] == 0
    tr = res['tracking']
    assert 5 * tr['ftc']['h_rmse'] < tr['nominal']['h_rmse']
    assert 2 * tr['ftc']['V_rmse'] < tr['nominal']['V_rmse']
    # D42: alpha&q's first gains met eq. (70) but their block, with its
    # innovation filter, had a mode at -1197 1/s; they were refused for
    # the next variant.  Every block stays in the disk, by the design's
    # own account and by the loop's Jacobian (independent of it).
    ests = [e for e in case.method.estimators.values() if e is not None]
    assert ests and all(e.info['fastest_mode'] <= 100.0 for e in ests)
    rejected = case.designs['theorem3[alpha&q]']['rejected']
    assert rejected and 'mode bound' in rejected[0]
    fastest = _estimator_jacobian_modes(case)
    assert len(fastest) == len(ests) and max(fastest) < 101.0
