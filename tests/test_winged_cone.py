"""The case study on the nonlinear winged cone: the shipped ``nonlinear``
scenario end to end, and a fault-free run at a corner of the +-10 %
parameter box (``uncertain``).

The paper's checks hold on ``nonlinear``, with the alarm within 0.1 s, but
for the disturbance: there the adaptive estimate is better than the PI
baseline's by less than 2x (departure D37).
"""

import pytest

import ftc
from ftc import hfv


@pytest.fixture(scope='module')
def nonlinear_run():
    # No fault-free twin: these tests compare FTC with nominal control.
    return hfv.run_case(hfv.load_scenario('nonlinear'), faultfree=False)


def test_nonlinear_plant_detects_and_isolates_with_a_short_delay(
        nonlinear_run):
    res = nonlinear_run[0]
    assert res['plant'] == 'nonlinear'
    assert res['detection']['false_alarms'] == 0
    assert 20.0 <= res['detection']['alarm_time'] <= 20.1
    assert res['isolation']['sensors'] == ['V', 'h']
    assert res['isolation']['timeline'][0]['sensors'] == ['V']
    assert 25.0 < res['isolation']['decision_time'] <= 29.0
    assert res['isolation']['named_before_onset'] == []
    est = res['estimation']
    # V and h are dead-reckoned on the T-S model (the other sensors barely
    # see them); its curvature terms keep the climb's model error small.
    assert est['fault_rmse']['V'] < 0.1 * 30.0
    assert est['fault_rmse']['h'] < 0.1 * 100.0
    # Between the h fault (25 s) and its isolation (26 s) the {V} estimator
    # compensates while h is already faulty; on the nonlinear plant the
    # excursion biases d-hat for a few seconds.  Once the set is decided,
    # the adaptive estimate is better than the PI observer's, but against
    # a baseline designed for the disturbance not by the paper's margin
    # (departure D37: 0.0042 against 0.0050), and both follow it.
    resp, d = nonlinear_run[1].responses['ftc'], nonlinear_run[1].disturbance
    after = res['isolation']['decision_time'] + 5.0
    adaptive = ftc.rmse(resp, 'est_dhat', d, after=after)
    pi = ftc.rmse(resp, 'pi_dhat', d, after=after)
    assert adaptive < pi < 0.25 * est['disturbance_rms']
    tr = res['tracking']
    for s in ('V', 'h'):
        assert tr['ftc'][f"{s}_rmse"] * 5 < tr['nominal'][f"{s}_rmse"]



def test_nonlinear_report_names_the_plant_and_the_g_terms(nonlinear_run,
                                                          tmp_path):
    results, case = nonlinear_run
    page = hfv.write_outputs(results, case, tmp_path)['report'].read_text()
    assert 'the nonlinear winged cone' in page
    mus = [r.lipschitz for r in case.model.rules]
    assert all(25 < mu < 35 for mu in mus)
    for mu in mus:
        assert f"<td class=\"num\">{mu:.3g}</td>" in page
    assert 'curvature of\ndV/dt in alpha' in page


def test_uncertain_fault_free_run_raises_no_alarm():
    sc = hfv.load_scenario('uncertain')
    assert not sc['faults'] and all(abs(v) == 0.1 for v in
                                    sc['uncertainty'].values())
    res, case = hfv.run_case(sc)
    # A fault-free scenario is its own fault-free reference.
    assert res['detection'] == {'alarm_time': None, 'false_alarms': 0,
                                'faultfree_alarm': None, 'delay': None}
    assert 'faultfree' not in res['tracking']
    assert res['isolation']['sensors'] is None
    # The threshold keeps a margin over the largest evaluated residual.
    reval = case.responses['ftc'].outputs[
        list(case.responses['ftc'].output_labels).index('det_reval')]
    assert reval.max() < 0.9 * sc['diagnosis']['epsilon']
