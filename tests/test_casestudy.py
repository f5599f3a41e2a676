"""The case study end to end on the paper's scenario (the winged cone's
IT2 T-S model); the nonlinear winged cone is in ``test_winged_cone.py`` and
its online thresholds in ``test_winged_cone_thresholds.py``.

Checked on ``paper``: every design of the method is solved and verified;
no alarm before the first fault at 20 s and one within 1 s of it; the
isolated pair is exactly V and h, decided after the onset; the fault
estimates are within 10 % of the amplitudes; the adaptive disturbance
estimate beats the PI observer by more than 2x, and the PI observer, a fair
baseline, estimates the disturbance to under a quarter of its RMS; FTC
tracking of V and h is more than 5x better than nominal control.
"""

import re

import numpy as np
import pytest

import design
import ftc
from ftc import hfv
from ftc.hfv import casestudy


@pytest.fixture(scope='module')
def paper_designs():
    return casestudy.design_case(hfv.load_scenario('paper'))


@pytest.fixture(scope='module')
def paper_run(paper_designs):
    return hfv.run_case(hfv.load_scenario('paper'), designs=paper_designs)


def test_every_design_of_the_method_is_verified(paper_run):
    results, case = paper_run
    d = results['design']
    for key in ('theorem1', 'theorem2', 'isolation_bank', 'theorem3[V&h]',
                'ftc[V&h]'):
        assert d[key]['feasible'], key
        assert d[key]['solve_time_s'] >= 0
    assert d['isolation_bank']['observers']['not y_V&y_h'] == \
        'observable part'
    assert results['isolation']['isolable']


def test_theorem3_and_ftc_for_the_sets_whose_q_fault_hides_the_disturbance(
        paper_run):
    d = paper_run[0]['design']
    # The pitch disturbance drives q-dot: with the q sensor faulty the
    # paper's block-diagonal form has no solution; the coupled one does.
    for name in ('q', 'V&q', 'gamma&q', 'h&q', 'alpha&q'):
        assert d[f'theorem3[{name}]']['feasible'], name
        assert d[f'theorem3[{name}]']['form'] == 'coupled', name
        assert d[f'ftc[{name}]']['feasible'], name
    # Where d reaches the law the paper's form is kept.
    for name in ('V&h', 'V', 'gamma&alpha'):
        assert d[f'theorem3[{name}]']['form'] == 'diagonal', name
        assert d[f'ftc[{name}]']['feasible'], name


def test_each_estimator_keeps_the_adaptation_bound_it_predicts_best(
        paper_run):
    # Departure D44: every bound of diagnosis.adaptation_bounds is designed
    # (until one is not reached), and the one with the smallest predicted
    # error is kept.  With gamma and h faulty, h is integrated from the
    # flight path the disturbance moves, so the faster law's better
    # disturbance estimate is worth its noise.
    d = paper_run[0]['design']
    bounds = hfv.load_scenario('paper')['diagnosis']['adaptation_bounds']
    nb = len(bounds)
    rec = d['theorem3[gamma&h]']
    assert rec['gamma_bound'] > bounds[0] and rec['first_stage'] == 'lmi'
    scores = rec['scores'][:nb]
    assert None not in scores
    assert rec['scores'][rec['choice']] <= min(scores) * 1.01
    assert scores[0] > 2 * min(scores)
    # The Kalman first stages (D47) follow the bounds in each group; the
    # law reads gamma&h's disturbance directly, where a Kalman filter's
    # gains would make the block's filtered derivative unstable, so they
    # are refused before any solve.
    assert rec['gamma_bounds'][nb:] == [None] * (len(rec['scores']) - nb)
    assert rec['scores'][nb:] == [None] * (len(rec['scores']) - nb)
    # The reduction of V&h leaves a mode at rest: no stationary error to
    # rank by, so the first bound is kept.
    assert d['theorem3[V&h]']['gamma_bound'] == bounds[0]
    assert d['theorem3[V&h]']['scores'][0] is None
    # A coupled design below its bound ends the search among the bounds;
    # the Kalman stages are still tried (only the slowest is stable in the
    # block, and it scores worse).
    rec = d['theorem3[q]']
    assert rec['form'] == 'coupled' and rec['scores'][1:nb] == [None, None]
    assert rec['first_stage'] == 'lmi' and rec['scores'][nb] > \
        rec['scores'][0]


