"""What the installed packages carry besides their modules.

The package data of ``setup.cfg`` ships the PEP 561 markers (``py.typed``
in fuzzyt2, design and ftc: the type hints of their public API) and the
report's bundled KaTeX (script, auto-render, style sheet, WOFF2 fonts and
licence), without which the report's equations would not render.  Checked
on the source tree, without building a wheel: every file that must ship
matches one of its package's globs.
"""

import configparser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _package_data():
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / 'setup.cfg')
    return {pkg: [g.strip() for g in value.split(',') if g.strip()]
            for pkg, value in cfg['options.package_data'].items()}


def _shipped(pkg, path, data):
    folder = ROOT.joinpath(*pkg.split('.'))
    rel = path.relative_to(folder)
    return any(rel.match(glob) and len(rel.parts) == len(Path(glob).parts)
               for glob in data.get(pkg, []))


@pytest.mark.parametrize('pkg', ['fuzzyt2', 'design', 'ftc'])
def test_each_package_ships_its_py_typed_marker(pkg):
    marker = ROOT / pkg / 'py.typed'
    assert marker.is_file()
    assert _shipped(pkg, marker, _package_data())


def test_the_bundled_katex_ships_with_the_report_templates():
    data = _package_data()
    katex = ROOT / 'ftc' / 'hfv' / 'templates' / 'katex'
    files = [p for p in katex.rglob('*') if p.is_file()]
    names = {p.name for p in files}
    assert {'katex.min.js', 'katex.min.css', 'auto-render.min.js',
            'LICENSE'} <= names
    assert sum(n.endswith('.woff2') for n in names) == 20
    unshipped = [str(p) for p in files if not _shipped('ftc.hfv', p, data)]
    assert not unshipped
