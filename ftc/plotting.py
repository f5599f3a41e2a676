"""Figures of a simulated loop, as `matplotlib.figure.Figure` objects.

The functions here build figures without pyplot: they never select a
backend nor register figures with pyplot's state, so they are safe in a
notebook (the figure displays inline when it is the cell's value), in a
GUI session and in a script that saves to a file.  matplotlib is imported
on first use only (``import ftc`` does not import it).

Conventions: time in seconds on the x axis; fault onsets as dotted
vertical lines with one legend entry; legends outside the axes, on the
right, so that they never hide data.  The figures display in Jupyter as
a cell's value even when no pyplot call has loaded the inline backend.
"""

from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .metrics import signal

if TYPE_CHECKING:                       # matplotlib is imported lazily
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ['new_figure', 'mark_onsets', 'plot_diagnosis']


def new_figure(width: float = 8.0, height: float = 3.0, nrows: int = 1,
               ncols: int = 1, **kwargs: Any) -> 'tuple[Figure, Any]':
    """A pyplot-free figure and its axes (constrained layout).

    Parameters
    ----------
    width, height : float, optional
        Size in inches.
    nrows, ncols : int, optional
        Grid of axes.
    **kwargs
        Passed to `matplotlib.figure.Figure.subplots` (``sharex``, ...).

    Returns
    -------
    fig : matplotlib.figure.Figure
        A subclass that also displays itself in Jupyter as PNG, whatever
        the backend.
    axes : matplotlib.axes.Axes or numpy.ndarray of them

    Examples
    --------
    >>> fig, ax = ftc.new_figure(4, 2)
    >>> type(fig).__name__, fig.get_size_inches().tolist()
    ('Figure', [4.0, 2.0])
    """
    from ._figure import Figure
    fig = Figure(figsize=(width, height), layout='constrained')
    axes = fig.subplots(nrows, ncols, squeeze=True, **kwargs)
    return fig, axes


def mark_onsets(ax: 'Axes', onsets: Iterable[float],
                label: str = 'fault onset') -> None:
    """Dotted vertical lines at the fault onsets, with one legend entry.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    onsets : iterable of float
        Times [s].
    label : str, optional
        Legend entry of the first line (the others have none).

    Examples
    --------
    >>> fig, ax = ftc.new_figure()
    >>> ftc.mark_onsets(ax, [10.0, 15.0])
    >>> [line.get_label() for line in ax.lines]
    ['fault onset', '_nolegend_']
    """
    for k, on in enumerate(sorted(set(onsets))):
        ax.axvline(on, color='0.45', lw=0.9, ls=':',
                   label=label if k == 0 else '_nolegend_')


def _legend(ax, **kwargs):
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize=8,
                  borderaxespad=0.0, **kwargs)


def _as_list(items):
    if items is None:
        return []
    if isinstance(items, (list, tuple)):
        return list(items)
    return [items]


def _truth(t, faults, y=None):
    """Sum of the additive faults on one sensor along `t`."""
    if callable(faults) and not hasattr(faults, 'value'):
        return np.asarray(faults(t), dtype=float).reshape(-1)
    items = _as_list(faults)
    y = np.zeros_like(t) if y is None else y
    return np.array([sum(f.value(tk, yk) for f in items)
                     for tk, yk in zip(t, y)], dtype=float)


