"""Fault, disturbance and noise sources.

Sensor faults act on the measurements: a sensor block maps the true
outputs y to the measured outputs ``y_f = y + f(t, y) + F_w w`` (eq. 10).
Every fault is a deterministic function of time (and, for stuck-at, of the
true output), so output functions stay pure, as `control.interconnect`
requires.  Noise is a seeded, sampled input signal built before the
simulation (`noise_signal`), never drawn inside an output function.  Every
abrupt change (onsets, intermittent switching) is declared as the block's
events (`ftc.protocol`) and listed by `event_times`, so that simulations
can be split there instead of letting the adaptive integrator step over
it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

from dataclasses import dataclass

import control as ct
import numpy as np
from numpy.typing import ArrayLike, NDArray

import fuzzyt2
from fuzzyt2._check import unique_names

from .protocol import attach, block_info

__all__ = ['SensorFault', 'create_sensor_iosystem',
           'create_disturbance_iosystem', 'create_reference_iosystem',
           'noise_signal', 'event_times', 'FAULT_KINDS']

FAULT_KINDS = ('bias', 'sinusoid', 'ramp', 'drift', 'stuck', 'intermittent')


def _num(value, name, kind, positive=False, nonneg=False):
    try:
        val = float(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{kind} fault: '{name}' must be a number, got "
                        f"{value!r}") from exc
    if not np.isfinite(val):
        raise ValueError(f"{kind} fault: '{name}' must be finite")
    if positive and val <= 0:
        raise ValueError(f"{kind} fault: '{name}' must be positive, got "
                         f"{val}")
    if nonneg and val < 0:
        raise ValueError(f"{kind} fault: '{name}' must be nonnegative, got "
                         f"{val}")
    return val


@dataclass(frozen=True)
class SensorFault:
    """One fault on one sensor, active from `onset` (until `end`).

    Kinds (``a`` = magnitude, ``t0`` = onset):

    * ``'bias'``: ``a``;
    * ``'sinusoid'``: ``a sin(omega t + phase)`` (absolute time, as the
      paper's ``100 sin(1.07 t - 2)``);
    * ``'ramp'``: ``a (t - t0)``;
    * ``'drift'``: ``a (1 - exp(-(t - t0) / tau))``;
    * ``'stuck'``: the sensor reads ``a`` instead of y;
    * ``'intermittent'``: bias ``a`` during the first ``duty`` fraction of
      every ``period``.

    Parameters
    ----------
    kind : str
    onset : float
        Time at which the fault starts (>= 0).
    magnitude : float
    omega, phase : float, optional
        Sinusoid frequency (rad/s) and phase (rad).
    tau : float, optional
        Drift time constant.
    period, duty : float, optional
        Intermittent period and duty cycle in (0, 1].
    end : float, optional
        Time at which the fault disappears (default: never).

    Examples
    --------
    >>> f = ftc.SensorFault('sinusoid', onset=25.0, magnitude=100.0,
    ...                     omega=1.07, phase=-2.0)
    >>> float(f.value(24.0, 0.0)), round(float(f.value(30.0, 0.0)), 3)
    (0.0, -96.77)
    """
    kind: str
    onset: float
    magnitude: float
    omega: float = 1.0
    phase: float = 0.0
    tau: float = 1.0
    period: float = 1.0
    duty: float = 0.5
    end: float = np.inf

    def __post_init__(self):
        if self.kind not in FAULT_KINDS:
            raise ValueError(f"fault kind must be one of {FAULT_KINDS}, got "
                             f"{self.kind!r}")
        _num(self.onset, 'onset', self.kind, nonneg=True)
        _num(self.magnitude, 'magnitude', self.kind)
        _num(self.omega, 'omega', self.kind)
        _num(self.phase, 'phase', self.kind)
        _num(self.tau, 'tau', self.kind, positive=True)
        _num(self.period, 'period', self.kind, positive=True)
        duty = _num(self.duty, 'duty', self.kind)
        if not 0 < duty <= 1:
            raise ValueError(f"{self.kind} fault: 'duty' must lie in (0, 1], "
                             f"got {duty}")
        if not self.end > self.onset:
            raise ValueError(f"{self.kind} fault: 'end' must come after "
                             f"'onset'")

    def active(self, t: float) -> bool:
        """Whether the fault acts at time t."""
        if not self.onset <= t < self.end:
            return False
        if self.kind == 'intermittent':
            phase = ((t - self.onset) / self.period) % 1.0
            return phase < self.duty
        return True

    def value(self, t: float, y: float) -> float:
        """Additive fault ``f(t, y)`` on a sensor whose true value is y."""
        if not self.active(t):
            return 0.0
        a, dt = self.magnitude, t - self.onset
        if self.kind in ('bias', 'intermittent'):
            return a
        if self.kind == 'sinusoid':
            return a * np.sin(self.omega * t + self.phase)
        if self.kind == 'ramp':
            return a * dt
        if self.kind == 'drift':
            return a * (1.0 - np.exp(-dt / self.tau))
        return a - y                                  # stuck at a

    def events(self, t_final: float) -> list[float]:
        """Times in [0, t_final] at which the fault changes abruptly."""
        times = [self.onset]
        if np.isfinite(self.end):
            times.append(self.end)
        if self.kind == 'intermittent':
            stop = min(self.end, t_final)
            k = 0
            while True:
                start = self.onset + k * self.period
                if start > stop:
                    break
                times += [start, start + self.duty * self.period]
                k += 1
        return sorted(t for t in set(times) if 0 <= t <= t_final)


def _sensor_index(sensors, key):
    if isinstance(key, (int, np.integer)):
        if not 0 <= key < len(sensors):
            raise ValueError(f"faults: sensor index {key} is out of range "
                             f"for {len(sensors)} sensors")
        return int(key)
    if key not in sensors:
        raise ValueError(f"faults: unknown sensor {key!r}; sensors are "
                         f"{list(sensors)}")
    return sensors.index(key)


def _fault_table(sensors, faults):
    table = {}
    for key, items in (faults or {}).items():
        idx = _sensor_index(list(sensors), key)
        items = [items] if isinstance(items, SensorFault) else list(items)
        for item in items:
            if not isinstance(item, SensorFault):
                raise TypeError(f"faults on {key!r} must be SensorFault "
                                f"objects")
        table[idx] = items
    return table


def create_sensor_iosystem(
        sensors: Sequence[str],
        faults: Mapping[str | int, SensorFault | Sequence[SensorFault]] | None = None,
        noise_gain: ArrayLike | None = None,
        inputs: Sequence[str] | None = None,
        outputs: Sequence[str] | None = None,
        noise_inputs: Sequence[str] | None = None,
        name: str = 'sensors') -> ct.NonlinearIOSystem:
    """Static block of the sensors: ``y_f = y + f(t, y) + F_w w``.

    Parameters
    ----------
    sensors : list of str
        Names of the sensors (used to address faults), one per output.
    faults : dict, optional
        Sensor name (or index) -> SensorFault or list of SensorFault.
    noise_gain : array_like, shape (p,) or (p, q), optional
        F_w; the block then has q noise inputs.
    inputs, outputs : list of str, optional
        Signal names of the true and the measured outputs (defaults
        ``y_<sensor>`` and ``ym_<sensor>``).
    noise_inputs : list of str, optional
        Names of the noise inputs (default ``w[j]``).
    name : str, optional

    Returns
    -------
    control.NonlinearIOSystem
        Static (no states); attribute ``faults`` (the table: sensor name
        -> list of SensorFault); it declares (``block.ftc``,
        `ftc.protocol`) the faults' events and the sensor names.

    Examples
    --------
    >>> sens = ftc.create_sensor_iosystem(
    ...     ['V', 'h'], {'V': ftc.SensorFault('bias', 20.0, 30.0)})
    >>> sens.output(25.0, [], [3850.0, 34500.0])
    array([ 3880., 34500.])
    """
    sensors = unique_names([str(s) for s in sensors], 'sensors',
                           what='sensor')
    p = len(sensors)
    table = _fault_table(sensors, faults)
    if noise_gain is None:
        Fw = np.zeros((p, 0))
    else:
        Fw = np.asarray(noise_gain, dtype=float)
        Fw = Fw.reshape(p, -1) if Fw.ndim < 2 else Fw
        if Fw.shape[0] != p or not np.all(np.isfinite(Fw)):
            raise ValueError(f"'noise_gain' must be finite with {p} rows")
    q = Fw.shape[1]
    inputs = inputs or [f"y_{s}" for s in sensors]
    outputs = outputs or [f"ym_{s}" for s in sensors]
    noise_inputs = noise_inputs or [f"w[{j}]" for j in range(q)]
    if len(inputs) != p or len(outputs) != p or len(noise_inputs) != q:
        raise ValueError("'inputs', 'outputs' and 'noise_inputs' must match "
                         "the sensors and the noise gain")
    unique_names(list(inputs) + list(noise_inputs), 'inputs',
                 what='signal name')
    unique_names(outputs, 'outputs', what='signal name')

    def out(t, x, u, params):
        y = u[:p]
        yf = y + (Fw @ u[p:] if q else 0.0)
        for idx, items in table.items():
            yf[idx] += sum(f.value(t, y[idx]) for f in items)
        return yf

    def events(t_final):
        return [t for items in table.values() for f in items
                for t in f.events(t_final)]

    sys = ct.nlsys(None, out, inputs=inputs + noise_inputs, outputs=outputs,
                   name=name)
    sys.faults = {sensors[k]: v for k, v in table.items()}
    return attach(sys, events=events, sensors=sensors)


def create_disturbance_iosystem(
        fn: Callable[[float], ArrayLike], outputs: Sequence[str] = ('d',),
        name: str = 'disturbance') -> ct.NonlinearIOSystem:
    """Static source block ``d = fn(t)`` (deterministic).

    Parameters
    ----------
    fn : callable
        ``fn(t)``, a number or an array with one entry per output.
    outputs : sequence of str, optional
        Output signal names.
    name : str, optional

    Returns
    -------
    control.NonlinearIOSystem
        Static (no states, no inputs).

    Examples
    --------
    >>> dist = ftc.create_disturbance_iosystem(
    ...     lambda t: 0.04 * np.sin(1.05 * t + 2.64))
    >>> round(float(dist.output(0.0, [], [])[0]), 6)
    0.019233
    """
    if not callable(fn):
        raise TypeError("'fn' must be a callable d(t)")
    outputs = list(outputs)
    # Every block carries its declarations, even when they are the defaults.
    return attach(ct.nlsys(None, lambda t, x, u, p: np.atleast_1d(fn(t)),
                           inputs=0, outputs=outputs, name=name))


def create_reference_iosystem(
        values: ArrayLike, outputs: Sequence[str],
        steps: Sequence[tuple[float, ArrayLike]] | None = None,
        tau: float = 0.0, start: ArrayLike | None = None,
        name: str = 'reference') -> ct.NonlinearIOSystem:
    """Static block of references: constants with optional steps.

    Parameters
    ----------
    values : array_like
        Initial reference values.
    outputs : list of str
    steps : list of (time, array_like), optional
        New values from the given times on.
    tau : float, optional
        Time constant of a command filter: with ``tau > 0`` each change
        (from `start` at t = 0, then at each step) is followed as the
        critically damped response ``1 - (1 + s) exp(-s)``, ``s = (t -
        t_k) / tau``, which starts with zero rate.  It is written in closed
        form, so the block stays static.
    start : array_like, optional
        Value the filtered command starts from (default `values`).
    name : str, optional

    Returns
    -------
    control.NonlinearIOSystem
        Static (no states, no inputs); it declares the step times as its
        events (`ftc.protocol`).

    Examples
    --------
    >>> ref = ftc.create_reference_iosystem([0.0], ['yd'], [(1.0, [2.0])])
    >>> float(ref.output(0.5, [], [])[0]), float(ref.output(1.5, [], [])[0])
    (0.0, 2.0)
    >>> slow = ftc.create_reference_iosystem([1.0], ['yd'], tau=2.0,
    ...                                      start=[0.0])
    >>> [round(float(slow.output(t, [], [])[0]), 4) for t in (0, 2, 20)]
    [0.0, 0.2642, 0.9995]
    """
    base = np.asarray(values, dtype=float).reshape(-1)
    outputs = list(outputs)
    if base.size != len(outputs) or not np.all(np.isfinite(base)):
        raise ValueError("'values' must be finite, one per output")
    table = sorted((float(t), np.asarray(v, dtype=float).reshape(-1))
                   for t, v in (steps or []))
    for t, v in table:
        if v.size != base.size or t < 0:
            raise ValueError("'steps' must be (time >= 0, values) pairs")

    tau = float(tau)
    if not (np.isfinite(tau) and tau >= 0):
        raise ValueError(f"'tau' must be a number >= 0, got {tau}")
    first = base if start is None else np.asarray(start, float).reshape(-1)
    if first.shape != base.shape or not np.all(np.isfinite(first)):
        raise ValueError("'start' must be finite, one per output")

    def out(t, x, u, params):
        if not tau:
            val = base
            for ts, v in table:
                if t >= ts:
                    val = v
            return val
        # Filtered: each change adds its own smooth transition.
        s = t / tau
        val = first + (base - first) * (1.0 - (1.0 + s) * np.exp(-s))
        prev = base
        for ts, v in table:
            if t >= ts:
                s = (t - ts) / tau
                val = val + (v - prev) * (1.0 - (1.0 + s) * np.exp(-s))
            prev = v
        return val

    sys = ct.nlsys(None, out, inputs=0, outputs=outputs, name=name)
    return attach(sys, events=[t for t, _ in table])


def noise_signal(T: ArrayLike, channels: int = 1, std: ArrayLike = 1.0,
                 seed: int = 0,
                 dt: float | None = None
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Seeded white noise sampled on a grid, as a simulation input.

    Parameters
    ----------
    T : array_like
        Time grid of the simulation (its first and last value are used).
    channels : int, optional
    std : float or array_like, optional
        Standard deviation of each channel (1 for the paper's unit power).
    seed : int, optional
    dt : float, optional
        Sample interval (default: the spacing of T); between samples the
        simulation interpolates linearly.

    Returns
    -------
    t, w : ndarray
        Sample times and values, shape (channels, len(t)).

    Examples
    --------
    >>> t, w = ftc.noise_signal(np.linspace(0, 10, 101), seed=1)
    >>> w.shape, bool(abs(w.std() - 1) < 0.2)
    ((1, 101), True)
    """
    T = np.asarray(T, dtype=float)
    step = float(T[1] - T[0]) if dt is None else float(dt)
    if not step > 0:
        raise ValueError("'dt' must be positive")
    t = np.arange(T[0], T[-1] + step / 2, step)
    std = np.broadcast_to(np.asarray(std, dtype=float), (channels,))
    rng = np.random.default_rng(seed)
    return t, std[:, None] * rng.standard_normal((channels, t.size))


def event_times(*blocks: ct.InputOutputSystem,
                t_final: float = np.inf) -> list[float]:
    """Abrupt-change times of sources, sensors and switching models.

    Parameters
    ----------
    *blocks : control.InputOutputSystem
        Blocks whose declared events (`ftc.protocol`) are read; a bare
        `fuzzyt2.IT2TSSystem` gives its ``event_times``.
    t_final : float, optional
        Only times in ``[0, t_final]`` are returned.

    Returns
    -------
    list of float
        Sorted times.

    Examples
    --------
    >>> sens = ftc.create_sensor_iosystem(
    ...     ['a'], {'a': ftc.SensorFault('bias', 2.0, 1.0)})
    >>> ftc.event_times(sens, t_final=10.0)
    [2.0]
    """
    times = set()
    for blk in blocks:
        events = block_info(blk).events
        if events is not None:
            times.update(events(t_final))
        elif isinstance(blk, fuzzyt2.IT2TSSystem):
            times.update(blk.event_times)
    return sorted(t for t in times if 0 <= t <= t_final)
