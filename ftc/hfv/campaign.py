"""Monte Carlo campaigns: many case-study scenarios from one spec, in parallel.

A campaign SPEC (TOML or a dict; shipped: `shipped_specs`) names a base
scenario and what varies between its cases: the faulty sensors
(``[faults] mode``: all pairs, all single faults, both, a given list, the
base scenario's faults, or none), the fault kinds and their parameter
ranges, onsets, noise seeds, parameter uncertainty (random corners or
uniform in a box) and the plant.  Case ``k`` of a campaign with seed ``s``
is drawn from ``numpy.random.default_rng(SeedSequence(s, spawn_key=(k,)))``
alone, so every case is reproducible from ``(s, k)`` and a campaign can be
extended or resumed; `cases_of` lists the cases without running anything.

`run` solves each distinct design set once (cases are grouped by
`design_key`), runs the cases on a process pool (or a Dask cluster),
appends each finished case at once as one JSON line to ``cases.jsonl``,
skips the cases already there when rerun, records a failing case with its
error and goes on, and finally writes ``cases.parquet``, ``summary.json``
and ``campaign.html`` (`ftc.hfv.campaign_report`).  `load` reads the table
as a pandas DataFrame; `mdf` finds a minimum detectable fault by
bisection over the magnitude.

Errors in a spec raise `CampaignError`, a `ValueError` whose one-line
message names the key.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import contextlib
import copy
import ctypes
import functools
import hashlib
import itertools
import json
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
import warnings
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from importlib import resources
from pathlib import Path

import numpy as np

from ..sources import FAULT_KINDS
from ._threads import one_blas_thread
from .scenario import (SENSORS, ScenarioError, ScenarioWarning, check_cost,
                       parse_scenario, read_toml, scenario_table)

if TYPE_CHECKING:
    import pandas as pd

#: A checked campaign specification (`parse_spec`).
Spec = dict[str, Any]
#: ``runner(scenario, designs) -> results`` and ``designer(scenario) ->
#: designs`` (`run_case` and `design_case` by default).
Runner = Callable[[dict[str, Any], Any], Any]
Designer = Callable[[dict[str, Any]], Any]

__all__ = ['CampaignError', 'parse_spec', 'load_spec', 'shipped_specs',
           'cases_of', 'run', 'load', 'mdf', 'longest_first', 'MAGNITUDES',
           'TIMING_COLUMNS']


class CampaignError(ValueError):
    """A malformed campaign spec or setting: the message names the key."""


#: Default magnitude ranges per sensor (m/s, rad, m, rad, rad/s); the
#: sign is drawn at random unless ``faults.sign`` says otherwise.
MAGNITUDES = dict(V=(10.0, 50.0), gamma=(0.002, 0.015), h=(50.0, 200.0),
                  alpha=(0.005, 0.04), q=(0.005, 0.04))

_MODES = ('pairs', 'singles', 'pairs+singles', 'list', 'base', 'none')
_TOP = ('name', 'description', 'base', 'cases', 'seed', 'plant', 'timeout',
        'execution', 'sample_time', 'scenario', 'faults', 'noise',
        'uncertainty')
_FAULTS = ('mode', 'order', 'kinds', 'sets', 'sign', 'onset', 'magnitude',
           'omega', 'phase', 'tau', 'period', 'duty', 'ramp_time')
_UNCERTAIN = ('dm', 'dIyy', 'dS', 'dSs', 'dce', 'dcq', 'drho')
#: Ranges of the kinds' own parameters (drawn only for those kinds).
_RANGES = dict(onset=(15.0, 30.0), omega=(0.5, 2.0),
               phase=(-math.pi, math.pi), tau=(1.0, 5.0),
               period=(2.0, 10.0), duty=(0.3, 0.7))


# --------------------------------------------------------------- the spec

def _fail(key, what):
    raise CampaignError(f"campaign: '{key}' {what}")


def _integer(value, key, minimum):
    if isinstance(value, bool) or not isinstance(value, int) or \
            value < minimum:
        _fail(key, f"must be an integer >= {minimum}, got {value!r}")
    return value


def _range(value, key, minimum=None, positive=False):
    ok = (isinstance(value, list) and len(value) == 2 and
          all(isinstance(v, (int, float)) and not isinstance(v, bool) and
              math.isfinite(v) for v in value) and value[0] <= value[1])
    if not ok:
        _fail(key, f"must be [low, high] with low <= high, got {value!r}")
    lo, hi = float(value[0]), float(value[1])
    if positive and lo <= 0:
        _fail(key, f"must be positive, got {value!r}")
    if minimum is not None and lo < minimum:
        _fail(key, f"must be >= {minimum:g}, got {value!r}")
    return [lo, hi]


def _known(table, key, allowed):
    if not isinstance(table, dict):
        _fail(key, "must be a table")
    for k in table:
        if k not in allowed:
            raise CampaignError(f"campaign: unknown key "
                                f"'{key + '.' if key else ''}{k}'")
    return table


def _sets(value, key):
    if not isinstance(value, list) or not value:
        _fail(key, "must be a non-empty list of sensor lists "
              "(mode 'list')")
    out = []
    for k, item in enumerate(value):
        if isinstance(item, str):
            item = [item]
        if not isinstance(item, list) or not item or len(set(item)) != \
                len(item):
            _fail(f"{key}[{k}]", f"must be a list of distinct sensors, got "
                  f"{item!r}")
        for s in item:
            if s not in SENSORS:
                _fail(f"{key}[{k}]", f"names {s!r}, not a sensor "
                      f"({', '.join(SENSORS)})")
        out.append(sorted(item))
    return out


def parse_spec(data: Mapping[str, Any], source: str = 'campaign') -> Spec:
    """Check a campaign spec and return it normalised (a plain dict).

    Keys (all optional but ``base``): ``name``, ``description``, ``base``
    (a shipped scenario or a path), ``cases`` (default 20), ``seed``
    (default 0), ``plant`` (override), ``timeout`` (seconds per case),
    ``execution`` (``continuous``, default, or ``discrete``: every case's
    loops sampled at ``sample_time`` seconds, default 0.001, see
    `ftc.simulate_sampled`), ``[scenario]`` (raw scenario keys laid over the base, checked by its
    schema), ``[faults]`` (``mode``: ``pairs``, ``singles``,
    ``pairs+singles``, ``list`` (with ``sets``), ``base`` (the base
    scenario's faults) or ``none``; ``order``: ``cycle`` through the sets
    by case index or ``random``; ``kinds``; ``sign``: ``random``,
    ``positive`` or ``negative``; ``[low, high]`` ranges ``onset``,
    ``omega``, ``phase`` (sinusoid), ``tau`` (drift), ``period``, ``duty``
    (intermittent) and ``[faults.magnitude]`` per sensor; ``ramp_time``:
    a ramp reaches its drawn magnitude after that many seconds),
    ``[noise] seeds`` (``random``, ``base`` or a list) and
    ``[uncertainty]`` (``mode``: ``none``, ``corners`` or ``uniform``;
    ``box``: a number or a table per parameter, default 0.1).

    Parameters
    ----------
    data : dict
        The spec table (as read from TOML).
    source : str, optional
        Where it came from, for its default name.

    Examples
    --------
    >>> spec = hfv.campaign.parse_spec({'base': 'paper', 'cases': 4})
    >>> spec['faults']['mode'], spec['faults']['magnitude']['V']
    ('pairs', [10.0, 50.0])
    >>> hfv.campaign.parse_spec({'base': 'paper', 'faults': {'kinds': []}})
    Traceback (most recent call last):
    ...
    ftc.hfv.campaign.CampaignError: campaign: 'faults.kinds' must be a non-empty list of fault kinds
    """
    data = _known(copy.deepcopy(data), '', _TOP)
    if 'base' not in data:
        raise CampaignError("campaign: 'base' is missing (a shipped "
                            "scenario or a path)")
    if not isinstance(data['base'], str):
        _fail('base', "must be a string")
    out = dict(name=data.get('name', Path(str(source)).stem),
               description=data.get('description', ''),
               base=data['base'],
               cases=_integer(data.get('cases', 20), 'cases', 1),
               seed=_integer(data.get('seed', 0), 'seed', 0),
               plant=data.get('plant'),
               timeout=data.get('timeout'),
               execution=data.get('execution', 'continuous'),
               sample_time=data.get('sample_time', 1e-3))
    if out['execution'] not in ('continuous', 'discrete'):
        _fail('execution', f"must be 'continuous' or 'discrete', got "
              f"{out['execution']!r}")
    if isinstance(out['sample_time'], bool) or not isinstance(
            out['sample_time'], (int, float)) or not out['sample_time'] > 0:
        _fail('sample_time', f"must be a positive number of seconds, got "
              f"{out['sample_time']!r}")
    for key in ('name', 'description'):
        if not isinstance(out[key], str):
            _fail(key, "must be a string")
    if out['plant'] not in (None, 'fuzzy', 'nonlinear'):
        _fail('plant', f"must be 'fuzzy' or 'nonlinear', got "
              f"{out['plant']!r}")
    if out['timeout'] is not None and (
            isinstance(out['timeout'], bool) or
            not isinstance(out['timeout'], (int, float)) or
            not out['timeout'] > 0):
        _fail('timeout', f"must be a positive number of seconds, got "
              f"{out['timeout']!r}")
    out['scenario'] = _known(data.get('scenario', {}), 'scenario',
                             set(data.get('scenario', {})))

    f = _known(data.get('faults', {}), 'faults', _FAULTS)
    mode = f.get('mode', 'pairs')
    if mode not in _MODES:
        _fail('faults.mode', f"must be one of {list(_MODES)}, got {mode!r}")
    order = f.get('order', 'cycle')
    if order not in ('cycle', 'random'):
        _fail('faults.order', f"must be 'cycle' or 'random', got {order!r}")
    kinds = f.get('kinds', ['bias'])
    if not isinstance(kinds, list) or not kinds:
        _fail('faults.kinds', "must be a non-empty list of fault kinds")
    for k, kind in enumerate(kinds):
        if kind not in FAULT_KINDS:
            _fail(f"faults.kinds[{k}]", f"must be one of "
                  f"{list(FAULT_KINDS)}, got {kind!r}")
    if mode != 'list' and f.get('sets') is not None:
        _fail('faults.sets', f"is read only with mode 'list', not {mode!r}")
    sign = f.get('sign', 'random')
    if sign not in ('random', 'positive', 'negative'):
        _fail('faults.sign', f"must be 'random', 'positive' or 'negative', "
              f"got {sign!r}")
    mags = _known(f.get('magnitude', {}), 'faults.magnitude', SENSORS)
    faults = dict(
        mode=mode, order=order, kinds=list(kinds), sign=sign,
        sets=_sets(f.get('sets'), 'faults.sets') if mode == 'list'
        else None,
        magnitude={s: _range(mags.get(s, list(MAGNITUDES[s])),
                             f"faults.magnitude.{s}", 0.0)
                   for s in SENSORS},
        ramp_time=f.get('ramp_time', 10.0))
    for key, default in _RANGES.items():
        faults[key] = _range(f.get(key, list(default)), f"faults.{key}",
                             positive=key in ('tau', 'period', 'duty'),
                             minimum=0.0 if key == 'onset' else None)
    if faults['duty'][1] > 1:
        _fail('faults.duty', f"must lie in (0, 1], got {faults['duty']}")
    if isinstance(faults['ramp_time'], bool) or not isinstance(
            faults['ramp_time'], (int, float)) or \
            not faults['ramp_time'] > 0:
        _fail('faults.ramp_time', "must be a positive number of seconds")
    out['faults'] = faults

    noise = _known(data.get('noise', {}), 'noise', ('seeds',))
    seeds = noise.get('seeds', 'random')
    if isinstance(seeds, list):
        if not seeds:
            _fail('noise.seeds', "is an empty list")
        for k, s in enumerate(seeds):
            _integer(s, f"noise.seeds[{k}]", 0)
    elif seeds not in ('random', 'base'):
        _fail('noise.seeds', f"must be 'random', 'base' or a list of "
              f"seeds, got {seeds!r}")
    out['noise'] = dict(seeds=seeds)

    unc = _known(data.get('uncertainty', {}), 'uncertainty', ('mode', 'box'))
    umode = unc.get('mode', 'none')
    if umode not in ('none', 'corners', 'uniform'):
        _fail('uncertainty.mode', f"must be 'none', 'corners' or 'uniform', "
              f"got {umode!r}")
    box = unc.get('box', 0.1)
    if isinstance(box, dict):
        _known(box, 'uncertainty.box', _UNCERTAIN)
        box = {k: box.get(k, 0.0) for k in _UNCERTAIN}
    else:
        box = {k: box for k in _UNCERTAIN}
    for k, v in box.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or \
                not 0 <= v < 0.99:
            _fail(f"uncertainty.box{'.' + k if isinstance(unc.get('box'), dict) else ''}",
                  f"must be a number in [0, 0.99), got {v!r}")
    out['uncertainty'] = dict(mode=umode, box={k: float(v)
                                               for k, v in box.items()})
    # The base must exist and, with the overrides, pass its schema.
    _base_table(out)
    return out


def shipped_specs() -> list[str]:
    """Names of the campaign specs shipped with the package.

    Examples
    --------
    >>> hfv.campaign.shipped_specs()            # doctest: +NORMALIZE_WHITESPACE
    ['nonlinear-faultfree', 'nonlinear-pairs', 'paper-faultfree',
     'paper-mixed', 'paper-pairs', 'paper-singles']
    """
    folder = resources.files('ftc.hfv') / 'campaigns'
    return sorted(p.name[:-5] for p in folder.iterdir()
                  if p.name.endswith('.toml'))


def load_spec(name_or_path: str | Path | Mapping[str, Any]) -> Spec:
    """Read and check a campaign spec: a shipped name or a TOML path.

    A dict is checked by `parse_spec` (which accepts its own output).

    Parameters
    ----------
    name_or_path : str, path or dict
        A shipped spec's name, a TOML file or a spec table.

    Examples
    --------
    >>> spec = hfv.campaign.load_spec('paper-pairs')
    >>> spec['base'], spec['faults']['mode']
    ('paper', 'pairs')
    """
    if isinstance(name_or_path, dict):
        return parse_spec(name_or_path)
    data, source = read_toml(name_or_path, 'campaigns', shipped_specs(),
                             CampaignError, 'campaign')
    return parse_spec(data, source)


def _merge(into, over):
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(into.get(k), dict):
            _merge(into[k], v)
        else:
            into[k] = copy.deepcopy(v)
    return into


def _base_table(spec):
    """The base scenario's raw table with the spec's overrides, checked."""
    try:
        table, source = scenario_table(spec['base'])
    except ScenarioError as exc:
        raise CampaignError(f"campaign: 'base': {exc}") from None
    _merge(table, spec['scenario'])
    if spec['plant']:
        table['plant'] = spec['plant']
    checked = table
    if spec['faults']['mode'] != 'base':
        # The cases draw their own faults: the base's are not part of any
        # case, so their times are not held against a shorter final time.
        checked = dict(table, faults=[])
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', ScenarioWarning)
            parse_scenario(checked, source)
    except ScenarioError as exc:
        raise CampaignError(f"campaign: 'scenario': {exc}") from None
    return table


# -------------------------------------------------------------- the cases

def _rng(seed, index):
    return np.random.default_rng(np.random.SeedSequence(seed,
                                                        spawn_key=(index,)))


def _fault_sets(faults):
    """The faulty sets a mode cycles through (None: the base's faults)."""
    mode = faults['mode']
    if mode == 'list':
        return faults['sets']
    if mode == 'base':
        return None
    if mode == 'none':
        return [[]]
    pairs = [sorted(p) for p in itertools.combinations(SENSORS, 2)]
    singles = [[s] for s in SENSORS]
    return dict(pairs=pairs, singles=singles)[mode] if '+' not in mode \
        else pairs + singles


def _draw(rng, lo_hi):
    lo, hi = lo_hi
    return float(rng.uniform(lo, hi)) if hi > lo else float(lo)


def _case(spec, base, index):
    """Scenario table and parameters of case `index`, from (seed, index)."""
    rng = _rng(spec['seed'], index)
    f = spec['faults']
    table = copy.deepcopy(base)
    params = dict(faulty=[], kind={}, magnitude={}, amplitude={}, onset={})
    sets = _fault_sets(f)
    # The draws come in a fixed order, so a case depends on its index only.
    pick = rng.integers(1 << 30)
    if sets is None:
        faults = table.get('faults', [])
    else:
        chosen = sets[index % len(sets)] if f['order'] == 'cycle' else \
            sets[pick % len(sets)]
        faults = []
        for s in chosen:
            kind = f['kinds'][rng.integers(len(f['kinds']))]
            lo, hi = f['magnitude'][s]
            amp = _draw(rng, (lo, hi))
            sign = {'positive': 1.0, 'negative': -1.0}.get(
                f['sign'], float(rng.choice([-1.0, 1.0])))
            item = dict(sensor=s, kind=kind, onset=round(_draw(
                rng, f['onset']), 3))
            mag = sign * amp
            if kind == 'sinusoid':
                item['omega'] = round(_draw(rng, f['omega']), 4)
                item['phase'] = round(_draw(rng, f['phase']), 4)
            elif kind == 'ramp':
                mag = mag / f['ramp_time']
            elif kind == 'drift':
                item['tau'] = round(_draw(rng, f['tau']), 3)
            elif kind == 'intermittent':
                item['period'] = round(_draw(rng, f['period']), 3)
                item['duty'] = round(_draw(rng, f['duty']), 3)
            item['magnitude'] = float(f"{mag:.6g}")
            faults.append(item)
        table['faults'] = faults
    for item in faults:
        s = item['sensor']
        if s not in params['faulty']:
            params['faulty'].append(s)
        params['kind'][s] = item['kind']
        params['magnitude'][s] = item['magnitude']
        params['amplitude'][s] = abs(item['magnitude']) * (
            f['ramp_time'] if item['kind'] == 'ramp' else 1.0)
        params['onset'][s] = min(item['onset'], params['onset'].get(
            s, math.inf))
    params['faulty'].sort()

    seeds = spec['noise']['seeds']
    seed = int(rng.integers(2 ** 31))
    if seeds == 'base':
        seed = table.get('seed', 0)
    elif isinstance(seeds, list):
        seed = seeds[index % len(seeds)]
    table['seed'] = seed
    params['seed'] = seed

    umode, box = spec['uncertainty']['mode'], spec['uncertainty']['box']
    draws = (rng.choice([-1.0, 1.0], len(_UNCERTAIN)) if umode == 'corners'
             else rng.uniform(-1.0, 1.0, len(_UNCERTAIN)))
    if umode != 'none':
        table['uncertainty'] = {k: float(f"{box[k] * z:.6g}")
                                for k, z in zip(_UNCERTAIN, draws)}
    params['uncertainty'] = {k: float(table.get('uncertainty', {}).get(
        k, 0.0)) for k in _UNCERTAIN}
    params['plant'] = table.get('plant', 'fuzzy')
    table['name'] = f"{spec['name']}-{index:04d}"
    return table, params


def _toml(value):
    """A TOML inline value (for the ``--set`` command lines)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return '[' + ', '.join(_toml(v) for v in value) + ']'
    return '{' + ', '.join(f"{k} = {_toml(v)}" for k, v in
                           value.items()) + '}'


def _command(spec, table, base, index):
    """``python -m ftc run`` line that reruns one case by hand."""
    sets = []
    for key in sorted(table):
        if key in ('name',) or table[key] == base.get(key):
            continue
        if isinstance(table[key], dict) and isinstance(base.get(key), dict):
            sets += [f"{key}.{k}={_toml(v)}" for k, v in table[key].items()
                     if base[key].get(k) != v]
        elif key != 'seed':
            sets.append(f"{key}={_toml(table[key])}")
    words = ['python', '-m', 'ftc', 'run', spec['base'], '--out',
             f"case-{index:04d}", '--seed', str(table['seed'])]
    for s in sets:
        words += ['--set', "'" + s.replace("'", "'\\''") + "'"]
    return ' '.join(words)


def cases_of(spec: Spec | str, start: int = 0,
             stop: int | None = None) -> list[dict[str, Any]]:
    """The cases of a campaign, checked, without running anything.

    Parameters
    ----------
    spec : dict or str
        A spec (`parse_spec`), a shipped name or a TOML path.
    start, stop : int, optional
        Index range (default: all ``spec['cases']``).

    Returns
    -------
    list of dict
        Per case: ``index``, ``scenario`` (checked by `parse_scenario`),
        ``params`` (faulty set, kinds, magnitudes, amplitudes, onsets,
        seed, uncertainty, plant) and ``command`` (the ``python -m ftc
        run ... --set`` line that reruns it).

    Examples
    --------
    >>> cases = hfv.campaign.cases_of('paper-pairs', stop=3)
    >>> [c['params']['faulty'] for c in cases]
    [['V', 'gamma'], ['V', 'h'], ['V', 'alpha']]
    >>> again = hfv.campaign.cases_of('paper-pairs', start=1, stop=2)
    >>> again[0]['scenario'] == cases[1]['scenario']
    True
    """
    spec = load_spec(spec)
    base = _base_table(spec)
    # The command line starts from the shipped scenario, so it states the
    # spec's own overrides too (the case differs from the raw base).
    raw, _ = scenario_table(spec['base'])
    stop = spec['cases'] if stop is None else stop
    out = []
    for k in range(start, stop):
        table, params = _case(spec, base, k)
        try:
            sc = parse_scenario(table, table['name'])
            # Each case's size, bounded as a single run's (before any work).
            check_cost(sc)
        except ScenarioError as exc:
            raise CampaignError(f"campaign: case {k}: {exc}") from None
        out.append(dict(index=k, scenario=sc, params=params,
                        command=_command(spec, table, raw, k)))
    return out


# ------------------------------------------------------------- execution

class CaseTimeout(Exception):
    """A case ran longer than its campaign's ``timeout``."""


@contextlib.contextmanager
def _deadline(seconds):
    """Raise `CaseTimeout` in this thread after `seconds` (None: never).

    Process-pool workers run cases in their main thread: SIGALRM.  Dask
    runs them in a worker thread, where a signal cannot reach: an
    asynchronous exception, delivered at the next Python bytecode (the
    integrator steps in Python, so a case is interrupted within a step).
    """
    if not seconds:
        yield
        return
    if threading.current_thread() is threading.main_thread() and \
            hasattr(signal, 'setitimer'):
        def ring(signum, frame):
            raise CaseTimeout
        old = signal.signal(signal.SIGALRM, ring)
        signal.setitimer(signal.ITIMER_REAL, seconds)
        try:
            yield
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, old)
        return
    target, lock, done = threading.get_ident(), threading.Lock(), [False]

    def watch():
        time.sleep(seconds)
        with lock:
            if not done[0]:
                ctypes.pythonapi.PyThreadState_SetAsyncExc(
                    ctypes.c_ulong(target), ctypes.py_object(CaseTimeout))
    threading.Thread(target=watch, daemon=True).start()
    try:
        yield
    finally:
        with lock:
            done[0] = True


def _real_runner(sc, designs, execution='continuous', sample_time=1e-3):
    from .casestudy import run_case
    return run_case(sc, designs=designs, execution=execution,
                    sample_time=sample_time)[0]


def _runner(spec, runner):
    """The given runner, or the case study's with the spec's execution."""
    if runner is not None:
        return runner
    return functools.partial(_real_runner, execution=spec['execution'],
                             sample_time=float(spec['sample_time']))


def _real_designer(sc):
    from .casestudy import design_case
    return design_case(sc)


#: What a worker needs (designs by key, runner, timeout), installed once
#: per worker process by `_install` (process pool) or per task (Dask).
_STATE = {}


def _install(blob, worker=None, limit=True):
    import cloudpickle
    if limit:
        one_blas_thread().__enter__()
    start = time.perf_counter()
    _STATE.clear()
    _STATE.update(cloudpickle.loads(blob))
    _STATE['blob'] = hashlib.sha1(blob).hexdigest()
    _STATE['worker'] = worker or f"pid {os.getpid()}"
    # Reported with this worker's first case (`setup_s`), 0 after it.
    _STATE['setup_s'] = time.perf_counter() - start


def _work(task):
    """Run one case in a worker; every error becomes a failed record.

    The record has the case's wall time, the CPU time its worker process
    used meanwhile (less than the wall time when the case waited for a
    core), when it started and ended (``time.time()`` epoch seconds,
    which compare across the processes of one machine), the worker that
    ran it and the seconds this worker spent installing the design set
    before it (its first case only).
    """
    index, sc, key = task
    started, cpu = time.time(), time.process_time()
    start = time.perf_counter()
    try:
        if key not in _STATE['designs']:
            raise RuntimeError(_STATE['design_errors'].get(
                key, "no design set for this case"))
        with _deadline(_STATE['timeout']):
            results = _STATE['runner'](sc, _STATE['designs'][key])
        status, error = 'ok', None
    except CaseTimeout:
        results, status = {}, 'failed'
        error = f"timeout after {_STATE['timeout']:g} s"
    except BaseException as exc:   # noqa: BLE001 - any failure is recorded
        if isinstance(exc, (KeyboardInterrupt, SystemExit)) and \
                threading.current_thread() is threading.main_thread():
            raise
        results, status = {}, 'failed'
        error = f"{type(exc).__name__}: {exc}".splitlines()[0][:500]
    wall = time.perf_counter() - start
    return dict(index=index, status=status, error=error, wall_s=wall,
                cpu_s=time.process_time() - cpu,
                started=started, ended=started + wall,
                worker=_STATE.get('worker', f"pid {os.getpid()}"),
                setup_s=_STATE.pop('setup_s', 0.0), results=results)


def _dask_work(blob, task):
    if _STATE.get('blob') != hashlib.sha1(blob).hexdigest():
        import distributed
        _install(blob, distributed.get_worker().address)
    return _work(task)


#: Dask settings for the LocalCluster a campaign starts.  Its servers'
#: periodic callbacks (the event-loop tick every 20 ms, the system
#: monitor every 0.5 s, the memory monitor every 0.1 s) kept 0.14 of a
#: core busy with the cluster idle (measured: the scheduler's process
#: 0.07, each worker 0.035), which the cases share the cores with and,
#: in a worker, take the GIL from the case's thread for; with these,
#: 0.03.  The workers' statistical profiler samples every task's stack
#: every 10 ms while holding the GIL: a few percent of every case, for
#: a profile nobody reads without a dashboard.
_QUIET_DASK = {'distributed.worker.profile.enabled': False,
               'distributed.admin.tick.interval': '1s',
               'distributed.admin.system-monitor.interval': '2s',
               'distributed.worker.memory.monitor-interval': '500ms'}


class _Executor:
    """Runs tasks on a process pool, Dask, or in this process (serial)."""

    def __init__(self, workers, scheduler=None):
        if isinstance(workers, bool) or not isinstance(workers, int) or \
                workers < 1:
            raise CampaignError(f"campaign: 'workers' must be an integer >= "
                                f"1, got {workers!r}")
        self.workers, self.scheduler = workers, scheduler
        self.client = self.cluster = self._started = self._error = None
        if scheduler in (None, 'processes', 'serial'):
            return
        if not isinstance(scheduler, str) or not (
                scheduler == 'dask-local' or '://' in scheduler):
            raise CampaignError(f"campaign: 'scheduler' must be 'processes', "
                                f"'serial', 'dask-local' or a Dask address "
                                f"such as tcp://host:8786, got "
                                f"{scheduler!r}")
        try:
            import distributed
        except ImportError:
            raise CampaignError("campaign: 'scheduler' needs Dask: pip "
                                "install 'fuzzyftc[campaign]'") from None
        if scheduler == 'dask-local':
            # Started in a thread: the workers' start (a Python process
            # each, importing the toolbox) overlaps the design solve;
            # `map` waits for it.
            self._started = threading.Thread(target=self._local_cluster,
                                             daemon=True)
            self._started.start()
            return
        try:
            self.client = distributed.Client(scheduler, timeout='5s')
        except (OSError, TimeoutError) as exc:
            raise CampaignError(f"campaign: 'scheduler' {scheduler} is not "
                                f"reachable ({type(exc).__name__})") from None

    def _local_cluster(self):
        import dask
        import distributed
        try:
            with dask.config.set(_QUIET_DASK):
                self.cluster = distributed.LocalCluster(
                    n_workers=self.workers, threads_per_worker=1,
                    processes=True, dashboard_address=None)
            self.client = distributed.Client(self.cluster)
        except Exception as exc:   # noqa: BLE001 - raised by `_ready`
            self._error = exc

    def _ready(self):
        if self._started is not None:
            self._started.join()
            self._started = None
        if self._error is not None:
            exc, self._error = self._error, None
            raise CampaignError(f"campaign: the Dask LocalCluster did not "
                                f"start ({type(exc).__name__}: {exc})"
                                .splitlines()[0])

    def close(self):
        if self._started is not None:
            self._started.join()
            self._started = None
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def map(self, state, tasks):
        """Yield the records of `tasks` as they finish."""
        import cloudpickle
        if not tasks:
            return
        blob = cloudpickle.dumps(state)
        if self.scheduler == 'serial':
            saved = dict(_STATE)
            _install(blob, limit=False)
            try:
                with one_blas_thread():
                    for task in tasks:
                        yield _work(task)
            finally:
                _STATE.clear()
                _STATE.update(saved)
            return
        self._ready()
        if self.client is not None:
            import distributed
            shared = self.client.scatter(blob, broadcast=True)
            # In the given order (the scheduler runs higher first).
            futures = [self.client.submit(_dask_work, shared, task,
                                          pure=False, priority=-k)
                       for k, task in enumerate(tasks)]
            try:
                for fut in distributed.as_completed(futures):
                    yield fut.result()
            finally:
                self.client.cancel(futures)
            return
        # The designs do not pickle (local closures in the T-S systems):
        # they travel as cloudpickle bytes, installed once per worker.
        with ProcessPoolExecutor(
                max_workers=min(self.workers, len(tasks)),
                mp_context=multiprocessing.get_context(),
                initializer=_install, initargs=(blob,)) as pool:
            futures = [pool.submit(_work, task) for task in tasks]
            try:
                for fut in as_completed(futures):
                    try:
                        yield fut.result()
                    except BrokenProcessPool:
                        raise RuntimeError(
                            "a campaign worker process died (out of memory "
                            "or a crash); the cases finished so far are "
                            "kept: rerun the same command to resume") \
                            from None
            finally:
                for fut in futures:
                    fut.cancel()


def _solve_designs(scenarios, designer):
    """Solve each distinct design set once; returns designs, errors, record."""
    from .casestudy import design_key
    designs, errors, record = {}, {}, {}
    for sc in scenarios:
        key = design_key(sc)
        if key in designs or key in errors:
            continue
        ident = _key_id(key)
        start = time.perf_counter()
        try:
            d = designer(sc)
        except Exception as exc:   # noqa: BLE001 - recorded, cases fail
            errors[key] = f"design set {ident}: {type(exc).__name__}: {exc}"
            record[ident] = dict(key=json.loads(key), feasible=False,
                                 error=errors[key].splitlines()[0],
                                 design_s=time.perf_counter() - start)
            continue
        designs[key] = d
        method = getattr(d, 'method', None)
        record[ident] = dict(
            key=json.loads(key), feasible=True, error=None,
            design_s=getattr(d, 'design_s', time.perf_counter() - start),
            designs=getattr(method, 'record', getattr(d, 'record', {})))
    return designs, errors, record


def _key_id(key):
    return hashlib.sha1(key.encode()).hexdigest()[:10]


# ----------------------------------------------------------------- tables

def _clean(value):
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    return value


def flatten(results, prefix='', skip=('design',)):
    """Flatten nested results into dotted keys (lists are kept whole).

    Examples
    --------
    >>> hfv.campaign.flatten({'a': {'b': 1, 'c': [1, 2]}, 'design': {},
    ...                       'd': float('nan')})
    {'a.b': 1, 'a.c': [1, 2], 'd': None}
    """
    out = {}
    for k, v in results.items():
        if not prefix and k in skip:
            continue
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, f"{name}.", skip))
        else:
            out[name] = _clean(v)
    return out