def test_each_fault_is_located_on_its_own_channel_at_once(paper_run):
    # `isolation.located`: when each observer that keeps a sensor first
    # had that sensor's channel over its threshold.  A fault enters its
    # own sensor's residual directly: V's (20 s) in all six observers that
    # keep V within 0.05 s, h's (25 s) in the two that keep h and were
    # quiet until then (those ignoring V and gamma, V and q) within 0.05 s.
    results, case = paper_run
    located = results['isolation']['located']
    assert set(located) == set(case.sensors)
    for s, entries in located.items():
        for e in entries:
            assert s not in e['observer'].split('&'), (s, e)
        assert [e['time'] for e in entries] == sorted(
            e['time'] for e in entries)
    v = {e['observer']: e['time'] for e in located['V']}
    assert len(v) == 6 and all(20.0 <= t <= 20.05 for t in v.values())
    h = {e['observer']: e['time'] for e in located['h'] if e['time'] >= 25}
    assert set(h) == {'V&gamma', 'V&q'}
    assert all(25.0 <= t <= 25.05 for t in h.values())


def test_alpha_and_q_are_estimated_with_a_kalman_first_stage(paper_run):
    # With alpha and q faulty, q is rebuilt from gamma's second derivative.
    # The LMI first stage's gains follow the disturbance too slowly: its
    # predicted fault errors are 27 and 8 times what the best stationary
    # filter reaches (design.estimation_reach).  A Kalman first stage at
    # 10 times the disturbance's rate power wins the ranking of D44.
    results, case = paper_run
    rec = results['design']['theorem3[alpha&q]']
    assert rec['first_stage'] == 'kalman' and rec['form'] == 'coupled'
    rate = (0.04 * 1.05) ** 2 / 2
    assert rec['intensity'] == pytest.approx(10 * rate)
    nb = rec['intensities'].index(rec['intensity'])
    assert rec['scores'][nb] < 0.5 * min(rec['scores'][:3])
    sc = case.scenario
    est = case.method.estimators[(3, 4)]
    pred = design.estimator_error(
        est, case.model, 1.05, 0.04, np.abs(np.array(sc['noise']['gain'])),
        sc['noise']['sample'], tau=hfv.casestudy.ESTIMATOR_TAU)['faults']
    reach = design.estimation_reach(
        case.model, (3, 4), sc['disturbance']['D'], 1.05, 0.04,
        np.abs(np.array(sc['noise']['gain'])), sc['noise']['sample'],
        noise_floor=sc['noise']['floor'],
        scale=sc['diagnosis']['fault_scale'],
        state_scale=hfv.casestudy.SIGNAL_SCALE, active=[0.0, 1.0])
    # Within 3.1 times the reach (3.0 and 2.3; the ranking also weighs
    # the disturbance estimate), where the LMI stage was 27 and 8 times it.
    ratio = pred / np.array(list(reach.error.values()))
    assert np.all(ratio < 3.1), ratio
    assert all(c.ok for c in est.checks)
    assert any('block' in c.condition for c in est.checks)


def test_alarm_within_a_second_of_the_first_fault(paper_run):
    det = paper_run[0]['detection']
    assert det['false_alarms'] == 0
    assert 20.0 <= det['alarm_time'] <= 21.0


def test_isolation_names_v_and_h(paper_run):
    iso = paper_run[0]['isolation']
    assert iso['sensors'] == ['V', 'h'] and iso['status'] == 'decided'
    # V alone first, h only once its own fault (from 25 s) made observers
    # fire: right for the right reason.
    first, last = iso['timeline'][0], iso['timeline'][-1]
    assert first['sensors'] == ['V'] and 20.0 < first['time'] < 22.0
    # The h observers fire `hold` after 25 s; the decision then waits
    # `settle` for the others to react before naming h.
    assert last['sensors'] == ['V', 'h'] and 25.0 < last['time'] < 29.0
    assert iso['decision_time'] == last['time']
    assert iso['named_before_onset'] == []
    # Each sensor was seen by an observer that uses it, after its own
    # onset and before it was named; none is left out.
    ev = iso['evidence']
    assert set(ev) == {'V', 'h'} and iso['missed'] == {}
    assert 20.0 <= ev['V']['fired'][0]['time'] <= first['time']
    assert 25.0 <= ev['h']['fired'][0]['time'] <= last['time']


