"""The case study's report (`ftc.hfv.report`): values as text without a
Python representation, the scenario as TOML that reads back, and the
provenance of a run.  The report of a whole run is tested with the case
study (tests/test_casestudy.py)."""

import re
import tomllib

import numpy as np
import pytest

from ftc import hfv
from ftc.hfv.report import fmt, provenance, scenario_toml


@pytest.mark.parametrize("value, text", [
    (None, '—'), (False, 'no'), (np.bool_(True), 'yes'), (np.int64(7), '7'),
    (-0.0, '0'), (2.5e-7, '2.5e-07'), (np.inf, '∞'), (-np.inf, '−∞'),
    (np.nan, 'n/a'), (complex(0.5, -0.25), '0.5 − 0.25j'),
    (complex(-1.0, 1e-15), '-1'), (np.array([1.0, 2.0]), '1, 2'),
    ((1, 'h'), '1, h'), ({'V': 1 / 3}, 'V: 0.3333'),
    ('modes [0j, (-0+0j), (1+2j)] are unstable',
     'modes 0 (2 modes), 1 + 2j are unstable'),
])
def test_values_as_text(value, text):
    assert fmt(value) == text


def test_the_format_of_the_real_numbers_is_chosen():
    assert fmt(np.pi, '.2f') == '3.14'
    assert fmt([np.e, 1], '.3g') == '2.72, 1'


@pytest.mark.parametrize('name', ['paper', 'nonlinear', 'uncertain'])
def test_every_shipped_scenario_reads_back_from_its_toml(name):
    sc = hfv.load_scenario(name)
    text = scenario_toml(sc)
    assert hfv.parse_scenario(tomllib.loads(text)) == sc
    # The initial and desired states as per-sensor tables.
    assert '[initial]' in text and '[desired]' in text


def test_a_value_without_toml_form_is_refused():
    sc = dict(hfv.load_scenario('paper'), name=object())
    with pytest.raises(TypeError, match="no TOML form for object"):
        scenario_toml(sc)


def test_provenance_names_the_versions_and_the_commit():
    prov = provenance('clarabel')
    assert re.fullmatch(r'\d{4}-\d\d-\d\d \d\d:\d\d:\d\d UTC', prov['date'])
    assert prov['solver'] == 'clarabel'
    assert {'numpy', 'control', 'picos', 'clarabel'} <= set(prov['versions'])
    assert prov['versions']['numpy'] == np.__version__
    assert prov['commit'] is None or re.fullmatch(r'[0-9a-f]{40}(\+dirty)?',
                                                  prov['commit'])
    assert 'PLoS ONE' in prov['citation'] and '2021' in prov['citation']
