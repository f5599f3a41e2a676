"""Sphinx configuration of the fuzzyftc documentation.

Build: ``python -m sphinx -W -b html docs docs/_build/html`` (the ``docs``
extra brings Sphinx, numpydoc and myst-nb; ``tests/test_sphinx.py`` builds
it with warnings as errors).  The classroom notebooks are copied from
``notebooks/`` into ``docs/_notebooks/`` (generated, ignored by git) and
shown with their outputs: they are stored without them, and myst-nb runs
them through a jupyter-cache in ``docs/_build/.jupyter_cache`` (mode
``cache``): a notebook is executed only when its code cells changed since
it was last executed.  ``tests/test_notebooks.py``, which executes every
notebook anyway, stores its executed copies in that cache, so the
documentation test that follows it executes nothing; a first build
without that takes as long as the notebooks (about 3 minutes on 2 cores).
The cache is keyed by the notebooks' code, not by the library's: after a
change to the packages, the outputs shown are refreshed by the notebook
test (or by deleting ``docs/_build/.jupyter_cache``).
"""

import os
import shutil
from pathlib import Path

from importlib import metadata

project = 'fuzzyftc'
author = 'fuzzyftc developers'
copyright = '2026, fuzzyftc developers; GPL-3.0-or-later'
try:
    release = metadata.version('fuzzyftc')
except metadata.PackageNotFoundError:          # pragma: no cover
    release = 'unknown'
version = release

extensions = [
    'sphinx.ext.autodoc',
    'sphinx.ext.viewcode',
    'numpydoc',
    'myst_nb',                  # Markdown (MyST) pages and the notebooks
]
source_suffix = {'.rst': 'restructuredtext', '.md': 'myst-nb',
                 '.ipynb': 'myst-nb'}
nb_execution_mode = 'cache'
nb_execution_cache_path = str(Path(__file__).resolve().parent / '_build' /
                              '.jupyter_cache')
nb_execution_timeout = 600          # per cell: notebook 03 runs the case
nb_execution_in_temp = True         # what a notebook writes stays out of docs/
nb_execution_raise_on_error = True
nb_merge_streams = True
# The kernel inherits this process's environment: with MPLBACKEND=Agg it
# would draw no inline figure (tests/test_notebooks.py does the same).
os.environ.pop('MPLBACKEND', None)
root_doc = 'index'
exclude_patterns = ['_build']

# Explicit anchors (<a id="d7"></a>) and heading anchors of the Markdown
# pages, so that links such as departures.md#d7 resolve.
myst_enable_extensions = ['html_image']
myst_heading_anchors = 3

autodoc_member_order = 'bysource'
autodoc_default_options = {'members': True, 'show-inheritance': False}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
# The signatures keep the names of the type aliases (ArrayLike, NDArray,
# design.models.Model, ...) instead of their expansions; the numpydoc
# Parameters sections stay the reference.
autodoc_typehints_format = 'short'
autodoc_type_aliases = {name: name for name in (
    'ArrayLike', 'NDArray', 'Model', 'Premise', 'PremiseVariable',
    'NonlinearTerm', 'Weights', 'Signals', 'Pair', 'Grades', 'Reference',
    'Sector', 'Build', 'Recover', 'ObserverCase', 'LipschitzMap',
    'Scenario', 'Spec', 'Runner', 'Designer', 'Section')}

html_theme = 'alabaster'
html_title = f"fuzzyftc {release}"
html_static_path = []


# The docstrings write math as plain text: |x| for a norm or an absolute
# value and [[A, B], [*, C]] for a symmetric block matrix.  In
# reStructuredText |x| is a substitution and a lone * starts emphasis, so
# both are escaped outside ``literals`` and doctest lines.
import re                                                   # noqa: E402

_LITERAL = re.compile(r'(``.*?``)')
_BAR = re.compile(r'(?<!\\)\|')
_STAR = re.compile(r'(?<=[\[,(] )\*(?=[,\]\s])|(?<=\[)\*(?=[,\]])')


def _escape_math(app, what, name, obj, options, lines):
    for k, line in enumerate(lines):
        if line.lstrip().startswith(('>>>', '... ')):
            continue
        parts = _LITERAL.split(line)
        for j in range(0, len(parts), 2):
            parts[j] = _STAR.sub(r'\\*', _BAR.sub(r'\\|', parts[j]))
        lines[k] = ''.join(parts)


# departures.md marks its entries with raw HTML anchors (<a id="d7"></a>,
# which tests/test_docs.py reads); for Sphinx they become MyST targets, so
# that links such as departures.md#d7 resolve without a warning.
_ANCHOR = re.compile(r'^<a id="(d\d+)"></a>$', re.MULTILINE)


def _anchors_as_targets(app, docname, source):
    source[0] = _ANCHOR.sub(r'(\1)=', source[0])


# Sphinx prints an alias inside a union or a tuple as
# TypeAliasForwardRef('ArrayLike'): the signatures show its name.
_ALIAS = re.compile(r"TypeAliasForwardRef\('([\w.]+)'\)")


def _alias_names(app, what, name, obj, options, signature,
                 return_annotation):
    return tuple(None if text is None else _ALIAS.sub(r'\1', text)
                 for text in (signature, return_annotation))


DOCS = Path(__file__).resolve().parent


def _copy_notebooks():
    target = DOCS / '_notebooks'
    target.mkdir(exist_ok=True)
    for nb in sorted((DOCS.parent / 'notebooks').glob('*.ipynb')):
        if not (target / nb.name).exists() or \
                (target / nb.name).read_bytes() != nb.read_bytes():
            shutil.copyfile(nb, target / nb.name)


_copy_notebooks()


def setup(app):
    app.connect('autodoc-process-docstring', _escape_math, priority=600)
    app.connect('source-read', _anchors_as_targets)
    app.connect('autodoc-process-signature', _alias_names)
