"""Outputs of a case-study run: results.json, figures, report.html.

`write_outputs` writes the figures matching the paper's Figs 3-7 as PNG
(200 dpi), the metrics as ``results.json``, the scenario that ran as
``scenario.toml`` and a self-contained ``report.html`` (figures embedded)
rendered by jinja2 with autoescaping, for a colleague who did not run it:
provenance (date, versions, commit, the paper's citation), the model and
its operating points, each design with its conditions (as equations,
rendered offline by the KaTeX copy in ``templates/katex``, inlined with
its fonts: see `ftc.hfv._equations`), status, relative
margin and why it failed (a structural verdict of the analysis or the
solver), the gains, the thresholds of every observer and sensor, the
eigenvalues of the observers and of the closed loop of each rule before
and after the structure switch, the bank's detectability table, the
decision timeline, the metrics with their units and the scenario.

Numbers, lists, booleans and complex numbers are formatted for reading
(`fmt`): no Python representation reaches the page.

`write_exports` (called by `write_outputs`) writes what a colleague loads
back: ``designs.npz`` (every gain, decision matrix and threshold, by
name), ``designs.json`` (their index: shape, unit, what) and
``timeseries.parquet`` (time, inputs and outputs of both loops).
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import TYPE_CHECKING

import base64
import datetime
import functools
import io
import json
import platform
import re
import subprocess
from pathlib import Path
from typing import Any

import jinja2
import markupsafe
import numpy as np

from design._parallel import forked_map

from ._equations import design_equations, threshold_equations
from .scenario import NOISE_FLOOR, SENSORS

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ['write_outputs', 'write_exports', 'make_figures', 'provenance',
           'scenario_toml', 'fmt', 'CITATION']


#: Where the bundled KaTeX (MIT licence, version in its README) lives.
_KATEX = Path(__file__).resolve().parent / 'templates' / 'katex'
_FONT_SRC = re.compile(r'src:url\(fonts/([\w-]+)\.woff2\) format\("woff2"\)'
                       r'(?:,url\([^)]*\) format\("[\w-]+"\))*')


@functools.lru_cache(maxsize=1)
def _katex():
    """KaTeX's script, its auto-render extension and its style sheet with
    the fonts inlined as data URIs: the report renders its equations
    without a network."""
    def font(match):
        data = (_KATEX / 'fonts' / f"{match.group(1)}.woff2").read_bytes()
        return ('src:url(data:font/woff2;base64,' +
                base64.b64encode(data).decode('ascii') + ') format("woff2")')
    css, n = _FONT_SRC.subn(font, (_KATEX / 'katex.min.css').read_text())
    if n == 0 or 'url(fonts/' in css:
        raise RuntimeError("the bundled KaTeX style sheet has an unexpected "
                           "form: its fonts could not be inlined")
    js = (_KATEX / 'katex.min.js').read_text()
    auto = (_KATEX / 'auto-render.min.js').read_text()
    if '</script' in js + auto or '</style' in css:
        raise RuntimeError("the bundled KaTeX cannot be inlined")
    return dict(css=css, js=js, autorender=auto)


def _json_default(obj):
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, complex):
        return [obj.real, obj.imag]
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


#: Units of the five sensors (the case study's SI units).
UNITS = dict(V='m/s', gamma='rad', h='m', alpha='rad', q='rad/s')

#: Resolution of the PNG figures (print quality).
DPI = 200


def make_figures(case: SimpleNamespace) -> dict[str, Figure]:
    """The five figures of the paper's Figs 3-7 (name -> Figure).

    The figures are `matplotlib.figure.Figure` objects made without
    pyplot: the caller's backend and pyplot state are left alone (in a
    notebook they display inline; save them with ``fig.savefig``).

    Parameters
    ----------
    case : types.SimpleNamespace
        A `ftc.hfv.run_case` case (with its ``responses``).

    Returns
    -------
    dict
        ``fig3_detection``, ``fig4_isolation``, ``fig5_faults``,
        ``fig6_disturbance``, ``fig7_tracking``.
    """
    from ..metrics import signal
    from ..plotting import mark_onsets, new_figure

    resp, nom = case.responses['ftc'], case.responses['nominal']
    t = np.asarray(resp.time)
    x_ref = case.info['x_ref']
    onsets = sorted({f.onset for items in case.faults.values()
                     for f in items})
    switch = case.scenario['structure']['switch_time'] \
        if case.scenario['structure']['kind'] != 'none' else None
    figs = {}

    def finish(ax, legend=True):
        mark_onsets(ax, onsets)
        if switch is not None and switch <= t[-1]:
            ax.axvline(switch, color='C7', lw=0.9, ls='-.',
                       label='structure switch')
        ax.set_xlabel('t [s]')
        ax.grid(alpha=0.3)
        if legend:
            ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0),
                      fontsize=8, borderaxespad=0.0)

    fig, ax = new_figure(8, 3)
    bounds = case.scenario['diagnosis']['thresholds'] == 'bounds'
    ax.plot(t, np.maximum(signal(resp, 'det_reval'), 1e-4),
            label='evaluated residual:\nlargest ratio to its\nsensor\'s '
            'threshold' if bounds else 'evaluated residual norm')
    ax.plot(t, signal(resp, 'det_J'), 'k--', label='threshold J')
    ax.set_yscale('log')
    ax.set_ylabel('residual / threshold' if bounds else
                  'residual norm (sensor units)')
    finish(ax)
    ax.set_title('Fig 3: detection residual and threshold', fontsize=10)
    figs['fig3_detection'] = fig

    fig, ax = new_figure(8, 3.6)
    observers = case.loops['ftc'].blocks['isolation'].observers
    for m, obs in enumerate(observers):
        name = "not " + "&".join(case.sensors[k] for k in obs.faulty)
        ax.plot(t, np.maximum(signal(resp, f"iso_r[{m}]"), 1e-4), lw=1.0,
                label=name)
    ax.axhline(1.0, color='k', ls='--', lw=0.9, label='threshold')
    ax.set_yscale('log')
    ax.set_ylabel('residual / threshold')
    finish(ax)
    ax.set_title('Fig 4: isolation observers (largest channel over its '
                 'threshold; fired above 1)', fontsize=10)
    figs['fig4_isolation'] = fig

    fig, axes = new_figure(8, 5, nrows=2, sharex=True)
    for ax, s in zip(axes, ('V', 'h')):
        y = signal(resp, f"y_{s}")
        truth = np.array([sum(f.value(tk, yk) for f in case.faults.get(
            s, [])) for tk, yk in zip(t, y)])
        ax.plot(t, signal(resp, f"est_xfw_{s}"), label=f"estimate of f_{s}")
        ax.plot(t, truth, 'k--', lw=1.0, label=f"true fault f_{s}")
        ax.set_ylabel(f"fault on {s} [{UNITS[s]}]")
        finish(ax)
    axes[0].set_xlabel('')
    axes[0].set_title('Fig 5: sensor fault estimates', fontsize=10)
    figs['fig5_faults'] = fig

    fig, axes = new_figure(8, 5, nrows=2, sharex=True)
    for ax, (name, label) in zip(axes, (('pi_dhat', 'PI observer'),
                                        ('est_dhat', 'adaptive observer'))):
        ax.plot(t, case.disturbance(t), 'k--', lw=1.0, label='true d(t)')
        ax.plot(t, signal(resp, name), label=f"estimate, {label}")
        ax.set_ylabel('disturbance d')
        finish(ax)
    axes[0].set_xlabel('')
    axes[0].set_title('Fig 6: disturbance estimates (PI observer, top; '
                      'adaptive observer, bottom)', fontsize=10)
    figs['fig6_disturbance'] = fig

    fig, axes = new_figure(8, 5, nrows=2, sharex=True)
    yd = case.scenario['desired']
    for ax, s, k in zip(axes, ('V', 'h'), (0, 2)):
        ax.plot(t, x_ref[k] + signal(nom, f"y_{s}"), label='nominal control')
        ax.plot(t, x_ref[k] + signal(resp, f"y_{s}"), label='FTC')
        ax.axhline(x_ref[k] + yd[k], color='k', ls='--', lw=0.8,
                   label='command')
        ax.set_ylabel(f"{s} [{UNITS[s]}]")
        finish(ax)
    axes[0].set_xlabel('')
    axes[0].set_title('Fig 7: tracking of V and h, nominal control and FTC',
                      fontsize=10)
    figs['fig7_tracking'] = fig
    return figs


def _png(fig):
    buf = io.BytesIO()
    fig.savefig(buf, format='png', dpi=DPI)
    return buf.getvalue()


#: The paper whose method and case study the toolbox implements.
CITATION = ("Fuzzy adaptive fault diagnosis and compensation for variable "
            "structure hypersonic vehicle with multiple faults. PLoS ONE, "
            "2021.")

#: Distributions whose versions the report records.
VERSIONED = ('fuzzyftc', 'control', 'picos', 'clarabel', 'numpy', 'scipy',
             'matplotlib')


def _git_commit():
    """The checkout's commit (with ``+dirty``), or None outside a checkout."""
    root = Path(__file__).resolve().parents[2]
    if not (root / '.git').exists():
        return None
    try:
        head = subprocess.run(['git', 'rev-parse', 'HEAD'], cwd=root,
                              capture_output=True, text=True, timeout=10,
                              check=True).stdout.strip()
        dirty = subprocess.run(['git', 'status', '--porcelain',
                                '--untracked-files=no'], cwd=root,
                               capture_output=True, text=True, timeout=10,
                               check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ('+dirty' if dirty else '') if head else None


def provenance(solver: str = 'clarabel') -> dict[str, Any]:
    """When, with what and from which commit a report was made.

    Parameters
    ----------
    solver : str, optional
        The LMI solver of the run.

    Returns
    -------
    dict
        ``date`` (UTC, ISO 8601), ``python``, ``platform``, ``versions``
        (distribution -> version, None when not installed), ``commit``
        (None outside a git checkout), ``solver``, ``citation``.

    Examples
    --------
    >>> prov = hfv.report.provenance()
    >>> sorted(prov['versions'])[:3], 'PLoS ONE' in prov['citation']
    (['clarabel', 'control', 'fuzzyftc'], True)
    """
    from importlib import metadata
    versions = {}
    for name in VERSIONED:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return dict(
        date=datetime.datetime.now(datetime.timezone.utc).strftime(
            '%Y-%m-%d %H:%M:%S UTC'),
        python=platform.python_version(),
        platform=f"{platform.system()} {platform.machine()}",
        versions=versions, commit=_git_commit(), solver=solver,
        citation=CITATION)


def _toml_value(value):
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        value = float(value)
        if np.isnan(value):
            return 'nan'
        if np.isinf(value):
            return 'inf' if value > 0 else '-inf'
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple, np.ndarray)):
        return '[' + ', '.join(_toml_value(v) for v in value) + ']'
    raise TypeError(f"no TOML form for {type(value).__name__}")