#: The scheduling columns (`load` gives them to tables written before
#: they existed, as missing values).
TIMING_COLUMNS = ('cpu_s', 'run_started', 'started_s', 'ended_s', 'worker',
                  'setup_s')


def _row(case, record, run_started):
    """One table row: the case's parameters, its figures, its status and
    when and where it ran (seconds since `run_started`, the epoch time
    at which the `run` call that ran it started)."""
    p = case['params']
    row = {'index': case['index'], 'status': record['status'],
           'error': record['error'], 'wall_s': record['wall_s'],
           'cpu_s': record['cpu_s'], 'run_started': run_started,
           'started_s': record['started'] - run_started,
           'ended_s': record['ended'] - run_started,
           'worker': record['worker'], 'setup_s': record['setup_s'],
           'command': case['command'], 'case.faulty': p['faulty'],
           'case.seed': p['seed'], 'case.plant': p['plant']}
    for part in ('kind', 'magnitude', 'amplitude', 'onset'):
        for s, v in p[part].items():
            row[f"case.{part}.{s}"] = v
    for k, v in p['uncertainty'].items():
        row[f"case.uncertainty.{k}"] = v
    row.update(flatten(record['results']))
    return _clean(row)


def _read_rows(path):
    """Rows of cases.jsonl; a line cut by a kill is dropped."""
    rows = {}
    if not path.exists():
        return rows
    for line in path.read_text().splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        rows[row['index']] = row
    return rows


