"""Every parameter of every public function and class is documented.

In the spirit of python-control's ``control/tests/docstrings_test.py``:
for each name in the ``__all__`` of every public module of `fuzzyt2`,
`design` and `ftc` (with `ftc.hfv`) that is a function or a class defined
there, every parameter of its signature must appear in the numpydoc
``Parameters`` section of its docstring (of the class, or of its
``__init__``), on a line that starts with the name, alone or in a
comma-separated group (``decay, lipschitz, active : ...``).

* ``self`` and parameters whose names start with an underscore (private
  switches) are exempt;
* ``*args`` may be documented as ``*args`` or ``args``; ``**kwargs`` by any
  ``**name`` entry (``**options``, ``**kwargs``);
* a dataclass, whose ``__init__`` is generated from its fields, may
  document them in an ``Attributes`` section instead.
"""

import dataclasses
import importlib
import inspect
import pkgutil

import pytest

import design
import ftc
import fuzzyt2

PACKAGES = (fuzzyt2, design, ftc)

# Parameters left undocumented in modules the lead was rewriting while this
# test was written (ftc/isolation.py, ftc/detection.py, ftc/residuals.py,
# design/thresholds.py, design/observer.py, ftc/hfv/casestudy.py): handed
# over to the lead.  The test fails as soon as an entry is no longer
# exactly the gap it records, so remove (or shrink) it with the fix.
KNOWN_GAPS = {
}


def _modules():
    names = []
    for pkg in PACKAGES:
        names.append(pkg.__name__)
        for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + '.'):
            # Private modules and ``__main__`` (which runs the CLI) are out.
            if not any(part.startswith('_')
                       for part in info.name.split('.')):
                names.append(info.name)
    return names


def _public():
    out = {}
    for modname in _modules():
        module = importlib.import_module(modname)
        for name in getattr(module, '__all__', ()):
            obj = getattr(module, name)
            if (inspect.isfunction(obj) or inspect.isclass(obj)) and \
                    obj.__module__ == modname:
                out[f"{modname}.{name}"] = obj
    return out


PUBLIC = _public()


def _section(doc, title):
    """Names listed in a numpydoc section, or None without the section."""
    lines = inspect.cleandoc(doc or '').splitlines()
    start = None
    for i, line in enumerate(lines[:-1]):
        under = lines[i + 1].strip()
        if line.strip() == title and len(under) >= 3 and set(under) == {'-'}:
            start = i
            break
    if start is None:
        return None
    indent = len(lines[start]) - len(lines[start].lstrip())
    names = set()
    for i in range(start + 2, len(lines)):
        line = lines[i]
        if i + 1 < len(lines) and line.strip():
            under = lines[i + 1].strip()
            if len(under) >= 3 and set(under) == {'-'}:
                break                       # the next section
        if not line.strip() or len(line) - len(line.lstrip()) != indent:
            continue                        # a description line
        head = line.split(' : ')[0] if ' : ' in line else line
        names.update(n.strip() for n in head.rstrip(' :\\').split(',')
                     if n.strip())
    return names


def documented(obj):
    """Names the docstring documents as parameters of `obj`."""
    names = _section(obj.__doc__, 'Parameters')
    if names is None and inspect.isclass(obj):
        if '__init__' in vars(obj):
            names = _section(obj.__init__.__doc__, 'Parameters')
        if names is None and dataclasses.is_dataclass(obj):
            names = _section(obj.__doc__, 'Attributes')
    return names or set()


def missing(obj):
    """Parameters of `obj`'s signature that its docstring leaves out."""
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):         # no introspectable signature
        return set()
    names = documented(obj)
    gaps = set()
    for par in sig.parameters.values():
        if par.name == 'self' or par.name.startswith('_'):
            continue
        if par.kind is par.VAR_KEYWORD:
            if par.name not in names and not any(
                    n.startswith('**') for n in names):
                gaps.add('**' + par.name)
        elif par.kind is par.VAR_POSITIONAL:
            if par.name not in names and '*' + par.name not in names:
                gaps.add('*' + par.name)
        elif par.name not in names:
            gaps.add(par.name)
    return gaps


def test_the_walk_sees_every_package():
    roots = {name.split('.')[0] for name in PUBLIC}
    assert roots == {'fuzzyt2', 'design', 'ftc'}
    assert any(name.startswith('ftc.hfv.') for name in PUBLIC)
    assert len(PUBLIC) > 80


@pytest.mark.parametrize('name', sorted(PUBLIC))
def test_parameters_are_documented(name):
    if name in KNOWN_GAPS:
        pytest.skip("known gap, handed over to the lead: "
                    f"{sorted(KNOWN_GAPS[name])}")
    gaps = missing(PUBLIC[name])
    assert not gaps, f"{name}: parameters not in its docstring: " \
        f"{sorted(gaps)}"


@pytest.mark.parametrize('name', sorted(KNOWN_GAPS))
def test_known_gaps_are_still_gaps(name):
    assert name in PUBLIC, f"{name} is gone: remove it from KNOWN_GAPS"
    assert missing(PUBLIC[name]) == KNOWN_GAPS[name], \
        f"{name} now misses {sorted(missing(PUBLIC[name]))}: update " \
        "KNOWN_GAPS"


def test_the_checker_reads_numpydoc_groups():
    def f(a, b, c, *args, _private=None, **options):
        """Demo.

        Parameters
        ----------
        a, b : float
            Two.
        *args
        **kwargs
            Anything.

        Returns
        -------
        c : float
        """
    assert missing(f) == {'c'}