def test_the_bank_signature_predicts_the_decision_and_its_limits(
        paper_run):
    results = paper_run[0]
    # Replayed on the firing its observers' scores promise, the bank
    # names {V} after V's onset and {V, h} after h's, as simulated.
    sig = results['isolation']['signature']
    assert sig['isolable'] and sig['sensors'] == ['V', 'h']
    assert [e['sensors'] for e in sig['timeline']] == [['V'], ['V', 'h']]
    assert 20.0 < sig['timeline'][0]['time'] < 25.0 < \
        sig['timeline'][1]['time']
    # For the smallest faults, all at once: 14 of the 15 sets.  The mean
    # test (D46) makes the observers that keep V or h and ignore q
    # witnesses of slow V and h faults, so h&q and V&q are told from q
    # alone.  gamma&q reads as gamma&alpha: the observer ignoring
    # gamma&alpha scores only 0.3 on q.
    bank = results['analysis']['bank']
    assert len(bank) == 15
    assert sum(v['isolable'] for v in bank.values()) == 14
    assert all(bank[s]['isolable'] for s in ('V', 'gamma', 'h', 'alpha',
                                             'q', 'V&h', 'h&q', 'V&q'))
    assert bank['gamma&q']['decided'] == ['gamma', 'alpha'] and \
        bank['gamma&q']['status'] == 'decided'


def test_fault_estimates_within_ten_percent(paper_run):
    results, _ = paper_run
    rmse = results['estimation']['fault_rmse']
    assert rmse['V'] < 0.1 * 30.0
    assert rmse['h'] < 0.1 * 100.0


def test_accuracy_bounds_of_every_set_agree_with_the_analysis():
    # No simulation: the model and the scenario alone.
    import itertools

    import design
    sc = hfv.load_scenario('paper')
    model, info = hfv.hfv_fuzzy_model(structure='derived')
    sets = [(j,) for j in range(5)] + list(itertools.combinations(
        range(5), 2))
    acc = hfv.accuracy_case(sc, model, info['sensors'], sets)
    assert len(acc['sets']) == 15
    assert acc['options']['floored'] == ['gamma', 'alpha', 'q']
    rep = design.diagnosability(
        model, faults=2, state_scale=hfv.SIGNAL_SCALE,
        output_scale=hfv.SIGNAL_SCALE, disturbance=sc['disturbance']['D'],
        active=[0.0, 1.0], labels=info['sensors'])
    for key, verdict in rep.estimable.items():
        row = acc['sets'][rep.name(key)]
        # From the onset alone, the same sets are estimable as by the PBH
        # test (V&h: an h bias is an altitude offset).
        assert row['estimable'] == verdict.possible, rep.name(key)
        for s, h in row['history'].items():
            # The samples before the onset only add information.
            assert h is not None
            if row['from_onset'][s] is not None:
                assert h <= row['from_onset'][s] * (1 + 1e-9)
    assert acc['sets']['V&h']['conditioning'] < 1e-12
    # The two estimable pairs whose faults are hardest to tell from a state
    # trajectory from the onset on: V&alpha and h&alpha.
    worst = sorted((r['conditioning'], k) for k, r in acc['sets'].items()
                   if r['estimable'])[:2]
    assert {k for _, k in worst} == {'V&alpha', 'h&alpha'}
    # The run's own faults: V from 20 s, h from 25 s; the h bias is then
    # told from an altitude offset by the 5 s between the onsets.
    truth = acc['truth']
    assert truth['set'] == 'V&h' and truth['estimable']
    assert truth['amplitude'] == {'V': 30.0, 'h': 100.0}


def test_the_reach_is_searched_once_per_model_disturbance_and_noise(
        monkeypatch):
    # The reach does not depend on the faults: the cases of a campaign
    # worker share each set's search, and a change of noise redoes it.
    import copy

    import design
    from ftc.hfv import casestudy as cs
    sc = hfv.load_scenario('paper')
    model, info = hfv.hfv_fuzzy_model(structure='derived')
    calls = []
    real = design.estimation_reach

    def counted(*args, **kw):
        calls.append(args[1])
        return real(*args, **kw)
    monkeypatch.setattr(design, 'estimation_reach', counted)
    monkeypatch.setattr(cs, '_REACHES', {})
    sets = [(0, 2), (3, 4)]
    first = hfv.accuracy_case(sc, model, info['sensors'], sets)
    other = copy.deepcopy(sc)
    other['faults'] = []
    again = hfv.accuracy_case(other, model, info['sensors'], sets)
    assert calls == sets
    assert first['sets']['alpha&q']['reach']['q'] > 0
    for name, row in first['sets'].items():
        assert again['sets'][name]['reach'] == row['reach'], name
    louder = copy.deepcopy(sc)
    louder['noise']['std'] *= 2
    hfv.accuracy_case(louder, model, info['sensors'], sets)
    assert calls == sets + sets


