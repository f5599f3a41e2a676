"""Monte Carlo campaigns: reproducible cases, designs once, resume, failures,
the Dask path, the spec errors and the command line.

Most tests use a stub runner and designer (seconds); one runs two real
short cases of the case study end to end through the command line, and
the Dask test runs the same two cases on a 2-worker LocalCluster and
compares the tables.
"""

import json
import os
import shlex
import time
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from ftc import hfv
from ftc.hfv import campaign as C
from ftc.hfv.cli import main

pytestmark = pytest.mark.filterwarnings(
    'ignore::DeprecationWarning')        # fork with threads (3.12+)


def stub_designer(sc):
    return SimpleNamespace(key=hfv.design_key(sc), design_s=0.0,
                           record={'stub': {'feasible': True}})


def stub_runner(sc, designs):
    """A diagnosis that is right, 0.2 s late and 1 % off, from the scenario."""
    faults = sc['faults']
    first = min((f['onset'] for f in faults), default=None)
    return dict(
        scenario=sc['name'], seed=sc['seed'],
        detection=dict(alarm_time=None if first is None else first + 0.2,
                       false_alarms=0),
        isolation=dict(sensors=sorted(f['sensor'] for f in faults) or None,
                       decision_time=None if first is None else
                       max(f['onset'] for f in faults) + 0.5),
        estimation=dict(fault_rmse={f['sensor']: 0.01 * abs(f['magnitude'])
                                    for f in faults}),
        tracking=dict(ftc=dict(V_rmse=1.0, h_rmse=2.0),
                      nominal=dict(V_rmse=4.0, h_rmse=10.0)))


def failing_runner(sc, designs):
    if sc['name'].endswith('1'):
        raise np.linalg.LinAlgError("integrator blew up\nat t = 3")
    if sc['name'].endswith('2'):
        while True:                   # never returns: the timeout ends it
            time.sleep(0.01)
    return stub_runner(sc, designs)


def _stable(table):
    """The table without wall times (and timings), for comparisons."""
    drop = [c for c in table.columns if c in ('wall_s',) + C.TIMING_COLUMNS
            or c.startswith('timing.')]
    return table.drop(columns=drop).sort_values('index').reset_index(
        drop=True)


def _run(spec, out, **kw):
    kw.setdefault('scheduler', 'serial')
    return C.run(spec, out, runner=kw.pop('runner', stub_runner),
                 designer=stub_designer, progress=False, **kw)


# ----------------------------------------------------------- the cases

def test_a_case_depends_on_the_seed_and_its_index_only():
    full = C.cases_of('paper-mixed', stop=6)
    alone = C.cases_of('paper-mixed', start=4, stop=5)[0]
    assert alone == full[4]
    again = C.cases_of('paper-mixed', stop=6)
    assert again == full
    assert full[4]['scenario'] != full[5]['scenario']
    other = C.cases_of(dict(C.load_spec('paper-mixed'), seed=1), stop=6)
    assert other[4]['scenario']['faults'] != full[4]['scenario']['faults']
    # The faulty set cycles with the index; the draws differ.
    assert other[4]['params']['faulty'] == full[4]['params']['faulty']


