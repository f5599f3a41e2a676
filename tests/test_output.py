"""Output directories of the command line (`ftc.hfv._output`): ``--out``
checked before any work, a directory written whole or not at all, and each
refusal named in one line."""

import json

import pytest

from ftc.hfv._output import MARKER, OutputError, Staging, prepare


def test_a_new_directory_is_written_whole_with_its_marker(tmp_path):
    out = prepare(tmp_path / 'a' / 'res', 'run')
    assert out.is_absolute() and not out.exists()
    with Staging(out, 'run', info={'scenario': 'paper'}) as tmp:
        assert tmp.parent == out.parent and tmp.name.startswith('.res.tmp-')
        (tmp / 'results.json').write_text('{}')
    assert sorted(p.name for p in out.iterdir()) == [MARKER, 'results.json']
    assert json.loads((out / MARKER).read_text()) == dict(
        command='run', scenario='paper')
    # Nothing is left beside it.
    assert [p.name for p in out.parent.iterdir()] == ['res']


def test_a_failure_leaves_the_previous_results(tmp_path):
    out = prepare(tmp_path / 'res', 'run')
    with Staging(out, 'run') as tmp:
        (tmp / 'results.json').write_text('"first"')
    out = prepare(out, 'run', force=True)
    with pytest.raises(RuntimeError, match='boom'):
        with Staging(out, 'run') as tmp:
            (tmp / 'results.json').write_text('"second"')
            raise RuntimeError('boom')
    assert (out / 'results.json').read_text() == '"first"'
    assert [p.name for p in tmp_path.iterdir()] == ['res']
    # With --force the same command replaces its own outputs.
    with Staging(out, 'run') as tmp:
        (tmp / 'report.html').write_text('<html></html>')
    assert sorted(p.name for p in out.iterdir()) == [MARKER, 'report.html']


def test_refusals_name_the_directory(tmp_path):
    (tmp_path / 'file').write_text('x')
    with pytest.raises(OutputError, match="is an existing file, not a "
                                          "directory"):
        prepare(tmp_path / 'file', 'run')
    with pytest.raises(OutputError, match="cannot be created: .*file is a "
                                          "file, not a directory"):
        prepare(tmp_path / 'file' / 'res', 'run')
    full = tmp_path / 'full'
    full.mkdir()
    (full / 'notes.txt').write_text('mine')
    with pytest.raises(OutputError, match=r"is not empty \(1 entries\); use "
                                          "--force"):
        prepare(full, 'run')
    with pytest.raises(OutputError, match="holds files this tool did not "
                                          "write \\(such as 'notes.txt'\\)"):
        prepare(full, 'run', force=True)
    out = prepare(tmp_path / 'design', 'design')
    with Staging(out, 'design'):
        pass
    with pytest.raises(OutputError, match="holds the output of 'design'; a "
                                          "'run' there would mix the two"):
        prepare(out, 'run', force=True)


def test_files_of_an_older_run_without_marker_count_as_ours(tmp_path):
    old = tmp_path / 'old'
    old.mkdir()
    for name in ('results.json', 'report.html', 'fig3.png'):
        (old / name).write_text('')
    assert prepare(old, 'run', force=True) == old