def test_measured_fault_rmse_is_above_its_lower_bound(paper_run):
    results, _ = paper_run
    est = results['estimation']
    assert est['bound_set'] == 'V&h'
    for s, err in est['fault_rmse'].items():
        # A lower bound holds; the one from the onset alone does not bind
        # an estimator that carries the state across the onset (V).
        assert est['bound'][s] <= est['bound_from_onset'][s]
        assert est['bound'][s] < err
    bound = results['analysis']['bound']
    assert len(bound['sets']) == 15
    assert results['timing']['accuracy_s'] < 0.1 * \
        results['timing']['simulation_s']


def test_adaptive_observer_beats_pi(paper_run):
    results = paper_run[0]
    est = results['estimation']
    assert est['disturbance_rmse'] < 0.5 * est['disturbance_rmse_pi']
    # A fair baseline (departure D37): designed for the disturbance, the PI
    # observer estimates it, to well under the disturbance's own RMS, as
    # its designed error gain at 1.05 rad/s says (0.15 on {V, h}).
    gain = est['pi_error_gain']
    assert gain['omega'] == 1.05 and gain['decided'] < 0.2
    assert est['disturbance_rmse_pi'] < 0.25 * est['disturbance_rms']
    assert est['disturbance_rms'] == pytest.approx(0.04 / np.sqrt(2),
                                                   rel=0.02)
    # Every set with a baseline follows it; those that keep the q sensor
    # within 0.2 (the rest see d only through alpha or further).  alpha&q,
    # on its slower disk (below), follows it no longer (1.54).
    for tag, g in gain['sets'].items():
        if tag == 'alpha&q':
            assert 1.0 < g < 2.0
            continue
        assert g is None or g < (0.2 if 'q' not in tag.split('&') else 0.5)
        assert (g is None) == (not results['design'][f"pi_observer[{tag}]"][
            'feasible']), tag
    assert results['design']['pi_observer[V&h]']['attenuation'] > 0
    # With the sensor noise, the baseline's predicted error: every set
    # that keeps alpha or q beats no estimate on the first disk.  alpha&q
    # needs gains that pass V's and h's noise: on the first disk its
    # disturbance error would be 300 times the disturbance's RMS, so the
    # slower disk (1 1/s) is kept, still above 1, and the report says so.
    predicted = gain['predicted']
    for tag, value in predicted.items():
        rec = results['design'][f"pi_observer[{tag}]"]
        if tag == 'alpha&q':
            assert rec['max_modulus'] == pytest.approx(1.0)
            assert rec['scores'][1] > 100 and 1.0 < value < 2.0
            assert value == pytest.approx(min(
                v for v in rec['scores'] if v is not None))
        elif tag != 'V&h':      # V&h's mode at rest has no stationary error
            assert rec['max_modulus'] == pytest.approx(10.0), tag
            assert value < 0.25, tag
    assert predicted['V&h'] is None


def test_ftc_tracking_five_times_better(paper_run):
    tr = paper_run[0]['tracking']
    for s in ('V', 'h'):
        assert tr['ftc'][f"{s}_rmse"] * 5 < tr['nominal'][f"{s}_rmse"]


def test_ftc_tracks_within_one_and_a_half_of_the_fault_free_run(paper_run):
    # The floor: the same scenario (noise, disturbance) without faults,
    # which raises no alarm.
    results = paper_run[0]
    tr = results['tracking']
    assert results['detection']['faultfree_alarm'] is None
    for s in ('V', 'h'):
        assert tr['ftc'][f"{s}_rmse"] < 1.5 * tr['faultfree'][f"{s}_rmse"]


def test_results_have_the_required_keys(paper_run):
    results, _ = paper_run
    for key in ('scenario', 'plant', 'seed', 'design', 'detection',
                'isolation', 'estimation', 'tracking', 'timing'):
        assert key in results
    assert set(results['detection']) == {'alarm_time', 'false_alarms',
                                         'faultfree_alarm', 'delay'}
    assert set(results['isolation']) >= {'sensors', 'decision_time',
                                         'timeline', 'status'}
    # Thresholds from bounds, one per observer and sensor, in the record.
    assert len(results['thresholds']['bank']) == 10
    assert set(results['timing']) == {'design_s', 'simulation_s',
                                      'accuracy_s'}
    assert np.isfinite(results['timing']['simulation_s'])


def test_plant_override_builds_the_winged_cone_in_deviations():
    sc = hfv.load_scenario('paper')
    sc['plant'] = 'nonlinear'
    case = hfv.build_case(sc)
    plant = case.loops['ftc'].blocks['plant']
    assert plant.ftc.model.name == 'hfv_plant'
    # The start trim is an equilibrium of the deviation plant.
    dx = plant.dynamics(0.0, np.zeros(5), np.zeros(3))
    assert np.max(np.abs(dx)) < 1e-8


