"""LMI solve times: this project's PICOS+Clarabel against two baselines.

For each size (states, inputs, rules) a random PDC problem that is feasible
by construction is solved, in one run, by

* ``ours``: `design.pdc` (PICOS modelling, Clarabel through
  `design.ClarabelSolver`, numpy verification of every condition);
* ``picos+cvxopt``: the same routine with ``solver='cvxopt'``;
* ``cvxpy+clarabel``: the same conditions written in cvxpy.

Every solve runs in its own subprocess with a time limit, so a slow or
memory-hungry baseline is reported as such and the run goes on; the child
reports its wall time, Clarabel's own solve time (where Clarabel is used)
and its peak resident memory.  The script prints medians over repeats and
the ratios the goals are stated in:

* ours at least 2x faster than PICOS+CVXOPT;
* ours no slower than cvxpy+Clarabel;
* ours within 1.5x of Clarabel's own solve time from 10 states up;
* ours under 1 GiB peak memory on (20, 4, 16).

Then the paper's full design set (`hfv.build_case` on the ``paper``
scenario: Theorem 1, Theorem 2, the isolation bank, Theorem 3 and the PI
observer for every pair, the FTC conditions) with Clarabel and with
CVXOPT, each in its own subprocess; the cvxpy baseline has no counterpart
there (the conditions exist only as this project's PICOS models).

Usage::

    python benchmarks/lmi.py [--repeat 3] [--limit 300] [--sizes 5,2,2 ...]
                             [--no-design-set]
"""

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time

import numpy as np

SIZES = [(5, 2, 2), (5, 2, 8), (10, 3, 8), (20, 4, 16)]
METHODS = ['ours', 'picos+cvxopt', 'cvxpy+clarabel']


def make_model(n, m, r, seed):
    """Random rules with X = I, M_j = K0 feasible for the basic conditions.

    ``A_i = S_i - c I + E_i + B_i K0`` with S_i skew-symmetric and
    ``||E_i|| < c / 2``: then ``He(A_i - B_i K0) = -2cI + He(E_i) < 0``.
    """
    rng = np.random.default_rng(seed)
    K0 = rng.normal(size=(m, n))
    c = 1.0
    model = []
    for _ in range(r):
        S = rng.normal(size=(n, n))
        S = S - S.T
        E = rng.normal(size=(n, n))
        E *= 0.4 * c / np.linalg.norm(E, 2)
        B = rng.normal(size=(n, m))
        model.append((S - c * np.eye(n) + E + B @ K0, B))
    return model


def solve_cvxpy(model, eps=1e-7):
    import cvxpy as cp
    n, m = model[0][1].shape
    r = len(model)
    X = cp.Variable((n, n), symmetric=True)
    M = [cp.Variable((m, n)) for _ in range(r)]

    def G(i, j):
        Z = model[i][0] @ X - model[i][1] @ M[j]
        return Z + Z.T
    cons = [X >> np.eye(n)]
    cons += [G(i, i) << -eps * np.eye(n) for i in range(r)]
    cons += [G(i, j) + G(j, i) << 0 for i in range(r)
             for j in range(i + 1, r)]
    prob = cp.Problem(cp.Minimize(0), cons)
    prob.solve(solver='CLARABEL')
    stats = prob.solver_stats
    return prob.status, getattr(stats, 'solve_time', None)


def _solve(method, model):
    import design
    if method == 'cvxpy+clarabel':
        return solve_cvxpy(model)
    solver = 'clarabel' if method == 'ours' else 'cvxopt'
    try:
        res = design.pdc(model, solver=solver, diagnose=False)
        return res.status, res.info['solver_info'].get('clarabel_solve_time')
    except design.InfeasibleDesignError as exc:
        return f"infeasible ({exc.status})", None


def run_one(method, n, m, r, seed):
    """Child process: solve once and print a JSON line.

    Imports and a warm-up solve of a tiny model come before the timer, so
    the figure is the solve, not Python's start-up.
    """
    _solve(method, make_model(3, 1, 2, 99))
    model = make_model(n, m, r, seed)
    start = time.perf_counter()
    status, inner = _solve(method, model)
    wall = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(json.dumps(dict(status=status, wall=wall, inner=inner,
                          peak_mib=peak)))


def run_design_set(method):
    """Child process: the paper's design set once, as a JSON line."""
    from ftc import hfv
    solver = 'clarabel' if method == 'ours' else 'cvxopt'
    _solve(method, make_model(3, 1, 2, 99))
    sc = hfv.load_scenario('paper')
    start = time.perf_counter()
    case = hfv.build_case(sc, solver=solver)
    wall = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    ok = sum(bool(d['feasible']) for d in case.designs.values())
    print(json.dumps(dict(status=f"{ok} of {len(case.designs)} feasible",
                          wall=wall, inner=None, peak_mib=peak)))


