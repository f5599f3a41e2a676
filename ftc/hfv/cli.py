"""Command line of the toolbox: ``python -m ftc <command> ...``.

Commands
--------
run
    The case study: ``python -m ftc run SCENARIO --out DIR`` builds the
    models, solves every LMI, simulates the loop under nominal control and
    under FTC, and writes ``results.json``, the figures (PNG),
    ``report.html``, the scenario as run (``scenario.toml``), every gain
    and threshold (``designs.npz``, indexed by ``designs.json``) and the
    time series of both loops (``timeseries.parquet``) to DIR; ``--plant fuzzy|nonlinear`` overrides the
    scenario's plant, ``--seed S`` its noise seed and ``--set KEY=VALUE``
    (repeatable) any dotted scenario key, checked by the same schema.
campaign
    ``python -m ftc campaign SPEC --out DIR`` runs (or resumes) a Monte
    Carlo campaign (`ftc.hfv.campaign`) and writes ``cases.jsonl``,
    ``cases.parquet``, ``summary.json`` and ``campaign.html``;
    ``python -m ftc campaign mdf BASE --sensor V --kind bias`` finds a
    minimum detectable fault.
check
    Read and check a scenario (a shipped name such as ``paper`` or a TOML
    path) and print what it simulates.
design
    Solve the paper's design set (Theorem 1, the detection observer of
    Theorem 2, the isolation bank of eq. 51, the augmented observer of
    Theorem 3, the PI baseline and the FTC conditions) for the two-rule
    teaching model and write ``results.json`` and ``report.txt``.

``python -m ftc --help`` lists the shipped scenarios (with where their
files are, to copy one) and ``--version`` prints the package's version.

A user error (a bad option or value, a scenario that cannot run, an
output directory that cannot be used, a run that diverges) prints one line
and exits with code 2; a design that turns out infeasible is reported in
the results (``run`` still writes its design record, then exits with 2).
An internal error prints one line that says so and where to report it,
and exits with code 3.

Output safety (``run`` and ``design``): ``--out`` is checked before any
work; an existing non-empty directory is refused unless ``--force`` (and
even then only one that holds this tool's outputs, of the same command);
the files are written into a temporary sibling directory and moved into
place at the end, so a failure leaves the previous results intact.
``run`` and ``check`` estimate the run's size first (`run_cost`) and
refuse it above ``--max-steps`` / ``--max-events``.
"""

from __future__ import annotations

from collections.abc import Sequence

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from ._threads import one_blas_thread

__all__ = ['main']

#: Where internal errors are to be reported.
REPORT_TO = "the project's issue tracker (issues new), with the command line"


