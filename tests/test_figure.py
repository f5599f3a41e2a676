"""The figures' class (`ftc._figure.Figure`): a matplotlib Figure without
pyplot that renders itself as PNG (what a notebook displays)."""

import matplotlib.figure
import numpy as np

from ftc._figure import Figure


def test_a_figure_renders_itself_as_png_without_pyplot():
    fig = Figure(figsize=(3, 2))
    ax = fig.subplots()
    ax.plot(np.arange(5), np.arange(5) ** 2)
    png = fig._repr_png_()
    assert isinstance(fig, matplotlib.figure.Figure)
    assert png[:8] == b'\x89PNG\r\n\x1a\n'
    # The IHDR chunk's width and height: about 3 x 2 inches at 100 dpi
    # (cropped tight to what is drawn).
    width = int.from_bytes(png[16:20], 'big')
    height = int.from_bytes(png[20:24], 'big')
    assert 200 < width <= 300 and 130 < height <= 200
    assert fig.canvas.manager is None          # no pyplot window behind it
