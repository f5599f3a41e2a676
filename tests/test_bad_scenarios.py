"""Bad scenarios and campaign specs (issue 15): `check` refuses what `run`
could not do, with one line naming the key; a property test feeds random
malformed documents to the checker, which must answer with a one-line
`ScenarioError` or a valid scenario, never a traceback."""

import copy
import math
import re
import warnings

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from ftc import hfv
from ftc.hfv.cli import main
from ftc.hfv.scenario import ScenarioError, ScenarioWarning

PAPER, _ = hfv.scenario_table('paper')


def _with(**changes):
    table = copy.deepcopy(PAPER)
    for key, value in changes.items():
        key = re.sub(r'__(\d+)__', r'[\1].', key).replace('__', '.')
        hfv.apply_setting(table, f"{key}={value}")
    return table


FAULT = "{sensor = 'V', kind = 'bias', onset = 20.0, magnitude = 30.0}"


# -- semantics that `check` refuses --------------------------------------
@pytest.mark.parametrize("changes, message", [
    (dict(final_time=15.0), r"'faults\[0\].onset' \(20 s\) is not before "
     r"'final_time' \(15 s\)"),
    (dict(final_time=23.0), r"'faults\[0\].onset' \(20 s\) is too close to "
     r"'final_time' \(23 s\)"),
    (dict(faults__0__end=20.0), r"'faults\[0\].end' \(20 s\) must come "
     r"after 'faults\[0\].onset'"),
    (dict(faults="[{sensor = 'V', kind = 'intermittent', onset = 20.0, "
          "magnitude = 30.0, duty = 0.0}]"), r"'faults\[0\].duty' must be "
     r"positive"),
    (dict(faults="[{sensor = 'V', kind = 'intermittent', onset = 20.0, "
          "magnitude = 30.0, duty = 1.5}]"), r"'faults\[0\].duty' must lie "
     r"in \(0, 1\]"),
    (dict(faults="[{sensor = 'V', kind = 'bias', onset = 20.0, "
          "magnitude = 30.0, omega = 2.0}]"), r"'faults\[0\].omega' does "
     r"not apply to a bias fault \(only to: sinusoid\)"),
    (dict(faults="[{sensor = 'V', kind = 'ramp', onset = 20.0, "
          "magnitude = 3.0, period = 2.0}]"), r"'faults\[0\].period' does "
     r"not apply to a ramp fault"),
    (dict(faults="[{sensor = 'V', kind = 'sinusoid', onset = 20.0, "
          "magnitude = 3.0, tau = 2.0}]"), r"'faults\[0\].tau' does not "
     r"apply to a sinusoid fault \(only to: drift\)"),
    (dict(model__reference="[375.0, 33500.0]"), r"'model.reference' V = "
     r"375 m/s is outside the winged-cone model's envelope"),
    (dict(model__points="[[3750.0, 33500.0], [3850.0, 345000.0]]"),
     r"'model.points\[1\]' h = 345000 m is outside"),
    (dict(initial__V=1e6), r"'initial.V' takes V to 1.00375e\+06 m/s"),
    (dict(desired__h=-30000.0), r"'desired.h' takes h to 3500 m"),
    (dict(initial__gamma=2.0), r"'initial.gamma' \(2 rad\) must lie"),
    (dict(diagnosis__estimator_decay_floor=0.5),
     r"'diagnosis.estimator_decay_floor' \(0.5\) must not exceed "
     r"'diagnosis.estimator_decay' \(0.01\)"),
    (dict(diagnosis__estimator_decay_floor=-1.0),
     r"'diagnosis.estimator_decay_floor' must be positive"),
    (dict(diagnosis__estimator_max_rate=0.005),
     r"'diagnosis.estimator_max_rate' must exceed "
     r"'diagnosis.estimator_decay'"),
    (dict(diagnosis__estimator_max_rate=0.0),
     r"'diagnosis.estimator_max_rate' must be positive"),
    (dict(diagnosis__adaptation_bounds="[]"),
     r"'diagnosis.adaptation_bounds' must not be empty"),
    (dict(diagnosis__adaptation_bounds="[10.0, -1.0]"),
     r"'diagnosis.adaptation_bounds\[1\]' must be a positive number"),
    (dict(diagnosis__adaptation_bounds="[10.0, 10.0]"),
     r"'diagnosis.adaptation_bounds' lists a value twice"),
    (dict(diagnosis__adaptation_bounds="10.0"),
     r"'diagnosis.adaptation_bounds' must be a list of numbers"),
    (dict(diagnosis__kalman_intensities="[10.0, 0.0]"),
     r"'diagnosis.kalman_intensities\[1\]' must be a positive number"),
    (dict(diagnosis__kalman_intensities="[1.0, 1.0]"),
     r"'diagnosis.kalman_intensities' lists a value twice"),
    (dict(diagnosis__consistency_fallback='"keep"'),
     r"'diagnosis.consistency_fallback' must be one of \['zero', 'hold'\], "
     r"got 'keep'"),
    (dict(diagnosis__isolation_faults="[50.0, 0.01, -200.0, 0.04, 0.04]"),
     r"'diagnosis.isolation_faults' must be nonnegative"),
    (dict(diagnosis__isolation_faults="[50.0, 0.01]"),
     r"'diagnosis.isolation_faults' must have 5 entries, got 2"),
    (dict(diagnosis__isolation_faults="[50.0, 0.01, nan, 0.04, 0.04]"),
     r"'diagnosis.isolation_faults\[2\]' must be finite"),
    (dict(diagnosis__adaptive_thresholds="true"),
     r"'diagnosis.adaptive_thresholds' needs 'plant' = \"nonlinear\""),
    (dict(plant="nonlinear", diagnosis__adaptive_thresholds="true"),
     r"'diagnosis.adaptive_thresholds' needs 'diagnosis.isolation_faults'"),
    (dict(plant="nonlinear", diagnosis__adaptive_thresholds="true",
          diagnosis__thresholds="paper",
          diagnosis__isolation_faults="[50.0, 0.01, 200.0, 0.04, 0.04]"),
     r"'diagnosis.adaptive_thresholds' needs 'diagnosis.thresholds' = "
     r"\"bounds\""),
    (dict(diagnosis__adaptive_thresholds="1"),
     r"'diagnosis.adaptive_thresholds' must be true or false"),
])
def test_semantics_refused_by_check(changes, message):
    with pytest.raises(ScenarioError, match=message):
        hfv.parse_scenario(_with(**changes))


