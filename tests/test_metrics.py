"""Diagnosis and tracking figures (`ftc.metrics`) on responses made by
hand: alarm and delay, false alarms, the decision timeline with a
withdrawn decision, the final decision, the bank's evidence per faulty
sensor and the RMSE."""

import control as ct
import numpy as np
import pytest

import ftc


def _resp(**signals):
    t = np.arange(len(next(iter(signals.values()))), dtype=float)
    return ct.TimeResponseData(t, np.array(list(signals.values()), float),
                               output_labels=list(signals), issiso=False)


def test_alarm_time_delay_and_false_alarms():
    resp = _resp(det_alarm=[0, 1, 0, 0, 1, 1, 0, 1])
    assert ftc.alarm_time(resp) == 1.0
    assert ftc.alarm_time(resp, after=2.0) == 4.0
    assert ftc.detection_delay(resp, onset=3.5) == 0.5
    # Episodes starting at 1, 4 and 7: two before an onset at 5 s.
    assert ftc.false_alarms(resp, first_onset=5.0) == 2
    assert ftc.false_alarms(resp, first_onset=0.5) == 0
    quiet = _resp(det_alarm=[0, 0, 0])
    assert ftc.alarm_time(quiet) is None
    assert ftc.detection_delay(quiet, onset=1.0) is None
    other = _resp(flag=[0, 0, 1])
    assert ftc.alarm_time(other, alarm='flag') == 2.0


def test_the_timeline_records_refinements_and_withdrawals():
    resp = _resp(iso_set=[0, 1, 1, 5, 0, 4])
    labels = ['V', 'gamma', 'h']
    assert ftc.isolation_timeline(resp, labels) == [
        {'time': 1.0, 'sensors': ['V']},
        {'time': 3.0, 'sensors': ['V', 'h']},
        {'time': 4.0, 'sensors': []},
        {'time': 5.0, 'sensors': ['h']}]
    assert ftc.isolation_decision(resp, labels) == (['h'], 5.0)
    withdrawn = _resp(iso_set=[0, 1, 0])
    assert ftc.isolation_decision(withdrawn, labels) == (None, None)
    assert ftc.isolation_decision(_resp(iso_set=[0, 0]), labels) == \
        (None, None)


def test_rmse_against_numbers_arrays_and_functions():
    resp = _resp(y=[1.0, 3.0, 5.0, 7.0])
    assert ftc.rmse(resp, 'y', 3.0, after=1.0) == pytest.approx(
        np.sqrt((0 + 4 + 16) / 3))
    assert ftc.rmse(resp, 'y', [1.0, 3.0, 5.0, 7.0]) == 0.0
    assert ftc.rmse(resp, 'y', lambda t: 2 * t + 1) == 0.0
    with pytest.raises(ValueError, match="no samples at or after t = 9"):
        ftc.rmse(resp, 'y', 0.0, after=9.0)
    with pytest.raises(ValueError, match="the response has no output 'z'"):
        ftc.signal(resp, 'z')


def test_evidence_counts_only_observers_quiet_at_the_onset():
    # Three sensors; observers ignoring V, gamma and h.  An h fault at
    # t = 2 fires the observer ignoring gamma at 3; the one ignoring V had
    # fired at 1 on an earlier fault, so it is no witness of h (its later
    # ratio 9 does not count), and the one ignoring h cannot see it.
    resp = _resp(**{
        'iso_r[0]': [0.5, 2.0, 3.0, 9.0, 9.0],
        'iso_r[1]': [0.1, 0.2, 0.4, 1.5, 1.2],
        'iso_r[2]': [0.1, 0.1, 7.0, 7.0, 7.0],
        'iso_fired[0]': [0, 1, 1, 1, 1],
        'iso_fired[1]': [0, 0, 0, 1, 1],
        'iso_fired[2]': [0, 0, 0, 0, 0]})
    sets, labels = [(0,), (1,), (2,)], ['V', 'gamma', 'h']
    ev = ftc.isolation_evidence(resp, sets, labels, {'h': 2.0, 'V': 4.0})
    assert ev['h'] == dict(onset=2.0, witnesses=['gamma'],
                           fired=[dict(observer='gamma', time=3.0)],
                           peak=1.5, peak_observer='gamma')
    # V at 4 s: every observer that uses V (ignoring gamma, h) is either
    # fired already or quiet to the end.
    assert ev['V']['witnesses'] == ['h'] and ev['V']['fired'] == []
    assert ev['V']['peak'] == 7.0 and ev['V']['peak_observer'] == 'h'
    none = ftc.isolation_evidence(resp, [(1, 2), (0, 1)], labels,
                                  {'gamma': 0.0})
    assert none['gamma'] == dict(onset=0.0, witnesses=[], fired=[],
                                 peak=None, peak_observer=None)


def test_evidence_refuses_unknown_sensors_and_observer_sets():
    resp = _resp(**{'iso_r[0]': [0.0, 1.0], 'iso_fired[0]': [0, 1]})
    with pytest.raises(ValueError, match="'onsets' names the sensor 'x'"):
        ftc.isolation_evidence(resp, [(0,)], ['V', 'h'], {'x': 1.0})
    with pytest.raises(ValueError, match=r"'faulty_sets' has the set \[3\]"):
        ftc.isolation_evidence(resp, [(3,)], ['V', 'h'], {'V': 1.0})
