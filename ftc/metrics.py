"""Figures of merit of a closed-loop response.

All functions read a `control.TimeResponseData` of an assembled loop by
signal name: alarm time and detection delay, false alarms (alarms before
the first fault onset), the isolation decision and its time, estimation
RMSE after a settling time, and tracking RMSE against references.
"""

import numpy as np

__all__ = ['signal', 'alarm_time', 'false_alarms', 'detection_delay',
           'isolation_decision', 'rmse']


def signal(resp, name):
    """The trajectory of the output `name` of a response.

    Parameters
    ----------
    resp : control.TimeResponseData
        Response of an assembled loop.
    name : str
        Output signal name.

    Examples
    --------
    >>> resp = ct.TimeResponseData([0.0, 1.0], [[1.0, 2.0]],
    ...                            output_labels=['y'], issiso=False)
    >>> ftc.signal(resp, 'y')
    array([1., 2.])
    """
    labels = list(resp.output_labels)
    if name not in labels:
        raise ValueError(f"the response has no output {name!r}")
    return np.asarray(resp.outputs).reshape(len(labels), -1)[
        labels.index(name)]


def _rising(flag):
    flag = np.asarray(flag) > 0.5
    return np.flatnonzero(flag & ~np.concatenate([[False], flag[:-1]]))


def alarm_time(resp, alarm='det_alarm', after=-np.inf):
    """First time at or after `after` at which the alarm is raised.

    Parameters
    ----------
    resp : control.TimeResponseData
        Response of an assembled loop.
    alarm : str, optional
        Name of the alarm output (1 while in alarm).
    after : float, optional
        Earliest time considered.

    Returns
    -------
    float or None
        None when the alarm is never raised.
    """
    t = np.asarray(resp.time)
    flag = signal(resp, alarm) > 0.5
    hits = np.flatnonzero(flag & (t >= after))
    return float(t[hits[0]]) if hits.size else None


def false_alarms(resp, first_onset, alarm='det_alarm'):
    """Number of alarm episodes that start before the first fault onset.

    Parameters
    ----------
    resp : control.TimeResponseData
        Response of an assembled loop.
    first_onset : float
        Onset time of the first fault.
    alarm : str, optional
        Name of the alarm output.

    Examples
    --------
    >>> resp = ct.TimeResponseData([0, 1, 2, 3, 4], [[0, 1, 0, 1, 1]],
    ...                            output_labels=['det_alarm'], issiso=False)
    >>> ftc.false_alarms(resp, first_onset=3.0)
    1
    """
    t = np.asarray(resp.time)
    starts = _rising(signal(resp, alarm))
    return int(np.sum(t[starts] < first_onset))


def detection_delay(resp, onset, alarm='det_alarm'):
    """Time from `onset` to the first alarm at or after it (None if none).

    Parameters
    ----------
    resp : control.TimeResponseData
        Response of an assembled loop.
    onset : float
        Fault onset time.
    alarm : str, optional
        Name of the alarm output.
    """
    at = alarm_time(resp, alarm, after=onset)
    return None if at is None else at - onset


def isolation_decision(resp, faulty_sets, labels, index='iso_decision',
                       after=-np.inf, hold=0.0):
    """The isolated sensor set and the time it was decided.

    The decision is the first observer index (``index >= 0``) reported
    from `after` on and kept for `hold` seconds; with the bank's latched
    ``iso_decision`` output, ``hold = 0`` reads the latch directly.

    Parameters
    ----------
    resp : control.TimeResponseData
        Response of an assembled loop.
    faulty_sets : sequence of tuple of int
        Faulty output set of each observer index (the isolation block's
        ``faulty_sets``).
    labels : sequence of str
        Sensor names of the outputs.
    index : str, optional
        Name of the observer-index output.
    after : float, optional
        Earliest time considered.
    hold : float, optional
        Seconds an index must be kept to count as the decision.

    Returns
    -------
    sensors : list of str or None
        Sorted sensor names, or None when nothing is isolated.
    time : float or None
    """
    t = np.asarray(resp.time)
    idx = np.round(signal(resp, index)).astype(int)
    for k in np.flatnonzero((idx >= 0) & (t >= after)):
        same = (t >= t[k]) & (t <= t[k] + hold)
        if np.all(idx[same] == idx[k]):
            names = sorted(labels[j] for j in faulty_sets[idx[k]])
            return names, float(t[k])
    return None, None


def rmse(resp, name, reference, after=-np.inf):
    """Root mean square of ``signal - reference`` for t >= `after`.

    Parameters
    ----------
    resp : control.TimeResponseData
        Response of an assembled loop.
    name : str
        Output signal name.
    reference : float, array_like or callable
        A number, an array over the response's time, or a callable of t.
    after : float, optional
        Earliest time included.

    Examples
    --------
    >>> resp = ct.TimeResponseData([0.0, 1.0, 2.0], [[1.0, 3.0, 3.0]],
    ...                            output_labels=['y'], issiso=False)
    >>> ftc.rmse(resp, 'y', 3.0, after=1.0)
    0.0
    """
    t = np.asarray(resp.time)
    y = signal(resp, name)
    ref = reference(t) if callable(reference) else np.broadcast_to(
        np.asarray(reference, dtype=float), t.shape)
    keep = t >= after
    if not np.any(keep):
        raise ValueError(f"no samples at or after t = {after}")
    return float(np.sqrt(np.mean((y[keep] - ref[keep]) ** 2)))
