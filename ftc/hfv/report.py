"""Outputs of a case-study run: results.json, figures, report.html.

`write_outputs` writes the figures matching the paper's Figs 3-7 as PNG,
the metrics as ``results.json`` and a self-contained ``report.html``
(figures embedded) rendered by jinja2 with autoescaping: the model and its
operating points, each LMI with status, margin and time, the gains, the
closed-loop eigenvalues of each rule, the FDI timeline, the metrics and
the scenario.
"""

import base64
import io
import json
from pathlib import Path

import jinja2
import numpy as np

__all__ = ['write_outputs', 'make_figures']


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


def make_figures(case):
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


def _design_rows(case):
    rows = []
    for key, rec in case.designs.items():
        rows.append(dict(name=key, feasible=rec['feasible'],
                         margin=rec.get('margin'), time=rec['solve_time_s'],
                         error=rec.get('error', '')))
    return rows


def _number(value, spec='.4g'):
    """Template filter: a number, or 'n/a' for a figure not measured."""
    return 'n/a' if value is None else format(value, spec)


def write_outputs(results, case, out):
    """Write results.json, the PNG figures and report.html to `out`.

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
        Paths of the written files.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {'results': out / 'results.json'}
    paths['results'].write_text(json.dumps(results, indent=2,
                                           default=_json_default))
    figs = make_figures(case)
    images = {}
    for name, fig in figs.items():
        data = _png(fig)
        (out / f"{name}.png").write_bytes(data)
        paths[name] = out / f"{name}.png"
        images[name] = base64.b64encode(data).decode('ascii')
    model = case.model
    nominal = case.method.nominal
    eigs = []
    if nominal is not None:
        for rule, K in zip(model.rules, nominal.gains['K']):
            lam = np.linalg.eigvals(rule.A - rule.B @ K)
            eigs.append(dict(rule=rule.name, eig=", ".join(
                f"{z.real:.3g}{z.imag:+.3g}j" for z in lam)))
    env = jinja2.Environment(
        loader=jinja2.PackageLoader('ftc.hfv', 'templates'),
        autoescape=jinja2.select_autoescape(['html']))
    env.filters['num'] = _number
    html = env.get_template('report.html').render(
        results=results, scenario=case.scenario, designs=_design_rows(case),
        images=images, eigs=eigs,
        gains=[dict(rule=r.name, K=np.array2string(K, precision=4))
               for r, K in zip(model.rules, nominal.gains['K'])]
        if nominal is not None else [],
        points=[dict(V=x[0], h=x[2], alpha=x[3], de=u[0], dT=u[1],
                     mu=rule.lipschitz)
                for (x, u), rule in zip(case.info['points'], model.rules)],
        observers=[dict(name=o.name, method=o.method, reason=o.reason)
                   for o in case.bank],
        scenario_json=json.dumps(case.scenario, indent=2,
                                 default=_json_default))
    paths['report'] = out / 'report.html'
    paths['report'].write_text(html)
    return paths
