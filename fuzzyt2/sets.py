"""Interval type-2 fuzzy sets.

An interval type-2 (IT2) set assigns to each premise value z an interval
``[lower(z), upper(z)]`` of type-1 grades, with ``0 <= lower <= upper <= 1``.
Every set here is vectorised: calling it on an array returns two arrays of
the same shape.  Constructors check the ordering of the bounds analytically
where the shape allows it (Gaussian and piecewise-linear sets) and on a
dense grid otherwise, and raise a `ValueError` that names the set and the
bound that is violated.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import itertools

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._check import finite_scalar

#: Lower and upper grades, arrays of the shape of the premise values.
Grades = tuple[NDArray[np.float64], NDArray[np.float64]]

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping, Sequence

    from matplotlib.axes import Axes

__all__ = ['IT2Set', 'GaussianUncertainStd', 'GaussianUncertainMean',
           'Trapezoidal', 'Triangular', 'Complement', 'FunctionSet',
           'UncertainParameterSet']

# Grades may exceed their bounds by rounding only.
_GRADE_TOL = 1e-12


class IT2Set:
    """Base class of interval type-2 fuzzy sets.

    Subclasses implement ``_grades(z)`` returning ``(lower, upper)`` for a
    float array `z`.  Calling the set evaluates it elementwise.

    Parameters
    ----------
    name : str, optional
        Name used in messages and plots.
    """

    def __init__(self, name: str | None = None) -> None:
        self.name = name if name is not None else type(self).__name__

    def __call__(self, z: ArrayLike) -> Grades:
        """Return the lower and upper grades at `z` (arrays like `z`)."""
        lower, upper = self._grades(np.asarray(z, dtype=float))
        return lower, upper

    def lower(self, z: ArrayLike) -> NDArray[np.float64]:
        """Return the lower membership grade at `z`."""
        return self(z)[0]

    def upper(self, z: ArrayLike) -> NDArray[np.float64]:
        """Return the upper membership grade at `z`."""
        return self(z)[1]

    def _grades(self, z):
        raise NotImplementedError

    def __repr__(self):
        return f"<{type(self).__name__} {self.name!r}>"

    def plot(self, domain: tuple[float, float], ax: Axes | None = None,
             num: int = 401, **kwargs: Any) -> Axes:
        """Plot the footprint of uncertainty over `domain` = (zmin, zmax).

        Returns the matplotlib axes.
        """
        import matplotlib.pyplot as plt
        ax = plt.gca() if ax is None else ax
        z = np.linspace(domain[0], domain[1], num)
        lower, upper = self(z)
        fill = ax.fill_between(z, lower, upper, alpha=0.3, label=self.name,
                               **kwargs)
        color = fill.get_facecolor()[0][:3]
        ax.plot(z, upper, color=color)
        ax.plot(z, lower, color=color, linestyle='--')
        ax.set_ylim(-0.02, 1.02)
        return ax

    def _check_on_grid(self, z):
        """Check 0 <= lower <= upper <= 1 on the points `z`."""
        lower, upper = self(z)
        checks = [
            (np.isfinite(lower) & np.isfinite(upper), "grades are finite"),
            (lower >= -_GRADE_TOL, "lower grade >= 0"),
            (lower <= upper + _GRADE_TOL, "lower grade <= upper grade"),
            (upper <= 1 + _GRADE_TOL, "upper grade <= 1"),
        ]
        for ok, what in checks:
            if not np.all(ok):
                idx = int(np.flatnonzero(~ok)[0])
                raise ValueError(
                    f"set '{self.name}': bound '{what}' is violated at "
                    f"z = {z[idx]:.6g} (lower = {lower[idx]:.6g}, "
                    f"upper = {upper[idx]:.6g})")


def _gaussian(z, mean, sigma):
    return np.exp(-0.5 * ((z - mean) / sigma) ** 2)


def _check_height(height, name):
    h = finite_scalar(height, 'lower_height', owner=f"set '{name}'")
    if not 0 < h <= 1:
        raise ValueError(
            f"set '{name}': 'lower_height' must lie in (0, 1], got {h}")
    return h


class GaussianUncertainStd(IT2Set):
    """Gaussian set with an uncertain standard deviation.

    ``upper(z) = exp(-(z - mean)**2 / (2 sigma_upper**2))`` and
    ``lower(z) = lower_height * exp(-(z - mean)**2 / (2 sigma_lower**2))``.
    The lower grade is the narrower Gaussian, so ``sigma_lower <=
    sigma_upper`` is required.

    Parameters
    ----------
    mean : float
        Centre of both Gaussians.
    sigma_lower, sigma_upper : float
        Standard deviations of the lower and the upper membership function.
    lower_height : float, optional
        Height of the lower membership function, in (0, 1].
    name : str, optional
        Name of the set.

    See Also
    --------
    GaussianUncertainStd.from_widths

    Examples
    --------
    >>> s = fuzzyt2.GaussianUncertainStd(0.0, 0.5, 1.0, name='zero')
    >>> lower, upper = s([0.0, 1.0])
    >>> np.round(lower, 4), np.round(upper, 4)
    (array([1.    , 0.1353]), array([1.    , 0.6065]))
    """

    def __init__(
            self, mean: float, sigma_lower: float, sigma_upper: float,
            lower_height: float = 1.0, name: str | None = None,
            _labels: tuple[str, str] = ('sigma_lower', 'sigma_upper')) -> None:
        super().__init__(name)
        owner = f"set '{self.name}'"
        self.mean = finite_scalar(mean, 'mean', owner)
        self.sigma_lower = finite_scalar(
            sigma_lower, _labels[0], owner, positive=True)
        self.sigma_upper = finite_scalar(
            sigma_upper, _labels[1], owner, positive=True)
        self.lower_height = _check_height(lower_height, self.name)
        if self.sigma_lower > self.sigma_upper:
            scale = 1 if _labels[0] == 'sigma_lower' else np.sqrt(2)
            raise ValueError(
                f"{owner}: lower grade exceeds upper grade away from the "
                f"mean because '{_labels[0]}' "
                f"({self.sigma_lower * scale:.6g}) > '{_labels[1]}' "
                f"({self.sigma_upper * scale:.6g}); lower and upper look "
                f"swapped")

    @classmethod
    def from_widths(cls, mean: float, lower_width: float, upper_width: float,
                    lower_height: float = 1.0,
                    name: str | None = None) -> GaussianUncertainStd:
        """Build the set from widths w in ``exp(-((z - mean) / w)**2)``.

        This is the form in which the paper prints its sets; a width w is
        a standard deviation ``w / sqrt(2)``.

        Examples
        --------
        >>> s = fuzzyt2.GaussianUncertainStd.from_widths(-0.5, 0.36, 0.44)
        >>> bool(np.isclose(s.upper(-0.06), np.exp(-1)))
        True
        >>> fuzzyt2.GaussianUncertainStd.from_widths(-0.5, 0.44, 0.36)
        Traceback (most recent call last):
        ...
        ValueError: set 'GaussianUncertainStd': lower grade exceeds upper \
