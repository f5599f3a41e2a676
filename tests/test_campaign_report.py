"""The campaign's report (`ftc.hfv.campaign_report`): the summary of a
table of cases (confusion matrix, delays, false alarms with their Wilson
interval, early decisions, estimation and tracking figures, failures) and
the Wilson interval against its formula."""

import pandas as pd
import pytest

from ftc.hfv import campaign_report as R


def test_summary_statistics():
    rows = [
        # Correct, detected after 0.5 s; the timeline names h too early.
        {'index': 0, 'status': 'ok', 'case.faulty': ['V', 'h'],
         'case.onset.V': 20.0, 'case.onset.h': 25.0,
         'case.amplitude.V': 10.0, 'case.amplitude.h': 100.0,
         'detection.alarm_time': 20.5, 'detection.false_alarms': 0,
         'isolation.sensors': ['V', 'h'],
         'isolation.timeline': [{'time': 21.0, 'sensors': ['V']},
                                {'time': 24.0, 'sensors': ['V', 'h']}],
         'estimation.fault_rmse.V': 1.0, 'estimation.fault_rmse.h': 2.0,
         'tracking.ftc.V_rmse': 1.0, 'tracking.nominal.V_rmse': 4.0},
        # Wrong set, a false alarm before the onset, delay unmeasured; q
        # left out although an observer that uses it fired.
        {'index': 1, 'status': 'ok', 'case.faulty': ['q'],
         'isolation.missed.q': 'overruled', 'isolation.evidence.q.peak': 3.0,
         'case.onset.q': 20.0, 'case.amplitude.q': 0.01,
         'detection.alarm_time': 3.0, 'detection.false_alarms': 1,
         'detection.delay': 2.5, 'isolation.sensors': ['alpha'],
         'isolation.decision_time': 23.0,
         'isolation.status': 'decided'},
        # Fault-free with an alarm: a false alarm; nothing decided.
        {'index': 2, 'status': 'ok', 'case.faulty': [],
         'detection.alarm_time': 40.0, 'isolation.sensors': None},
        {'index': 3, 'status': 'failed', 'error': 'boom'},
    ]
    s = R.summarise(pd.DataFrame(rows))
    assert (s['cases'], s['ok'], s['failed']) == (4, 3, 1)
    iso = s['isolation']
    assert iso['confusion'] == {'V+h': {'V+h': 1}, 'q': {'alpha': 1},
                                'none': {'none': 1}}
    assert iso['share_correct'] == pytest.approx(2 / 3)
    assert iso['status'] == {'decided': 1}
    assert iso['missed'] == dict(count=1, reasons={'overruled': 1}, cases=[
        dict(index=1, sensor='q', reason='overruled', peak=3.0)])
    assert s['detection']['delays']['median'] == pytest.approx(1.5)
    assert s['detection']['within_1s'] == 0.5
    fa = s['false_alarms']
    assert fa['cases'] == [1, 2] and fa['rate'] == pytest.approx(2 / 3)
    lo, hi = R.wilson(2, 3)
    assert fa['wilson95'] == [lo, hi] and lo < 2 / 3 < hi
    # A sensor that never fails, named at any time, is named before its
    # own fault's onset.
    assert s['early_decisions']['cases'] == [
        dict(index=0, time=24.0, sensors=['h']),
        dict(index=1, time=23.0, sensors=['alpha'])]
    assert s['estimation']['per_sensor']['V']['median'] == 0.1
    assert s['estimation']['per_set']['V+h']['max'] == 0.1
    assert s['tracking']['nominal_V']['median'] == 0.25
    assert s['failures'] == [dict(index=3, error='boom')]
    # No case carries the signature's prediction: nothing to say.
    assert iso['signature'] is None