def scenario_toml(sc: dict[str, Any]) -> str:
    """A checked scenario as TOML text that `parse_scenario` reads back.

    Every key the run used is written, defaults included; ``initial`` and
    ``desired`` as per-sensor tables, faults as ``[[faults]]`` tables.
    Keys whose value is None (not set) are left out.

    Parameters
    ----------
    sc : dict
        A checked scenario (`load_scenario`).

    Examples
    --------
    >>> import tomllib
    >>> sc = hfv.load_scenario('paper')
    >>> text = hfv.report.scenario_toml(sc)
    >>> hfv.parse_scenario(tomllib.loads(text)) == sc
    True
    """
    top, tables, arrays = [], [], []
    for key, value in sc.items():
        if value is None:
            continue
        if key in ('initial', 'desired') and len(value) == len(SENSORS):
            value = dict(zip(SENSORS, value))
        if isinstance(value, dict):
            lines = [f"[{key}]"] + [f"{k} = {_toml_value(v)}"
                                    for k, v in value.items()
                                    if v is not None]
            tables.append("\n".join(lines))
        elif isinstance(value, list) and value and \
                all(isinstance(v, dict) for v in value):
            for item in value:
                lines = [f"[[{key}]]"] + [f"{k} = {_toml_value(v)}"
                                          for k, v in item.items()
                                          if v is not None]
                arrays.append("\n".join(lines))
        elif isinstance(value, list) and not value:
            # An empty array of tables: TOML writes it as an empty array.
            top.append(f"{key} = []")
        else:
            top.append(f"{key} = {_toml_value(value)}")
    return "\n\n".join(["\n".join(top)] + tables + arrays) + "\n"


