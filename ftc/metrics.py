"""Figures of merit of a closed-loop response.

All functions read a `control.TimeResponseData` of an assembled loop by
signal name: alarm time and detection delay, false alarms (alarms before
the first fault onset), the isolation decisions over time and the bank's
evidence for each faulty sensor, estimation RMSE after a settling time, and
tracking RMSE against references.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any, Union

import control as ct
import numpy as np
from numpy.typing import ArrayLike, NDArray

from design import set_name

#: A reference signal: a constant, samples on the response's time grid,
#: or a function of time.
Reference = Union[float, ArrayLike,
                  Callable[[NDArray[np.float64]], ArrayLike]]

__all__ = ['signal', 'alarm_time', 'false_alarms', 'detection_delay',
           'isolation_timeline', 'isolation_decision', 'isolation_evidence',
           'rmse']


def signal(resp: ct.TimeResponseData, name: str) -> NDArray[np.float64]:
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


def alarm_time(resp: ct.TimeResponseData, alarm: str = 'det_alarm',
               after: float = -np.inf) -> float | None:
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


def false_alarms(resp: ct.TimeResponseData, first_onset: float,
                 alarm: str = 'det_alarm') -> int:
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


def detection_delay(resp: ct.TimeResponseData, onset: float,
                    alarm: str = 'det_alarm') -> float | None:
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


def isolation_timeline(resp: ct.TimeResponseData, labels: Sequence[str],
                       code: str = 'iso_set') -> list[dict[str, Any]]:
    """The isolation decisions of a response, as they were refined.

    Parameters
    ----------
    resp : control.TimeResponseData
        Response of an assembled loop.
    labels : sequence of str
        Sensor names, in the order of the set codes' bits.
    code : str, optional
        The output carrying the decided set's code (`ftc.set_mask`).

    Returns
    -------
    list of dict
        ``{'time': t, 'sensors': [...]}`` at each change of the decided
        set (an empty list where the decision is withdrawn).

    Examples
    --------
    >>> resp = ct.TimeResponseData([0, 1, 2, 3], [[0, 1, 1, 5]],
    ...                            output_labels=['iso_set'], issiso=False)
    >>> ftc.isolation_timeline(resp, ['V', 'gamma', 'h'])
    [{'time': 1.0, 'sensors': ['V']}, {'time': 3.0, 'sensors': ['V', 'h']}]
    """
    t = np.asarray(resp.time, dtype=float)
    masks = np.rint(signal(resp, code)).astype(int)
    out, last = [], 0
    for k in np.flatnonzero(np.diff(np.concatenate([[0], masks])) != 0):
        last = masks[k]
        out.append(dict(time=float(t[k]), sensors=[
            labels[j] for j in range(len(labels)) if last >> j & 1]))
    return out


def isolation_decision(
        resp: ct.TimeResponseData, labels: Sequence[str],
        code: str = 'iso_set') -> tuple[list[str] | None, float | None]:
    """The final isolated sensor set and the time it was first decided.

    Parameters
    ----------
    resp : control.TimeResponseData
        Response of an assembled loop.
    labels : sequence of str
        Sensor names, in the order of the set codes' bits.
    code : str, optional
        The output carrying the decided set's code (`ftc.set_mask`).

    Returns
    -------
    sensors : list of str or None
        Sensor names (in the labels' order) decided at the end of the
        response, or None when nothing is.
    time : float or None
        When that set was decided (the start of its last stretch).

    Examples
    --------
    >>> resp = ct.TimeResponseData([0, 1, 2, 3], [[0, 1, 5, 5]],
    ...                            output_labels=['iso_set'], issiso=False)
    >>> ftc.isolation_decision(resp, ['V', 'gamma', 'h'])
    (['V', 'h'], 2.0)
    """
    line = isolation_timeline(resp, labels, code)
    if not line or not line[-1]['sensors']:
        return None, None
    return line[-1]['sensors'], line[-1]['time']


def isolation_evidence(
        resp: ct.TimeResponseData, faulty_sets: Sequence[Sequence[int]],
        labels: Sequence[str], onsets: Mapping[str, float],
        prefix: str = 'iso') -> dict[str, dict[str, Any]]:
    """What the bank's residuals showed of each faulty sensor's fault.

    A sensor can be named on evidence from the observers that use it.  An
    observer that has already fired when the sensor's fault begins (on an
    earlier fault) tells nothing new; the others that use it are the
    fault's *witnesses*, and at least one of them must fire after the
    onset for the fault to be seen.  So a faulty sensor the decision
    leaves out was either not seen (no witness fired: the bank's
    sensitivity at this magnitude, or no witness at all) or seen and left
    out by the decision logic: different reasons, which a campaign needs to
    tell apart (`ftc.hfv.casestudy.missed_reasons` names them).

    Parameters
    ----------
    resp : control.TimeResponseData
        Response of a loop with an isolation block.
    faulty_sets : sequence of sequence of int
        The sensors each bank observer ignores, in the order of the
        block's outputs ``<prefix>_r[m]`` (residual over threshold) and
        ``<prefix>_fired[m]`` (latched firing).
    labels : sequence of str
        Sensor names, in the order of the indices.
    onsets : mapping of str to float
        The onset of each faulty sensor's fault (s).
    prefix : str, optional
        The isolation block's output prefix.

    Returns
    -------
    dict
        Per sensor of `onsets`: ``onset``; ``witnesses``, the observers
        (named by the sets they ignore) that use the sensor and had not
        fired by its onset; ``fired``, ``{'observer', 'time'}`` for those
        that fired after it, in order; ``peak``, the largest ratio of a
        witness's residual to its threshold after the onset (None without
        witnesses), and ``peak_observer``, whose it is.

    Raises
    ------
    ValueError
        For a sensor of `onsets` not in `labels`, or an observer index
        out of range.

    Examples
    --------
    Two observers over sensors V, gamma, h, one ignoring V and one
    ignoring h; an h fault from t = 1 fires the one that uses h:

    >>> resp = ct.TimeResponseData(
    ...     [0, 1, 2, 3], [[0.1, 0.3, 2.0, 3.0], [0.2, 0.2, 0.4, 0.5],
    ...                    [0, 0, 1, 1], [0, 0, 0, 0]],
    ...     output_labels=['iso_r[0]', 'iso_r[1]', 'iso_fired[0]',
    ...                    'iso_fired[1]'], issiso=False)
    >>> ev = ftc.isolation_evidence(resp, [(0,), (2,)], ['V', 'gamma', 'h'],
    ...                             {'h': 1.0})
    >>> ev['h']['witnesses'], ev['h']['fired'], ev['h']['peak']
    (['V'], [{'observer': 'V', 'time': 2.0}], 3.0)
    """
    t = np.asarray(resp.time, dtype=float)
    p = len(labels)
    ignored = [set(int(j) for j in S) for S in faulty_sets]
    for S in ignored:
        if any(not 0 <= j < p for j in S):
            raise ValueError(f"'faulty_sets' has the set {sorted(S)}, "
                             f"outside the {p} sensors of 'labels'")
    names = [set_name(S, labels) for S in ignored]
    # Each observer's latched firing and ratio, read once for all sensors.
    flags = [signal(resp, f"{prefix}_fired[{m}]") > 0.5
             for m in range(len(ignored))]
    ratios = [signal(resp, f"{prefix}_r[{m}]") for m in range(len(ignored))]
    out = {}
    for sensor, onset in onsets.items():
        if sensor not in labels:
            raise ValueError(f"'onsets' names the sensor {sensor!r}, not "
                             f"one of {list(labels)}")
        j, onset = list(labels).index(sensor), float(onset)
        after = t >= onset
        witnesses, fired, peak, peak_by = [], [], None, None
        for m, S in enumerate(ignored):
            if j in S:
                continue
            flag = flags[m]
            if np.any(flag[~after]):
                continue                    # fired on an earlier fault
            witnesses.append(names[m])
            if np.any(flag & after):
                fired.append(dict(observer=names[m],
                                  time=float(t[flag & after][0])))
            ratio = ratios[m][after]
            if ratio.size and (peak is None or ratio.max() > peak):
                peak, peak_by = float(ratio.max()), names[m]
        out[sensor] = dict(onset=onset, witnesses=witnesses,
                           fired=sorted(fired, key=lambda e: e['time']),
                           peak=peak, peak_observer=peak_by)
    return out


def rmse(resp: ct.TimeResponseData, name: str, reference: Reference,
         after: float = -np.inf) -> float:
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
