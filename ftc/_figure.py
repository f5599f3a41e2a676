"""The Figure class of `ftc.plotting` (imports matplotlib: loaded lazily).

A `matplotlib.figure.Figure` made without pyplot shows in Jupyter only
once some pyplot call has loaded the inline backend, which registers the
notebook's figure formatter.  This subclass carries its own PNG
representation, so that it displays as a cell's value (or through
``display``) whatever the backend and whether or not pyplot was used.
"""

import io

import matplotlib.figure

__all__ = ['Figure']


class Figure(matplotlib.figure.Figure):
    """A matplotlib Figure that renders itself in notebooks.

    Examples
    --------
    >>> from ftc._figure import Figure
    >>> fig = Figure(figsize=(2, 1))
    >>> fig._repr_png_()[:4]
    b'\\x89PNG'
    """

    def _repr_png_(self):
        buf = io.BytesIO()
        self.savefig(buf, format='png', dpi=100, bbox_inches='tight')
        return buf.getvalue()