def test_modes_kinds_and_ranges_follow_the_spec():
    pairs = C.cases_of('paper-pairs', stop=10)
    assert len({tuple(c['params']['faulty']) for c in pairs}) == 10
    assert all(len(c['params']['faulty']) == 2 for c in pairs)
    mixed = C.cases_of(dict(C.load_spec('paper-mixed'), cases=45))
    kinds = {k for c in mixed for k in c['params']['kind'].values()}
    assert kinds == {'bias', 'sinusoid', 'ramp'}
    assert {len(c['params']['faulty']) for c in mixed} == {1, 2}
    for c in mixed:
        for f in c['scenario']['faults']:
            lo, hi = C.MAGNITUDES[f['sensor']]
            amp = c['params']['amplitude'][f['sensor']]
            assert lo <= amp <= hi
            assert 15.0 <= f['onset'] <= 30.0
            if f['kind'] == 'sinusoid':
                assert 0.5 <= f['omega'] <= 2.0
            if f['kind'] == 'ramp':      # reaches amp after ramp_time
                assert abs(f['magnitude']) * 10.0 == pytest.approx(amp)
    signs = {np.sign(f['magnitude']) for c in mixed
             for f in c['scenario']['faults']}
    assert signs == {-1.0, 1.0}
    free = C.cases_of('paper-faultfree')
    assert len(free) == 20 and all(not c['scenario']['faults']
                                   for c in free)
    assert len({c['params']['seed'] for c in free}) == 20
    corners = C.cases_of('nonlinear-faultfree')
    for c in corners:
        assert c['scenario']['plant'] == 'nonlinear'
        assert {abs(v) for v in c['scenario']['uncertainty'].values()} == \
            {0.1}
    assert len({tuple(c['scenario']['uncertainty'].values())
                for c in corners}) > 5
    spec = C.parse_spec(dict(base='paper', cases=6, faults=dict(
        mode='list', sets=[['h'], ['q', 'V']], order='cycle'),
        uncertainty=dict(mode='uniform', box=dict(dm=0.05))))
    cases = C.cases_of(spec)
    assert [c['params']['faulty'] for c in cases] == [['h'], ['V', 'q']] * 3
    for c in cases:
        u = c['scenario']['uncertainty']
        assert abs(u['dm']) <= 0.05 and u['dIyy'] == 0.0


@pytest.mark.parametrize('name', ['nonlinear-faultfree', 'nonlinear-pairs'])
def test_a_case_command_line_reruns_its_scenario(name):
    # nonlinear-pairs overrides the base's diagnosis keys: the command
    # must state them, since it starts from the shipped scenario.
    spec = dict(C.load_spec(name))
    spec['faults'] = dict(C.load_spec('paper-mixed')['faults'])
    for case in C.cases_of(spec, stop=4):
        words = shlex.split(case['command'])
        assert words[:5] == ['python', '-m', 'ftc', 'run', 'nonlinear']
        table, source = hfv.scenario_table(words[4])
        for k, w in enumerate(words):
            if w == '--set':
                hfv.apply_setting(table, words[k + 1])
            if w == '--seed':
                table['seed'] = int(words[k + 1])
        sc = hfv.parse_scenario(table, source)
        assert dict(sc, name='') == dict(case['scenario'], name='')


BAD_SPECS = [
    (dict(cases=3), "'base' is missing"),
    (dict(base='nowhere'), "'base': scenario: 'nowhere' is neither"),
    (dict(base='paper', cases=0), "'cases' must be an integer >= 1"),
    (dict(base='paper', seed=-1), "'seed' must be an integer >= 0"),
    (dict(base='paper', cses=3), "unknown key 'cses'"),
    (dict(base='paper', faults=dict(mdoe='pairs')),
     "unknown key 'faults.mdoe'"),
    (dict(base='paper', faults=dict(mode='triples')), "'faults.mode' must"),
    (dict(base='paper', faults=dict(kinds=[])), "'faults.kinds' must be a "
     "non-empty"),
    (dict(base='paper', faults=dict(kinds=['bais'])),
     r"'faults.kinds\[0\]' must be one of"),
    (dict(base='paper', faults=dict(mode='list')), "'faults.sets' must be a "
     "non-empty"),
    (dict(base='paper', faults=dict(mode='list', sets=[['V', 'x']])),
     r"'faults.sets\[0\]' names 'x'"),
    (dict(base='paper', faults=dict(sets=[['V']])), "'faults.sets' is read "
     "only with mode 'list'"),
    (dict(base='paper', faults=dict(onset=[30.0, 15.0])),
     r"'faults.onset' must be \[low, high\]"),
    (dict(base='paper', faults=dict(magnitude=dict(V=[-1.0, 5.0]))),
     "'faults.magnitude.V' must be >= 0"),
    (dict(base='paper', faults=dict(magnitude=dict(x=[1.0, 5.0]))),
     "unknown key 'faults.magnitude.x'"),
    (dict(base='paper', noise=dict(seeds=[])), "'noise.seeds' is an empty"),
    (dict(base='paper', uncertainty=dict(mode='corner')),
     "'uncertainty.mode' must be"),
    (dict(base='paper', uncertainty=dict(box=dict(dm=2.0))),
     "'uncertainty.box.dm' must be a number in"),
    (dict(base='paper', plant='linear'), "'plant' must be"),
    (dict(base='paper', timeout=0), "'timeout' must be a positive"),
    (dict(base='paper', scenario=dict(final_tme=3.0)),
     "'scenario': scenario: unknown key 'final_tme'"),
]