@pytest.mark.parametrize("changes, message", [
    (dict(faults=f"[{FAULT}, {{sensor = 'V', kind = 'ramp', onset = 30.0, "
          "magnitude = 1.0}]"), r"faults\[0\] and faults\[1\] all act on "
     r"sensor 'V': their values add up"),
    (dict(faults=f"[{FAULT}, {FAULT.replace('V', 'h')}, "
          f"{FAULT.replace('V', 'q')}]"), r"puts faults on 3 sensors \(V, "
     r"h, q\), the isolation bank assumes at most 2: .*cannot name"),
    (dict(faults__0__magnitude=1e9), r"'faults\[0\].magnitude' \(1e\+09\) "
     r"is 1e\+08 times .*probably diverge"),
    (dict(structure__switch_time=70.0), r"'structure.switch_time' \(70 s\) "
     r"is not before 'final_time' \(60 s\): .* never switches"),
])
def test_semantics_warned_with_the_consequence(changes, message):
    with pytest.warns(ScenarioWarning, match=message):
        hfv.parse_scenario(_with(**changes))


def test_shipped_scenarios_give_no_warning():
    with warnings.catch_warnings():
        warnings.simplefilter('error', ScenarioWarning)
        for name in hfv.shipped_scenarios():
            hfv.load_scenario(name)


@pytest.mark.parametrize("content, message", [
    (b"", "is empty: it sets no key"),
    (b"# only a comment\n\n", "is empty: it sets no key"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe", "is not a text file"),
    (b"final_time = [1, 'a']\n", "'final_time' must be a number"),
])
def test_files_that_are_no_scenario(tmp_path, content, message, capsys):
    path = tmp_path / 'case.toml'
    path.write_bytes(content)
    with pytest.raises(ScenarioError, match=message):
        hfv.load_scenario(path)
    assert main(['check', str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and message in err and 'Traceback' not in err


# -- cost bounds ----------------------------------------------------------
@pytest.mark.parametrize("changes, flag, message", [
    (dict(final_time=1e4), '--max-steps', "about 1000000 integration steps"),
    (dict(final_time=1e9), '--max-steps', "integration steps"),
    (dict(output_step=1e-6, final_time=30.0), '--max-steps',
     "integration steps"),
    (dict(faults="[{sensor = 'V', kind = 'intermittent', onset = 20.0, "
          "magnitude = 30.0, period = 1e-6}]"), '--max-events',
     "events .*'period'"),
])
def test_run_size_bounded(tmp_path, changes, flag, message, capsys):
    sc = hfv.parse_scenario(_with(**changes))
    with pytest.raises(ScenarioError, match=message):
        hfv.check_cost(sc)
    path = tmp_path / 'big.toml'
    path.write_text(_toml(_with(**changes)))
    for cmd in (['check', str(path)],
                ['run', str(path), '--out', str(tmp_path / 'out')]):
        assert main(cmd) == 2
        err = capsys.readouterr().err
        assert err.count('\n') == 1 and flag in err
    assert not (tmp_path / 'out').exists()


def test_limit_can_be_raised(tmp_path, capsys):
    path = tmp_path / 'long.toml'
    path.write_text(_toml(_with(final_time=3000.0)))
    assert main(['check', str(path)]) == 2
    capsys.readouterr()
    assert main(['check', str(path), '--max-steps', '400000']) == 0
    assert 'about 300000 steps' in capsys.readouterr().out
    assert main(['check', str(path), '--max-steps', '0']) == 2


def test_cost_estimate_of_the_paper():
    cost = hfv.run_cost(hfv.load_scenario('paper'))
    assert cost['steps'] == 6000 and cost['events'] == 3
    assert 0 < cost['memory'] < 2 ** 30


def _toml(value, key=None):
    """A small TOML writer for the scenario tables of these tests."""
    def val(v):
        if isinstance(v, bool):
            return 'true' if v else 'false'
        if isinstance(v, str):
            return '"' + v.replace('\\', '\\\\').replace('"', '\\"') + '"'
        if isinstance(v, float):
            return repr(v) if math.isfinite(v) else (
                'nan' if math.isnan(v) else ('inf' if v > 0 else '-inf'))
        if isinstance(v, list):
            return '[' + ', '.join(val(x) for x in v) + ']'
        if isinstance(v, dict):
            return '{' + ', '.join(f"{k} = {val(x)}" for k, x in v.items()) \
                + '}'
        return repr(v)
    return "".join(f"{k} = {val(v)}\n" for k, v in value.items())


# -- property: random malformed documents ---------------------------------
scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10 ** 12, 10 ** 12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8), st.sampled_from(['V', 'h', 'bias', 'intermittent',
                                          'paper', 'fuzzy', 'literal']))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4),
    st.dictionaries(st.text(max_size=6), inner, max_size=3)), max_leaves=8)
