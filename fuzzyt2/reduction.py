"""Normalised grades and type reduction of IT2 firing strengths.

Given lower and upper firing strengths ``w_low <= w_up`` of r rules, an IT2
T-S model blends its local models with grades ``h_i >= 0`` that sum to 1.
Three blending rules are offered:

* `weighted_grades`: the paper's eqs. (8)-(9), with weights ``v_i`` in
  [0, 1]: ``phi_low,i = v_i w_low,i / S``, ``phi_up,i = (1 - v_i) w_up,i /
  S``, ``S = sum_i (v_i w_low,i + (1 - v_i) w_up,i)`` and ``h_i = phi_low,i
  + phi_up,i``;
* `nie_tan_grades`: the same with ``v_i = 1/2``;
* `bmm_grades`: Begian-Melek-Mendel, ``h_i = m w_low,i / sum(w_low) +
  (1 - m) w_up,i / sum(w_up)``.

`km_bounds` gives the Karnik-Mendel interval of a blended quantity: the
smallest and largest value of ``sum w_i y_i / sum w_i`` over all
``w_i`` in ``[w_low,i, w_up,i]``; each blending rule above lies inside it.
All functions are vectorised over leading axes; the rule axis is last.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Two arrays of grades or bounds (lower, upper).
Pair = tuple[NDArray[np.float64], NDArray[np.float64]]

__all__ = ['weighted_grades', 'nie_tan_grades', 'bmm_grades', 'km_bounds']


def _no_rule_fires(total):
    bad = ~(total > 0)
    if np.any(np.isnan(total)):
        raise ValueError(
            "grades are NaN: the state (or a premise value) contains NaN "
            "or None; a premise must be evaluated at finite values")
    if np.any(bad):
        raise ValueError(
            "no rule fires: the sum of firing strengths is zero (the point "
            "lies outside the premise domain of every rule)")


def weighted_grades(
        w_low: ArrayLike, w_up: ArrayLike,
        v: ArrayLike = 0.5) -> Pair:
    """Lower and upper normalised grades of the paper's eqs. (8)-(9).

    Parameters
    ----------
    w_low, w_up : array_like, shape (..., r)
        Lower and upper firing strengths.
    v : float or array_like, broadcastable to (..., r)
        Weights in [0, 1] of the lower firing strengths.

    Returns
    -------
    phi_low, phi_up : ndarray, shape (..., r)
        Their sum over both arrays and the rule axis is 1.

    Examples
    --------
    >>> phi_low, phi_up = fuzzyt2.weighted_grades([0.2, 0.6], [0.4, 1.0],
    ...                                          v=[0.25, 0.75])
    >>> h = phi_low + phi_up            # [0.35, 0.70] / 1.05
    >>> np.round(h, 4), round(float(h.sum()), 12)
    (array([0.3333, 0.6667]), 1.0)
    """
    w_low = np.asarray(w_low, dtype=float)
    w_up = np.asarray(w_up, dtype=float)
    v = np.asarray(v, dtype=float)
    if np.any((v < 0) | (v > 1)) or not np.all(np.isfinite(v)):
        raise ValueError("weights 'v' must lie in [0, 1]")
    lo = v * w_low
    up = (1.0 - v) * w_up
    total = np.sum(lo + up, axis=-1, keepdims=True)
    _no_rule_fires(total)
    return lo / total, up / total


def nie_tan_grades(
        w_low: ArrayLike,
        w_up: ArrayLike) -> Pair:
    """Nie-Tan grades ``h_i = (w_low,i + w_up,i) / sum(w_low + w_up)``.

    Returns the same pair as `weighted_grades` with ``v = 1/2``.

    Parameters
    ----------
    w_low, w_up : array_like, shape (..., r)
        Lower and upper firing strengths, ``0 <= w_low <= w_up``.

    Examples
    --------
    >>> lo, up = fuzzyt2.nie_tan_grades([0.2, 0.6], [0.4, 1.0])
    >>> np.round(lo + up, 4)
    array([0.2727, 0.7273])
    """
    return weighted_grades(w_low, w_up, 0.5)


def bmm_grades(
        w_low: ArrayLike, w_up: ArrayLike,
        m: float = 0.5) -> Pair:
    """Begian-Melek-Mendel grades, split into lower and upper parts.

    ``phi_low,i = m w_low,i / sum(w_low)`` and ``phi_up,i = (1 - m)
    w_up,i / sum(w_up)``.

    Parameters
    ----------
    w_low, w_up : array_like, shape (..., r)
    m : float
        Weight in [0, 1] of the lower-firing type-1 model.

    Examples
    --------
    >>> lo, up = fuzzyt2.bmm_grades([0.2, 0.6], [0.4, 1.0], m=0.5)
    >>> np.round(lo + up, 4)
    array([0.2679, 0.7321])
    """
    if not 0 <= m <= 1:
        raise ValueError(f"'m' must lie in [0, 1], got {m}")
    w_low = np.asarray(w_low, dtype=float)
    w_up = np.asarray(w_up, dtype=float)
    s_up = np.sum(w_up, axis=-1, keepdims=True)
    _no_rule_fires(s_up)
    s_low = np.sum(w_low, axis=-1, keepdims=True)
    if m > 0:
        _no_rule_fires(s_low)
        lo = m * w_low / s_low
    else:
        lo = np.zeros_like(w_low)
    return lo, (1.0 - m) * w_up / s_up


def km_bounds(
        y: ArrayLike, w_low: ArrayLike,
        w_up: ArrayLike) -> Pair:
    """Karnik-Mendel interval ``[y_l, y_r]`` of a blended quantity.

    Exact (not iterative): after sorting the rule values, every switch
    point is evaluated with cumulative sums and the extreme one is kept, so
    the result is the true minimum and maximum of ``sum w y / sum w`` over
    the box ``w_low <= w <= w_up``.

    Parameters
    ----------
    y : array_like, shape (..., r)
        Value of the quantity in each rule (the rule axis is last).
    w_low, w_up : array_like, broadcastable to `y`
        Lower and upper firing strengths.

    Returns
    -------
    y_l, y_r : ndarray, shape (...)

    Examples
    --------
    The lower bound puts the upper firing strength on the smaller value,
    (0.4 * 1 + 0.6 * 3) / (0.4 + 0.6); the upper bound does the reverse:

    >>> y_l, y_r = fuzzyt2.km_bounds([1.0, 3.0], [0.2, 0.6], [0.4, 1.0])
    >>> round(float(y_l), 12), round(float(y_r), 12)
    (2.2, 2.666666666667)
    """
    y = np.asarray(y, dtype=float)
    w_low, w_up = (np.broadcast_to(np.asarray(w, dtype=float), y.shape)
                   for w in (w_low, w_up))
    if np.any(w_low > w_up) or np.any(w_low < 0):
        raise ValueError("firing strengths must satisfy 0 <= w_low <= w_up")
    order = np.argsort(y, axis=-1)
    ys = np.take_along_axis(y, order, axis=-1)
    lo = np.take_along_axis(w_low, order, axis=-1)
    up = np.take_along_axis(w_up, order, axis=-1)
    return _switch_extreme(ys, up, lo, np.min), \
        _switch_extreme(ys, lo, up, np.max)


def _switch_extreme(ys, first, last, pick):
    """Extreme of sum(w y)/sum(w) over weightings that use `first` for the
    k smallest values and `last` for the rest, k = 0..r."""
    zero = np.zeros(ys.shape[:-1] + (1,))
    num_first = np.concatenate([zero, np.cumsum(first * ys, -1)], -1)
    den_first = np.concatenate([zero, np.cumsum(first, -1)], -1)
    num_last = np.concatenate(
        [np.cumsum((last * ys)[..., ::-1], -1)[..., ::-1], zero], -1)
    den_last = np.concatenate(
        [np.cumsum(last[..., ::-1], -1)[..., ::-1], zero], -1)
    den = den_first + den_last
    # A weighting with all weights zero is not admissible; skip it.
    _no_rule_fires(np.max(den, axis=-1))
    with np.errstate(invalid='ignore', divide='ignore'):
        ratio = np.where(den > 0, (num_first + num_last) / den, np.nan)
    return (np.nanmin if pick is np.min else np.nanmax)(ratio, axis=-1)
