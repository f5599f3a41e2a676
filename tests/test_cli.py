"""The command line (`ftc.hfv.cli`) says what it is and what it ships:
``--version`` and the shipped scenarios in ``--help``.  Its output safety
and error reporting are tested in tests/test_cli_safety.py."""

import pytest

from ftc import hfv
from ftc.hfv.cli import main


def test_version(capsys):
    assert main(['--version']) == 0
    from importlib import metadata
    assert capsys.readouterr().out.strip() == \
        f"fuzzyftc {metadata.version('fuzzyftc')}"


@pytest.mark.parametrize('argv', [['--help'], ['run', '--help']])
def test_help_lists_the_shipped_scenarios(argv, capsys):
    assert main(argv) == 0
    out = capsys.readouterr().out
    for name in hfv.shipped_scenarios():
        assert f"  {name} " in out, name
    assert 'Section 4' in out and 'scenarios' in out and '.toml' in out