def test_outputs_are_written_and_the_report_escapes(paper_run, tmp_path):
    import copy
    import html.parser
    import json

    results, case = paper_run
    case = copy.copy(case)
    case.scenario = dict(case.scenario,
                         description='<script>alert("x")</script> & co')
    import matplotlib
    import matplotlib.pyplot as plt
    backend, open_figures = matplotlib.get_backend(), plt.get_fignums()
    paths = hfv.write_outputs(results, case, tmp_path)
    # The library leaves the caller's backend and pyplot state alone.
    assert matplotlib.get_backend() == backend
    assert plt.get_fignums() == open_figures
    for name in ('fig3_detection', 'fig4_isolation', 'fig5_faults',
                 'fig6_disturbance', 'fig7_tracking'):
        assert paths[name].read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert json.loads(paths['results'].read_text())['scenario'] == 'paper'
    page = paths['report'].read_text()
    assert '&lt;script&gt;' in page and '<script>' not in page
    for section in ('LMI designs', 'Isolation observers', 'Fault diagnosis '
                    'timeline', 'Metrics', 'closed-loop eigenvalues',
                    'What these scores let the bank isolate'):
        assert section in page
    assert page.count('data:image/png;base64,') == 5
    # The timeline says which observer first saw each fault.
    text = html.unescape(page)
    for s_ in ('V', 'h'):
        first = results['isolation']['evidence'][s_]['fired'][0]
        assert (f"{s_}'s fault: first seen by the observer ignoring "
                f"{first['observer']}") in text
    html.parser.HTMLParser().feed(page)


def test_exports_load_back(paper_run, tmp_path):
    import json
    import tomllib

    import pandas as pd
    results, case = paper_run
    paths = hfv.write_outputs(results, case, tmp_path)
    index = json.loads(paths['index'].read_text())
    with np.load(paths['designs']) as data:
        assert set(data.files) == set(index['arrays'])
        for name, entry in index['arrays'].items():
            assert list(data[name].shape) == entry['shape'], name
            assert entry['unit'] and entry['what']
        for k, K in enumerate(case.method.nominal.gains['K']):
            np.testing.assert_array_equal(data[f"theorem1/gains/K/{k}"], K)
        np.testing.assert_array_equal(
            data['theorem3[V&h]/gains/M/0'],
            case.method.estimators[(0, 2)].gains['M'][0])
        bank = results['thresholds']['bank']['V&h']
        row = data['thresholds/bank/not V&h']
        np.testing.assert_allclose(row[bank['outputs']], bank['threshold'])
        assert np.isnan(row[[0, 2]]).all()
        # The mean test's thresholds (D46), under their own name.
        row = data['thresholds/bank_mean/not V&h']
        np.testing.assert_allclose(row[bank['outputs']],
                                   bank['mean_threshold'])
        assert 'mean test' in index['arrays'][
            'thresholds/bank_mean/not V&h']['what']
    assert index['rules'] == ['R1', 'R2'] and index['units']['h'] == 'm'
    series = pd.read_parquet(paths['timeseries'])
    resp = case.responses['ftc']
    assert len(series) == len(resp.time)
    np.testing.assert_array_equal(series['ftc/y_V'], ftc.signal(resp, 'y_V'))
    assert 'nominal/y_h' in series and 'ftc/iso_set' in series
    # The scenario as run reads back as the same scenario.
    assert hfv.parse_scenario(tomllib.loads(
        paths['scenario'].read_text())) == case.scenario


#: What a Python repr looks like in a page's text: list or dict literals of
#: strings, complex numbers, booleans and None, numpy reprs.
PYTHON_REPR = re.compile(
    r"\[\s*'|'\s*\]|\{\s*'|\(-?[\d.e]*[+-][\d.e]*j\)|(?<![\w.])(?<![−+±] )[\d.]+j\b|"
    r"\b(True|False|None)\b|array\(|<Figure|\bnan\b|\binf\b")


def _page_text(html_text):
    import html.parser

    class Text(html.parser.HTMLParser):
        def __init__(self):
            super().__init__()
            self.parts, self.skip = [], 0

        def handle_starttag(self, tag, attrs):
            self.skip += tag in ('style', 'script')

        def handle_endtag(self, tag):
            self.skip -= tag in ('style', 'script')

        def handle_data(self, data):
            if not self.skip:
                self.parts.append(data)
    parser = Text()
    parser.feed(html_text)
    return ' '.join(parser.parts)