class UsageError(Exception):
    """A user error: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise UsageError(message)


def _specs():
    from .campaign import shipped_specs
    return ', '.join(shipped_specs())


def _version():
    from importlib import metadata
    try:
        return metadata.version('fuzzyftc')
    except metadata.PackageNotFoundError:
        return 'unknown'


def _scenarios():
    """The shipped scenarios with their descriptions, for ``--help``."""
    from importlib import resources

    from .scenario import ScenarioError, scenario_table, shipped_scenarios
    lines = []
    for name in shipped_scenarios():
        try:
            desc = scenario_table(name)[0].get('description', '')
        except ScenarioError:
            desc = ''
        lines.append(f"  {name:12s}{desc}")
    folder = resources.files('ftc.hfv') / 'scenarios'
    return ("shipped scenarios (python -m ftc run NAME --out DIR):\n"
            + "\n".join(lines) + f"\n\nTo write your own, copy one of "
            f"{folder}/*.toml\nand run it by path; or change one key with "
            "--set KEY=VALUE.")


def _parser():
    parser = _Parser(prog='python -m ftc',
                     description="IT2 T-S fuzzy fault diagnosis and "
                     "fault-tolerant control toolbox",
                     epilog=_scenarios(),
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--version', action='version',
                        version=f"fuzzyftc {_version()}")
    sub = parser.add_subparsers(dest='command', required=True)
    run = sub.add_parser('run', help="run a case-study scenario",
                         epilog=_scenarios(),
                         formatter_class=argparse.RawDescriptionHelpFormatter)
    run.add_argument('scenario', help="shipped name (e.g. paper) or path")
    run.add_argument('--out', required=True, help="output directory")
    run.add_argument('--plant', choices=('fuzzy', 'nonlinear'),
                     help="override the scenario's plant: the IT2 T-S "
                     "model (as the paper) or the nonlinear winged cone")
    run.add_argument('--seed', type=int, help="override the noise seed")
    run.add_argument('--set', action='append', default=[],
                     metavar='KEY=VALUE', dest='settings',
                     help="set a dotted scenario key to a TOML value, e.g. "
                     "diagnosis.epsilon=0.6 or faults[0].magnitude=20 "
                     "(repeatable)")
    run.add_argument('--execution', choices=('continuous', 'discrete'),
                     default='continuous',
                     help="simulate with the integrator, or with the "
                     "diagnosis and control blocks sampled at "
                     "--sample-time (fixed step)")
    run.add_argument('--sample-time', type=float, default=1e-3,
                     metavar='TS', help="sample time of --execution "
                     "discrete, in s (default 0.001)")
    run.add_argument('--workers', type=int,
                     help="processes for the designs and the loops side by "
                     "side (default: the cores the load average leaves "
                     "idle; 1: one process)")
    _force(run)
    _limits(run)
    chk = sub.add_parser('check', help="check a scenario file")
    chk.add_argument('scenario', help="shipped name (e.g. paper) or path")
    _limits(chk)
    des = sub.add_parser('design', help="solve the paper's design set for "
                         "the two-rule teaching model")
    des.add_argument('--out', required=True, help="output directory")
    _force(des)
    des.add_argument('--solver', default='clarabel',
                     help="'clarabel' (default) or a PICOS solver name")
    des.add_argument('--faults', type=int, default=2,
                     help="simultaneous sensor faults m (default 2)")
    camp = sub.add_parser(
        'campaign', help="run or resume a Monte Carlo campaign (or: "
        "campaign mdf ...)",
        description="Run a Monte Carlo campaign of case-study scenarios "
        "in parallel; rerun the same command to resume. Shipped specs: "
        f"{_specs()}. 'python -m ftc campaign mdf --help': the minimum "
        "detectable fault.")
    camp.add_argument('spec', help="shipped spec name or TOML path")
    camp.add_argument('--out', required=True, help="output directory")
    camp.add_argument('--cases', type=int, help="number of cases")
    camp.add_argument('--seed', type=int, help="campaign seed")
    camp.add_argument('--workers', type=int,
                      help="worker processes (default: the cores)")
    camp.add_argument('--scheduler', help="'processes' (default), "
                      "'dask-local' or a Dask address tcp://host:port")
    camp.add_argument('--timeout', type=float,
                      help="seconds per case before it is failed")
    camp.add_argument('--force', action='store_true',
                      help="start afresh in a directory holding another "
                      "campaign")
    camp.add_argument('--retry-failed', action='store_true',
                      help="run the failed cases again")
    camp.add_argument('--no-progress', action='store_true',
                      help="no progress bar")
    return parser


def _force(parser):
    parser.add_argument('--force', action='store_true',
                        help="replace the contents of a non-empty --out "
                        "that holds this command's earlier outputs")


def _limits(parser):
    from .scenario import LIMITS
    parser.add_argument('--max-steps', type=int, default=LIMITS['steps'],
                        help="refuse runs estimated above this many "
                        f"integration steps (default {LIMITS['steps']})")
    parser.add_argument('--max-events', type=int, default=LIMITS['events'],
                        help="refuse runs with more events (fault onsets, "
                        "intermittent switchings; default "
                        f"{LIMITS['events']})")


def _positive_limits(args):
    for flag, val in (('--max-steps', args.max_steps),
                      ('--max-events', args.max_events)):
        if val < 1:
            raise UsageError(f"{flag} must be at least 1, got {val}")


def _scenario(load):
    """Load a scenario, turning its warnings into one stderr line each."""
    from .scenario import ScenarioWarning
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always', ScenarioWarning)
        sc = load()
    said = set()
    for w in caught:
        if issubclass(w.category, ScenarioWarning):
            if str(w.message) not in said:
                said.add(str(w.message))
                print(f"python -m ftc: warning: {w.message}",
                      file=sys.stderr)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename,
                                   w.lineno)
    return sc


def _mdf_parser():
    p = _Parser(prog='python -m ftc campaign mdf',
                description="Minimum detectable fault: the smallest "
                "magnitude detected within DELAY seconds in at least "
                "FRACTION of the noise seeds, by bisection.")
    p.add_argument('base', help="a scenario (e.g. paper) or a campaign "
                   f"spec ({_specs()})")
    p.add_argument('--sensor', required=True)
    p.add_argument('--kind', default='bias')
    p.add_argument('--delay', type=float, default=1.0)
    p.add_argument('--fraction', type=float, default=0.95)
    p.add_argument('--seeds', type=int, default=10)
    p.add_argument('--onset', type=float)
    p.add_argument('--low', type=float)
    p.add_argument('--high', type=float)
    p.add_argument('--rtol', type=float, default=0.05)
    p.add_argument('--workers', type=int)
    p.add_argument('--scheduler')
    p.add_argument('--out', help="write mdf.json there")
    return p


def _mdf_spec(base):
    """A campaign spec, or a scenario wrapped as one."""
    import tomllib

    from .campaign import load_spec, shipped_specs
    if base in shipped_specs():
        return load_spec(base)
    path = Path(base)
    if path.suffix == '.toml' and path.is_file():
        try:
            if 'base' in tomllib.loads(path.read_text()):
                return load_spec(path)
        except tomllib.TOMLDecodeError as exc:
            raise UsageError(f"{base} is not valid TOML ({exc})") from exc
    return load_spec(dict(base=base, name='mdf'))


def _campaign(args):
    from .campaign import run
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")
    if args.cases is not None and args.cases < 1:
        raise UsageError(f"--cases must be at least 1, got {args.cases}")
    res = run(args.spec, args.out, cases=args.cases, seed=args.seed,
              workers=args.workers, scheduler=args.scheduler,
              timeout=args.timeout, force=args.force,
              retry_failed=args.retry_failed,
              progress=not args.no_progress)
    s = res['summary']
    share = s['isolation']['share_correct']
    fa = s['false_alarms']
    sig = s['isolation'].get('signature')
    among = '' if not sig else (
        f" ({sig['correct']}/{sig['isolable']} of the cases its signature "
        f"calls isolable)")
    print(f"{s['spec']}: {s['cases']} cases ({res['ran']} run now, "
          f"{res['skipped']} already done; {s['failed']} failed); isolation "
          f"correct {'n/a' if share is None else f'{share:.1%}'}{among}, "
          f"false alarms {fa['count']}/{s['ok']}; report in "
          f"{Path(args.out) / 'campaign.html'}")


def _mdf(argv):
    from .campaign import mdf
    args = _mdf_parser().parse_args(argv)
    if args.out:
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise UsageError(f"--out {out} is an existing file, not a "
                             f"directory")
        from ._output import _creatable
        _creatable(out.absolute())
    res = mdf(_mdf_spec(args.base), args.sensor, args.kind, args.delay,
              args.fraction, args.seeds, onset=args.onset, low=args.low,
              high=args.high, rtol=args.rtol, workers=args.workers,
              scheduler=args.scheduler)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / 'mdf.json').write_text(json.dumps(res, indent=1))
    mag = res['magnitude']
    print(f"{args.kind} on {args.sensor}: " + (
        f"minimum detectable magnitude {mag:.4g} (bracket "
        f"{res['bracket'][0]:.4g}-{res['bracket'][1]:.4g}, "
        f"{len(res['steps'])} steps)" if mag is not None else
        f"not detected up to {res['bracket'][1]:.4g}"))


def run_design(out, solver='clarabel', faults=2, progress=print):
    """Solve the design set of the teaching model; return the record.

    Parameters
    ----------
    out : str or path-like
        Directory for ``results.json`` and ``report.txt`` (created).
    solver : str, optional
        ``'clarabel'`` or a PICOS solver name.
    faults : int, optional
        Simultaneous sensor faults m of the isolation bank.
    progress : callable, optional
        Called with one message per design.

    Returns
    -------
    dict
        The design record (every design, feasible or not).
    """
    import design
    import fuzzyt2

    sys_ = fuzzyt2.examples.paper_two_rule_system()
    D = np.array([0, 0, 0, 0, np.pi / 60])
    mu = 0.01
    # Estimators and FTC for the paper's pair (V, h) only: the teaching
    # model is small, and the full set is the case study's business.
    md = design.method_designs(
        sys_, D, faults=faults, sets=[(0, 2)],
        nominal_options=dict(active=0.0, g1=0.05),
        detection_options=dict(decay=0.02, lipschitz=mu, active=0.0),
        bank_options=dict(decay=0.02, lipschitz=mu, active=0.0),
        estimator_options=dict(decay=0.02, lipschitz=mu,
                               rate_range=(0.0, 1.0)),
        pi_options=dict(decay=0.02, lipschitz=mu),
        ftc_options=dict(lipschitz=mu, active=0.0),
        labels=['V', 'gamma', 'h', 'alpha', 'q'], solver=solver,
        progress=progress)
    record = md.record
    lines = [res.summary() for res in (md.nominal, md.detection,
                                       md.estimators[(0, 2)])
             if res is not None]
    lines.append(md.bank.summary())
    if md.detection is not None:
        J = design.threshold(md.detection, epsilon=0.5)
        record['theorem2']['lambda'] = md.detection.info['lambda']
        record['theorem2']['threshold_J'] = float(J(0.0))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'results.json').write_text(json.dumps(
        dict(model='two-rule teaching model', solver=solver,
             design=record), indent=2))
    (out / 'report.txt').write_text("\n\n".join(lines) + "\n")
    return record


def _run(args):
    from design import InfeasibleDesignError
    from design._parallel import idle_cores

    from ..sampled import SampleTimeError
    from ..simulation import SimulationError
    from ._output import Staging, prepare
    from .casestudy import run_case
    from .report import write_outputs
    from .scenario import (ScenarioError, apply_setting, check_cost,
                           parse_scenario, scenario_table)
    _positive_limits(args)
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")
    if not (np.isfinite(args.sample_time) and args.sample_time > 0):
        raise UsageError(f"--sample-time must be positive, got "
                         f"{args.sample_time}")

    def load():
        table, source = scenario_table(args.scenario)
        for setting in args.settings:
            apply_setting(table, setting)
        if args.seed is not None:
            table['seed'] = args.seed
        if args.plant:
            table['plant'] = args.plant
        return parse_scenario(table, source)
    try:
        sc = _scenario(load)
        check_cost(sc, args.max_steps, args.max_events)
    except ScenarioError as exc:
        raise UsageError(str(exc)) from exc
    out = prepare(args.out, 'run', args.force)
    start = time.perf_counter()

    def say(msg):
        # One write a line: loops simulated side by side say their lines
        # from their own processes.
        sys.stderr.write(f"[{time.perf_counter() - start:6.1f} s] {msg}\n")
        sys.stderr.flush()
    info = dict(scenario=sc['name'], plant=sc['plant'])
    workers = args.workers or idle_cores()
    try:
        results, case = run_case(sc, progress=say,
                                 execution=args.execution,
                                 sample_time=args.sample_time,
                                 workers=workers)
    except InfeasibleDesignError as exc:
        # The design record is promised even when a design fails.
        with Staging(out, 'run', info) as tmp:
            (tmp / 'results.json').write_text(json.dumps(dict(
                scenario=sc['name'], plant=sc['plant'], seed=sc['seed'],
                error=str(exc), design=getattr(exc, 'record', None)),
                indent=2, default=_json_default))
        raise UsageError(f"{exc} (design record in "
                         f"{out / 'results.json'})") from exc
    except (SimulationError, SampleTimeError) as exc:
        raise UsageError(str(exc)) from exc
    except NotImplementedError as exc:
        # What the sampled form does not cover (a nonlinear plant).
        raise UsageError(f"--execution discrete: {exc}") from exc
    say("writing results.json, figures, report.html and the exports "
        "(designs.npz, timeseries.parquet)")
    with Staging(out, 'run', info) as tmp:
        write_outputs(results, case, tmp, workers=workers)
    iso, alarm = results['isolation'], results['detection']['alarm_time']
    said = f"alarm at {alarm:g} s" if alarm is not None else "no alarm"
    said += (f", isolated {iso['sensors']} at {iso['decision_time']:g} s"
             if iso['sensors'] else ", nothing isolated")
    print(f"{sc['name']}: {said}; report in {out / 'report.html'}")


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def _check(args):
    from .scenario import ScenarioError, check_cost, load_scenario
    _positive_limits(args)
    try:
        sc = _scenario(lambda: load_scenario(args.scenario))
        cost = check_cost(sc, args.max_steps, args.max_events)
    except ScenarioError as exc:
        raise UsageError(str(exc)) from exc
    faults = ", ".join(f"{f['kind']} on {f['sensor']} from "
                       f"{f['onset']:g} s" for f in sc['faults'])
    m = sc['model']
    terms = (f", g_i: alpha-curvature saturated at {m['curvature']:g} rad"
             if m['curvature'] else "")
    print(f"{sc['name']}: {sc['plant']} plant, {sc['final_time']:g} s, "
          f"faults: {faults or 'none'}; structure {sc['structure']['kind']} "
          f"from {sc['structure']['switch_time']:g} s; T-S model premise "
          f"{m['premise']}{terms}; about {cost['steps']} steps, "
          f"{cost['events']} events")


def _design(args):
    from ._output import Staging, prepare
    if not 1 <= args.faults < 5:
        raise UsageError(f"--faults must be between 1 and 4, got "
                         f"{args.faults}")
    if args.solver != 'clarabel':
        import picos
        if args.solver not in picos.available_solvers():
            raise UsageError(f"--solver: unknown solver {args.solver!r}")
    out = prepare(args.out, 'design', args.force)
    with Staging(out, 'design', dict(solver=args.solver)) as tmp:
        record = run_design(tmp, args.solver, args.faults,
                            progress=lambda m: print(f"[design] {m}",
                                                     file=sys.stderr))
    ok = sum(1 for r in record.values() if r['feasible'])
    print(f"{ok}/{len(record)} designs feasible; results in "
          f"{out / 'results.json'}")


def _dispatch(argv):
    from .scenario import ScenarioError
    if argv[:2] == ['campaign', 'mdf']:
        from .campaign import CampaignError
        try:
            _mdf(argv[2:])
        except (CampaignError, ScenarioError) as exc:
            raise UsageError(str(exc)) from exc
        return
    args = _parser().parse_args(argv)
    if args.command == 'campaign':
        from .campaign import CampaignError
        try:
            _scenario(lambda: _campaign(args))
        except (CampaignError, ScenarioError) as exc:
            raise UsageError(str(exc)) from exc
    elif args.command == 'run':
        with one_blas_thread():
            _run(args)
    elif args.command == 'check':
        _check(args)
    elif args.command == 'design':
        with one_blas_thread():
            _design(args)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit code.

    0: done; 2: a user error (one line on stderr, no traceback); 3: an
    internal error (one line that says so and where to report it); 130:
    interrupted.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default ``sys.argv[1:]``).
    """
    from ._output import OutputError
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        _dispatch(argv)
    except (UsageError, OutputError) as exc:
        print(f"python -m ftc: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("python -m ftc: interrupted; an output directory being "
              "written is left as it was", file=sys.stderr)
        return 130
    except SystemExit as exc:           # argparse's --help and --version
        return exc.code if isinstance(exc.code, int) else 0
    except Exception as exc:            # noqa: BLE001 - the last resort
        where = ''
        tb = exc.__traceback__
        while tb is not None and tb.tb_next is not None:
            tb = tb.tb_next
        if tb is not None:
            code = tb.tb_frame.f_code
            where = f" at {Path(code.co_filename).name}:{tb.tb_lineno}"
        print(f"python -m ftc: internal error{where}: "
              f"{type(exc).__name__}: {_one_line(exc)}; this is a bug, "
              f"please report it to {REPORT_TO}", file=sys.stderr)
        return 3
    return 0


def _one_line(exc):
    return " ".join(str(exc).split()) or type(exc).__name__
