"""The classroom notebooks run from top to bottom and show their figures.

Each notebook is executed with nbclient (the engine of ``jupyter
nbconvert --execute``) in a temporary directory, so that nothing it
writes lands in the checkout; a cell that draws (pyplot, `ftc.plot_*`,
`hfv.make_figures`) must leave an ``image/png`` output in the executed
notebook: a backend switched behind the notebook's back (as
``matplotlib.use('Agg')`` in library code did) leaves only the text
``<Figure size ...>``.

The executed notebook (its source with the outputs) is then stored in the
documentation's jupyter-cache (``docs/_build/.jupyter_cache``, ignored by
git, the cache of ``docs/conf.py``), keyed by its code cells: the Sphinx
build of ``tests/test_sphinx.py`` shows these outputs instead of
executing every notebook a second time.
"""

import re
import shutil
from pathlib import Path

import pytest

nbformat = pytest.importorskip('nbformat')
nbclient = pytest.importorskip('nbclient')

ROOT = Path(__file__).resolve().parent.parent
DOCS_CACHE = ROOT / 'docs' / '_build' / '.jupyter_cache'
NOTEBOOKS = sorted((ROOT / 'notebooks').glob('*.ipynb'))
DRAWS = re.compile(r'\.plot\(|\bplt\.(semilogy|subplots|figure|step)\b|'
                   r'\bftc\.plot_\w+\(|\bmake_figures\(')


def _draws(cell):
    return cell.cell_type == 'code' and DRAWS.search(cell.source)


def _images(cell):
    return [out for out in cell.get('outputs', [])
            if 'image/png' in out.get('data', {})]


def _store_for_the_docs(path, executed):
    """The notebook at `path` with the outputs of `executed`, in the docs'
    jupyter-cache (skipped without jupyter-cache: the docs then execute)."""
    try:
        from jupyter_cache import get_cache
        from jupyter_cache.base import CacheBundleIn
    except ImportError:                         # pragma: no cover
        return
    # The source's own metadata and cells, so that the cache key (its code
    # cells and kernelspec) is the one the docs build computes.
    nb = nbformat.read(path, as_version=4)
    for cell, done in zip(nb.cells, executed.cells):
        if cell.cell_type == 'code':
            cell.outputs = done.outputs
            cell.execution_count = done.execution_count
    DOCS_CACHE.parent.mkdir(parents=True, exist_ok=True)
    get_cache(str(DOCS_CACHE)).cache_notebook_bundle(
        CacheBundleIn(nb, str(path)), overwrite=True)


def test_the_pattern_sees_drawing_cells():
    cell = nbformat.v4.new_code_cell("fig = ftc.plot_diagnosis(resp)")
    assert _draws(cell)
    assert not _draws(nbformat.v4.new_code_cell("print(1)"))


@pytest.mark.parametrize('path', NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_executes_and_shows_its_figures(path, tmp_path,
                                                 monkeypatch):
    # The kernel picks matplotlib's inline backend unless told otherwise.
    monkeypatch.delenv('MPLBACKEND', raising=False)
    work = tmp_path / path.name
    shutil.copy(path, work)
    nb = nbformat.read(work, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=600, kernel_name='python3',
        resources={'metadata': {'path': str(tmp_path)}})
    client.execute()
    drawing = [k for k, cell in enumerate(nb.cells) if _draws(cell)]
    blind = [k for k in drawing if not _images(nb.cells[k])]
    assert not blind, (f"{path.name}: cells {blind} draw but show no "
                       "image (was the backend switched?)")
    if path.stem.startswith('03'):
        assert len(drawing) >= 1
    _store_for_the_docs(path, nb)