def _repair(path):
    """Cut a partial last line (a kill while writing) before appending."""
    if not path.exists():
        return
    data = path.read_bytes()
    if data and not data.endswith(b'\n'):
        path.write_bytes(data[:data.rfind(b'\n') + 1])


def load(out: str | Path) -> pd.DataFrame:
    """The campaign table in `out` as a pandas DataFrame (one row per case).

    Columns: ``index``, ``status`` (``ok`` or ``failed``), ``error``,
    ``wall_s`` (the case's own time in its worker), ``cpu_s`` (the CPU
    seconds its worker process used meanwhile: below ``wall_s`` when the
    case waited for a core), when and where it
    ran (``run_started``: the epoch time, `time.time`, at which the
    `run` call that ran it started, so the rows of one call share it
    and a resumed campaign's calls are told apart; ``started_s`` and
    ``ended_s``: seconds since then, read on the worker's wall clock,
    which on one machine is the parent's; ``worker``: ``pid N`` for a
    process, the worker's address on Dask; ``setup_s``: the seconds the
    worker spent installing the design set before this case, its first,
    and 0 for its later ones), ``command``, the case's parameters
    (``case.faulty``,
    ``case.kind.V``, ``case.magnitude.V``, ``case.amplitude.V``,
    ``case.onset.V``, ..., ``case.seed``, ``case.plant``,
    ``case.uncertainty.dm``, ...) and its flattened results
    (``detection.alarm_time``, ``isolation.sensors``,
    ``estimation.fault_rmse.V``, ``tracking.ftc.V_rmse``, ...).  Rows are
    sorted by index, whatever order the cases finished in.

    Parameters
    ----------
    out : str or path
        The campaign's output directory.
    """
    import pandas as pd
    path = Path(out) / 'cases.jsonl'
    if not path.exists():
        raise CampaignError(f"campaign: {out} holds no cases.jsonl")
    rows = _read_rows(path)
    frame = pd.DataFrame([rows[k] for k in sorted(rows)])
    # Tables written before the scheduling columns existed: missing.
    for k, col in enumerate(TIMING_COLUMNS):
        if col not in frame.columns:
            frame.insert(min(4 + k, len(frame.columns)), col,
                         None if col == 'worker' else math.nan)
    return frame.reset_index(drop=True)