def _complex(z, spec='.4g'):
    z = complex(z)
    re_, im = z.real + 0.0, z.imag + 0.0          # no signed zeros
    if abs(im) <= 1e-12 * max(1.0, abs(re_)):
        return format(re_, spec)
    sign = '−' if im < 0 else '+'
    return f"{format(re_, spec)} {sign} {format(abs(im), spec)}j"


def fmt(value: object, spec: str = '.4g') -> str:
    """A value as text for the report: never a Python representation.

    None -> an em dash; booleans -> yes/no; complex -> ``a + bj`` (no
    signed zeros); sequences -> comma-separated; dicts -> ``k: v``;
    numpy scalars and arrays as numbers.

    Parameters
    ----------
    value : object
    spec : str, optional
        Format of the real numbers.

    Examples
    --------
    >>> fmt = hfv.report.fmt
    >>> fmt(['V', 'h']), fmt([complex(-0.0, 0.0), 0j]), fmt(True), fmt(None)
    ('V, h', '0, 0', 'yes', '—')
    >>> fmt(complex(-1, -2)), fmt({'V': 0.5, 'h': 2}), fmt(np.float64(1/3))
    ('-1 − 2j', 'V: 0.5, h: 2', '0.3333')
    """
    if value is None:
        return '—'
    if isinstance(value, (bool, np.bool_)):
        return 'yes' if value else 'no'
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return format(value + 0.0, spec) if np.isfinite(value) else \
            ('∞' if value > 0 else '−∞' if value < 0 else 'n/a')
    if isinstance(value, (complex, np.complexfloating)):
        return _complex(value, spec)
    if isinstance(value, str):
        return _clean(value)
    if isinstance(value, dict):
        return ', '.join(f"{k}: {fmt(v, spec)}" for k, v in value.items())
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple, set)):
        return ', '.join(fmt(v, spec) for v in value)
    return _clean(str(value))


_COMPLEX_LIST = re.compile(r'\[([^\[\]]*j[^\[\]]*)\]')


