"""The command line's output safety and error reporting (issue 15):
``--out`` checked before any work, non-empty directories refused unless
``--force``, outputs moved into place whole, a design record even when a
design fails, one line and exit code 2 for a user error, 3 for an internal
one.  The long jobs are replaced by stubs (the real ``design`` runs once)."""

import json
import os
import subprocess
import sys

import pytest

import design
from ftc.hfv import casestudy, cli, report
from ftc.hfv.cli import main
from ftc.simulation import SimulationError


def _err(capsys):
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if not ln.startswith('[')]
    return lines


@pytest.fixture
def no_work(monkeypatch):
    """Fail loudly if a command starts its work."""
    def forbidden(*args, **kwargs):
        raise AssertionError("the work started before --out was checked")
    monkeypatch.setattr(cli, 'run_design', forbidden)
    monkeypatch.setattr(casestudy, 'run_case', forbidden)


@pytest.mark.parametrize("command", [['design'], ['run', 'paper']])
@pytest.mark.parametrize("make, message", [
    (lambda p: p.write_text('x') and p, "is an existing file"),
    (lambda p: (p.write_text('x'), p / 'sub')[1],
     "cannot be created: .* is a file"),
    (lambda p: (p.mkdir(), (p / 'old.txt').write_text('x'), p)[2],
     "is not empty"),
])
def test_out_checked_before_any_work(tmp_path, no_work, capsys, command,
                                     make, message):
    out = make(tmp_path / 'out')
    assert main(command + ['--out', str(out)]) == 2
    lines = _err(capsys)
    assert len(lines) == 1 and pytest.importorskip('re').search(
        message, lines[0]), lines


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_unwritable_parent_refused(tmp_path, no_work, capsys):
    locked = tmp_path / 'locked'
    locked.mkdir()
    locked.chmod(0o555)
    try:
        assert main(['design', '--out', str(locked / 'out')]) == 2
        assert 'not writable' in _err(capsys)[0]
    finally:
        locked.chmod(0o755)


def _fake_design(out, solver='clarabel', faults=2, progress=print):
    from pathlib import Path
    (Path(out) / 'results.json').write_text(json.dumps({'n': faults}))
    (Path(out) / 'report.txt').write_text('ok\n')
    return {'theorem1': dict(feasible=True)}


def test_force_replaces_only_this_tools_outputs(tmp_path, monkeypatch,
                                               capsys):
    monkeypatch.setattr(cli, 'run_design', _fake_design)
    out = tmp_path / 'out'
    assert main(['design', '--out', str(out), '--faults', '1']) == 0
    assert json.loads((out / '.fuzzyftc.json').read_text())['command'] == \
        'design'
    assert main(['design', '--out', str(out)]) == 2
    assert 'use --force' in _err(capsys)[-1]
    assert main(['design', '--out', str(out), '--force',
                 '--faults', '3']) == 0
    assert json.loads((out / 'results.json').read_text()) == {'n': 3}
    # No temporary or old sibling is left behind.
    assert sorted(p.name for p in tmp_path.iterdir()) == ['out']
    # A directory with files this tool did not write: refused even forced.
    other = tmp_path / 'mine'
    other.mkdir()
    (other / 'thesis.tex').write_text('x')
    assert main(['design', '--out', str(other), '--force']) == 2
    assert "'thesis.tex'" in _err(capsys)[-1]
    assert (other / 'thesis.tex').exists()


def test_run_into_a_design_output_refused(tmp_path, monkeypatch, no_work,
                                          capsys):
    out = tmp_path / 'out'
    out.mkdir()
    (out / '.fuzzyftc.json').write_text('{"command": "design"}')
    (out / 'results.json').write_text('{}')
    assert main(['run', 'paper', '--out', str(out), '--force']) == 2
    assert "holds the output of 'design'" in _err(capsys)[-1]


def test_failure_while_writing_keeps_previous_results(tmp_path, monkeypatch,
                                                     capsys):
    monkeypatch.setattr(cli, 'run_design', _fake_design)
    out = tmp_path / 'out'
    assert main(['design', '--out', str(out), '--faults', '1']) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def broken(out, *args, **kwargs):
        from pathlib import Path
        (Path(out) / 'results.json').write_text('half')
        raise RuntimeError("disk on fire")
    monkeypatch.setattr(cli, 'run_design', broken)
    assert main(['design', '--out', str(out), '--force']) == 3
    lines = _err(capsys)
    assert len(lines) == 1 and 'internal error' in lines[0]
    assert 'disk on fire' in lines[0] and 'report it' in lines[0]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ['out']