def _write_parquet(frame, path):
    import pyarrow as pa
    import pyarrow.parquet as pq
    frame = frame.copy()
    # Nested values (sets, timelines) as JSON text: a stable schema.
    for col in frame.columns:
        if frame[col].map(lambda v: isinstance(v, (list, dict))).any():
            frame[col] = frame[col].map(
                lambda v: None if v is None or (isinstance(v, float) and
                                                 math.isnan(v))
                else json.dumps(v))
    pq.write_table(pa.Table.from_pandas(frame, preserve_index=False), path)


# -------------------------------------------------------------------- run

def _check_dir(out):
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / '.write-test'
        probe.write_text('')
        probe.unlink()
    except OSError as exc:
        raise CampaignError(f"campaign: output directory {out} is not "
                            f"writable ({exc.strerror or exc})") from None
    return out


def _same_spec(a, b):
    # Cases depend on (seed, index) only: a different count extends or
    # shortens the same campaign; the timeout changes no finished case.
    free = ('cases', 'timeout')
    return {k: v for k, v in a.items() if k not in free} == \
        {k: v for k, v in b.items() if k not in free}


def run(spec: Spec | str, out: str | Path, cases: Sequence[int] | None = None,
        seed: int | None = None, workers: int | None = None,
        scheduler: str | None = None, timeout: float | None = None,
        force: bool = False, retry_failed: bool = False,
        limit: int | None = None, progress: bool = True,
        runner: Runner | None = None, designer: Designer | None = None,
        report: bool = True) -> dict[str, Any]:
    """Run (or resume) a campaign into directory `out`.

    The cases are started longest first where `out` holds their wall
    times from an earlier run (`longest_first`), in index order
    otherwise; the results do not depend on the order.  A Dask
    ``LocalCluster`` starts while the designs are solved.

    Parameters
    ----------
    spec : dict or str
        A spec (`parse_spec` input or output), a shipped name or a path.
    out : str or pathlib.Path
        Output directory: ``spec.json``, ``designs.json``,
        ``cases.jsonl`` (one line per finished case, appended as it
        finishes), ``cases.parquet``, ``summary.json``, ``campaign.html``.
    cases, seed, timeout : optional
        Override the spec's ``cases``, ``seed`` and ``timeout``.
    workers : int, optional
        Worker processes (default `os.cpu_count`).
    scheduler : str, optional
        ``'processes'`` (default: a process pool), ``'serial'`` (this
        process), ``'dask-local'`` (a `distributed.LocalCluster` with
        `workers` single-thread processes) or a Dask scheduler address
        (``tcp://host:8786``).
    force : bool, optional
        Start afresh in a directory that holds another campaign.
    retry_failed : bool, optional
        Run the cases recorded as failed again (default: kept as done).
    limit : int, optional
        Run at most this many new cases, then stop (resume later).
    progress : bool, optional
        A tqdm bar on stderr (only when stderr is a terminal).
    runner : callable, optional
        ``runner(scenario, designs) -> results`` (default: `run_case`);
        it must be cloudpickle-able.
    designer : callable, optional
        ``designer(scenario) -> designs`` (default: `design_case`), called
        once per distinct `design_key`.
    report : bool, optional
        Write ``cases.parquet``, ``summary.json`` and ``campaign.html``.

    Returns
    -------
    dict
        ``table`` (`load`), ``summary`` (`campaign_report.summarise`),
        ``ran`` (cases run now), ``skipped`` (already done), ``out``,
        ``run_started`` (this call's start, epoch seconds: the cases it
        ran have it in their ``run_started`` column) and ``stages``
        (seconds since then at which the executor was started
        ``executor``, the designs were solved ``designs``, the last case
        finished ``cases`` and the executor was closed ``closed``).

    Raises
    ------
    CampaignError
        Before any work: a bad spec or override, zero cases or workers,
        an unwritable `out`, an unreachable scheduler, another campaign
        in `out` (without `force`).
    """
    run_started, clock = time.time(), time.perf_counter()
    spec = load_spec(spec)
    if cases is not None:
        spec['cases'] = _integer(cases, 'cases', 1)
    if seed is not None:
        spec['seed'] = _integer(seed, 'seed', 0)
    if timeout is not None:
        if not (isinstance(timeout, (int, float)) and timeout > 0):
            _fail('timeout', f"must be a positive number, got {timeout!r}")
        spec['timeout'] = timeout
    if limit is not None:
        _integer(limit, 'limit', 0)
    workers = os.cpu_count() or 1 if workers is None else workers
    all_cases = cases_of(spec)
    out = _check_dir(out)
    spec_path, lines = out / 'spec.json', out / 'cases.jsonl'
    if spec_path.exists() and not force:
        try:
            old = json.loads(spec_path.read_text())['spec']
        except (json.JSONDecodeError, KeyError):
            old = None
        if old is None or not _same_spec(old, spec):
            raise CampaignError(f"campaign: {out} holds another campaign "
                                f"(its spec.json differs); use another "
                                f"directory or --force to start afresh")
    # Earlier wall times in `out` (this campaign's, or one --force
    # replaces) predict which cases are long: they are started first.
    _repair(lines)
    earlier = {r.get('command'): r.get('wall_s')
               for r in _read_rows(lines).values()}
    if force:
        for name in ('cases.jsonl', 'cases.parquet', 'summary.json',
                     'campaign.html', 'designs.json'):
            (out / name).unlink(missing_ok=True)
    executor = _Executor(workers, scheduler)
    stages = dict(executor=time.perf_counter() - clock)
    try:
        spec_path.write_text(json.dumps(dict(spec=spec, cases=[
            dict(index=c['index'], params=c['params'], command=c['command'])
            for c in all_cases]), indent=1))
        _repair(lines)
        done = _read_rows(lines)
        keep = {k for k, r in done.items() if k < spec['cases'] and (
            r['status'] == 'ok' or not retry_failed)}
        todo = [c for c in all_cases if c['index'] not in keep]
        if limit is not None:
            todo = todo[:limit]
        todo = longest_first(todo, earlier)
        from .casestudy import design_key
        designs, errors, record = _solve_designs(
            [c['scenario'] for c in todo], designer or _real_designer)
        drec = out / 'designs.json'
        if drec.exists():
            record = {**json.loads(drec.read_text()), **record}
        drec.write_text(json.dumps(_clean(record), indent=1))
        stages['designs'] = time.perf_counter() - clock
        state = dict(designs=designs, design_errors=errors,
                     runner=_runner(spec, runner),
                     timeout=spec['timeout'])
        by_index = {c['index']: c for c in all_cases}
        tasks = [(c['index'], c['scenario'], design_key(c['scenario']))
                 for c in todo]
        _progress_run(executor, state, tasks, by_index, lines, len(keep),
                      spec['cases'], progress, run_started)
        stages['cases'] = time.perf_counter() - clock
    finally:
        executor.close()
    stages['closed'] = time.perf_counter() - clock
    table = load(out)
    table = table[table['index'] < spec['cases']].reset_index(drop=True)
    summary = None
    if report:
        from . import campaign_report
        _write_parquet(table, out / 'cases.parquet')
        summary = campaign_report.write(table, spec, record, out)
    return dict(table=table, summary=summary, ran=len(todo),
                skipped=len(keep), out=out, run_started=run_started,
                stages=stages)