def _clean(text):
    """Python lists of complex numbers in a message, as readable text.

    The design routines' messages quote eigenvalues as Python reprs
    (``[0j, (-0+0j)]``); they become ``0 (2 modes)``.
    """
    def repl(match):
        try:
            items = [complex(x.strip().strip('()'))
                     for x in match.group(1).split(',')]
        except ValueError:
            return match.group(0)
        counts = {}
        for z in items:
            key = _complex(complex(round(z.real, 10), round(z.imag, 10)))
            counts[key] = counts.get(key, 0) + 1
        return ", ".join(f"{k} ({n} modes)" if n > 1 else k
                         for k, n in counts.items())
    return _COMPLEX_LIST.sub(repl, text)


#: What each family of designs is, in the paper's terms.
DESIGN_KINDS = {
    'theorem1': ("nominal controller", "Theorem 1, eq. (15): gains K_i "
                 "with a common P_c so that every rule's closed loop "
                 "(A_i - B_i K_i, with and without the structure terms) "
                 "decays"),
    'theorem2': ("detection observer", "Theorem 2, eq. (32): Lipschitz "
                 "observer gains H_i with a common P; the residual is "
                 "y - C x_hat"),
    'isolation_bank': ("isolation bank", "eq. (51): one observer per "
                       "hypothesis of m faulty sensors, each ignoring its "
                       "set (an observer of the observable part where the "
                       "kept sensors leave a mode unobservable)"),
    'theorem3': ("adaptive augmented observer", "Theorem 3, eqs. (57)-(70): "
                 "estimates the state, the decided set's sensor faults and "
                 "the disturbance"),
    'pi_observer': ("PI observer", "the constant-disturbance baseline the "
                    "adaptive observer is compared with"),
    'ftc': ("fault-tolerant controller", "eqs. (99), (102), (104): the "
            "closed loop with the compensated faults and the estimation "
            "error"),
}

_SOLVER_STATUS = re.compile(r'solver status: ([\w-]+)')


def _verdict(rec):
    """('verified' | 'structural' | 'solver' | 'verification', status)."""
    if rec.get('feasible'):
        return 'verified', 'verified'
    status = rec.get('status')
    error = rec.get('error', '') or ''
    # With several variants, the verdict of the last one tried.
    last = error.split(' | ')[-1]
    if status is None:
        found = _SOLVER_STATUS.findall(last)
        status = found[-1] if found else 'structural'
    if status == 'structural':
        return 'structural', status
    if status == 'verification':
        return 'verification', status
    return 'solver', status


def _result_of(md, key, labels):
    """The `DesignResult` (or list of them) behind a record key."""
    import design
    if key == 'theorem1':
        return md.nominal
    if key == 'theorem2':
        return md.detection
    if key == 'isolation_bank':
        return [o.result for o in md.bank.observers
                if o.result is not None] if md.bank is not None else None
    m = re.fullmatch(r'(\w+)\[(.+)\]', key)
    if not m:
        return None
    table = dict(theorem3=md.estimators, pi_observer=md.pi_observers,
                 ftc=md.ftc).get(m.group(1), {})
    for faulty, res in table.items():
        if design.set_name(faulty, labels) == m.group(2):
            return res
    return None


def _checks(res):
    if res is None:
        return []
    if isinstance(res, list):
        return [c for r in res for c in r.checks]
    return list(res.checks)


def _variables(res):
    if res is None or isinstance(res, list):
        return ''
    out = []
    for name, val in res.variables.items():
        shape = np.shape(val)
        out.append(name + (f" ({'×'.join(str(n) for n in shape)})"
                           if len(shape) > 0 and np.size(val) > 1 else ''))
    return ', '.join(out)


def _design_rows(case):
    md = case.method
    labels = list(md.labels)
    rows = []
    for key, rec in case.designs.items():
        family = key.split('[')[0]
        kind, explanation = DESIGN_KINDS.get(family, (family, ''))
        faulty = key[len(family) + 1:-1] if '[' in key else \
            rec.get('decided') if key == 'ftc' else None
        # The record's 'ftc' is the decided set's FTC design.
        res = _result_of(md, f"ftc[{rec['decided']}]" if key == 'ftc' and
                         rec.get('decided') else key, labels)
        checks = _checks(res)
        strict = [c for c in checks if c.strict]
        rel = [c.relative for c in strict if c.relative is not None]
        worst = max(strict, key=lambda c: c.margin, default=None)
        verdict, status = _verdict(rec)
        note = rec.get('error', '')
        if rec.get('rejected'):
            note = (f"variant {rec['variant']} kept; rejected before it: "
                    + " | ".join(rec['rejected']))
        if rec.get('scores') and rec.get('gamma_bounds'):
            kinds = rec.get('intensities') or [None] * len(rec['scores'])
            shown = ", ".join(
                f"{'Kalman ' + format(i, '.3g') if b is None else format(b, '.3g')}"
                f": {'none' if s_ is None else f'{s_:.3g}'}"
                for b, i, s_ in zip(rec['gamma_bounds'], kinds,
                                    rec['scores']))
            kept = (f"Kalman first stage (d-dot intensity "
                    f"{rec['intensity']:.3g}; departure D47)"
                    if rec.get('first_stage') == 'kalman' else
                    f"adaptation bound {rec['gamma_bound']:.3g}")
            note = (note + "; " if note else "") + (
                f"{kept} kept by predicted error (candidate: score, {shown}; "
                f"departure D44)")
        groups = {}
        for c in checks:
            g = groups.setdefault(c.condition, dict(
                condition=c.condition, strict=c.strict, rules=[],
                margin=-np.inf, relative=None))
            if c.rule is not None and str(c.rule) not in g['rules']:
                g['rules'].append(str(c.rule))
            g['margin'] = max(g['margin'], c.margin)
            if c.relative is not None:
                g['relative'] = c.relative if g['relative'] is None else \
                    max(g['relative'], c.relative)
        rows.append(dict(
            conditions=list(groups.values()),
            name=key, kind=kind + (f" for the faulty set {{{faulty.replace('&', ', ')}}}"
                                   if faulty else ''),
            explanation=explanation, verdict=verdict, status=status,
            margin=rec.get('margin'), relative=max(rel) if rel else None,
            worst=(f"{worst.condition}" + (f" [{worst.rule}]"
                                           if worst.rule is not None
                                           else '')) if worst else '',
            nchecks=len(checks), time=rec['solve_time_s'],
            variables=_variables(res), note=_clean(note)))
    return rows