KEYS = ['name', 'description', 'plant', 'final_time', 'output_step', 'seed',
        'model', 'model.reference', 'model.points', 'model.premise',
        'initial', 'initial.V', 'desired.h', 'faults', 'faults[0]',
        'faults[0].onset', 'faults[0].kind', 'faults[0].sensor',
        'faults[0].magnitude', 'faults[1].omega', 'faults[0].period',
        'faults[0].duty', 'faults[0].end', 'disturbance.D', 'noise',
        'noise.sample', 'structure.kind', 'structure.switch_time',
        'uncertainty.dm', 'diagnosis', 'diagnosis.epsilon',
        'diagnosis.fault_scale', 'command.tau', 'integration.atol',
        'integration.method', 'bogus', 'model.bogus']


def _set(table, key, value):
    node = table
    parts = key.replace('[', '.[').split('.')
    for k, part in enumerate(parts):
        last = k == len(parts) - 1
        if part.startswith('['):
            idx = int(part[1:-1])
            if not isinstance(node, list) or idx >= len(node):
                return
            if last:
                node[idx] = value
            else:
                node = node[idx]
        else:
            if not isinstance(node, dict):
                return
            if last:
                node[part] = value
            elif parts[k + 1].startswith('['):
                node = node.get(part)
            else:
                node = node.setdefault(part, {})


@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(edits=st.lists(st.tuples(st.sampled_from(KEYS), values), min_size=1,
                      max_size=4),
       drop=st.lists(st.sampled_from(list(PAPER)), max_size=3))
def test_random_documents_give_one_line_or_a_scenario(edits, drop):
    table = copy.deepcopy(PAPER)
    for key in drop:
        table.pop(key, None)
    for key, value in edits:
        _set(table, key, value)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', ScenarioWarning)
        try:
            sc = hfv.parse_scenario(table, 'random')
        except ScenarioError as exc:
            msg = str(exc)
            assert msg.startswith('scenario: ') and '\n' not in msg
            return
    assert isinstance(sc['final_time'], float) and sc['final_time'] > 0
    assert all(f['onset'] < sc['final_time'] for f in sc['faults'])
    hfv.run_cost(sc)


@settings(max_examples=40, deadline=None)
@given(text=st.text(max_size=80))
def test_random_text_files_give_one_line(tmp_path_factory, text):
    path = tmp_path_factory.mktemp('rnd') / 'case.toml'
    path.write_bytes(text.encode('utf-8', 'replace'))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', ScenarioWarning)
            hfv.load_scenario(path)
    except ScenarioError as exc:
        assert '\n' not in str(exc)


# -- campaign specs ---------------------------------------------------------
@pytest.mark.parametrize("text, message", [
    ("", "campaign: .* is empty"),
    ("base = 'paper'\n[faults]\nonset = [50.0, 58.0]\n",
     r"case 0: scenario: 'faults\[0\].onset' \(5\d.\d+ s\) is too close"),
    ("base = 'paper'\n[faults]\nkinds = ['intermittent']\n"
     "period = [1e-3, 2e-3]\n", "case 0: scenario: the run has about .* "
     "events"),
    ("base = 'paper'\n[scenario]\nfinal_time = 1e9\n",
     "integration steps"),
    ("base = 'paper'\n[scenario.model]\nreference = [1.0, 2.0]\n",
     "outside the winged-cone model's envelope"),
])
def test_campaign_specs_checked_before_work(tmp_path, text, message,
                                            capsys):
    from ftc.hfv import campaign
    path = tmp_path / 'spec.toml'
    path.write_text(text)
    with pytest.raises(campaign.CampaignError, match=message):
        campaign.cases_of(campaign.load_spec(path))
    assert main(['campaign', str(path), '--out', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'Traceback' not in err
    assert not (tmp_path / 'o').exists()


def test_binary_campaign_spec(tmp_path):
    from ftc.hfv import campaign
    path = tmp_path / 'spec.toml'
    path.write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(campaign.CampaignError, match="not a text file"):
        campaign.load_spec(path)
