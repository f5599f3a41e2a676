"""Diagnosis and tracking figures (`ftc.metrics`) on responses made by
hand: alarm and delay, false alarms, the decision timeline with a
withdrawn decision, the final decision and the RMSE."""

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