def _matrix(M, spec='.4g'):
    """A matrix as rows of formatted numbers (for an HTML table)."""
    M = np.atleast_2d(np.asarray(M, dtype=float))
    return [[fmt(v, spec) for v in row] for row in M]


def _eig_text(lam):
    lam = np.asarray(lam, dtype=complex)
    # Round-off around a zero eigenvalue reads as 0, not as 4e-14.
    tiny = 1e-10 * max(1.0, float(np.max(np.abs(lam)))) if lam.size else 0
    lam = np.where(np.abs(lam.real) < tiny, 1j * lam.imag, lam)
    lam = np.where(np.abs(lam.imag) < tiny, lam.real + 0j, lam)
    lam = sorted(lam, key=lambda z: (z.real, abs(z.imag)))
    out, skip = [], set()
    for k, z in enumerate(lam):
        if k in skip:
            continue
        if abs(z.imag) > 1e-9 and k + 1 < len(lam) and \
                abs(lam[k + 1] - np.conj(z)) < 1e-8 * max(1, abs(z)):
            out.append(f"{fmt(z.real, '.3g')} ± {fmt(abs(z.imag), '.3g')}j")
            skip.add(k + 1)
        else:
            out.append(_complex(z, '.3g'))
    return ', '.join(out)


def _eigenvalues(case, decided=None):
    """Eigenvalues per rule, before and after the structure switch: the
    nominal closed loop, the detection observer's error dynamics, the
    decided set's augmented observer, and each bank observer's slowest."""
    model, md = case.model, case.method
    switched = case.scenario['structure']['kind'] != 'none'
    phases = [(0.0, 'before the switch')] + \
        ([(1.0, 'after the switch')] if switched else [])
    rows = []
    for active, when in phases:
        local = model.local_models(active)
        for rule, ss in zip(model.rules, local):
            A, B, C = (np.asarray(m) for m in (ss.A, ss.B, ss.C))
            i = model.rules.index(rule)
            if md.nominal is not None:
                K = md.nominal.gains['K'][i]
                rows.append(dict(system='closed loop A_i - B_i K_i',
                                 rule=rule.name, when=when,
                                 eig=_eig_text(np.linalg.eigvals(A - B @ K))))
            if md.detection is not None:
                H = md.detection.gains['H'][i]
                rows.append(dict(system='detection observer A_i + H_i C_i',
                                 rule=rule.name, when=when,
                                 eig=_eig_text(np.linalg.eigvals(A + H @ C))))
    est = md.estimators.get(decided) if decided else None
    if est is not None and 'M' in est.gains:
        for active, when in phases:
            for i, rule in enumerate(model.rules):
                M = est.gains['M'][i] + active * est.gains.get('M_s', 0.0)
                rows.append(dict(
                    system='augmented observer M_i + s M_s (decided set)',
                    rule=rule.name, when=when,
                    eig=_eig_text(np.linalg.eigvals(M))))
    bank = []
    if md.bank is not None:
        for o in md.bank.observers:
            hurwitz = [c for c in (o.result.checks if o.result else [])
                       if 'Hurwitz' in c.condition]
            bank.append(dict(name=o.name.replace('y_', ''), method=o.method,
                             slowest=', '.join(
                                 f"{c.rule}: {fmt(c.margin, '.3g')}"
                                 for c in hurwitz)))
    return rows, bank