def test_the_repr_pattern_sees_reprs():
    for leak in ("['V', 'h']", "[(-0+0j), 0j]", "feasible False", "None",
                 "{'a': 1}", "array([1.])"):
        assert PYTHON_REPR.search(leak), leak
    for fine in ("V, h", "0, 0", "-1 − 2j", "R1@0,rho=0", "eq. (15)",
                 "2.3e-07", "verified"):
        assert not PYTHON_REPR.search(fine), fine


def _chromium(tmp_path):
    import shutil
    browser = shutil.which('chromium') or shutil.which('chromium-browser')
    if browser is None:
        pytest.skip("Chromium is not installed")
    return [browser, '--headless', '--no-sandbox', '--disable-gpu',
            '--disable-background-networking', '--no-first-run',
            '--disable-component-update', '--disable-sync',
            '--disable-quic', f'--user-data-dir={tmp_path / "profile"}']


def test_report_renders_in_headless_chromium(paper_run, tmp_path):
    import subprocess
    flags = _chromium(tmp_path)
    results, case = paper_run
    paths = hfv.write_outputs(results, case, tmp_path)
    # As a colleague reads it: a wide screen and a narrow one.
    for width in (1400, 700):
        shot = tmp_path / f'shot{width}.png'
        subprocess.run(flags + [f'--screenshot={shot}',
                                f'--window-size={width},2000',
                                paths['report'].as_uri()], check=True,
                       timeout=120, capture_output=True)
        assert shot.stat().st_size > 10_000
    dom = subprocess.run(flags + ['--dump-dom', paths['report'].as_uri()],
                         check=True, timeout=120, capture_output=True,
                         text=True).stdout
    text = _page_text(dom)
    for needle in ('Provenance', 'PLoS ONE', 'python-control', 'PICOS',
                   'Clarabel', 'relative margin', 'structural', 'R1@0',
                   'Thresholds and detectability', '[[faults]]',
                   'closed-loop eigenvalues', 'after the switch',
                   'bank decides'):
        assert needle in text, needle
    leaks = [text[max(0, m.start() - 40):m.end() + 40]
             for m in PYTHON_REPR.finditer(text)]
    assert not leaks, "Python reprs in the report:\n" + "\n".join(leaks)


class _MathText:
    """The text of a rendered page outside KaTeX's MathML copies (whose
    annotations keep the TeX source), and its KaTeX elements."""

    def __init__(self, dom):
        import html.parser
        outer = self

        class Parser(html.parser.HTMLParser):
            def handle_starttag(self, tag, attrs):
                classes = (dict(attrs).get('class') or '').split()
                outer.skip += tag in ('style', 'script', 'math')
                outer.katex += 'katex' in classes
                outer.display += 'katex-display' in classes
                outer.errors += 'katex-error' in classes

            def handle_endtag(self, tag):
                outer.skip -= tag in ('style', 'script', 'math')

            def handle_data(self, data):
                if not outer.skip:
                    outer.parts.append(data)
        self.parts, self.skip = [], 0
        self.katex = self.display = self.errors = 0
        Parser().feed(dom)
        self.text = ' '.join(self.parts)


def test_report_equations_are_rendered_offline(paper_run, tmp_path):
    import subprocess
    flags = _chromium(tmp_path)
    results, case = paper_run
    paths = hfv.write_outputs(results, case, tmp_path)
    page = paths['report'].read_text()
    # Self-contained: KaTeX and its fonts are inlined, nothing is fetched.
    assert re.search(r'(src|href)\s*=\s*"(https?:)?//|url\((https?:)?//|'
                     r'@import', page.split('<script id="katex-js">')[0]) \
        is None
    assert 'data:font/woff2;base64,' in page
    source = _MathText(page)
    # Before rendering: TeX between \[ \] (display) and \( \) (inline).
    ndisplay = source.text.count('\\[')
    ninline = source.text.count('\\(')
    assert ndisplay >= 20 and ninline >= 40
    for needle in (r'\hat G - 2X', r'2\alpha P', r'C_i^{ks}',
                   r'-(1+\rho)\Gamma_2', r'P_{f2}', r'\varsigma',
                   r'J(t) = \beta J_0(t) + \varepsilon',
                   r'J_j = m\, \bar r_j'):
        assert needle in source.text, needle
    dom = subprocess.run(flags + ['--dump-dom', paths['report'].as_uri()],
                         check=True, timeout=120, capture_output=True,
                         text=True).stdout
    shown = _MathText(dom)
    # Every equation became KaTeX markup, none failed to parse, and no TeX
    # or delimiter is left in the text a reader sees.
    assert shown.errors == 0
    assert shown.display == ndisplay
    assert shown.katex == ndisplay + ninline
    leftover = re.findall(r'\\[\[\]()]|\\[A-Za-z]+|\$', shown.text)
    assert not leftover, leftover[:10]
    for title in ('Theorem 1 (eq. 15)', 'Theorem 2 (eq. 32)',
                  'Eq. (51): the isolation bank', 'Theorem 3',
                  'The PI observer', 'FTC conditions', 'Thresholds: the rule'):
        assert title in shown.text, title


