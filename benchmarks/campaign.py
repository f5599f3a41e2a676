"""Campaign throughput: a `paper` campaign on 1 and 2 local workers and on a
2-worker Dask LocalCluster.

Prints cases per minute, the parallel efficiency of 2 workers against 1
(goal: at least 0.8), Dask's overhead against the process pool with the
same workers (goal: under 10 %), and the design time, solved once per
campaign (a per-case design would cost it ``cases`` times).  The times
are wall times of `ftc.hfv.campaign.run` minus its one design solve, so
they measure the case throughput; all three runs draw the same cases.
The machine's own ceiling is measured in the same run, before and after
the campaigns: identical CPU-bound jobs (small matrix products in a
Python loop, like a case's simulation) alone and one per worker at once.
Cores that slow down when all of them are busy (shared or throttled
virtual cores) cap any campaign's efficiency at that ceiling, so the
campaign's efficiency is also printed as a fraction of it.

Where the time goes, from the table's per-case times (``started_s``,
``ended_s``, ``worker``, ``setup_s``): each run's worker-seconds
(workers x its time) split into the cases' own time (``busy``: the sum
of their ``wall_s``), ``start-up`` (each worker's wait before its first
case, beyond the design solve: the executor's start, the design set's
pickling, transfer and install), ``gaps`` (a worker idle between two of
its cases: dispatch and result handling), ``tail`` (workers idle at the
end while another still runs a case) and ``end`` (after the last case:
closing the executor, reading the table).  The efficiency lost on
`workers` workers and Dask's overhead are then printed as sums of the
differences of these terms: ``side by side`` is the extra busy time of
cases run beside each other (what the machine's ceiling predicts), the
rest is the campaign runner's.  Busy time is also split into time on a
core (the cases' ``cpu_s``) and time waiting for one (other processes
on the machine).  Dask's overhead is also given on the whole run, where
``designs`` is the design solve's share (the LocalCluster starts while
the designs are solved, and on a busy machine slows the solve).

Usage: ``python benchmarks/campaign.py [--cases 16] [--workers 2]``.
"""

import argparse
import json
import multiprocessing
import tempfile
import time
from pathlib import Path

import numpy as np

from ftc.hfv import campaign


def _timed(spec, out, cases, workers, scheduler):
    start = time.perf_counter()
    res = campaign.run(spec, out, cases=cases, workers=workers,
                       scheduler=scheduler, progress=False, report=False)
    wall = time.perf_counter() - start
    (rec,) = json.loads((Path(out) / 'designs.json').read_text()).values()
    table = res['table']
    bad = table[table['status'] != 'ok']
    if len(bad):
        # A throughput of failed cases measures nothing: say why and stop.
        raise SystemExit(f"{scheduler}, {workers} workers: {len(bad)} of "
                         f"{len(table)} cases failed; the first: "
                         f"{bad['error'].iloc[0]}")
    parts = _breakdown(table, wall, rec['design_s'], workers)
    parts['detail'].update(stages=res['stages'], wall=wall,
                           design_s=rec['design_s'])
    return wall - rec['design_s'], rec['design_s'], 0, table, parts


#: The terms of a run's worker-seconds, in the order they are printed.
TERMS = ('busy', 'start-up', 'gaps', 'tail', 'end', 'unused')


def _breakdown(table, wall, design_s, workers):
    """A run's worker-seconds, ``workers * (wall - design_s)``, by term.

    All times are on the run's clock (seconds since its start: the
    table's ``started_s`` and ``ended_s``); the design solve, before any
    case can start, is not counted (as in the printed times).  A worker
    that ran no case is ``unused`` for the whole run.
    """
    out = dict.fromkeys(TERMS, 0.0)
    last = float(table['ended_s'].max())
    first, setup = [], []
    for _, mine in table.sort_values('started_s').groupby('worker'):
        start, end = mine['started_s'].values, mine['ended_s'].values
        out['busy'] += float(mine['wall_s'].sum())
        out['start-up'] += float(start[0]) - design_s
        out['gaps'] += float((start[1:] - end[:-1]).sum())
        out['tail'] += last - float(end[-1])
        out['end'] += wall - last
        first.append(float(start[0]))
        setup.append(float(mine['setup_s'].iloc[0]))
    used = table['worker'].nunique()
    out['unused'] = (workers - used) * (wall - design_s)
    total = workers * (wall - design_s)
    assert abs(sum(out.values()) - total) < 1e-6 * max(total, 1.0)
    out['detail'] = dict(first=first, setup=setup, last=last,
                         cases=table.groupby('worker').size().tolist(),
                         cpu=float(table['cpu_s'].sum()))
    return out