def _thresholds(case, results):
    """Per-observer thresholds per sensor (and the detector's)."""
    sensors = list(case.sensors)
    th = results.get('thresholds') or {}
    rows = []
    det = th.get('detector')
    if det:
        rows.append(dict(observer='detector', values={
            sensors[k]: v for k, v in zip(det['outputs'], det['threshold'])},
            sensitivity={}))
    for name, b in (th.get('bank') or {}).items():
        rows.append(dict(observer='not ' + name, values={
            sensors[k]: v for k, v in zip(b['outputs'], b['threshold'])},
            sensitivity=dict(zip(sensors, b.get('sensitivity', [])))))
    # The mean test's thresholds (D46), after the others.
    for name, b in (th.get('bank') or {}).items():
        if 'mean_threshold' in b:
            rows.append(dict(observer=f"not {name}, mean test", values={
                sensors[k]: v for k, v in zip(b['outputs'],
                                              b['mean_threshold'])},
                sensitivity={}, test='mean', name='not ' + name))
    return sensors, rows


def _analysis(results):
    """The diagnosability verdicts of results.json as table rows."""
    an = results.get('analysis')
    if not an:
        return None
    rows = []
    for table, question in (('detectable', 'detectable'),
                            ('observer', 'observer ignoring it observes '
                             'the state'),
                            ('isolable', 'isolable'),
                            ('estimable', 'estimable')):
        for key, v in an.get(table, {}).items():
            rows.append(dict(question=question, key=key.replace('&', ' & '),
                             possible=v['possible'], margin=v['margin'],
                             reason=v['reason']))
    return dict(state_scale=an['state_scale'],
                output_scale=an['output_scale'], tol=an['tol'], rows=rows)


def _bank_isolability(results):
    """The bank's isolability from its signature (results.json's
    ``analysis.bank``) as table rows, and the case's own prediction."""
    table = (results.get('analysis') or {}).get('bank')
    if not table:
        return None

    def text(names):
        return '{' + ', '.join(names) + '}' if names else 'nothing'
    rows = [dict(key=key.replace('&', ' & '), isolable=v['isolable'],
                 decided=text(v['decided']), status=v['status'],
                 rival=text(v['rival']) if v['rival'] is not None else '',
                 gap=v['gap'])
            for key, v in table.items()]
    own = results['isolation'].get('signature')
    return dict(rows=rows, isolable=sum(r['isolable'] for r in rows),
                own=None if own is None else dict(
                    own, named=text(own['sensors'])))


def _bounds(results, scenario):
    """The accuracy bounds of results.json as table rows: per faulty set,
    and for the run's own faults beside their measured RMSE."""
    an = (results.get('analysis') or {}).get('bound')
    if not an or not an.get('sets'):
        return None
    opts = an['options']
    sets = []
    for name, row in an['sets'].items():
        for k, s in enumerate(row['at_delay']):
            sets.append(dict(
                set=name.replace('&', ' & ') if k == 0 else '',
                rows=len(row['at_delay']) if k == 0 else 0,
                estimable=row['estimable'], conditioning=row['conditioning'],
                sensor=s, unit=UNITS.get(s, ''), at_delay=row['at_delay'][s],
                from_onset=(row['from_onset'] or {}).get(s),
                history=(row['history'] or {}).get(s),
                relative=(row['relative'] or {}).get(s),
                floor_share=(row['floor_share'] or {}).get(s),
                reach=(row.get('reach') or {}).get(s),
                reach_relative=(row.get('reach_relative') or {}).get(s)))
    est = results['estimation']
    own = []
    amp = {}
    for f in scenario['faults']:
        amp[f['sensor']] = max(amp.get(f['sensor'], 0.0),
                               abs(f['magnitude']))

    def rel(v, s):
        return v / amp[s] if v is not None and amp.get(s) else None
    for s, err in est['fault_rmse'].items():
        b = (est.get('bound') or {}).get(s)
        o = (est.get('bound_from_onset') or {}).get(s)
        own.append(dict(sensor=s, unit=UNITS.get(s, ''), rmse=err, bound=b,
                        from_onset=o, amplitude=amp.get(s),
                        rmse_rel=rel(err, s), bound_rel=rel(b, s),
                        from_onset_rel=rel(o, s)))
    floor = dict(zip(SENSORS, opts.get('noise_floor', [])))
    noise = dict(zip(SENSORS, opts.get('noise', [])))
    return dict(sets=sets, own=own, set=est.get('bound_set'), options=opts,
                floor_ratio=NOISE_FLOOR,
                noise=[dict(sensor=s, unit=UNITS[s], used=noise.get(s),
                            floor=floor.get(s),
                            floored=s in opts.get('floored', []))
                       for s in SENSORS if s in noise])


def _number(value, spec='.4g'):
    """Template filter: a number, or an em dash for a figure not measured."""
    return fmt(value, spec)


def _units(case):
    d_unit = 'as d(t)'
    return dict(V='m/s', gamma='rad', h='m', alpha='rad', q='rad/s',
                d=d_unit)