def measure(method, size, seed, limit):
    cmd = [sys.executable, __file__, '--one', method,
           *(str(s) for s in size), str(seed)] if size is not None else \
        [sys.executable, __file__, '--design-set', method]
    try:
        out = subprocess.run(cmd, capture_output=True, text=True,
                             timeout=limit, check=True)
    except subprocess.TimeoutExpired:
        return dict(status=f"time limit ({limit:g} s)", wall=None,
                    inner=None, peak_mib=None)
    except subprocess.CalledProcessError as exc:
        tail = (exc.stderr or '').strip().splitlines()[-1:] or ['?']
        return dict(status=f"error: {tail[0]}", wall=None, inner=None,
                    peak_mib=None)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _median(rows, key):
    vals = [row[key] for row in rows if row[key] is not None]
    return statistics.median(vals) if vals else None


def _fmt(val, unit='s'):
    return '      -' if val is None else f"{val:7.3f}{unit}"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=3)
    parser.add_argument('--limit', type=float, default=300.0,
                        help="time limit of one solve, seconds")
    parser.add_argument('--sizes', nargs='*', default=None,
                        help="sizes as n,m,r (default: the four of the goals)")
    parser.add_argument('--no-design-set', action='store_true',
                        help="skip the paper's design set")
    parser.add_argument('--one', nargs=5, help=argparse.SUPPRESS)
    parser.add_argument('--design-set', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.design_set:
        run_design_set(args.design_set)
        return 0
    if args.one:
        method, *rest = args.one
        run_one(method, *(int(x) for x in rest))
        return 0
    sizes = SIZES if not args.sizes else [
        tuple(int(x) for x in s.split(',')) for s in args.sizes]
    print(f"PDC basic conditions, medians of {args.repeat} runs, each solve "
          f"in a subprocess limited to {args.limit:g} s")
    print(f"{'size':>12} {'method':>15} {'wall':>8} {'clarabel':>8} "
          f"{'peak MiB':>9}  status")
    summary = []
    for size in sizes:
        results = {}
        for method in METHODS:
            rows = [measure(method, size, seed, args.limit)
                    for seed in range(args.repeat)]
            results[method] = rows
            peak = _median(rows, 'peak_mib')
            print(f"{str(size):>12} {method:>15} {_fmt(_median(rows, 'wall'))}"
                  f" {_fmt(_median(rows, 'inner'))} "
                  f"{'-' if peak is None else f'{peak:9.0f}'}  "
                  f"{rows[0]['status']}", flush=True)
        summary.append((size, results))
    print("\nratios (ours as the numerator; goal in brackets)")
    for size, results in summary:
        ours = _median(results['ours'], 'wall')
        cvxopt = _median(results['picos+cvxopt'], 'wall')
        cvxpy = _median(results['cvxpy+clarabel'], 'wall')
        inner = _median(results['ours'], 'inner')
        parts = []
        if ours is not None and cvxopt is not None:
            parts.append(f"cvxopt/ours {cvxopt / ours:5.1f}x [>= 2]")
        elif ours is not None:
            parts.append("cvxopt: " + results['picos+cvxopt'][0]['status'])
        if ours is not None and cvxpy is not None:
            parts.append(f"ours/cvxpy {ours / cvxpy:5.2f} [<= 1]")
        if ours is not None and inner:
            parts.append(f"ours/clarabel-own {ours / inner:5.2f} "
                         f"[<= 1.5 from n = 10]")
        peak = _median(results['ours'], 'peak_mib')
        if peak is not None:
            parts.append(f"peak {peak:.0f} MiB")
        print(f"{str(size):>12}: " + "; ".join(parts))
    if args.no_design_set:
        return 0
    print("\nthe paper's design set (hfv.build_case on 'paper'), medians of "
          f"{args.repeat} runs")
    sets = {}
    for method in ('ours', 'picos+cvxopt'):
        rows = [measure(method, None, 0, args.limit)
                for _ in range(args.repeat)]
        sets[method] = rows
        peak = _median(rows, 'peak_mib')
        print(f"{'design set':>12} {method:>15} {_fmt(_median(rows, 'wall'))}"
              f" {'':>8} {'-' if peak is None else f'{peak:9.0f}'}  "
              f"{rows[0]['status']}", flush=True)
    ours = _median(sets['ours'], 'wall')
    cvxopt = _median(sets['picos+cvxopt'], 'wall')
    if ours is not None and cvxopt is not None:
        same = sets['ours'][0]['status'] == sets['picos+cvxopt'][0]['status']
        print(f"{'design set':>12}: cvxopt/ours {cvxopt / ours:5.1f}x [>= 2]"
              f"; verdicts {'agree' if same else 'DIFFER'}")
    elif ours is not None:
        print(f"{'design set':>12}: cvxopt: {sets['picos+cvxopt'][0]['status']}"
              f" (ours {ours:.2f} s)")
    return 0


if __name__ == '__main__':
    sys.exit(main())