@pytest.mark.parametrize('data, message', BAD_SPECS,
                         ids=[m for _, m in BAD_SPECS])
def test_spec_errors_name_the_key(data, message):
    with pytest.raises(C.CampaignError, match=message) as info:
        C.parse_spec(data)
    assert '\n' not in str(info.value)


def test_malformed_toml_spec(tmp_path):
    path = tmp_path / 'bad.toml'
    path.write_text('base = "paper"\ncases = [\n')
    with pytest.raises(C.CampaignError, match='is not valid TOML'):
        C.load_spec(path)


# ------------------------------------------------------ running and resuming

SMALL = dict(base='paper', name='small', cases=3, seed=5,
             faults=dict(mode='pairs+singles', kinds=['bias', 'sinusoid']))


def test_designs_are_solved_once_and_recorded(tmp_path):
    calls = []

    def designer(sc):
        calls.append(sc['name'])
        return stub_designer(sc)
    res = C.run(SMALL, tmp_path, runner=stub_runner, designer=designer,
                scheduler='processes', workers=2, progress=False)
    assert len(calls) == 1
    record = json.loads((tmp_path / 'designs.json').read_text())
    (only,) = record.values()
    assert only['feasible'] and only['designs'] == {'stub':
                                                    {'feasible': True}}
    assert list(res['table']['status']) == ['ok'] * 3
    assert (tmp_path / 'cases.parquet').exists()
    back = pd.read_parquet(tmp_path / 'cases.parquet')
    assert list(back['index']) == [0, 1, 2]
    assert json.loads(back['case.faulty'][0]) == res['table'][
        'case.faulty'][0]


def test_an_interrupted_campaign_resumes_to_the_same_table(tmp_path):
    clean = _run(SMALL, tmp_path / 'clean', scheduler='processes',
                 workers=2)['table']
    part = _run(SMALL, tmp_path / 'part', limit=2)
    assert part['ran'] == 2 and len(part['table']) == 2
    # A kill while writing leaves a cut line: dropped, the case rerun.
    lines = tmp_path / 'part' / 'cases.jsonl'
    text = lines.read_text().splitlines()
    lines.write_text(text[0] + '\n' + text[1][:40])
    rest = _run(SMALL, tmp_path / 'part')
    assert (rest['ran'], rest['skipped']) == (2, 1)
    pd.testing.assert_frame_equal(_stable(rest['table']), _stable(clean))
    again = _run(SMALL, tmp_path / 'part')
    assert (again['ran'], again['skipped']) == (0, 3)
    summary = json.loads((tmp_path / 'part' / 'summary.json').read_text())
    assert summary['cases'] == 3 and summary['isolation']['correct'] == 3


def sleepy_runner(sc, designs):
    time.sleep(0.05)
    return stub_runner(sc, designs)