def _unit_of(key, case):
    """Unit and meaning of an exported array, from its name."""
    parts = key.split('/')
    if parts[0] == 'thresholds':
        return ('sensor units: ' + ', '.join(
            f"{s} [{UNITS.get(s, '-')}]" for s in case.sensors),
            "threshold per sensor" + (
                " of the mean test (departure D46)" if parts[1:2] ==
                ['bank_mean'] else "") +
            " (NaN: the observer does not use it)")
    if 'gains' in parts:
        name = parts[parts.index('gains') + 1]
        if parts[0] == 'theorem1' and name == 'K':
            return ("input units per state unit (u = -K_i x, deviations)",
                    f"Theorem 1 gain of rule {_rule(parts, case)}")
        if name == 'H':
            return ("state units per output unit",
                    f"observer gain of rule {_rule(parts, case)}")
        if name.endswith('_solved'):
            return ("solver's (scaled) coordinates", f"gain {name}")
        return ("model units (deviations)", f"gain {name}")
    if 'variables' in parts:
        return ("solver's (scaled) coordinates",
                "decision variable " + parts[parts.index('variables') + 1])
    return ("model units (deviations)", "derived matrix " + parts[-1]
            if not parts[-1].isdigit() else "derived matrix " + parts[-2])


def _rule(parts, case):
    try:
        return case.model.rules[int(parts[-1])].name
    except (ValueError, IndexError):
        return 'all'


def write_exports(results: dict[str, Any], case: SimpleNamespace,
                  out: str | Path) -> dict[str, Path]:
    """Write designs.npz, designs.json and timeseries.parquet to `out`.

    ``designs.npz`` holds every array of every verified design under
    ``<design>/<group>/<name>[/<rule index>]`` (for example
    ``theorem1/gains/K/0``, ``isolation_bank/not V&h/gains/H/1``,
    ``theorem3[V&h]/gains/M/0``), and the thresholds under
    ``thresholds/detector``, ``thresholds/bank/not V&h`` and, with the
    mean test, ``thresholds/bank_mean/not V&h``;
    ``designs.json`` indexes them (shape, unit, meaning) with the rule,
    state, input and sensor names. ``timeseries.parquet`` has one row
    per output time: ``time`` and ``<loop>/<signal>`` for the inputs and
    outputs of the ``ftc`` and ``nominal`` loops.

    Parameters
    ----------
    results : dict
        Figures of merit of `ftc.hfv.run_case`.
    case : types.SimpleNamespace
        Its case (with its ``responses``).
    out : str or path-like
        Output directory (created when missing).

    Returns
    -------
    dict
        Paths of the written files (``designs``, ``index``,
        ``timeseries``).
    """
    import pandas as pd
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    md = case.method
    labels = list(md.labels)
    arrays = {}
    for key in case.designs:
        res = _result_of(md, key, labels)
        if key == 'isolation_bank' and md.bank is not None:
            for o in md.bank.observers:
                if o.result is not None:
                    name = o.name.replace('y_', '')
                    for k, v in o.result.arrays().items():
                        arrays[f"{key}/{name}/{k}"] = v
        elif res is not None and not isinstance(res, list):
            for k, v in res.arrays().items():
                arrays[f"{key}/{k}"] = v
    _, rows = _thresholds(case, results)
    for row in rows:
        vec = np.array([row['values'].get(s, np.nan) for s in case.sensors],
                       dtype=float)
        name = 'detector' if row['observer'] == 'detector' else \
            f"bank_mean/{row['name']}" if row.get('test') == 'mean' else \
            f"bank/{row['observer']}"
        arrays[f"thresholds/{name}"] = vec
    paths = dict(designs=out / 'designs.npz', index=out / 'designs.json',
                 timeseries=out / 'timeseries.parquet')
    np.savez_compressed(paths['designs'], **arrays)
    index = dict(
        file='designs.npz', load="numpy.load('designs.npz')[name]",
        rules=[r.name for r in case.model.rules],
        states=list(case.model.state_labels),
        inputs=list(case.model.input_labels),
        sensors=list(case.sensors),
        units={s: UNITS.get(s) for s in case.sensors},
        arrays={k: dict(shape=list(v.shape), dtype=str(v.dtype),
                        unit=_unit_of(k, case)[0],
                        what=_unit_of(k, case)[1])
                for k, v in arrays.items()})
    paths['index'].write_text(json.dumps(index, indent=1))
    columns = {}
    for kind, resp in case.responses.items():
        t = np.asarray(resp.time, dtype=float)
        columns.setdefault('time', t)
        for group in ('inputs', 'outputs'):
            names = list(getattr(resp, f"{group[:-1]}_labels"))
            data = np.asarray(getattr(resp, group)).reshape(len(names), -1)
            for name, row in zip(names, data):
                columns[f"{kind}/{name}"] = row
    pd.DataFrame(columns).to_parquet(paths['timeseries'], index=False)
    return paths


