"""The documentation site builds without a warning.

``python -m sphinx -W -b html docs DIR``: the API reference of fuzzyt2,
design, ftc and ftc.hfv from the numpydoc docstrings, the guide, the paper
map and the departures (Markdown through MyST), and the classroom
notebooks with their outputs (myst-nb, execution mode ``cache``: the
executed copies ``tests/test_notebooks.py`` stored in
``docs/_build/.jupyter_cache``, or an execution where they are missing or
stale).  Sphinx, numpydoc and myst-nb come with the ``docs`` extra (part
of ``test``).
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_docs_build_with_warnings_as_errors(tmp_path):
    for name in ('sphinx', 'numpydoc', 'myst_nb'):
        pytest.importorskip(name)
    out = tmp_path / 'html'
    env = {k: v for k, v in os.environ.items() if k != 'MPLBACKEND'}
    proc = subprocess.run(
        [sys.executable, '-m', 'sphinx', '-W', '--keep-going', '-E', '-q',
         '-b', 'html', str(ROOT / 'docs'), str(out)],
        capture_output=True, text=True, timeout=1200, cwd=ROOT, env=env)
    assert proc.returncode == 0, proc.stderr[-5000:]
    for page in ('index', 'start', 'paper_map', 'departures', 'api/fuzzyt2',
                 'api/design', 'api/ftc', 'api/hfv'):
        assert (out / f"{page}.html").is_file(), page
    for nb in sorted((ROOT / 'notebooks').glob('*.ipynb')):
        page = out / '_notebooks' / f"{nb.stem}.html"
        assert page.is_file(), nb.name
        # Shown with their outputs: the figures as images of the site.
        html = page.read_text()
        images = re.findall(r'<img [^>]*src="(\.\./_images/[^"]+)"', html)
        assert images, f"{nb.name}: no figure in its page"
        for src in images:
            assert (page.parent / src).resolve().is_file(), src
        assert '&lt;Figure size' not in html, nb.name
        assert 'cell_output' in html, nb.name
    api = (out / 'api' / 'ftc.html').read_text()
    assert 'plot_diagnosis' in api and 'create_ftc_loop' in api
    # The departures' anchors survive as link targets.
    assert 'id="d7"' in (out / 'departures.html').read_text()
    assert 'departures.html#d7' in (out / 'paper_map.html').read_text()