grade away from the mean because 'lower_width' (0.44) > 'upper_width' \
(0.36); lower and upper look swapped
        """
        root2 = np.sqrt(2.0)
        lw = finite_scalar(lower_width, 'lower_width', name, positive=True)
        uw = finite_scalar(upper_width, 'upper_width', name, positive=True)
        return cls(mean, lw / root2, uw / root2, lower_height=lower_height,
                   name=name, _labels=('lower_width', 'upper_width'))

    def _grades(self, z):
        return (self.lower_height * _gaussian(z, self.mean, self.sigma_lower),
                _gaussian(z, self.mean, self.sigma_upper))

    def _scalar_grades(self, z):
        # Same formula on a Python float: numpy's per-call overhead
        # dominates for one point (the simulation's hot path).
        d = z - self.mean
        return (self.lower_height * math.exp(-0.5 * (d / self.sigma_lower)
                                             ** 2),
                math.exp(-0.5 * (d / self.sigma_upper) ** 2))


class GaussianUncertainMean(IT2Set):
    """Gaussian set whose mean lies anywhere in ``[mean_lower, mean_upper]``.

    The upper grade is 1 between the two means and the nearer Gaussian
    outside; the lower grade is the smaller of the two Gaussians (times
    `lower_height`).

    Parameters
    ----------
    mean_lower, mean_upper : float
        Range of the uncertain mean, ``mean_lower <= mean_upper``.
    sigma : float
        Standard deviation of both Gaussians.
    lower_height : float, optional
        Height of the lower membership function, in (0, 1].
    name : str, optional

    Examples
    --------
    >>> s = fuzzyt2.GaussianUncertainMean(-1, 1, 1.0)
    >>> lower, upper = s([0.0, 3.0])
    >>> np.round(lower, 4), np.round(upper, 4)
    (array([0.6065, 0.0003]), array([1.    , 0.1353]))
    """

    def __init__(self, mean_lower: float, mean_upper: float, sigma: float,
                 lower_height: float = 1.0, name: str | None = None) -> None:
        super().__init__(name)
        owner = f"set '{self.name}'"
        self.mean_lower = finite_scalar(mean_lower, 'mean_lower', owner)
        self.mean_upper = finite_scalar(mean_upper, 'mean_upper', owner)
        self.sigma = finite_scalar(sigma, 'sigma', owner, positive=True)
        self.lower_height = _check_height(lower_height, self.name)
        if self.mean_lower > self.mean_upper:
            raise ValueError(
                f"{owner}: 'mean_lower' ({self.mean_lower:.6g}) > "
                f"'mean_upper' ({self.mean_upper:.6g}); lower and upper look "
                f"swapped")

    def _grades(self, z):
        g1 = _gaussian(z, self.mean_lower, self.sigma)
        g2 = _gaussian(z, self.mean_upper, self.sigma)
        upper = np.where(z < self.mean_lower, g1,
                         np.where(z > self.mean_upper, g2, 1.0))
        return self.lower_height * np.minimum(g1, g2), upper


def _trapezoid(z, a, b, c, d, height):
    """Trapezoid with feet a, d and shoulders b, c; a, b may be -inf and
    c, d may be +inf (open shoulders)."""
    # A subnormal width overflows the quotient: the clip below handles it.
    with np.errstate(invalid='ignore', divide='ignore', over='ignore'):
        rise = np.where(z >= b, 1.0, (z - a) / (b - a))
        fall = np.where(z <= c, 1.0, (d - z) / (d - c))
    grade = np.clip(np.minimum(rise, fall), 0.0, 1.0)
    grade = np.where((z < a) | (z > d), 0.0, grade)
    return height * grade


class Trapezoidal(IT2Set):
    """Trapezoidal set with a lower and an upper trapezoid.

    Each shape is ``(a, b, c, d)``: grade 0 outside ``[a, d]``, rising
    linearly on ``[a, b]``, at its height on ``[b, c]``, falling on
    ``[c, d]``.  Use ``a = b = -inf`` or ``c = d = inf`` for a shoulder at
    the end of a premise domain.

    Parameters
    ----------
    lower, upper : sequence of 4 floats
        Breakpoints of the lower and the upper membership function.
    lower_height, upper_height : float, optional
        Heights of the two shapes, with ``lower_height <= upper_height``.
    name : str, optional

    Examples
    --------
    >>> s = fuzzyt2.Trapezoidal(lower=(-1, 0, 0, 1), upper=(-2, -1, 1, 2))
    >>> s([-1.5, 0.5])
    (array([0. , 0.5]), array([0.5, 1. ]))
    """

    def __init__(self, lower: Sequence[float], upper: Sequence[float],
                 lower_height: float = 1.0, upper_height: float = 1.0,
                 name: str | None = None) -> None:
        super().__init__(name)
        self._lower = self._shape(lower, 'lower')
        self._upper = self._shape(upper, 'upper')
        owner = f"set '{self.name}'"
        self.lower_height = finite_scalar(
            lower_height, 'lower_height', owner, unit_interval=True)
        self.upper_height = finite_scalar(
            upper_height, 'upper_height', owner, unit_interval=True)
        if self.upper_height == 0:
            raise ValueError(f"{owner}: 'upper_height' must be positive")
        self._check_breakpoints()

    def _shape(self, shape, label):
        owner = f"set '{self.name}'"
        try:
            pts = np.array(shape, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"{owner}: '{label}' must be 4 numbers") from exc
        if pts.size != 4:
            raise ValueError(
                f"{owner}: '{label}' must have 4 breakpoints (a, b, c, d), "
                f"got {pts.size}")
        if np.any(np.isnan(pts)) or np.any(pts[1:] < pts[:-1]):
            raise ValueError(
                f"{owner}: '{label}' breakpoints must be ordered "
                f"a <= b <= c <= d, got {tuple(pts)}")
        if label == 'upper' and pts[0] == pts[3]:
            # (A lower shape may be degenerate: an empty lower membership
            # function is a valid IT2 set; an empty upper one is not.)
            raise ValueError(
                f"{owner}: '{label}' has zero support (a = d = {pts[0]:g}): "
                f"the set would fire at a single point only; give a < d")
        if np.isinf(pts[1]) and pts[1] > 0 or np.isinf(pts[2]) and pts[2] < 0:
            raise ValueError(
                f"{owner}: '{label}' must reach its height at a finite "
                f"point, got {tuple(pts)}")
        return pts

    def _check_breakpoints(self):
        # Both shapes are piecewise linear: their difference takes its
        # extremes at a breakpoint (or a one-sided limit at a jump).
        pts = np.concatenate([self._lower, self._upper])
        pts = np.unique(pts[np.isfinite(pts)])
        span = max(1.0, float(np.ptp(pts)) if pts.size else 1.0)
        delta = 1e-9 * span
        z = np.concatenate([pts - delta, pts, pts + delta,
                            [pts.min() - span, pts.max() + span]])
        self._check_on_grid(np.sort(z))

    def _grades(self, z):
        return (_trapezoid(z, *self._lower, self.lower_height),
                _trapezoid(z, *self._upper, self.upper_height))


class Triangular(Trapezoidal):
    """Triangular set with a lower and an upper triangle ``(a, b, c)``.

    Parameters
    ----------
    lower, upper : sequence of 3 floats
        Left foot, apex and right foot of each triangle.
    lower_height, upper_height : float, optional
    name : str, optional

    Examples
    --------
    >>> s = fuzzyt2.Triangular(lower=(-0.5, 0, 0.5), upper=(-1, 0, 1),
    ...                        lower_height=0.8)
    >>> [float(g) for g in s(0.25)]
    [0.4, 0.75]
    """

    def __init__(self, lower: Sequence[float], upper: Sequence[float],
                 lower_height: float = 1.0, upper_height: float = 1.0,
                 name: str | None = None) -> None:
        def widen(shape, label):
            pts = np.array(shape, dtype=float).reshape(-1)
            if pts.size != 3:
                raise ValueError(
                    f"set '{name or 'Triangular'}': '{label}' must have 3 "
                    f"breakpoints (a, b, c), got {pts.size}")
            return pts[[0, 1, 1, 2]]
        super().__init__(widen(lower, 'lower'), widen(upper, 'upper'),
                         lower_height, upper_height, name=name or 'Triangular')


class Complement(IT2Set):
    """Complement ``1 - A`` of an IT2 set A.

    The lower grade is ``1 - upper_A`` and the upper grade ``1 - lower_A``.

    Parameters
    ----------
    base : IT2Set
    name : str, optional
        Defaults to ``'not <base name>'``.

    Examples
    --------
    >>> near = fuzzyt2.GaussianUncertainStd.from_widths(-0.5, 0.36, 0.44)
    >>> far = fuzzyt2.Complement(near)
    >>> lower, upper = far(-0.5)
    >>> float(lower), float(upper)
    (0.0, 0.0)
    """

    def __init__(self, base: IT2Set, name: str | None = None) -> None:
        if not isinstance(base, IT2Set):
            raise TypeError(
                f"'base' must be an IT2Set, got {type(base).__name__}")
        super().__init__(name if name is not None else f"not {base.name}")
        self.base = base

    def _grades(self, z):
        lower, upper = self.base._grades(z)
        return 1.0 - upper, 1.0 - lower


class FunctionSet(IT2Set):
    """IT2 set from two user functions of the premise value.

    Parameters
    ----------
    lower, upper : callable
        Vectorised functions ``f(z) -> array`` of the lower and upper grade.
    domain : (float, float)
        Premise range on which the bounds ``0 <= lower <= upper <= 1`` are
        checked at construction.
    name : str, optional
    num : int, optional
        Number of grid points of the check (default 2001).

    Examples
    --------
    >>> s = fuzzyt2.FunctionSet(lambda z: 0.5 / (1 + z**2),
    ...                         lambda z: 1 / (1 + z**2), domain=(-5, 5))
    >>> s(1.0)
    (array(0.25), array(0.5))
    >>> fuzzyt2.FunctionSet(lambda z: 1 + 0 * z, lambda z: 0.5 + 0 * z,
    ...                     domain=(0, 1), name='bad')
    Traceback (most recent call last):
    ...
    ValueError: set 'bad': bound 'lower grade <= upper grade' is violated \
