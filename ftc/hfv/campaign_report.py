"""Statistics and report of a campaign: summary.json and campaign.html.

`summarise` turns the campaign table (`ftc.hfv.campaign.load`) into the
figures a user judges a diagnosis by: the isolation confusion matrix
(true faulty set x decided set) and the share decided correctly, the
detection-delay distribution, the false-alarm rate with a 95 % Wilson
interval, the decisions that name a sensor before its fault's onset, the
fault-estimate error relative to the amplitude per sensor and per set
(beside the median Cramer-Rao lower bound of each set, when the cases
carry it), the FTC/nominal tracking ratios and the failed cases.  It reads the keys
the case study writes today and uses newer ones when present
(``detection.delay``, ``isolation.timeline``, ``isolation.status``,
``tracking.faultfree``, ``estimation.bound``); a missing key counts as not measured.

`write` saves ``summary.json`` and a self-contained ``campaign.html``
(jinja2, figures embedded as PNG).  Figures are drawn with
`matplotlib.figure.Figure` only: the caller's backend and pyplot state
are left alone.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import base64
import io
import json
import math
from pathlib import Path

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

__all__ = ['summarise', 'wilson', 'write', 'set_label']

_Z95 = 1.959963984540054


def wilson(k: int, n: int,
           z: float = _Z95) -> tuple[float, float] | tuple[None, None]:
    """Wilson score interval of a proportion k/n (95 % by default).

    Parameters
    ----------
    k, n : int
        Successes and trials.
    z : float, optional
        Standard normal quantile of the interval.

    Examples
    --------
    >>> lo, hi = hfv.campaign_report.wilson(0, 20)
    >>> round(lo, 3), round(hi, 3)
    (0.0, 0.161)
    """
    if n == 0:
        return None, None
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, mid - half), min(1.0, mid + half)


def set_label(sensors: Sequence[str] | None) -> str:
    """``'V+h'`` for a set of sensors, ``'none'`` for none.

    Parameters
    ----------
    sensors : sequence of str or None

    Examples
    --------
    >>> hfv.campaign_report.set_label(['h', 'V']), \\
    ...     hfv.campaign_report.set_label(None)
    ('V+h', 'none')
    """
    if sensors is None or (isinstance(sensors, float) and
                           math.isnan(sensors)) or len(sensors) == 0:
        return 'none'
    if isinstance(sensors, str):
        sensors = json.loads(sensors) if sensors.startswith('[') else \
            [sensors]
    return '+'.join(sorted(sensors))


def _get(row, key):
    """A row's value, None when missing or NaN."""
    v = row.get(key)
    if v is None:
        return None
    if isinstance(v, float) and math.isnan(v):
        return None
    return v


def _stats(values):
    v = np.asarray([x for x in values if x is not None], float)
    if v.size == 0:
        return dict(n=0, median=None, p95=None, max=None)
    return dict(n=int(v.size), median=float(np.median(v)),
                p95=float(np.percentile(v, 95)), max=float(v.max()))


def _bound_stats(values):
    """Median of relative bounds; an infinite one (not estimable from the
    samples) is counted, not averaged."""
    finite = [v for v in values if math.isfinite(v)]
    return dict(n=len(values), median=float(np.median(finite)) if finite
                else None, not_estimable=len(values) - len(finite))


def _onsets(row):
    return {k[len('case.onset.'):]: v for k, v in row.items()
            if k.startswith('case.onset.') and _get(row, k) is not None}