def test_run_writes_the_design_record_when_a_design_fails(tmp_path,
                                                          monkeypatch,
                                                          capsys):
    def infeasible(sc, progress=None, **kwargs):
        err = design.InfeasibleDesignError("the case study's theorem1",
                                           'infeasible', detail='no P')
        err.record = {'theorem1': dict(feasible=False, error='no P')}
        raise err
    monkeypatch.setattr(casestudy, 'run_case', infeasible)
    out = tmp_path / 'out'
    assert main(['run', 'paper', '--out', str(out)]) == 2
    lines = _err(capsys)
    assert len(lines) == 1 and 'design record in' in lines[0]
    rec = json.loads((out / 'results.json').read_text())
    assert rec['design']['theorem1']['feasible'] is False
    assert rec['scenario'] == 'paper' and 'no P' in rec['error']


def test_diverging_run_is_one_line(tmp_path, monkeypatch, capsys):
    def diverges(sc, progress=None, **kwargs):
        raise SimulationError("simulation stopped at t = 20 s: a state left "
                              "the bound 1e+10; Likely cause: the loop "
                              "diverges")
    monkeypatch.setattr(casestudy, 'run_case', diverges)
    out = tmp_path / 'out'
    assert main(['run', 'paper', '--set', 'faults[0].magnitude=1e9',
                 '--out', str(out)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert any('warning' in ln and 'probably diverge' in ln for ln in lines)
    errors = [ln for ln in lines if 'error' in ln]
    assert len(errors) == 1 and 'Likely cause' in errors[0]
    assert not out.exists()


def test_run_writes_into_place(tmp_path, monkeypatch, capsys):
    def fake_run(sc, progress=None, **kwargs):
        return dict(isolation=dict(sensors=['V'], decision_time=21.0),
                    detection=dict(alarm_time=20.01)), None

    def fake_write(results, case, out, **kwargs):
        from pathlib import Path
        (Path(out) / 'results.json').write_text(json.dumps(results))
        (Path(out) / 'report.html').write_text('<html></html>')
    monkeypatch.setattr(casestudy, 'run_case', fake_run)
    monkeypatch.setattr(report, 'write_outputs', fake_write)
    out = tmp_path / 'out'
    assert main(['run', 'paper', '--out', str(out)]) == 0
    assert f"report in {out / 'report.html'}" in capsys.readouterr().out
    assert (out / 'report.html').exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ['out']


def test_internal_error_says_so(monkeypatch, capsys):
    def bug(args):
        raise KeyError('oops')
    monkeypatch.setattr(cli, '_check', bug)
    assert main(['check', 'paper']) == 3
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith('python -m ftc: internal error at ')
    assert 'KeyError' in line and 'this is a bug' in line


def test_real_design_once(tmp_path, capsys):
    out = tmp_path / 'des'
    assert main(['design', '--out', str(out)]) == 0
    assert {'results.json', 'report.txt', '.fuzzyftc.json'} <= {
        p.name for p in out.iterdir()}


@pytest.mark.parametrize("argv", [
    ['run', 'paper', '--out', '/dev/null'],
    ['run', 'paper', '--max-steps', 'many', '--out', 'x'],
    ['check', '/dev/null'],
    ['campaign', 'mdf', 'paper', '--sensor', 'V', '--out', '/dev/null'],
])
def test_no_traceback_as_a_process(argv):
    proc = subprocess.run([sys.executable, '-m', 'ftc', *argv],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert 'Traceback' not in proc.stderr
    assert proc.stderr.count('\n') == 1, proc.stderr


def test_unwritable_parent_refused_whoever_runs(tmp_path, no_work, capsys,
                                                monkeypatch):
    from ftc.hfv import _output
    monkeypatch.setattr(_output.os, 'access', lambda path, mode: False)
    assert main(['design', '--out', str(tmp_path / 'out')]) == 2
    (line,) = _err(capsys)
    assert 'cannot be created' in line and 'is not writable' in line