def test_the_summary_counts_right_decisions_among_predicted_isolable():
    rows = [
        # Predicted isolable and decided right.
        {'index': 0, 'status': 'ok', 'case.faulty': ['V', 'h'],
         'isolation.sensors': ['V', 'h'],
         'isolation.signature.sensors': ['V', 'h'],
         'isolation.signature.isolable': True},
        # Predicted ambiguous ({alpha}) and decided so: not isolable by
        # the bank, and the prediction agrees.
        {'index': 1, 'status': 'ok', 'case.faulty': ['V', 'alpha'],
         'isolation.sensors': ['alpha'],
         'isolation.signature.sensors': ['alpha'],
         'isolation.signature.isolable': False},
        # Predicted isolable, decided wrong.
        {'index': 2, 'status': 'ok', 'case.faulty': ['q'],
         'isolation.sensors': ['h', 'q'],
         'isolation.signature.sensors': ['q'],
         'isolation.signature.isolable': True},
        # Fault-free: no prediction.
        {'index': 3, 'status': 'ok', 'case.faulty': [],
         'isolation.sensors': None, 'isolation.signature': None},
    ]
    sig = R.summarise(rows)['isolation']['signature']
    assert (sig['cases'], sig['isolable'], sig['correct'], sig['agree']) \
        == (3, 2, 1, 2)
    assert sig['share_correct'] == 0.5
    assert sig['not_isolable'] == [dict(index=1, faulty='V+alpha',
                                        predicted='alpha', decided='alpha')]


def test_summary_sets_the_lower_bounds_beside_the_error():
    base = {'status': 'ok', 'case.faulty': ['V', 'h'],
            'case.amplitude.V': 10.0, 'case.amplitude.h': 100.0,
            'isolation.sensors': ['V', 'h'],
            'estimation.fault_rmse.V': 1.0, 'estimation.fault_rmse.h': 2.0}
    rows = [dict(base, index=0, **{
        'estimation.bound_set': 'V&h', 'estimation.bound_from_onset.V': 0.1,
        'estimation.bound_from_onset.h': 2.0, 'estimation.bound.V': 0.01,
        'estimation.bound.h': 0.1}),
        # Not estimable from the onset (the h bias an altitude offset).
        dict(base, index=1, **{
            'estimation.bound_set': 'V&h',
            'estimation.bound_from_onset.V': None,
            'estimation.bound_from_onset.h': None,
            'estimation.bound.V': 0.02, 'estimation.bound.h': 0.3}),
        # A case from before the bounds: not counted.
        dict(base, index=2)]
    est = R.summarise(rows)['estimation']
    assert est['per_set']['V+h']['n'] == 6
    assert est['onset_per_set']['V+h'] == dict(n=4, median=0.015,
                                               not_estimable=2)
    assert est['bound_per_set']['V+h']['median'] == pytest.approx(0.0015)
    assert est['bound_per_set']['V+h']['not_estimable'] == 0


def test_wilson_interval_matches_the_formula():
    lo, hi = R.wilson(5, 50)
    assert (round(lo, 4), round(hi, 4)) == (0.0435, 0.2136)


def test_the_report_says_which_faulty_sensors_were_left_out_and_why(
        tmp_path):
    import html
    rows = [{'index': 0, 'status': 'ok', 'case.faulty': ['V', 'h'],
             'case.onset.V': 29.9, 'case.onset.h': 26.1,
             'detection.alarm_time': 26.2, 'isolation.sensors': ['h'],
             'isolation.missed.V': 'not seen',
             'isolation.evidence.V.peak': 0.94, 'command': 'run 0'},
            {'index': 1, 'status': 'ok', 'case.faulty': ['V', 'alpha'],
             'case.onset.V': 27.2, 'case.onset.alpha': 21.8,
             'detection.alarm_time': 21.9, 'isolation.sensors': ['alpha'],
             'isolation.missed.V': 'ambiguous',
             'isolation.evidence.V.peak': 2.5, 'command': 'run 1'}]
    spec = dict(name='pairs', description='', base='nonlinear', seed=0,
                faults=dict(mode='pairs', kinds=['bias'], onset=[15, 30]),
                uncertainty=dict(mode='none'))
    summary = R.write(pd.DataFrame(rows), spec, {}, tmp_path)
    assert summary['isolation']['missed']['reasons'] == {'ambiguous': 1,
                                                         'not seen': 1}
    page = html.unescape((tmp_path / 'campaign.html').read_text())
    assert 'left out of the final set: <b>2</b>' in page
    assert "case 0 V (not seen, witnesses' peak 0.94 of threshold)" in page
    assert '<td>V (ambiguous)</td>' in page