def longest_first(cases: Sequence[dict[str, Any]],
                  earlier: Mapping[str, float | None]) -> list[dict[str, Any]]:
    """The cases in the order to start them: the longest first.

    A case's length is estimated by its wall time in an earlier run of
    the same case (keyed by its ``command``, which names the scenario),
    where there is one; a case without it counts as the median of those
    with one, and ties keep the index order.  With no earlier times the
    order is the index order.  Started longest first, the last cases to
    finish are short ones, so fewer workers wait at the end.  The order
    changes no result: a case depends on its seed and index alone, and
    the table is sorted by index.

    On the shipped ``paper`` specs the cases' times are nearly equal (a
    coefficient of variation of 3-10 % on a quiet machine) and a case's
    time in one run predicts it in the next only weakly (correlation
    0.2-0.6), so there the gain is small; it is large for campaigns
    whose cases differ in length, and when failed or timed-out cases
    are run again (``retry_failed``).

    Parameters
    ----------
    cases : list of dict
        As `cases_of` returns them.
    earlier : dict
        Earlier wall time (seconds or None) by case command.

    Examples
    --------
    Case 0 has no earlier time: it counts as the median, 10 s, and
    comes before case 3, as long, by its index:

    >>> cases = [dict(index=k, command=f"c{k}") for k in range(4)]
    >>> [c['index'] for c in hfv.campaign.longest_first(
    ...     cases, {'c1': 5.0, 'c2': 30.0, 'c3': 10.0})]
    [2, 0, 3, 1]
    >>> [c['index'] for c in hfv.campaign.longest_first(cases, {})]
    [0, 1, 2, 3]
    """
    known = {c['command']: float(earlier[c['command']]) for c in cases
             if isinstance(earlier.get(c['command']), (int, float))
             and math.isfinite(earlier[c['command']])}
    if not known:
        return list(cases)
    typical = float(np.median(list(known.values())))
    return sorted(cases, key=lambda c: -known.get(c['command'], typical))