def write_outputs(results: dict[str, Any], case: SimpleNamespace,
                  out: str | Path, solver: str = 'clarabel',
                  workers: int = 1) -> dict[str, Path]:
    """Write results.json, the figures, scenario.toml, report.html and the
    exports of `write_exports`.

    Parameters
    ----------
    results : dict
        Figures of merit of `ftc.hfv.run_case`.
    case : types.SimpleNamespace
        Its case (with its ``responses``).
    out : str or path-like
        Output directory (created when missing).
    solver : str, optional
        The LMI solver of the run (for the provenance block).
    workers : int, optional
        Processes (forked) that render the figures side by side.

    Returns
    -------
    dict
        Paths of the written files.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {'results': out / 'results.json'}
    paths['results'].write_text(json.dumps(results, indent=2,
                                           default=_json_default))
    toml_text = scenario_toml(case.scenario)
    paths['scenario'] = out / 'scenario.toml'
    paths['scenario'].write_text(toml_text)
    figs = make_figures(case)
    names = list(figs)
    images = {}
    for name, data in zip(names, forked_map(lambda i: _png(figs[names[i]]),
                                            len(names), workers)):
        (out / f"{name}.png").write_bytes(data)
        paths[name] = out / f"{name}.png"
        images[name] = base64.b64encode(data).decode('ascii')
    model = case.model
    md = case.method
    nominal = md.nominal
    decided = tuple(sorted(case.sensors.index(s)
                           for s in results['isolation']['sensors'] or []))
    eigs, bank_eigs = _eigenvalues(case, decided or None)
    sensors, thresholds = _thresholds(case, results)
    gains = []
    if nominal is not None:
        gains += [dict(name=f"K of rule {r.name} (Theorem 1; u = -K x)",
                       rows=_matrix(K), cols=list(model.state_labels),
                       index=list(model.input_labels[:len(K)]))
                  for r, K in zip(model.rules, nominal.gains['K'])]
    if md.detection is not None:
        gains += [dict(name=f"H of rule {r.name} (detection observer)",
                       rows=_matrix(H), index=list(model.state_labels),
                       cols=list(case.sensors))
                  for r, H in zip(model.rules, md.detection.gains['H'])]
    more = []
    if md.bank is not None:
        for o in md.bank.observers:
            if o.result is None:
                continue
            kept = [case.sensors[k] for k in o.kept]
            for r, H in zip(model.rules, o.result.gains['H']):
                H = np.atleast_2d(H)
                more.append(dict(
                    name=f"H of rule {r.name}, observer "
                    f"{o.name.replace('y_', '')}" + (
                        " (on its observable part)"
                        if H.shape[0] != model.nstates else ""),
                    rows=_matrix(H), cols=kept[:H.shape[1]],
                    index=(list(model.state_labels)
                           if H.shape[0] == model.nstates else
                           [f"z{k + 1}" for k in range(H.shape[0])])))
    for label, table in (('augmented observer (Theorem 3)', md.estimators),
                         ('PI observer', md.pi_observers)):
        res = table.get(decided) if decided else None
        if res is None:
            continue
        for gname, value in res.gains.items():
            mats = value if isinstance(value, list) else [value]
            for k, M in enumerate(mats):
                M = np.atleast_2d(np.asarray(M, dtype=float))
                where = f" of rule {model.rules[k].name}" \
                    if isinstance(value, list) else ""
                more.append(dict(
                    name=f"{gname}{where}, {label} of the decided set",
                    rows=_matrix(M), cols=[str(j + 1)
                                           for j in range(M.shape[1])],
                    index=[str(i + 1) for i in range(M.shape[0])]))
    structure = None
    if md.bank is not None:
        S = np.asarray(md.bank.structure_matrix())
        structure = dict(cols=list(case.sensors), rows=[
            dict(name=o.name.replace('y_', ''), cells=[fmt(int(v)) for v in r])
            for o, r in zip(md.bank.observers, S)])
    iso = results['isolation']
    timeline = [dict(time=e['time'], sensors=fmt(e['sensors']) or 'none')
                for e in iso.get('timeline', [])]
    env = jinja2.Environment(
        loader=jinja2.PackageLoader('ftc.hfv', 'templates'),
        autoescape=jinja2.select_autoescape(['html']))
    env.filters['num'] = _number
    env.filters['fmt'] = fmt
    rows = _design_rows(case)
    counts = {}
    for row in rows:
        counts[row['verdict']] = counts.get(row['verdict'], 0) + 1
    html = env.get_template('report.html').render(
        verdicts=counts,
        results=results, scenario=case.scenario, designs=rows,
        images=images, eigs=eigs, bank_eigs=bank_eigs, gains=gains,
        more_gains=more,
        sensors=sensors, thresholds=thresholds, structure=structure,
        analysis=_analysis(results), bounds=_bounds(results, case.scenario),
        bank_iso=_bank_isolability(results), timeline=timeline, units=_units(case), prov=provenance(solver),
        points=[dict(V=x[0], h=x[2], alpha=x[3], de=u[0], dT=u[1],
                     mu=rule.lipschitz)
                for (x, u), rule in zip(case.info['points'], model.rules)],
        observers=[dict(name=o.name.replace('y_', ''), method=o.method,
                        reason=o.reason) for o in case.bank],
        scenario_toml=toml_text, equations=design_equations(case),
        threshold_equations=threshold_equations(case),
        katex={k: markupsafe.Markup(v) for k, v in _katex().items()})
    paths['report'] = out / 'report.html'
    paths['report'].write_text(html)
    paths.update(write_exports(results, case, out))
    return paths

