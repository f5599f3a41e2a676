"""Variable-structure terms A_s, B_s added to every rule while active.

The paper's model (5) adds ``A_s x + B_s u`` to each local model once the
variable aerodynamic area is deployed.  Because the grades sum to one, the
blended model gains exactly ``sigma(t) (A_s x + B_s u)``, where the
activation ``sigma`` is 0 or 1 from a switch time, or the value of a
scheduling input signal (which may also move gradually between 0 and 1).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._check import finite_matrix, finite_scalar

__all__ = ['VariableStructure']


class VariableStructure:
    """Structure terms ``A_s``, ``B_s`` and their activation schedule.

    Give exactly one of `switch_time` and `signal`.

    Parameters
    ----------
    A_s : array_like, shape (n, n)
    B_s : array_like, shape (n, m), optional
        Zero by default.
    a_s : array_like, shape (n,), optional
        Affine term added with them (zero by default); a structure derived
        by linearising with and without the extra area has one wherever
        the extra forces do not vanish at the operating point.
    switch_time : float, optional
        The terms are off for ``t < switch_time`` and on afterwards.  An I/O
        system built with this structure reads the parameter
        ``switch_time`` from its params, so one value can drive every
        block of an interconnection.
    signal : str, optional
        Name of a scheduling input whose value multiplies the terms.

    Examples
    --------
    >>> vs = fuzzyt2.VariableStructure(np.eye(2), switch_time=20.0)
    >>> vs.activation(19.9), vs.activation(20.0)
    (0.0, 1.0)
    """

    def __init__(self, A_s: ArrayLike, B_s: ArrayLike | None = None,
                 switch_time: float | None = None, signal: str | None = None,
                 a_s: ArrayLike | None = None) -> None:
        owner = 'variable structure'
        self.A_s = finite_matrix(A_s, 'A_s', owner)
        n = self.A_s.shape[0]
        if self.A_s.shape != (n, n):
            raise ValueError(
                f"{owner}: 'A_s' must be square, got shape {self.A_s.shape}")
        self.B_s = None if B_s is None else \
            finite_matrix(B_s, 'B_s', owner, shape=(n, None))
        self.a_s = np.zeros(n) if a_s is None else \
            finite_matrix(a_s, 'a_s', owner, shape=(n,), ndim=1)
        if (switch_time is None) == (signal is None):
            raise ValueError(
                f"{owner}: give exactly one of 'switch_time' and 'signal'")
        self.switch_time = None if switch_time is None else \
            finite_scalar(switch_time, 'switch_time', owner)
        if signal is not None and (not isinstance(signal, str)
                                   or '.' in signal or not signal):
            raise ValueError(
                f"{owner}: 'signal' must be a signal name without '.', "
                f"got {signal!r}")
        self.signal = signal

    def activation(self, t: float, value: float | None = None,
                   switch_time: float | None = None) -> float:
        """Return the activation at time `t` (or of the signal `value`).

        `switch_time` overrides the stored switch time.
        """
        if self.signal is not None:
            return float(value)
        ts = self.switch_time if switch_time is None else switch_time
        return 1.0 if t >= ts else 0.0

    def B_for(self, ninputs: int) -> NDArray[np.float64]:
        """`B_s` checked against (or zero-filled for) `ninputs` inputs."""
        if self.B_s is None:
            return np.zeros((self.A_s.shape[0], ninputs))
        if self.B_s.shape[1] != ninputs:
            raise ValueError(
                f"variable structure: 'B_s' has {self.B_s.shape[1]} "
                f"columns, the rules have {ninputs} inputs")
        return self.B_s

    def __repr__(self):
        when = f"t >= {self.switch_time}" if self.signal is None \
            else f"signal {self.signal!r}"
        return f"<VariableStructure active when {when}>"
