"""The package layering, read from the import statements of the sources:
fuzzyt2 <- design <- ftc <- ftc.hfv (the case study), never an arrow back;
``import ftc`` brings neither the case study nor its file and template
libraries.  Outside fuzzyt2 no module reads a private attribute of an
`fuzzyt2.IT2TSSystem`: the blocks use its documented views.  The tests
mirror the modules: every module of fuzzyt2, design, ftc and ftc.hfv has
its test file, ``tests/test_<module>.py``."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import control as ct
import pytest

import fuzzyt2

ROOT = Path(__file__).resolve().parents[1]
LAYERS = {'fuzzyt2': 0, 'design': 1, 'ftc': 2, 'ftc.hfv': 3}


def _layer(module):
    parts = module.split('.')
    if parts[:2] == ['ftc', 'hfv']:
        return 3
    return LAYERS.get(parts[0])


def _module_name(path):
    rel = path.relative_to(ROOT).with_suffix('')
    parts = list(rel.parts)
    if parts[-1] == '__init__':
        parts = parts[:-1]
    return '.'.join(parts)


def _imports(path, text=None):
    """Absolute names of the project modules that `path` imports."""
    tree = ast.parse(path.read_text() if text is None else text, str(path))
    here = _module_name(path).split('.')
    package = here if path.name == '__init__.py' else here[:-1]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                mod = '.'.join(base + ([node.module] if node.module else []))
                names = [f"{mod}.{a.name}" for a in node.names] \
                    if not node.module else [mod]
                found += names
            else:
                found.append(node.module)
    return [m for m in found if _layer(m) is not None]


def _sources():
    for top in ('fuzzyt2', 'design', 'ftc'):
        for path in sorted((ROOT / top).rglob('*.py')):
            # The entry point of `python -m ftc` starts the case study's
            # command line: it is not part of the library.
            if path.relative_to(ROOT).as_posix() != 'ftc/__main__.py':
                yield path


@pytest.mark.parametrize('path', list(_sources()),
                         ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_import_against_the_layering(path):
    mine = _layer(_module_name(path))
    for target in _imports(path):
        assert _layer(target) <= mine, (
            f"{path.relative_to(ROOT)} imports {target}, a layer above it "
            f"(fuzzyt2 <- design <- ftc <- ftc.hfv)")


def test_the_checker_sees_an_arrow_back():
    # Relative imports are resolved: in ftc/hfv ``from ..isolation import
    # x`` is ftc.isolation (allowed); in ftc ``from .hfv import y`` is
    # ftc.hfv, and in design ``import ftc`` is ftc (both arrows back).
    assert _imports(ROOT / 'ftc' / 'hfv' / 'probe.py',
                    "from ..isolation import x\n") == ['ftc.isolation']
    assert _imports(ROOT / 'ftc' / 'probe.py',
                    "from .hfv import vehicle\n") == ['ftc.hfv']
    assert _layer('ftc.hfv') > _layer('ftc') > _layer('design') > \
        _layer('fuzzyt2')


def test_import_ftc_leaves_the_case_study_and_its_libraries_out():
    code = ("import sys, ftc; bad = [m for m in ('ftc.hfv', 'jinja2', "
            "'tomllib') if m in sys.modules]; print(','.join(bad))")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True,
                         text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == ''


def _private(obj):
    return {a for a in dir(obj) if a.startswith('_') and
            not a.startswith('__')}


def _model_private_names():
    """IT2TSSystem's own private attributes (python-control's are not
    its to hide)."""
    model = fuzzyt2.examples.paper_two_rule_system(structure='paper')
    plain = ct.nlsys(lambda t, x, u, p: x, lambda t, x, u, p: x, states=1,
                     inputs=1, outputs=1)
    return _private(model) - _private(plain)


MODEL_PRIVATE = _model_private_names()


def _private_reads(path, text=None):
    """``obj._name`` in `path` for the model's private names, any object
    but ``self`` (a class of its own may use the same names)."""
    tree = ast.parse(path.read_text() if text is None else text, str(path))
    hits = [node for node in ast.walk(tree)
            if isinstance(node, ast.Attribute) and node.attr in MODEL_PRIVATE
            and not (isinstance(node.value, ast.Name) and
                     node.value.id in ('self', 'cls'))]
    return [f"{path.relative_to(ROOT)}:{node.lineno}: .{node.attr}"
            for node in sorted(hits, key=lambda n: (n.lineno, n.col_offset))]


def _outside_fuzzyt2():
    for top in ('design', 'ftc', 'benchmarks'):
        yield from sorted((ROOT / top).rglob('*.py'))


@pytest.mark.parametrize('path', list(_outside_fuzzyt2()),
                         ids=lambda p: p.relative_to(ROOT).as_posix())
def test_no_private_model_attribute_outside_fuzzyt2(path):
    bad = _private_reads(path)
    assert not bad, ("use IT2TSSystem's public views (rule_matrices, "
                     "output_matrices, structure_matrices, ...) instead "
                     "of:\n" + "\n".join(bad))


def test_the_checker_sees_a_private_read():
    assert {'_M', '_N', '_g', '_premise'} <= MODEL_PRIVATE
    assert '_current_params' not in MODEL_PRIVATE      # python-control's
    probe = ROOT / 'ftc' / 'probe.py'
    assert _private_reads(probe, "blk.model._M[0]\nmodel._g\n") == [
        'ftc/probe.py:1: ._M', 'ftc/probe.py:2: ._g']
    assert _private_reads(probe, "self._M = 1\n") == []


# -- the tests mirror the modules ---------------------------------------------

def _modules():
    """Every module of the packages (not ``__init__`` or ``__main__``)."""
    return [path for path in _sources()
            if path.name not in ('__init__.py', '__main__.py')]


def _test_file(path, modules=None):
    """The test file of the module at `path`: ``tests/test_<name>.py``,
    the name without a leading underscore; where modules of two packages
    share a name, ``tests/test_<package>_<name>.py``."""
    def name(p):
        return p.stem.lstrip('_')
    modules = _modules() if modules is None else modules
    shared = sum(name(m) == name(path) for m in modules) > 1
    stem = f"{path.parent.name}_{name(path)}" if shared else name(path)
    return f"tests/test_{stem}.py"


@pytest.mark.parametrize('path', _modules(),
                         ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_module_has_its_test_file(path):
    rel = _test_file(path)
    test = ROOT / rel
    assert test.is_file(), (f"{path.relative_to(ROOT)} has no test file: "
                            f"add {rel} (tests mirror the modules)")
    assert re.search(r'^def test_', test.read_text(), re.MULTILINE), \
        f"{rel} defines no test"


def test_the_checker_names_the_test_files():
    ftc_dir, fz = ROOT / 'ftc', ROOT / 'fuzzyt2'
    mods = [ftc_dir / '_kernel.py', ftc_dir / 'hfv' / 'vehicle.py',
            ftc_dir / 'examples.py', fz / 'examples.py', fz / 'sets.py']
    assert [_test_file(m, mods) for m in mods] == [
        'tests/test_kernel.py', 'tests/test_vehicle.py',
        'tests/test_ftc_examples.py', 'tests/test_fuzzyt2_examples.py',
        'tests/test_sets.py']
    assert ROOT / 'ftc' / '__main__.py' not in _modules()
    assert ROOT / 'ftc' / 'hfv' / 'casestudy.py' in _modules()
