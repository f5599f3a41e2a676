"""Fault detectability, isolability and estimability, before synthesis.

Which sensor faults a bank of observers can tell apart is a property of
the model, not of the LMIs: `diagnosability` answers it from the rule
matrices, for a hypothesis of at most m faulty sensors and a bank whose
observers each ignore m sensors.  Every verdict is computed in scaled
coordinates (states and outputs divided by their typical sizes, which the
report states), so that m/s, m and rad weigh alike, and comes with a
unit-free number, the relative smallest singular value
``sigma_min / sigma_max`` of the matrix that decides it, least favourable
over the frozen rules and structure activations.  A number under `tol` is
a "no"; a number just above it is a "yes, but slowly": it is what makes an
estimator of that set slow, and it is reported, not hidden.

* **detectable** (per sensor): a bias on sensor j differs from every state
  trajectory of the plant at steady state when
  ``[[A, 0], [C, e_j]]`` has full column rank (a bias the model can
  reproduce with a state offset, such as an altitude bias on a vehicle
  whose dynamics barely depend on altitude, shows only at its onset);
  sinusoids at the frequencies of `band` likewise with ``A - i w I``.
* **observer** (per observer of the bank): the observability of the
  state from the kept sensors, the number that bounds how fast and how
  accurately that residual generator can be made.
* **isolable** (per candidate set of at most m sensors): the set's fault
  signature (the observers that keep one of its sensors and can see that
  sensor's bias or sinusoids) differs from every other candidate's; the
  number is how many observers tell it from the nearest other candidate.
* **estimable** (per candidate set): the state and a constant fault of
  every sensor of the set (and, given a disturbance direction D, a
  constant disturbance too, which the method's estimators estimate with
  the faults) can be reconstructed from all the sensors: the augmented
  pair ``([[A, 0, D], [0, 0, 0], [0, 0, 0]], [C, E_S, 0])`` is observable
  (PBH at s = 0 and at every eigenvalue of A).

Examples
--------
>>> model = ftc.examples.four_sensor_model()
>>> rep = design.diagnosability(model, faults=1, active=[0.0])
>>> sorted(rep.detectable), rep.isolable[(0,)].possible
(['y_x1', 'y_x2', 'y_x3', 'y_x4'], True)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import itertools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from .models import vertices

from .models import Model

__all__ = ['Verdict', 'DiagnosabilityReport', 'diagnosability']


@dataclass(frozen=True)
class Verdict:
    """One answer of the analysis.

    Attributes
    ----------
    possible : bool
    margin : float
        The unit-free number behind it (a relative singular value, or for
        isolability a count of observers).
    reason : str
        What the number measures, in words.
    """
    possible: bool
    margin: float
    reason: str

    def to_dict(self) -> dict[str, Any]:
        return dict(possible=self.possible, margin=self.margin,
                    reason=self.reason)


@dataclass
class DiagnosabilityReport:
    """Result of `diagnosability`.

    Attributes
    ----------
    labels : list of str
        Sensor names.
    faults : int
        The hypothesis m.
    state_scale, output_scale : ndarray
        The scaling of the verdicts.
    detectable : dict
        Sensor name -> `Verdict` (bias and band).
    observer : dict
        Ignored set (tuple of indices) -> `Verdict` (observability from
        the kept sensors).
    isolable, estimable : dict
        Candidate set (tuple of indices) -> `Verdict`.
    tol : float
    """
    labels: list
    faults: int
    state_scale: np.ndarray
    output_scale: np.ndarray
    detectable: dict = field(default_factory=dict)
    observer: dict = field(default_factory=dict)
    isolable: dict = field(default_factory=dict)
    estimable: dict = field(default_factory=dict)
    tol: float = 1e-9

    def name(self, key: Sequence[int]) -> str:
        """'V&h' for the set (0, 2) of sensors V, gamma, h, ..."""
        return '&'.join(self.labels[k] for k in key)

    def summary(self) -> str:
        """A plain-text table of every verdict with its number."""
        lines = [f"scaling: states {self.state_scale.tolist()}, outputs "
                 f"{self.output_scale.tolist()}; 'no' below {self.tol:g}"]
        for title, table, keyname in (
                ('detectable', self.detectable, str),
                ('observer (ignoring)', self.observer, self.name),
                ('isolable', self.isolable, self.name),
                ('estimable', self.estimable, self.name)):
            lines.append(title)
            for key, v in table.items():
                lines.append(f"  {keyname(key):12s} "
                             f"{'yes' if v.possible else 'no ':3s} "
                             f"{v.margin:10.3g}  {v.reason}")
        return '\n'.join(lines)

    def to_dict(self) -> dict[str, Any]:
        """Plain types, sets named by their sensors."""
        return dict(
            faults=self.faults, tol=self.tol,
            state_scale=self.state_scale.tolist(),
            output_scale=self.output_scale.tolist(),
            detectable={k: v.to_dict() for k, v in self.detectable.items()},
            observer={self.name(k): v.to_dict()
                      for k, v in self.observer.items()},
            isolable={self.name(k): v.to_dict()
                      for k, v in self.isolable.items()},
            estimable={self.name(k): v.to_dict()
                       for k, v in self.estimable.items()})


def _relative_smallest(M):
    s = np.linalg.svd(M, compute_uv=False)
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


def _scaled(vs, sx, sy):
    for v in vs:
        for A, C in zip(v.A, v.C):
            yield (A * sx[None, :]) / sx[:, None], \
                (C * sx[None, :]) / sy[:, None]


def diagnosability(model: Model, faults: int = 2,
                   state_scale: ArrayLike | None = None,
                   output_scale: ArrayLike | None = None,
                   disturbance: ArrayLike | None = None,
                   band: tuple[float, float] = (0.5, 2.0),
                   active: Sequence[float] = (0.0, 1.0),
                   labels: Sequence[str] | None = None, tol: float = 1e-09,
                   points: int = 5) -> DiagnosabilityReport:
    """What a bank of observers can detect, isolate and estimate.

    Parameters
    ----------
    model : IT2TSSystem or sequence of local models
    faults : int, optional
        The hypothesis m: at most m faulty sensors; the bank's observers
        each ignore m sensors.
    state_scale, output_scale : array_like, optional
        Typical sizes of the states and outputs (ones by default); the
        verdicts are computed for the scaled model.
    disturbance : array_like, shape (n,) or (n, q), optional
        D, for the estimability of each set together with d.
    band : (float, float) or None, optional
        Frequencies of the sinusoidal faults of interest (rad/s).
    active : sequence of float, optional
        Structure activations to cover.
    labels : sequence of str, optional
        Sensor names (the model's output labels by default).
    tol : float, optional
        Relative singular value under which a verdict is "no".
    points : int, optional
        Frequencies sampled in `band`.

    Returns
    -------
    DiagnosabilityReport

    Examples
    --------
    Two sensors of one integrator chain: a bias on the position sensor is
    a position offset at steady state (not detectable as a bias), one on
    the velocity sensor is not.

    >>> sys = [(np.array([[0.0, 1.0], [0.0, -1.0]]), np.array([[0.0], [1.0]]),
    ...         np.eye(2))]
    >>> rep = design.diagnosability(sys, faults=1, band=None)
    >>> rep.detectable['y0'].possible, rep.detectable['y1'].possible
    (False, True)
    >>> rep.estimable[(1,)].possible
    True
    """
    acts = [float(a) for a in np.atleast_1d(active)]
    vs = [vertices(model, a) for a in acts]
    n, p = vs[0].nstates, vs[0].noutputs
    faults = int(faults)
    if not 1 <= faults < p:
        raise ValueError(f"'faults' must be from 1 to {p - 1}, got {faults}")
    sx = np.ones(n) if state_scale is None else \
        np.asarray(state_scale, dtype=float).reshape(-1)
    sy = np.ones(p) if output_scale is None else \
        np.asarray(output_scale, dtype=float).reshape(-1)
    for label, arr, size in (('state_scale', sx, n),
                             ('output_scale', sy, p)):
        if arr.size != size or not np.all(np.isfinite(arr)) or \
                np.any(arr <= 0):
            raise ValueError(f"'{label}' must be {size} positive numbers")
    if labels is None:
        labels = list(getattr(model, 'output_labels', None) or
                      [f"y{j}" for j in range(p)])
    labels = [str(s) for s in labels]
    if len(labels) != p:
        raise ValueError(f"'labels' must name the {p} outputs")
    Dd = np.zeros((n, 0)) if disturbance is None else \
        np.asarray(disturbance, dtype=float).reshape(n, -1) / sx[:, None]
    if not np.all(np.isfinite(Dd)):
        raise ValueError("'disturbance' must be finite")
    freqs = [] if band is None else list(np.linspace(
        float(band[0]), float(band[1]), max(int(points), 1)))
    rules = list(_scaled(vs, sx, sy))
    I = np.eye(n)

    def fault_margin(cols, rows, s, d=np.zeros((n, 0))):
        # [[A - s I, 0, D], [C_rows, E_cols, 0]]: a fault on `cols` at
        # frequency s (0: bias), with the unknown input d, seen through the
        # sensors `rows`.
        worst = np.inf
        q = d.shape[1]
        for A, C in rules:
            E = np.zeros((p, len(cols)))
            E[list(cols), range(len(cols))] = 1.0
            M = np.block([[A - s * I, np.zeros((n, len(cols))), d],
                          [C[rows], E[rows], np.zeros((len(rows), q))]])
            worst = min(worst, _relative_smallest(M))
        return worst

    rep = DiagnosabilityReport(labels, faults, sx, sy, tol=tol)
    every = list(range(p))
    seen = {}
    for j in range(p):
        dc = fault_margin((j,), every, 0.0)
        ac = min((fault_margin((j,), every, 1j * w) for w in freqs),
                 default=np.nan)
        ok = dc > tol or (freqs and ac > tol)
        rep.detectable[labels[j]] = Verdict(
            bool(ok), dc, "bias: relative sigma_min of [[A, 0], [C, e_j]]"
            + ("" if not freqs else f"; sinusoids in the band: {ac:.3g}"))
    # The bank: one observer per ignored set of m sensors.
    for ignored in itertools.combinations(range(p), faults):
        kept = [k for k in range(p) if k not in ignored]
        worst = np.inf
        for A, C in rules:
            O = np.vstack([C[kept] @ np.linalg.matrix_power(A, k)
                           for k in range(n)])
            worst = min(worst, _relative_smallest(O))
        rep.observer[ignored] = Verdict(
            worst > tol, worst, "relative sigma_min of the observability "
            "matrix of the kept sensors")
        for j in kept:
            m = fault_margin((j,), kept, 0.0)
            if freqs:
                m = max(m, min(fault_margin((j,), kept, 1j * w)
                               for w in freqs))
            seen[ignored, j] = m > tol
    observers = list(rep.observer)
    candidates = [c for size in range(1, faults + 1)
                  for c in itertools.combinations(range(p), size)]

    def signature(c):
        return np.array([any(seen.get((o, j), False) for j in c)
                         for o in observers])
    sigs = {c: signature(c) for c in candidates}
    for c in candidates:
        apart = min(int(np.sum(sigs[c] != sigs[d]))
                    for d in candidates if d != c)
        rep.isolable[c] = Verdict(
            apart > 0 and bool(sigs[c].any()), float(apart),
            "observers whose firing tells the set from the nearest other "
            "candidate")
    with_d = " and the disturbance" if Dd.shape[1] else ""
    for c in candidates:
        worst = fault_margin(c, every, 0.0, Dd)
        for A, C in rules:
            for lam in np.linalg.eigvals(A):
                worst = min(worst, _relative_smallest(
                    np.vstack([A - lam * I, C])))
        rep.estimable[c] = Verdict(
            worst > tol, worst, "relative sigma_min of the PBH matrices of "
            "the state with a constant fault of each sensor of the set"
            + with_d)
    return rep