def summarise(
        table: pd.DataFrame | Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Campaign statistics from its table (a DataFrame or list of rows).

    Parameters
    ----------
    table : pandas.DataFrame or list of dict
        `ftc.hfv.campaign.load` output.

    Returns
    -------
    dict
        ``cases``, ``ok``, ``failed``; ``isolation`` (``labels``,
        ``confusion`` {true: {decided: count}}, ``share_correct``,
        ``status`` counts when the results carry it, ``missed``: the
        faulty sensors left out of the final set, ``count``, ``reasons``
        counts and ``cases`` with index, sensor, reason and the witnesses'
        peak ratio, `ftc.isolation_evidence`; ``signature``, for cases
        run with the bank's predicted decision,
        `ftc.hfv.casestudy.signature_prediction`: ``cases``, how many it
        calls ``isolable``, how many of those were decided right
        (``correct``, ``share_correct``), how often it ``agree``-s with
        the simulated decision, and the ``not_isolable`` cases, or None);
        ``detection``
        (``delays`` statistics, ``within_1s`` share, ``missed``);
        ``false_alarms`` (``count``, ``cases``, ``rate``, ``wilson95``);
        ``early_decisions`` (``count``, ``cases``: index, time, sensors);
        ``estimation`` (relative RMSE statistics ``per_sensor`` and
        ``per_set``, and beside them, where the cases carry the accuracy
        bounds, the median relative lower bound per set,
        ``bound_per_set``, and that from the samples after the onset
        alone, ``onset_per_set``, each with its count of cases not
        estimable from the samples); ``tracking`` (FTC/nominal and, when measured,
        FTC/fault-free ratios for V and h); ``failures`` (index, error).

    Examples
    --------
    >>> rows = [{'index': 0, 'status': 'ok', 'case.faulty': ['V'],
    ...          'case.onset.V': 20.0, 'case.amplitude.V': 30.0,
    ...          'detection.alarm_time': 20.2, 'isolation.sensors': ['V'],
    ...          'isolation.decision_time': 21.0,
    ...          'estimation.fault_rmse.V': 0.3},
    ...         {'index': 1, 'status': 'failed', 'error': 'boom'}]
    >>> s = hfv.campaign_report.summarise(rows)
    >>> s['isolation']['share_correct'], s['detection']['within_1s']
    (1.0, 1.0)
    >>> s['estimation']['per_sensor']['V']['median'], s['failures']
    (0.01, [{'index': 1, 'error': 'boom'}])
    """
    rows = table if isinstance(table, list) else table.to_dict('records')
    rows = sorted(rows, key=lambda r: r['index'])
    ok = [r for r in rows if r.get('status') == 'ok']
    failed = [dict(index=int(r['index']), error=_get(r, 'error'))
              for r in rows if r.get('status') != 'ok']
    confusion, correct, statuses = {}, 0, {}
    # What the bank's signature predicts (cases run with it).
    sig = dict(cases=0, isolable=0, correct=0, agree=0, not_isolable=[])
    delays, within, missed, n_faulty = [], 0, 0, 0
    alarms_false, early, left_out = [], [], []
    rel_sensor, rel_set = {}, {}
    bound_set: dict[str, list] = {}
    onset_set: dict[str, list] = {}
    ratios = {f"{kind}_{s}": [] for kind in ('nominal', 'faultfree')
              for s in ('V', 'h')}
    for r in ok:
        faulty = _get(r, 'case.faulty') or []
        truth = set_label(faulty)
        decided = set_label(_get(r, 'isolation.sensors'))
        confusion.setdefault(truth, {}).setdefault(decided, 0)
        confusion[truth][decided] += 1
        correct += truth == decided
        predicted = _get(r, 'isolation.signature.isolable')
        if predicted is not None:
            expect = set_label(_get(r, 'isolation.signature.sensors'))
            sig['cases'] += 1
            sig['agree'] += expect == decided
            if predicted:
                sig['isolable'] += 1
                sig['correct'] += truth == decided
            else:
                sig['not_isolable'].append(dict(
                    index=int(r['index']), faulty=truth, predicted=expect,
                    decided=decided))
        status = _get(r, 'isolation.status')
        if status is not None:
            statuses[status] = statuses.get(status, 0) + 1
        onsets = _onsets(r)
        first = min(onsets.values(), default=math.inf)
        for s in faulty:
            reason = _get(r, f"isolation.missed.{s}")
            if reason is not None:
                left_out.append(dict(
                    index=int(r['index']), sensor=s, reason=reason,
                    peak=_get(r, f"isolation.evidence.{s}.peak")))
        alarm = _get(r, 'detection.alarm_time')
        n_false = _get(r, 'detection.false_alarms') or 0
        if (alarm is not None and alarm < first) or n_false > 0:
            alarms_false.append(int(r['index']))
        if faulty:
            n_faulty += 1
            delay = _get(r, 'detection.delay')
            if delay is None and alarm is not None and alarm >= first:
                delay = alarm - first
            if delay is None and alarm is None:
                missed += 1
            if delay is not None:
                delays.append(delay)
                within += delay <= 1.0
        timeline = _get(r, 'isolation.timeline')
        if timeline is None and _get(r, 'isolation.sensors'):
            timeline = [dict(time=_get(r, 'isolation.decision_time'),
                             sensors=_get(r, 'isolation.sensors'))]
        for entry in timeline or []:
            t, named = entry.get('time'), entry.get('sensors') or []
            if t is None:
                continue
            # Named before its own fault's onset: a sensor that never
            # fails is named before its (absent) onset at any time.
            bad = [s for s in named if t < onsets.get(s, math.inf)]
            if bad:
                early.append(dict(index=int(r['index']), time=t,
                                  sensors=sorted(bad)))
        for s in faulty:
            err, amp = _get(r, f"estimation.fault_rmse.{s}"), \
                _get(r, f"case.amplitude.{s}")
            if err is None or not amp:
                continue
            rel_sensor.setdefault(s, []).append(err / amp)
            rel_set.setdefault(truth, []).append(err / amp)
            # The lower bounds beside it (cases run with them): None for a
            # set not estimable from the samples.
            if _get(r, 'estimation.bound_set') is not None:
                for key, into in (('bound', bound_set),
                                  ('bound_from_onset', onset_set)):
                    b = _get(r, f"estimation.{key}.{s}")
                    into.setdefault(truth, []).append(
                        math.inf if b is None else b / amp)
        for s in ('V', 'h'):
            ftc_ = _get(r, f"tracking.ftc.{s}_rmse")
            for ref in ('nominal', 'faultfree'):
                other = _get(r, f"tracking.{ref}.{s}_rmse")
                if ftc_ is not None and other:
                    ratios[f"{ref}_{s}"].append(ftc_ / other)
    n = len(ok)
    labels = sorted(set(confusion) | {d for row in confusion.values()
                                      for d in row},
                    key=lambda x: (x == 'none', x.count('+'), x))
    lo, hi = wilson(len(alarms_false), n)
    return dict(
        cases=len(rows), ok=n, failed=len(failed),
        isolation=dict(labels=labels, confusion=confusion,
                       correct=correct,
                       share_correct=correct / n if n else None,
                       status=statuses or None,
                       signature=dict(sig, share_correct=sig['correct'] /
                                      sig['isolable'] if sig['isolable']
                                      else None) if sig['cases'] else None,
                       missed=dict(count=len(left_out), reasons=dict(
                           sorted(Counter(e['reason'] for e in left_out)
                                  .items())), cases=left_out)),
        detection=dict(faulty_cases=n_faulty, delays=_stats(delays),
                       within_1s=within / n_faulty if n_faulty else None,
                       missed=missed),
        false_alarms=dict(count=len(alarms_false), cases=alarms_false,
                          rate=len(alarms_false) / n if n else None,
                          wilson95=[lo, hi]),
        early_decisions=dict(count=len(early), cases=early),
        estimation=dict(
            per_sensor={s: _stats(v) for s, v in sorted(rel_sensor.items())},
            per_set={k: _stats(v) for k, v in sorted(rel_set.items())},
            bound_per_set={k: _bound_stats(v)
                           for k, v in sorted(bound_set.items())},
            onset_per_set={k: _bound_stats(v)
                           for k, v in sorted(onset_set.items())}),
        tracking={k: _stats(v) for k, v in ratios.items() if v},
        failures=failed)


# ---------------------------------------------------------------- figures

def _png(fig):
    buf = io.BytesIO()
    fig.savefig(buf, format='png', dpi=100)
    return base64.b64encode(buf.getvalue()).decode('ascii')


def figures(table, summary):
    """The report's figures as base64 PNG (name -> text)."""
    from matplotlib.figure import Figure
    rows = table if isinstance(table, list) else table.to_dict('records')
    ok = [r for r in rows if r.get('status') == 'ok']
    out = {}
    iso = summary['isolation']
    labels = iso['labels']
    if labels:
        truth = [t for t in labels if t in iso['confusion']]
        M = np.array([[iso['confusion'][t].get(d, 0) for d in labels]
                      for t in truth])
        fig = Figure(figsize=(1.2 + 0.55 * len(labels),
                              1.0 + 0.4 * len(truth)), layout='constrained')
        ax = fig.add_subplot()
        im = ax.imshow(M, cmap='Blues', aspect='auto')
        ax.set_xticks(range(len(labels)), labels, rotation=60, ha='right')
        ax.set_yticks(range(len(truth)), truth)
        for (i, j), v in np.ndenumerate(M):
            if v:
                ax.text(j, i, str(v), ha='center', va='center',
                        color='w' if v > M.max() / 2 else 'k', fontsize=8)
        ax.set_xlabel('decided set')
        ax.set_ylabel('true faulty set')
        fig.colorbar(im, ax=ax, shrink=0.8, label='cases')
        out['confusion'] = _png(fig)
    delays = []
    for r in ok:
        d = _get(r, 'detection.delay')
        onset = min(_onsets(r).values(), default=math.inf)
        a = _get(r, 'detection.alarm_time')
        if d is None and a is not None and a >= onset:
            d = a - onset
        if d is not None:
            delays.append(d)
    if delays:
        fig = Figure(figsize=(6, 2.8), layout='constrained')
        ax = fig.add_subplot()
        ax.hist(delays, bins=min(30, max(5, len(delays) // 2)), color='C0')
        ax.axvline(1.0, color='k', ls='--', lw=0.8, label='1 s')
        ax.set_xlabel('detection delay after the first onset [s]')
        ax.set_ylabel('cases')
        ax.legend()
        out['delay'] = _png(fig)
    per = {}
    for r in ok:
        for s in _get(r, 'case.faulty') or []:
            err, amp = _get(r, f"estimation.fault_rmse.{s}"), \
                _get(r, f"case.amplitude.{s}")
            if err is not None and amp:
                per.setdefault(s, []).append(err / amp)
    if per:
        fig = Figure(figsize=(6, 2.8), layout='constrained')
        ax = fig.add_subplot()
        names = sorted(per)
        ax.boxplot([per[s] for s in names], tick_labels=names)
        vals = np.concatenate([per[s] for s in names])
        if vals.min() > 0 and vals.max() > 10 * vals.min():
            ax.set_yscale('log')
        ax.set_ylabel('fault RMSE / amplitude')
        ax.grid(alpha=0.3)
        out['estimation'] = _png(fig)
    return out


def _fmt(value, spec='.3g'):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return 'n/a'
    if isinstance(value, (int, float, np.floating)):
        return format(value, spec)
    return str(value)


def write(table: pd.DataFrame, spec: Mapping[str, Any],
          designs: Mapping[str, Any], out: str | Path) -> dict[str, Any]:
    """Write ``summary.json`` and ``campaign.html`` to `out`; return summary.

    Parameters
    ----------
    table : pandas.DataFrame
    spec : dict
        The campaign spec (`ftc.hfv.campaign.parse_spec`).
    designs : dict
        The design record (``designs.json``).
    out : str or pathlib.Path
    """
    import jinja2
    out = Path(out)
    summary = summarise(table)
    summary['spec'] = spec['name']
    summary['designs'] = {k: dict(feasible=v.get('feasible'),
                                  design_s=v.get('design_s'),
                                  error=v.get('error'))
                          for k, v in designs.items()}
    (out / 'summary.json').write_text(json.dumps(summary, indent=1))
    rows = table.to_dict('records')
    cases = [dict(index=int(r['index']), status=r['status'],
                  truth=set_label(_get(r, 'case.faulty')),
                  kinds=', '.join(f"{k[len('case.kind.'):]}: {v}"
                                  for k, v in r.items()
                                  if k.startswith('case.kind.') and
                                  _get(r, k) is not None),
                  decided=set_label(_get(r, 'isolation.sensors')),
                  missed=', '.join(
                      f"{k[len('isolation.missed.'):]} ({v})"
                      for k, v in r.items()
                      if k.startswith('isolation.missed.') and
                      _get(r, k) is not None),
                  alarm=_get(r, 'detection.alarm_time'),
                  wall=_get(r, 'wall_s'), command=r.get('command', ''),
                  error=_get(r, 'error') or '')
             for r in rows]
    env = jinja2.Environment(
        loader=jinja2.PackageLoader('ftc.hfv', 'templates'),
        autoescape=jinja2.select_autoescape(['html']))
    env.filters['num'] = _fmt
    html = env.get_template('campaign.html').render(
        spec=spec, summary=summary, images=figures(table, summary),
        cases=cases, designs=designs,
        spec_json=json.dumps(spec, indent=1))
    (out / 'campaign.html').write_text(html)
    return summary