def test_each_case_records_when_and_where_it_ran(tmp_path):
    before = time.time()
    res = _run(dict(SMALL, cases=6), tmp_path, scheduler='processes',
               workers=2, runner=sleepy_runner)
    t = res['table']
    assert list(t.columns[:10]) == ['index', 'status', 'error', 'wall_s'] + \
        list(C.TIMING_COLUMNS)
    # A worker's CPU time can exceed its case's wall time (its other
    # threads: BLAS's spinning, the pool's feeder), never all the cores'.
    cores = os.cpu_count() or 1
    assert ((t['cpu_s'] >= 0) &
            (t['cpu_s'] <= cores * t['wall_s'] + 0.05)).all()
    assert (t['run_started'] == res['run_started']).all()
    assert before <= res['run_started'] <= time.time()
    st = res['stages']
    assert 0 <= st['executor'] <= st['designs'] <= st['cases'] <= \
        st['closed']
    # On the run's clock: after the designs, before the last case's end,
    # each case as long as its wall time.
    assert (t['started_s'] >= st['designs']).all()
    assert (t['ended_s'] <= st['cases'] + 0.05).all()
    assert np.allclose(t['ended_s'] - t['started_s'], t['wall_s'])
    assert (t['wall_s'] >= 0.05).all()
    assert t['worker'].str.fullmatch(r'pid \d+').all()
    assert 1 <= t['worker'].nunique() <= 2
    for _, mine in t.sort_values('started_s').groupby('worker'):
        # One case at a time per worker; the design set installed once,
        # before its first case.
        assert (mine['started_s'].values[1:] >=
                mine['ended_s'].values[:-1]).all()
        assert mine['setup_s'].iloc[0] > 0
        assert (mine['setup_s'].iloc[1:] == 0).all()
    back = pd.read_parquet(tmp_path / 'cases.parquet')
    assert list(back['worker']) == list(t['worker'])


def test_cases_known_to_be_long_start_first_with_the_same_results(tmp_path):
    def runner(sc, designs):
        # Case k takes longer the larger k is.
        time.sleep(0.02 * (1 + int(sc['name'][-1])))
        return stub_runner(sc, designs)
    spec = dict(SMALL, cases=5)
    first = _run(spec, tmp_path, runner=runner)['table']
    assert list(first.sort_values('started_s')['index']) == [0, 1, 2, 3, 4]
    # Run again afresh in the same directory: the earlier wall times put
    # the long cases first; the table is the same.
    again = _run(spec, tmp_path, runner=runner, force=True)['table']
    assert list(again.sort_values('started_s')['index']) == [4, 3, 2, 1, 0]
    pd.testing.assert_frame_equal(_stable(again), _stable(first))
    # On two processes too; and a directory without earlier times runs
    # in index order, to the same table.
    pool = _run(spec, tmp_path, runner=runner, force=True,
                scheduler='processes', workers=2)['table']
    assert list(pool.sort_values('started_s')['index'])[:2] in (
        [4, 3], [3, 4])
    pd.testing.assert_frame_equal(_stable(pool), _stable(first))
    order = C.longest_first(C.cases_of(spec), {})
    assert [c['index'] for c in order] == [0, 1, 2, 3, 4]


def blas_runner(sc, designs):
    from threadpoolctl import threadpool_info
    blas = [i['num_threads'] for i in threadpool_info()
            if i['user_api'] == 'blas']
    return dict(stub_runner(sc, designs), blas=max(blas, default=1))


def test_a_worker_runs_its_cases_with_one_blas_thread(tmp_path):
    from threadpoolctl import threadpool_info, threadpool_limits

    def mine():
        return [i['num_threads'] for i in threadpool_info()
                if i['user_api'] == 'blas']
    with threadpool_limits(2, user_api='blas'):
        before = mine()
        for scheduler in ('processes', 'serial'):
            t = _run(SMALL, tmp_path / scheduler, scheduler=scheduler,
                     workers=2, runner=blas_runner)['table']
            assert list(t['blas']) == [1, 1, 1], scheduler
        assert mine() == before        # the calling process's is kept


def test_a_table_without_the_timing_columns_loads_and_resumes(tmp_path):
    _run(SMALL, tmp_path)
    # As written before the scheduling columns existed.
    lines = tmp_path / 'cases.jsonl'
    rows = [json.loads(line) for line in lines.read_text().splitlines()]
    lines.write_text(''.join(json.dumps({k: v for k, v in r.items()
                                         if k not in C.TIMING_COLUMNS}) +
                             '\n' for r in rows))
    old = C.load(tmp_path)
    assert old[list(C.TIMING_COLUMNS)].isna().all().all()
    assert list(old.columns[:10]) == ['index', 'status', 'error', 'wall_s'] + \
        list(C.TIMING_COLUMNS)
    more = _run(dict(SMALL, cases=5), tmp_path)
    assert (more['ran'], more['skipped']) == (2, 3)
    t = more['table']
    assert t.loc[:2, 'started_s'].isna().all()
    assert t.loc[3:, 'started_s'].notna().all()
    assert t.loc[3:, 'worker'].notna().all()
    pd.testing.assert_frame_equal(
        _stable(t), _stable(_run(dict(SMALL, cases=5),
                                 tmp_path / 'fresh')['table']))