def plot_diagnosis(resp: Any, labels: Sequence[str] | None = None,
                   faults: Mapping[str, Any] | None = None,
                   units: Mapping[str, str] | None = None,
                   observers: Sequence[str] | None = None,
                   estimates: bool = True, floor: float = 1e-4,
                   width: float = 8.0) -> 'Figure':
    """One figure of a loop's diagnosis: residuals, decisions, estimates.

    Panels, top to bottom, for the signals the response carries:

    1. detection: the evaluated residual ``det_reval`` against its
       threshold ``det_J`` (log scale) and the alarm;
    2. isolation: each observer's residual over its threshold
       (``iso_r[m]``, fired above 1);
    3. the decision timeline: for each sensor, when the decided set
       ``iso_set`` names it;
    4. the fault estimates ``est_xfw_<sensor>`` against the true faults,
       for the faulty sensors (`faults`) or, without them, for the sensors
       the bank decided.

    Parameters
    ----------
    resp : control.TimeResponseData
        Response of a loop assembled by `create_ftc_loop`.
    labels : sequence of str, optional
        Sensor names in the order of the set codes' bits (default: read
        from the ``ym_<sensor>`` outputs).
    faults : dict, optional
        Sensor name -> `SensorFault`, list of them, or a function of time
        (the true faults, for the onset lines and the estimate panel).
    units : dict, optional
        Sensor name -> unit of its signal (for the estimate axes).
    observers : sequence of str, optional
        Legend names of the isolation observers (default ``'observer m'``).
    estimates : bool, optional
        Whether to draw the estimate panel.
    floor : float, optional
        Smallest value drawn on the log scales.
    width : float, optional
        Figure width in inches.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> ex = ftc.examples.four_sensor_example()
    >>> T = np.linspace(0.0, 20.0, 101)
    >>> resp = ftc.simulate(ex.loop, T, ex.X0, method='fused')
    >>> fig = ftc.plot_diagnosis(resp, faults=ex.faults)
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['detection residual', 'residual / threshold', 'decided set', 'fault estimate']
    """
    t = np.asarray(resp.time, dtype=float)
    outputs = list(resp.output_labels)
    if labels is None:
        labels = [n[3:] for n in outputs if n.startswith('ym_')]
    labels = list(labels)
    units = dict(units or {})
    faults = dict(faults or {})
    onsets = [f.onset for items in faults.values()
              for f in _as_list(items) if hasattr(f, 'onset')]
    iso = sorted((n for n in outputs if n.startswith('iso_r[')),
                 key=lambda n: int(n[6:-1]))
    decided = set()
    if 'iso_set' in outputs:
        masks = np.rint(signal(resp, 'iso_set')).astype(int)
        decided = {s for k, s in enumerate(labels)
                   if np.any(masks & (1 << k))}
    est_sensors = [s for s in labels if f"est_xfw_{s}" in outputs and
                   (s in faults if faults else s in decided)]
    panels = []
    if 'det_reval' in outputs:
        panels.append('detection')
    if iso:
        panels.append('isolation')
    if 'iso_set' in outputs and labels:
        panels.append('decision')
    if estimates and est_sensors:
        panels.append('estimates')
    if not panels:
        raise ValueError("the response has none of the diagnosis outputs "
                         "(det_reval, iso_r[m], iso_set, est_xfw_<sensor>)")
    heights = {'detection': 1.0, 'isolation': 1.2, 'decision':
               0.35 + 0.12 * len(labels), 'estimates': 1.0}
    fig, axes = new_figure(width, 1.9 * sum(heights[p] for p in panels) + 0.4,
                           nrows=len(panels), sharex=True,
                           gridspec_kw=dict(height_ratios=[heights[p]
                                                           for p in panels]))
    axes = np.atleast_1d(axes)
    for ax, panel in zip(axes, panels):
        if panel == 'detection':
            ax.plot(t, np.maximum(signal(resp, 'det_reval'), floor),
                    label='evaluated residual')
            if 'det_J' in outputs:
                ax.plot(t, signal(resp, 'det_J'), 'k--', lw=1.0,
                        label='threshold J')
            if 'det_alarm' in outputs:
                alarm = signal(resp, 'det_alarm') > 0.5
                if alarm.any():
                    ax.axvline(t[np.argmax(alarm)], color='C3', lw=1.0,
                               label='first alarm')
            ax.set_yscale('log')
            ax.set_ylabel('detection residual')
            ax.set_title('Detection', fontsize=10, loc='left')
        elif panel == 'isolation':
            names = list(observers) if observers is not None else \
                [f"observer {m}" for m in range(len(iso))]
            for name, sig in zip(names, iso):
                ax.plot(t, np.maximum(signal(resp, sig), floor), lw=1.0,
                        label=name)
            ax.axhline(1.0, color='k', ls='--', lw=0.9, label='threshold')
            ax.set_yscale('log')
            ax.set_ylabel('residual / threshold')
            ax.set_title('Isolation bank (fired above 1)', fontsize=10,
                         loc='left')
        elif panel == 'decision':
            masks = np.rint(signal(resp, 'iso_set')).astype(int)
            for k, s in enumerate(labels):
                on = (masks & (1 << k)) != 0
                ax.fill_between(t, k - 0.35, k + 0.35, where=on, step='post',
                                color=f"C{k}", alpha=0.8, lw=0)
            ax.set_yticks(range(len(labels)), labels)
            ax.set_ylim(-0.6, len(labels) - 0.4)
            ax.set_ylabel('decided set')
            ax.set_title('Decision timeline (bars: the sensor is in the '
                         'decided faulty set)', fontsize=10, loc='left')
        else:
            for k, s in enumerate(est_sensors):
                unit = units.get(s)
                suffix = f" [{unit}]" if unit else ""
                ax.plot(t, signal(resp, f"est_xfw_{s}"), color=f"C{k}",
                        label=f"estimate of f_{s}{suffix}")
                if s in faults:
                    y = signal(resp, f"y_{s}") if f"y_{s}" in outputs \
                        else None
                    ax.plot(t, _truth(t, faults[s], y), '--', color=f"C{k}",
                            lw=1.0, label=f"true f_{s}")
            ax.set_ylabel('fault estimate')
            ax.set_title('Fault estimates (in each sensor\'s unit)',
                         fontsize=10, loc='left')
        mark_onsets(ax, onsets)
        ax.grid(alpha=0.3)
        _legend(ax)
    axes[-1].set_xlabel('t [s]')
    return fig
