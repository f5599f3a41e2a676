"""Argument checks shared by the fuzzyt2 modules.

Each helper raises ``ValueError`` (or ``TypeError``) with a message that
names the offending argument and, where given, its owner (a set or rule),
so that bad input fails at construction, before any simulation.
"""

import numpy as np

__all__ = []


def _where(owner):
    return f"{owner}: " if owner else ""


def finite_matrix(value, argname, owner=None, shape=None, ndim=2):
    """Return `value` as a float array of `ndim` dimensions, checked.

    `shape` may hold ``None`` for dimensions that are free.
    """
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"{_where(owner)}'{argname}' must be a numeric array") from exc
    if ndim == 1 and arr.ndim == 0:
        arr = arr.reshape(1)
    if ndim == 2 and arr.ndim < 2:
        arr = np.atleast_2d(arr)
    if arr.ndim != ndim:
        raise ValueError(
            f"{_where(owner)}'{argname}' must be {ndim}-D, "
            f"got shape {arr.shape}")
    if shape is not None:
        for got, want in zip(arr.shape, shape):
            if want is not None and got != want:
                want_txt = ', '.join('*' if w is None else str(w)
                                     for w in shape)
                if len(shape) == 1:
                    want_txt += ','
                raise ValueError(
                    f"{_where(owner)}'{argname}' has shape {arr.shape}, "
                    f"expected ({want_txt})")
    if not np.all(np.isfinite(arr)):
        raise ValueError(
            f"{_where(owner)}'{argname}' contains NaN or Inf entries")
    return arr


def finite_scalar(value, argname, owner=None, positive=False,
                  nonnegative=False, unit_interval=False):
    """Return `value` as a float, checked for finiteness and sign."""
    try:
        val = float(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"{_where(owner)}'{argname}' must be a real number, "
            f"got {value!r}") from exc
    if not np.isfinite(val):
        raise ValueError(f"{_where(owner)}'{argname}' must be finite")
    if positive and val <= 0:
        raise ValueError(
            f"{_where(owner)}'{argname}' must be positive, got {val}")
    if nonnegative and val < 0:
        raise ValueError(
            f"{_where(owner)}'{argname}' must be nonnegative, got {val}")
    if unit_interval and not 0 <= val <= 1:
        raise ValueError(
            f"{_where(owner)}'{argname}' must lie in [0, 1], got {val}")
    return val


def integer(value, argname, owner=None, minimum=None, maximum=None):
    """Return `value` as an int, refusing non-integral numbers and bools.

    ``2.0`` is accepted as 2; ``2.5``, ``True`` and ``'2'`` are not.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(
            value, (int, np.integer, float, np.floating)):
        raise TypeError(f"{_where(owner)}'{argname}' must be an integer, "
                        f"got {value!r}")
    if not np.isfinite(value) or int(value) != value:
        raise ValueError(f"{_where(owner)}'{argname}' must be an integer, "
                         f"got {value!r}")
    val = int(value)
    if minimum is not None and val < minimum:
        raise ValueError(f"{_where(owner)}'{argname}' must be >= "
                         f"{minimum}, got {val}")
    if maximum is not None and val > maximum:
        raise ValueError(f"{_where(owner)}'{argname}' must be <= "
                         f"{maximum}, got {val}")
    return val


def unique_names(names, argname, owner=None, what='name'):
    """Raise ValueError naming the first repeated entry of `names`."""
    seen = {}
    for k, nm in enumerate(names):
        if nm in seen:
            raise ValueError(
                f"{_where(owner)}'{argname}': {what} {nm!r} is given twice "
                f"(entries {seen[nm]} and {k}); names must be unique")
        seen[nm] = k
    return list(names)


def vector_length(value, size, argname, owner=None):
    """`value` as a float array whose last axis has `size` entries.

    Only the shape is checked (cheap enough for a simulation's inner
    loop); ``None`` entries become NaN, which the callers report.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{_where(owner)}'{argname}' must be a numeric "
                        f"array, got {value!r}") from exc
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise ValueError(f"{_where(owner)}'{argname}' must have {size} "
                         f"entries (last axis), got shape {arr.shape}")
    return arr
