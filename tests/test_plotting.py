"""The figures of a response (`ftc.plotting`): the panels the response's
signals give, onset lines, and pyplot left alone."""

import sys

import control as ct
import numpy as np
import pytest

import ftc
from ftc._figure import Figure


def _resp(t, **signals):
    return ct.TimeResponseData(t, np.array(list(signals.values()), float),
                               output_labels=list(signals), issiso=False)


def test_the_panels_follow_the_signals():
    t = np.linspace(0.0, 10.0, 11)
    fault = ftc.SensorFault('bias', 4.0, 1.0)
    resp = _resp(t, det_reval=np.linspace(0.1, 2.0, 11),
                 det_J=np.ones(11), det_alarm=(t >= 5).astype(float),
                 **{'iso_r[0]': np.linspace(0.1, 3.0, 11),
                    'iso_r[1]': np.full(11, 0.2)},
                 iso_set=np.where(t >= 6, 1.0, 0.0), ym_a=np.zeros(11),
                 ym_b=np.zeros(11), est_xfw_a=np.where(t >= 7, 1.0, 0.0),
                 est_xfw_b=np.zeros(11))
    pyplot_before = 'matplotlib.pyplot' in sys.modules
    fig = ftc.plot_diagnosis(resp, faults={'a': fault}, units={'a': 'm'})
    assert isinstance(fig, Figure)
    assert [ax.get_ylabel() for ax in fig.axes] == [
        'detection residual', 'residual / threshold', 'decided set',
        'fault estimate']
    det, iso, decision, est = fig.axes
    assert [ln.get_label() for ln in det.lines][:3] == [
        'evaluated residual', 'threshold J', 'first alarm']
    assert det.lines[2].get_xdata()[0] == 5.0
    assert [ln.get_label() for ln in iso.lines][:2] == ['observer 0',
                                                        'observer 1']
    assert [tick.get_text() for tick in decision.get_yticklabels()] == \
        ['a', 'b']
    # Only the faulty sensor's estimate, against its true fault.
    labels = [ln.get_label() for ln in est.lines]
    assert labels[:2] == ['estimate of f_a [m]', 'true f_a']
    np.testing.assert_array_equal(est.lines[1].get_ydata(),
                                  (t >= 4).astype(float))
    assert 'fault onset' in labels
    assert ('matplotlib.pyplot' in sys.modules) == pyplot_before


def test_a_response_without_diagnosis_signals_is_refused():
    resp = _resp(np.arange(3.0), y=np.zeros(3))
    with pytest.raises(ValueError, match="none of the diagnosis outputs"):
        ftc.plot_diagnosis(resp)


def test_a_figure_and_its_onset_lines():
    fig, axes = ftc.new_figure(6, 2, nrows=2, sharex=True)
    assert axes.shape == (2,) and fig.get_size_inches().tolist() == [6, 2]
    ftc.mark_onsets(axes[0], [15.0, 10.0, 15.0], label='onset')
    assert [ln.get_xdata()[0] for ln in axes[0].lines] == [10.0, 15.0]
    assert [ln.get_label() for ln in axes[0].lines] == ['onset',
                                                        '_nolegend_']
