"""Residual evaluation: raw norm, low-pass filtered norm, moving RMS.

A raw residual norm compared with a constant threshold raises false alarms
as soon as white noise enters the outputs (departure D14,
docs/departures.md).  Evaluation
filters it first:

* ``'raw'``: ``r``;
* ``'lowpass'``: first-order filter of r, time constant ``tau``;
* ``'rms'``: exponentially weighted moving RMS, ``sqrt(s)`` with
  ``tau ds/dt = r^2 - s`` (an effective window of about ``tau``; a
  boxcar window would need a delay line, which an ODE block cannot hold).

`Evaluation` holds the choice and provides the filter's state update and
output, vectorised over several residuals; the detection and isolation
blocks embed it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ['Evaluation', 'EVALUATIONS']

EVALUATIONS = ('raw', 'lowpass', 'rms')


@dataclass(frozen=True)
class Evaluation:
    """How a residual norm is evaluated before the threshold test.

    Parameters
    ----------
    kind : {'raw', 'lowpass', 'rms'}, optional
        The evaluation (see the module docstring).
    tau : float, optional
        Time constant of the filter (s).

    Examples
    --------
    >>> ev = ftc.Evaluation('rms', tau=2.0)
    >>> ev.nstates(3), ev.value(np.array([4.0]), np.array([1.0]))
    (3, array([2.]))
    """
    kind: str = 'rms'
    tau: float = 1.0

    def __post_init__(self):
        if self.kind not in EVALUATIONS:
            raise ValueError(f"residual evaluation must be one of "
                             f"{EVALUATIONS}, got {self.kind!r}")
        if not (np.isfinite(self.tau) and self.tau > 0):
            raise ValueError(f"evaluation 'tau' must be positive, got "
                             f"{self.tau}")

    def nstates(self, count: int) -> int:
        """Filter states needed for `count` residuals."""
        return 0 if self.kind == 'raw' else count

    def derivative(self, s: NDArray[np.float64],
                   r: NDArray[np.float64]) -> NDArray[np.float64]:
        """Filter state derivative for residual norms r."""
        if self.kind == 'raw':
            return np.zeros(0)
        target = r if self.kind == 'lowpass' else r ** 2
        return (target - s) / self.tau

    def value(self, s: NDArray[np.float64],
              r: NDArray[np.float64]) -> NDArray[np.float64]:
        """Evaluated residuals from filter states s and raw norms r."""
        if self.kind == 'raw':
            return r
        if self.kind == 'lowpass':
            return s
        return np.sqrt(np.maximum(s, 0.0))


class LastCall:
    """Memo of one function's last result, keyed on exact arguments.

    A block's output and state update share their expensive part (grades,
    residuals) for the same (t, x, inputs); the simulators call both in
    turn, so keeping the last result avoids computing it twice.

    Examples
    --------
    >>> calls = []
    >>> memo = ftc.residuals.LastCall(lambda t, x: calls.append(t) or 2 * x)
    >>> a = memo(0.0, np.ones(2)); b = memo(0.0, np.ones(2))
    >>> len(calls), bool(np.array_equal(a, b))
    (1, True)
    """

    def __init__(self, fn):
        self.fn = fn
        self.key = None
        self.value = None

    def __call__(self, t, *arrays):
        # Raw bytes compare exactly (as array_equal does for finite
        # values) at a fraction of the cost on small arrays.
        key = (t,) + tuple(np.ascontiguousarray(a, dtype=float).tobytes()
                           for a in arrays)
        if key == self.key:
            return self.value
        self.value = self.fn(t, *arrays)
        self.key = key
        return self.value


def residual_memo(fn, model, ncontrol):
    """`LastCall` of ``fn(t, x, u)`` for a block whose inputs are the
    control ``u[:ncontrol]`` and then the measurements.

    Without feedthrough terms D_i the residuals depend on (x, y_f) only, so
    the control input is left out of the key: the fused path evaluates a
    block's outputs before the control is known, and its state update then
    reuses them.  Whatever `fn` returns must not depend on the control.

    Examples
    --------
    >>> model = ftc.examples.four_sensor_model()
    >>> calls = []
    >>> memo = ftc.residuals.residual_memo(
    ...     lambda t, x, u: calls.append(t) or u[2:].sum(), model, 2)
    >>> a = memo(0.0, np.ones(4), np.array([1.0, 2.0, 3.0, 4.0]))
    >>> b = memo(0.0, np.ones(4), np.array([9.0, 9.0, 3.0, 4.0]))
    >>> len(calls), float(a), float(b)
    (1, 7.0, 7.0)
    """
    memo = LastCall(fn)
    key_all = any(np.any(rule.D) for rule in model.rules)

    if key_all:
        return memo

    def call(t, x, u):
        key = (t, x.tobytes(), u[ncontrol:].tobytes())
        if key == memo.key:
            return memo.value
        memo.value = fn(t, x, np.concatenate([np.zeros(ncontrol),
                                              u[ncontrol:]]))
        memo.key = key
        return memo.value
    return call