def _progress_run(executor, state, tasks, by_index, lines, done, total,
                  progress, run_started):
    from tqdm import tqdm
    failed = 0
    bar = tqdm(total=total, initial=done, unit='case', file=sys.stderr,
               disable=not progress or not sys.stderr.isatty(),
               desc='campaign', dynamic_ncols=True)
    try:
        with open(lines, 'a') as fh:
            for record in executor.map(state, tasks):
                row = _row(by_index[record['index']], record, run_started)
                fh.write(json.dumps(row) + '\n')
                fh.flush()
                os.fsync(fh.fileno())
                failed += record['status'] != 'ok'
                bar.update(1)
                bar.set_postfix(failed=failed, refresh=False)
    finally:
        bar.close()


# -------------------------------------------------- minimum detectable fault

def mdf(spec: Spec | str, sensor: str, kind: str = 'bias', delay: float = 1.0,
        fraction: float = 0.95, seeds: int = 10, onset: float | None = None,
        low: float | None = None, high: float | None = None,
        rtol: float = 0.05, max_steps: int = 12, workers: int | None = None,
        scheduler: str | None = None, runner: Runner | None = None,
        designer: Designer | None = None, **fault: float) -> dict[str, Any]:
    """Minimum detectable fault: bisection over the magnitude.

    A magnitude is detected when the alarm comes within `delay` seconds of
    the onset, with no alarm before it, in at least `fraction` of `seeds`
    noise seeds (drawn from the spec's seed, the same for every
    magnitude).  Each tested magnitude is one small campaign (designs
    solved once, cases in parallel).

    Parameters
    ----------
    spec : dict or str
        A campaign spec (its base, overrides, plant and uncertainty are
        used; its faults are replaced by one fault on `sensor`).
    sensor, kind : str
    delay, fraction : float
    seeds : int
    onset : float, optional
        Default: the middle of the spec's onset range.
    low, high : float, optional
        Bracket (default: a tenth of the spec's lowest magnitude for the
        sensor, and its highest, doubled until detected, at most 4 times).
    rtol : float
        Stop when ``high - low <= rtol * high``.
    max_steps : int, optional
        Most bisection steps.
    workers, scheduler : optional
        As in `run`.
    runner, designer : callable, optional
        Replace the case runner and the design step (tests and stubs).
    **fault
        Other fault keys (``omega``, ``tau``, ...).

    Returns
    -------
    dict
        ``magnitude`` (the smallest detected, None when even the largest
        bracket is not), ``bracket``, ``steps`` (magnitude, detected
        share), and the settings.

    Examples
    --------
    A stub runner that detects magnitudes above 2 on every seed:

    >>> def stub(sc, designs):
    ...     f = sc['faults'][0]
    ...     hit = abs(f['magnitude']) > 2.0
    ...     return {'detection': {'alarm_time': f['onset'] + 0.1 if hit
    ...                           else None}}
    >>> res = hfv.campaign.mdf({'base': 'paper'}, 'V', seeds=3, low=0.5,
    ...                        high=10.0, rtol=0.01, scheduler='serial',
    ...                        runner=stub, designer=lambda sc: None)
    >>> round(res['magnitude'], 1)
    2.0
    """
    spec = load_spec(spec)
    if sensor not in SENSORS:
        _fail('sensor', f"must be one of {list(SENSORS)}, got {sensor!r}")
    if kind not in FAULT_KINDS:
        _fail('kind', f"must be one of {list(FAULT_KINDS)}, got {kind!r}")
    _integer(seeds, 'seeds', 1)
    if not 0 < fraction <= 1:
        _fail('fraction', f"must lie in (0, 1], got {fraction!r}")
    if not delay > 0:
        _fail('delay', f"must be positive, got {delay!r}")
    lo_mag, hi_mag = spec['faults']['magnitude'][sensor]
    low = lo_mag / 10 if low is None else float(low)
    high = hi_mag if high is None else float(high)
    if not 0 <= low < high:
        _fail('low', f"must satisfy 0 <= low < high, got {low}, {high}")
    onset = float(np.mean(spec['faults']['onset'])) if onset is None \
        else float(onset)
    base = _base_table(spec)
    noise = [int(_rng(spec['seed'], k).integers(2 ** 31))
             for k in range(seeds)]

    def scenarios(mag):
        out = []
        for k, s in enumerate(noise):
            table = copy.deepcopy(base)
            table['faults'] = [dict(sensor=sensor, kind=kind, onset=onset,
                                    magnitude=float(mag), **fault)]
            table['seed'] = s
            table['name'] = f"mdf-{sensor}-{kind}-{k}"
            try:
                out.append(parse_scenario(table, table['name']))
            except ScenarioError as exc:
                raise CampaignError(f"campaign: mdf: {exc}") from None
        return out

    from .casestudy import design_key
    first = scenarios(high)
    designs, errors, _ = _solve_designs(first[:1], designer or
                                        _real_designer)
    if errors:
        raise CampaignError(f"campaign: mdf: {next(iter(errors.values()))}")
    state = dict(designs=designs, design_errors=errors,
                 runner=_runner(spec, runner), timeout=spec['timeout'])
    key = design_key(first[0])
    steps = []
    executor = _Executor(os.cpu_count() or 1 if workers is None else workers,
                         scheduler)

    def share(mag):
        hits = 0
        for rec in executor.map(state, [(k, sc, key) for k, sc in
                                        enumerate(scenarios(mag))]):
            det = rec['results'].get('detection', {}) if \
                rec['status'] == 'ok' else {}
            t = det.get('alarm_time')
            hits += t is not None and onset <= t <= onset + delay
        steps.append(dict(magnitude=mag, detected=hits / seeds))
        return hits / seeds >= fraction
    try:
        for _ in range(5):
            if share(high):
                break
            low, high = high, 2 * high
        else:
            return dict(magnitude=None, bracket=[low, high], steps=steps,
                        sensor=sensor, kind=kind, delay=delay,
                        fraction=fraction, seeds=seeds, onset=onset)
        if low > 0 and share(low):
            high = low
        else:
            for _ in range(max_steps):
                if high - low <= rtol * high:
                    break
                mid = 0.5 * (low + high)
                if share(mid):
                    high = mid
                else:
                    low = mid
    finally:
        executor.close()
    return dict(magnitude=high, bracket=[low, high], steps=steps,
                sensor=sensor, kind=kind, delay=delay, fraction=fraction,
                seeds=seeds, onset=onset)
