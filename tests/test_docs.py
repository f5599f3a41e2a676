"""The repository documents the paper inside itself.

* No file points outside the repository for what the paper gets wrong:
  code, tests, notebooks and scenario files cite the departures of
  ``docs/departures.md`` instead (the forbidden words are spelled in
  pieces below, so that this file passes its own test).
* Every "departure D<n>" reference resolves to an anchor of that file.
* Every path, ``file.py:name`` and ``tests/x.py::test_name`` cited in
  ``docs/paper_map.md`` exists.
"""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / 'docs'
DEPARTURES = DOCS / 'departures.md'
PAPER_MAP = DOCS / 'paper_map.md'
SUFFIXES = ('.py', '.toml', '.ipynb', '.md', '.html')
SKIP_DIRS = {'.git', '.venv', 'venv', 'build', '_build', '_notebooks', 'dist',
             'out', '__pycache__', '.pytest_cache', '.hypothesis'}


OUTSIDE = re.compile('err' + 'ata|' + 'shared/' + 'reference', re.IGNORECASE)
# "departure D7", "departures D1, D2", "departures D15-D22",
# "departures.md#d7".
REFERENCE = re.compile(
    r'\bdepartures?(?:\.md)?\s+(D\d+(?:\s*(?:,|-|and|to)\s*D\d+)*)')
LINK = re.compile(r'departures\.md#(d\d+)\b')
ANCHOR = re.compile(r'<a id="(d\d+)"></a>')


def _files():
    out = []
    for path in sorted(ROOT.rglob('*')):
        rel = path.relative_to(ROOT)
        if any(part in SKIP_DIRS or part.endswith('.egg-info')
               for part in rel.parts[:-1]):
            continue
        if path.is_file() and path.suffix in SUFFIXES:
            out.append(rel.as_posix())
    return out


FILES = _files()


def _text(rel):
    return (ROOT / rel).read_text(encoding='utf-8', errors='replace')


def _outside_references(rel):
    hits = []
    for number, line in enumerate(_text(rel).splitlines(), 1):
        if OUTSIDE.search(line):
            hits.append(f"{rel}:{number}: {line.strip()}")
    return hits


def _anchors():
    return set(ANCHOR.findall(DEPARTURES.read_text(encoding='utf-8')))


def _cited(text):
    """Departure ids (``'d7'``) cited in a text, with ranges expanded."""
    ids = set(LINK.findall(text))
    for group in REFERENCE.findall(text):
        numbers = [int(n) for n in re.findall(r'D(\d+)', group)]
        ids.update(f"d{n}" for n in numbers)
        for lo, hi in re.findall(r'D(\d+)\s*(?:-|to)\s*D(\d+)', group):
            ids.update(f"d{n}" for n in range(int(lo), int(hi) + 1))
    # A range written across two links: "[D15](...#d15)-[D22](...#d22)".
    for lo, hi in re.findall(r'#d(\d+)\)-\[D\d+\]\(departures\.md#d(\d+)',
                             text):
        ids.update(f"d{n}" for n in range(int(lo), int(hi) + 1))
    return ids


@pytest.mark.parametrize(
    'rel', FILES)
def test_no_reference_points_outside_the_repository(rel):
    hits = _outside_references(rel)
    assert not hits, ("cite a departure of docs/departures.md (for example "
                      "'departure D7') instead of:\n" + "\n".join(hits))


def test_departures_have_unique_anchors_and_headings():
    text = DEPARTURES.read_text(encoding='utf-8')
    anchors = ANCHOR.findall(text)
    assert anchors and len(anchors) == len(set(anchors))
    headings = re.findall(r'^## (D\d+) — ', text, re.MULTILINE)
    assert [h.lower() for h in headings] == anchors


def test_every_departure_reference_resolves():
    anchors = _anchors()
    missing = []
    for rel in FILES:
        for ident in sorted(_cited(_text(rel)) - anchors):
            missing.append(f"{rel}: {ident.upper()}")
    assert not missing, "no such departure in docs/departures.md:\n" + \
        "\n".join(missing)


def test_reference_syntax():
    text = ("see departure D7, departures D1, D2 and departures D15-D17; "
            "[D9](departures.md#d9)")
    assert _cited(text) == {'d1', 'd2', 'd7', 'd9', 'd15', 'd16', 'd17'}


def _defines(path, qualname):
    """Whether a Python file defines `qualname` (``f``, ``Cls.method``)."""
    text = path.read_text(encoding='utf-8')
    parts = qualname.split('.')
    ok = re.search(rf'^class {re.escape(parts[0])}\b|^def {re.escape(parts[0])}\(',
                   text, re.MULTILINE)
    for name in parts[1:]:
        ok = ok and re.search(rf'^\s+def {re.escape(name)}\(', text,
                              re.MULTILINE)
    return bool(ok)


MAP_PATH = re.compile(
    r'`((?:[\w.-]+/)*[\w.-]+\.(?:py|toml|ipynb|md|html))(?::([\w.]+))?`')
MAP_TEST = re.compile(r'`(tests/[\w/]+\.py)::(\w+)`')


def test_paper_map_cites_only_what_exists():
    text = PAPER_MAP.read_text(encoding='utf-8')
    bad = []
    cited = MAP_PATH.findall(text)
    assert len(cited) > 50
    for rel, name in cited:
        path = ROOT / rel
        if not path.is_file():
            bad.append(f"no file {rel}")
        elif name and not _defines(path, name):
            bad.append(f"{rel} defines no {name}")
    tests = MAP_TEST.findall(text)
    assert len(tests) > 30
    for rel, name in tests:
        path = ROOT / rel
        if not path.is_file() or not re.search(
                rf'^def {name}\(', path.read_text(encoding='utf-8'),
                re.MULTILINE):
            bad.append(f"no test {rel}::{name}")
    assert not bad, "docs/paper_map.md cites:\n" + "\n".join(bad)


@pytest.mark.parametrize('package', ['fuzzyt2', 'design', 'ftc'])
def test_package_docstrings_link_the_paper_map(package):
    module = __import__(package)
    assert 'docs/paper_map.md' in module.__doc__