def test_failures_and_timeouts_are_recorded_and_the_campaign_goes_on(
        tmp_path):
    spec = dict(SMALL, cases=4)
    res = C.run(spec, tmp_path, runner=failing_runner,
                designer=stub_designer, scheduler='processes', workers=2,
                timeout=1.0, progress=False)
    t = res['table'].set_index('index')
    assert list(t['status']) == ['ok', 'failed', 'failed', 'ok']
    assert t.loc[1, 'error'] == 'LinAlgError: integrator blew up'
    assert t.loc[2, 'error'] == 'timeout after 1 s'
    assert t.loc[2, 'wall_s'] < 5.0
    assert res['summary']['failures'] == [
        dict(index=1, error='LinAlgError: integrator blew up'),
        dict(index=2, error='timeout after 1 s')]
    html = (tmp_path / 'campaign.html').read_text()
    assert 'integrator blew up' in html
    # Failed cases are done; --retry-failed runs them again.
    assert _run(spec, tmp_path)['ran'] == 0
    retry = _run(spec, tmp_path, retry_failed=True)
    assert retry['ran'] == 2 and set(retry['table']['status']) == {'ok'}


def test_an_infeasible_design_set_fails_its_cases_only(tmp_path):
    def designer(sc):
        raise hfv.campaign.CampaignError("theorem1 infeasible")
    res = C.run(dict(SMALL, cases=2), tmp_path, runner=stub_runner,
                designer=designer, scheduler='serial', progress=False)
    assert set(res['table']['status']) == {'failed'}
    assert 'theorem1 infeasible' in res['table']['error'][0]
    (rec,) = json.loads((tmp_path / 'designs.json').read_text()).values()
    assert rec['feasible'] is False


def test_another_spec_in_the_same_directory_is_refused(tmp_path):
    _run(SMALL, tmp_path)
    with pytest.raises(C.CampaignError, match='holds another campaign'):
        _run(dict(SMALL, seed=6), tmp_path)
    # More cases of the same campaign extend it.
    more = _run(dict(SMALL, cases=4), tmp_path)
    assert (more['ran'], more['skipped']) == (1, 3)
    fresh = _run(dict(SMALL, seed=6), tmp_path, force=True)
    assert fresh['ran'] == 3


def test_mdf_bisects_to_the_detection_boundary():
    def runner(sc, designs):
        f = sc['faults'][0]
        # Detection needs more than 2 + (seed % 3): harder on some seeds.
        hit = abs(f['magnitude']) > 2.0 + sc['seed'] % 3
        return dict(detection=dict(alarm_time=f['onset'] + 0.5 if hit
                                   else None))
    res = C.mdf(dict(base='paper', seed=3), 'h', 'bias', seeds=6,
                fraction=0.5, low=0.1, high=8.0, rtol=0.01,
                scheduler='serial', runner=runner, designer=stub_designer)
    seeds = [int(C._rng(3, k).integers(2 ** 31)) for k in range(6)]
    need = sorted(2.0 + s % 3 for s in seeds)[2]    # half of the seeds
    assert res['magnitude'] == pytest.approx(need, rel=0.02)
    assert res['steps'][0] == dict(magnitude=8.0, detected=1.0)


# ------------------------------------------------- real cases, CLI and Dask

TINY = """
name = "tiny"
base = "paper"
cases = 2
seed = 11
[scenario]
final_time = 7.0
[faults]
mode = "pairs"
kinds = ["bias"]
onset = [1.0, 2.0]
"""


@pytest.fixture(scope='module')
def tiny_run(tmp_path_factory):
    """Two real short cases through the command line (process pool)."""
    root = tmp_path_factory.mktemp('tiny')
    spec = root / 'tiny.toml'
    spec.write_text(TINY)
    out = root / 'out'
    code = main(['campaign', str(spec), '--out', str(out), '--workers', '2',
                 '--no-progress'])
    return code, spec, out