def _print_breakdown(label, b):
    d = b['detail']
    st = d['stages']
    print(f"  {label}: " + ', '.join(
        f"{k} {b[k]:.1f}" for k in TERMS if k != 'unused' or b[k]) +
        f" worker-s (busy: {d['cpu']:.1f} on a core, "
        f"{b['busy'] - d['cpu']:.1f} waiting for one); executor started "
        f"at {st['executor']:.1f} s, designs done at {st['designs']:.1f} "
        f"s, first cases at " +
        ', '.join(f"{t:.1f}" for t in d['first']) + " s (install " +
        ', '.join(f"{t:.2f}" for t in d['setup']) + " s), last ends at "
        f"{d['last']:.1f} s, executor closed at {st['closed']:.1f} s, "
        f"run returned at {d['wall']:.1f} s; cases per worker " +
        ', '.join(str(n) for n in d['cases']))


def _print_loss(what, total, ref, new, budget, terms=TERMS):
    """`total` (a fraction) as the sum of the terms' differences over
    `budget` worker-seconds."""
    parts = [(k, (new[k] - ref.get(k, 0.0)) / budget) for k in terms]
    names = {'busy': 'side by side'}
    print(f"  {what} {total:+.3f} = " + ' '.join(
        f"{v:+.3f} {names.get(k, k)}" for k, v in parts
        if k != 'unused' or v))


def _reference_job(_=None):
    rng = np.random.default_rng(0)
    a, x = rng.normal(size=(40, 40)) / 40.0, np.ones(40)
    start = time.perf_counter()
    for _ in range(150_000):
        x = a @ x
        x /= np.linalg.norm(x)
    return time.perf_counter() - start


def _ceiling(workers, repeat=5):
    """Efficiency of `workers` identical jobs at once against one: the
    median of `repeat` paired measurements (a single pair of 2 s jobs
    read anything from 0.77 to 1.41 on a shared machine)."""
    ratios = []
    with multiprocessing.get_context('fork').Pool(workers) as pool:
        for _ in range(repeat):
            alone = _reference_job()
            start = time.perf_counter()
            pool.map(_reference_job, range(workers))
            ratios.append(alone / (time.perf_counter() - start))
    return float(np.median(ratios))


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--cases', type=int, default=16)
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--spec', default='paper-pairs')
    args = p.parse_args(argv)
    runs = [('process pool, 1 worker', 1, 'processes'),
            (f"process pool, {args.workers} workers", args.workers,
             'processes'),
            (f"Dask LocalCluster, {args.workers} workers", args.workers,
             'dask-local')]
    times, tables, parts = {}, {}, {}
    ceilings = [_ceiling(args.workers)]
    with tempfile.TemporaryDirectory() as tmp:
        for n, (label, workers, scheduler) in enumerate(runs):
            cases_s, design_s, failed, table, parts[n] = _timed(
                args.spec, Path(tmp) / str(n), args.cases, workers,
                scheduler)
            times[n], tables[n] = cases_s, table
            print(f"{label:32s} {cases_s:7.1f} s for {args.cases} cases "
                  f"({60 * args.cases / cases_s:5.1f} cases/min, {failed} "
                  f"failed); design solved once: {design_s:.1f} s")
    ceilings.append(_ceiling(args.workers))
    ceiling = float(np.mean(ceilings))
    eff = times[0] / (args.workers * times[1])
    over = times[2] / times[1] - 1.0
    same = all(tables[0][c].equals(tables[k][c]) for k in (1, 2)
               for c in ('detection.alarm_time', 'isolation.sensors'))
    print(f"parallel efficiency on {args.workers} workers: {eff:.2f} "
          f"(goal >= 0.8); the machine's ceiling for {args.workers} "
          f"identical jobs: {ceiling:.2f} (before {ceilings[0]:.2f}, after "
          f"{ceilings[1]:.2f}), so {eff / ceiling:.2f} of it")
    whole = parts[2]['detail']['wall'] / parts[1]['detail']['wall'] - 1.0
    print(f"Dask overhead against the process pool: {100 * over:+.1f} % "
          f"(goal < 10 %); on the whole run, design solve included: "
          f"{100 * whole:+.1f} %")
    print("where the time goes (worker-seconds, beyond the design solve):")
    for n, (label, _, _) in enumerate(runs):
        _print_breakdown(label, parts[n])
    slower = parts[1]['busy'] / parts[0]['busy']
    print(f"  cases side by side take {slower:.2f}x their time alone (the "
          f"ceiling predicts {1 / ceiling:.2f}x)")
    _print_loss(f"efficiency - 1 on {args.workers} workers:", eff - 1.0,
                parts[0], parts[1], -args.workers * times[1])
    _print_loss("Dask overhead:", over, parts[1], parts[2],
                args.workers * times[1])
    # On the whole run the design solve counts too: a cluster that starts
    # while the designs are solved can slow the solve on a busy machine.
    whole_parts = [dict(parts[n], designs=args.workers *
                        parts[n]['detail']['design_s']) for n in (1, 2)]
    _print_loss("Dask overhead on the whole run:", whole, whole_parts[0],
                whole_parts[1], args.workers * parts[1]['detail']['wall'],
                terms=('designs',) + TERMS)
    print(f"design time counted once: {design_s:.1f} s per campaign "
          f"(solved per case: {args.cases * design_s:.0f} s); same alarms "
          f"and decisions on all three: {same}")


if __name__ == '__main__':
    main()