def test_run_command_errors_are_one_line(tmp_path, capsys):
    from ftc.hfv.cli import main
    assert main(['run', 'no-such-case', '--out', str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'neither a shipped scenario' in err[0]
    assert main(['run', 'paper']) == 2          # --out is required


def test_fuzzy_plant_at_a_corner_is_quiet_with_the_box_in_its_thresholds():
    # The T-S plant of the perturbed vehicle at a corner of the +-10 % box
    # (every fault-free corner alarmed with thresholds sized for the
    # nominal model): with the box's model error in the detector's
    # thresholds, no alarm, so FTC tracks as nominal control does.
    sc = hfv.load_scenario('paper')
    signs = (1, -1, 1, -1, 1, -1, 1)
    sc = dict(sc, faults=[], uncertainty={
        k: 0.1 * s for k, s in zip(sc['uncertainty'], signs)},
        diagnosis=dict(sc['diagnosis'], uncertainty_box=0.1))
    res, case = hfv.run_case(sc)
    assert res['detection']['alarm_time'] is None
    assert res['detection']['false_alarms'] == 0
    tr = res['tracking']
    assert tr['ftc'] == tr['nominal']
    # The box is what keeps it quiet: on some channel the model error's
    # share of the threshold is larger than the disturbance's and noise's.
    det = {k: np.array(v) for k, v in case.thresholds['detector'].items()}
    rest = det['disturbance'] + det['noise_factor'] * det['noise']
    assert np.any(det['model_error'] > rest)
    reval = case.responses['ftc'].outputs[
        list(case.responses['ftc'].output_labels).index('det_reval')]
    assert reval.max() < 1.0



def test_at_a_corner_the_bank_bounded_online_fires_only_where_v_is_kept():
    # A V bias on the T-S plant at a corner of the +-10 % box.  With the
    # bank's thresholds sized for the nominal model, the corner's model
    # error fires all ten observers, which no pair explains (D35).  With
    # that error bounded online over the box's corners (D40 on the T-S
    # plant), an observer fires only if it keeps V: the decision names
    # no healthy sensor.
    table, _ = hfv.scenario_table('paper')
    table['final_time'] = 25.0
    for s in ['diagnosis.uncertainty_box=0.1', 'diagnosis.isolation_box=0.1',
              'diagnosis.isolation_faults=[50.0, 0.015, 200.0, 0.04, 0.04]',
              'diagnosis.adaptive_thresholds=true',
              # The online bounds have no mean test (D46).
              'diagnosis.mean_test=false',
              'faults=[{sensor = "V", kind = "bias", onset = 20.0, '
              'magnitude = 20.0}]']:
        hfv.apply_setting(table, s)
    for k, sign in zip(['dm', 'dIyy', 'dS', 'dSs', 'dce', 'dcq', 'drho'],
                       (1, -1, 1, -1, 1, -1, 1)):
        hfv.apply_setting(table, f'uncertainty.{k}={0.1 * sign}')
    res, case = hfv.run_case(hfv.parse_scenario(table), faultfree=False)
    resp = case.responses['ftc']
    labels = list(resp.output_labels)
    fired = [S for m, S in enumerate(case.faulty_sets)
             if resp.outputs[labels.index(f'iso_fired[{m}]')].max() > 0.5]
    assert fired and all(0 not in S for S in fired)
    assert res['isolation']['named_before_onset'] == []
    assert set(res['isolation']['sensors'] or []) <= {'V'}
    assert res['isolation']['status'] != \
        "more faulty sensors than the bank's hypothesis"


def test_a_set_the_compensated_residuals_disagree_with_is_withdrawn():
    # Departure D41 on `paper`: {V} is decided at 21 s and stays the
    # decided set after h's fault at 25 s, until {V, h} at 28 s.  Its
    # compensated residual leaves its bound after h's onset, and its
    # compensation is withdrawn before {V, h} is decided; that set agrees
    # with the measurements and keeps its compensation.
    sc = hfv.parse_scenario(dict(hfv.scenario_table('paper')[0],
                                 final_time=32.0), 'paper')
    sc['diagnosis']['consistency'] = True
    designs = casestudy.design_case(sc)
    results, case = hfv.run_case(sc, faultfree=False, designs=designs)
    assert [e['sensors'] for e in results['isolation']['timeline']] == \
        [['V'], ['V', 'h']]
    gone = results['estimation']['withdrawn']
    decided = results['isolation']['decision_time']
    assert [e['sensors'] for e in gone] == [['V']]
    assert 25.0 < gone[0]['time'] < decided
    trust = ftc.signal(case.responses['ftc'], 'est_trust')
    t = case.responses['ftc'].time
    assert np.all(trust[t >= decided] == 1.0)
    assert np.all(trust[t < 25.0] == 1.0)
    with pytest.raises(ValueError, match="does not run 'diagnosis."
                       "consistency'"):
        hfv.run_case(sc, execution='discrete')
    assert hfv.design_key(sc) != hfv.design_key(hfv.load_scenario('paper'))
    # The fallback acts at run time (same designs): with 'hold' the
    # estimator carries a held copy of each design's fault estimates.
    held = dict(sc, diagnosis=dict(sc['diagnosis'],
                                   consistency_fallback='hold'))
    assert hfv.design_key(held) == hfv.design_key(sc)
    labels = casestudy.build_case(held, designs=designs).loops[
        'ftc'].state_labels
    assert sum('_held[' in s_ for s_ in labels) == 5 * len(
        case.loops['ftc'].blocks['estimator'].faulty_sets)
    assert not any('_held[' in s_ for s_ in case.loops['ftc'].state_labels)
    with pytest.raises(hfv.ScenarioError, match="diagnosis.consistency"):
        hfv.parse_scenario(dict(hfv.scenario_table('paper')[0], diagnosis=dict(
            consistency='yes')), 'paper')


def test_v_and_alpha_are_estimated_at_a_slower_decay_and_compensated(
        paper_designs):
    # With V and alpha faulty, gamma, h and q see V only through gamma-dot's
    # weak dependence on V: no estimator meets the paper's decay 0.01, and
    # `paper` accepts the slower ones down to estimator_decay_floor
    # (departure D38).  Theorem 3 (coupled form) and the PI baseline are
    # then both designed, and the decided {V, alpha} is compensated.
    # The faults do not change the designs; 48 s leave 20 s of tracking
    # from 4 s after the decision.
    table = dict(hfv.scenario_table('paper')[0], final_time=48.0, faults=[
        dict(sensor='V', kind='bias', onset=18.0, magnitude=20.0),
        dict(sensor='alpha', kind='bias', onset=24.0, magnitude=0.015)])
    sc = hfv.parse_scenario(table, 'paper')
    results, case = hfv.run_case(sc, designs=paper_designs)
    d = results['design']
    rate = sc['diagnosis']['estimator_decay']
    for name in ('theorem3[V&alpha]', 'pi_observer[V&alpha]', 'ftc[V&alpha]'):
        assert d[name]['feasible'], name
    for name in ('theorem3[V&alpha]', 'pi_observer[V&alpha]'):
        assert sc['diagnosis']['estimator_decay_floor'] <= d[name]['decay'] \
            < rate, name
        assert d[name]['rejected'], name        # the faster attempts
    assert d['theorem3[V&alpha]']['form'] == 'coupled'
    assert [e['sensors'] for e in results['isolation']['timeline']] == \
        [['V'], ['V', 'alpha']]
    assert results['isolation']['timeline'][1]['time'] > 24.0
    est = results['estimation']['fault_rmse']
    assert est['V'] < 0.1 * 20.0 and est['alpha'] < 0.1 * 0.015
    track = results['tracking']
    for k in ('V_rmse', 'h_rmse'):
        assert track['ftc'][k] <= 1.5 * track['faultfree'][k], k
    assert track['ftc']['V_rmse'] < track['nominal']['V_rmse'] / 2


def test_a_bank_without_a_signature_predicts_nothing():
    # The paper's thresholds give the bank no fault signature: no table
    # and no prediction, rather than the bare structure's.
    import control as ct
    block = ftc.attach(ct.nlsys(None, lambda t, x, u, p: u, inputs=1,
                                outputs=1, name='isolation'),
                       sampled=dict(expected=None))
    sc = hfv.load_scenario('paper')
    assert casestudy.bank_table(block, list(hfv.SENSORS)) is None
    faults = {'V': [ftc.SensorFault('bias', 20.0, 30.0)]}
    assert casestudy.signature_prediction(block, faults, list(hfv.SENSORS),
                                          sc) is None