def test_two_real_cases_end_to_end(tiny_run, capsys):
    code, spec, out = tiny_run
    assert code == 0
    for name in ('spec.json', 'designs.json', 'cases.jsonl',
                 'cases.parquet', 'summary.json', 'campaign.html'):
        assert (out / name).exists(), name
    table = C.load(out)
    assert list(table['status']) == ['ok', 'ok'], list(table['error'])
    assert list(table['case.faulty']) == [['V', 'gamma'], ['V', 'h']]
    assert (table['detection.alarm_time'] >= 1.0).all()
    assert (table['timing.design_s'] == 0.0).all()   # solved once, above
    (rec,) = json.loads((out / 'designs.json').read_text()).values()
    assert rec['designs']['theorem1']['feasible']
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['ok'] == 2
    html = (out / 'campaign.html').read_text()
    assert 'data:image/png;base64,' in html and '--set' in html
    # Rerun: nothing left to do.
    assert main(['campaign', str(spec), '--out', str(out),
                 '--no-progress']) == 0
    assert '0 run now, 2 already done' in capsys.readouterr().out


def test_dask_local_cluster_gives_the_same_table(tiny_run, tmp_path):
    pytest.importorskip('distributed')
    _, spec, out = tiny_run
    res = C.run(spec, tmp_path, scheduler='dask-local', workers=2,
                progress=False)
    pd.testing.assert_frame_equal(_stable(res['table']),
                                  _stable(C.load(out)))
    assert res['table']['worker'].str.startswith('tcp://').all()
    assert (res['table']['setup_s'] > 0).sum() == \
        res['table']['worker'].nunique()


@pytest.mark.parametrize('argv, message', [
    (['campaign', 'nope', '--out', '{tmp}'], "'nope' is neither a shipped"),
    (['campaign', 'paper-pairs', '--out', '{tmp}', '--workers', '0'],
     '--workers must be at least 1'),
    (['campaign', 'paper-pairs', '--out', '{tmp}', '--cases', '0'],
     '--cases must be at least 1'),
    (['campaign', 'paper-pairs', '--out', '/proc/no/such'], 'not writable'),
    (['campaign', 'paper-pairs', '--out', '{tmp}', '--scheduler',
      'tcp://127.0.0.1:9'], "'scheduler' tcp://127.0.0.1:9 is not "
     "reachable"),
    (['campaign', 'paper-pairs', '--out', '{tmp}', '--scheduler', 'mpi'],
     "'scheduler' must be"),
    (['campaign', '{tmp}/bad.toml', '--out', '{tmp}'], "unknown key 'cses'"),
    (['campaign', 'mdf', 'paper', '--sensor', 'x'], "'sensor' must be one"),
    (['run', 'paper', '--out', '{tmp}', '--set', 'faults[4].onset=1'],
     "--set faults\\[4\\].onset: 'faults' has 2 entries"),
    (['run', 'paper', '--out', '{tmp}', '--set', 'diagnosis.epsilon="x"'],
     "'diagnosis.epsilon' must be a number"),
])
def test_command_line_errors_exit_2_with_one_line(argv, message, tmp_path,
                                                  capsys):
    (tmp_path / 'bad.toml').write_text('base = "paper"\ncses = 3\n')
    start = time.perf_counter()
    code = main([a.replace('{tmp}', str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count('\n') == 1, err
    assert pytest.importorskip('re').search(message, err), err
    assert time.perf_counter() - start < 10.0
    assert not (tmp_path / 'cases.jsonl').exists()


def test_campaign_spec_takes_the_execution():
    from ftc.hfv import campaign
    spec = campaign.parse_spec({'base': 'paper', 'execution': 'discrete',
                                'sample_time': 0.01})
    assert (spec['execution'], spec['sample_time']) == ('discrete', 0.01)
    run = campaign._runner(spec, None)
    assert run.keywords == dict(execution='discrete', sample_time=0.01)
    with pytest.raises(campaign.CampaignError, match="'execution'"):
        campaign.parse_spec({'base': 'paper', 'execution': 'fast'})
    with pytest.raises(campaign.CampaignError, match="'sample_time'"):
        campaign.parse_spec({'base': 'paper', 'sample_time': 0})
