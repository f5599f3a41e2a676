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


def make_figures(case):
    """The five figures (name -> matplotlib Figure).

    Parameters
    ----------
    case : types.SimpleNamespace
        A `ftc.hfv.run_case` case (with its ``responses``).
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from ..metrics import signal

    resp, nom = case.responses['ftc'], case.responses['nominal']
    t = np.asarray(resp.time)
    x_ref = case.info['x_ref']
    onsets = sorted({f.onset for items in case.faults.values()
                     for f in items})
    figs = {}

    def marks(ax):
        for on in onsets:
            ax.axvline(on, color='0.6', lw=0.8, ls=':')
        ax.set_xlabel('t [s]')
        ax.grid(alpha=0.3)

    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(t, np.maximum(signal(resp, 'det_reval'), 1e-4),
            label='evaluated residual (per-sensor: largest over threshold)')
    ax.plot(t, signal(resp, 'det_J'), 'k--', label='threshold J')
    ax.set_yscale('log')
    ax.legend()
    marks(ax)
    ax.set_title('Fig 3: detection residual and threshold')
    figs['fig3_detection'] = fig

    fig, ax = plt.subplots(figsize=(10, 3.6))
    observers = case.loops['ftc'].blocks['isolation'].observers
    for m, obs in enumerate(observers):
        name = "not " + "&".join(case.sensors[k] for k in obs.faulty)
        ax.plot(t, np.maximum(signal(resp, f"iso_r[{m}]"), 1e-4), lw=1.0,
                label=name)
    ax.axhline(1.0, color='k', ls='--', lw=0.9, label='threshold')
    ax.set_yscale('log')
    ax.set_ylabel('residual / threshold')
    ax.legend(loc='upper left', bbox_to_anchor=(1.01, 1.0), fontsize=7)
    marks(ax)
    ax.set_title('Fig 4: isolation observers (largest channel over its '
                 'threshold)')
    figs['fig4_isolation'] = fig

    fig, axes = plt.subplots(1, 2, figsize=(10, 3))
    for ax, s in zip(axes, ('V', 'h')):
        truth = np.array([sum(f.value(tk, 0.0) for f in case.faults.get(
            s, [])) for tk in t])
        ax.plot(t, signal(resp, f"est_xfw_{s}"), label=f"estimate of f_{s}")
        ax.plot(t, truth, 'k--', label='fault')
        ax.set_title(f"Fig 5: fault on {s}")
        ax.legend()
        marks(ax)
    figs['fig5_faults'] = fig

    fig, axes = plt.subplots(1, 2, figsize=(10, 3))
    for ax, (name, label) in zip(axes, (('pi_dhat', 'PI observer'),
                                        ('est_dhat', 'adaptive observer'))):
        ax.plot(t, case.disturbance(t), 'k--', label='d(t)')
        ax.plot(t, signal(resp, name), label=label)
        ax.set_title(f"Fig 6: disturbance, {label}")
        ax.legend()
        marks(ax)
    figs['fig6_disturbance'] = fig

    fig, axes = plt.subplots(1, 2, figsize=(10, 3))
    yd = case.scenario['desired']
    for ax, s, k in zip(axes, ('V', 'h'), (0, 2)):
        ax.plot(t, x_ref[k] + signal(nom, f"y_{s}"), label='nominal control')
        ax.plot(t, x_ref[k] + signal(resp, f"y_{s}"), label='FTC')
        ax.axhline(x_ref[k] + yd[k], color='k', ls='--', lw=0.8,
                   label='command')
        ax.set_title(f"Fig 7: {s} ({'m/s' if s == 'V' else 'm'})")
        ax.legend()
        marks(ax)
    figs['fig7_tracking'] = fig
    for f in figs.values():
        f.tight_layout()
    return figs


def _png(fig):
    buf = io.BytesIO()
    fig.savefig(buf, format='png', dpi=110)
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
    import matplotlib.pyplot as plt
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
        plt.close(fig)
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