at z = 0 (lower = 1, upper = 0.5)
    """

    def __init__(self, lower: Callable[[NDArray[np.float64]], ArrayLike],
                 upper: Callable[[NDArray[np.float64]], ArrayLike],
                 domain: tuple[float, float], name: str | None = None,
                 num: int = 2001) -> None:
        super().__init__(name)
        for label, fn in (('lower', lower), ('upper', upper)):
            if not callable(fn):
                raise TypeError(
                    f"set '{self.name}': '{label}' must be callable")
        self._lower_fn, self._upper_fn = lower, upper
        self.domain = _domain(domain, self.name)
        self._check_on_grid(np.linspace(*self.domain, int(num)))

    def _grades(self, z):
        lower = np.asarray(self._lower_fn(z), dtype=float)
        upper = np.asarray(self._upper_fn(z), dtype=float)
        return (np.broadcast_to(lower, np.shape(z)),
                np.broadcast_to(upper, np.shape(z)))


def _domain(domain, name):
    try:
        lo, hi = (float(v) for v in domain)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"set '{name}': 'domain' must be a pair (zmin, zmax)") from exc
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise ValueError(
            f"set '{name}': 'domain' must be finite with zmin < zmax, "
            f"got ({lo}, {hi})")
    return lo, hi


class UncertainParameterSet(IT2Set):
    """IT2 set that bounds a type-1 set over a box of uncertain parameters.

    For a type-1 membership function ``mf(z, **p)`` whose parameters p lie
    in a box, the lower grade is the smallest and the upper grade the
    largest type-1 grade over a grid of the box (its vertices included), so
    the footprint of uncertainty covers every member of the family that the
    grid resolves.  For families monotone in each parameter, such as a
    Gaussian with uncertain width, the vertices give the exact bounds.

    Parameters
    ----------
    mf : callable
        Vectorised type-1 membership function ``mf(z, **params)``.
    box : dict
        Parameter name -> (low, high).
    domain : (float, float)
        Premise range on which ``0 <= mf <= 1`` is checked.
    num : int, optional
        Grid points per parameter axis (default 3: both ends and the middle).
    name : str, optional

    Examples
    --------
    >>> def bell(z, centre):
    ...     return np.exp(-(z - centre)**2 / 2)
    >>> s = fuzzyt2.UncertainParameterSet(bell, {'centre': (-0.1, 0.1)},
    ...                                   domain=(-3, 3))
    >>> lower, upper = s(0.0)
    >>> float(np.round(lower, 6)), float(upper)
    (0.995012, 1.0)
    """

    def __init__(self, mf: Callable[..., ArrayLike],
                 box: Mapping[str, tuple[float, float]],
                 domain: tuple[float, float], num: int = 3,
                 name: str | None = None) -> None:
        super().__init__(name)
        owner = f"set '{self.name}'"
        if not callable(mf):
            raise TypeError(f"{owner}: 'mf' must be callable")
        if not isinstance(box, dict) or not box:
            raise TypeError(f"{owner}: 'box' must be a non-empty dict")
        axes = []
        for key, rng in box.items():
            try:
                lo, hi = (float(v) for v in rng)
            except (TypeError, ValueError) as exc:
                raise TypeError(
                    f"{owner}: box entry '{key}' must be (low, high)") from exc
            if not (np.isfinite(lo) and np.isfinite(hi)) or lo > hi:
                raise ValueError(
                    f"{owner}: box entry '{key}' must be finite with "
                    f"low <= high, got ({lo}, {hi})")
            axes.append(np.linspace(lo, hi, max(2, int(num))))
        self.mf = mf
        self.box = dict(box)
        self._samples = [dict(zip(box, vals))
                         for vals in itertools.product(*axes)]
        self.domain = _domain(domain, self.name)
        z = np.linspace(*self.domain, 2001)
        for params in self._samples:
            grade = np.asarray(mf(z, **params), dtype=float)
            if np.any(grade < -_GRADE_TOL) or np.any(grade > 1 + _GRADE_TOL) \
                    or not np.all(np.isfinite(grade)):
                raise ValueError(
                    f"{owner}: type-1 grades leave [0, 1] at parameters "
                    f"{params}")

    def _grades(self, z):
        grades = np.stack([np.broadcast_to(
            np.asarray(self.mf(z, **p), dtype=float), np.shape(z))
            for p in self._samples])
        return grades.min(axis=0), grades.max(axis=0)
