"""The report's equations (`ftc.hfv._equations`): every design family of a
run stated as the code solves it, with what depends on the run (coupled
sets, nonlinear terms, the threshold rule) read from the case."""

import copy
from types import SimpleNamespace

import pytest

from ftc import hfv
from ftc.examples import four_sensor_example
from ftc.hfv._equations import design_equations, threshold_equations


@pytest.fixture(scope='module')
def case():
    # The 4-sensor example's designs with the paper scenario's options:
    # a case as the report reads it (scenario, model, method).
    ex = four_sensor_example()
    return SimpleNamespace(scenario=hfv.load_scenario('paper'),
                           model=ex.model, method=ex.designs)


def test_one_block_per_design_family(case):
    blocks = design_equations(case)
    assert [b['key'] for b in blocks] == ['theorem1', 'theorem2',
                                          'isolation_bank', 'theorem3',
                                          'pi_observer', 'ftc']
    for b in blocks:
        assert b['title'] and b['lead']
        assert b['display'] and all(isinstance(eq, list) and eq and
                                    all(isinstance(p, str) for p in eq)
                                    for eq in b['display'])
        # Relations are split at \qquad, so none is left inside one.
        assert not any('\\qquad' in p for eq in b['display'] for p in eq)
        assert all(len(pair) == 2 for pair in b['symbols'])


def test_what_depends_on_the_run_is_read_from_it(case):
    blocks = {b['key']: b for b in design_equations(case)}
    text = ' '.join(' '.join(p for eq in b['display'] for p in eq)
                    for b in blocks.values())
    # No rule of the 4-sensor model has a nonlinear term: no Lipschitz
    # rows.
    assert '\\kappa \\mu_i^2' not in text
    # Its sets with the x4 sensor hide the disturbance: the coupled form,
    # named in the Theorem 3 block.
    t3 = blocks['theorem3']
    prose = t3['lead'] + t3.get('note', '')
    assert 'x4' in prose and 'coupled' in prose


def test_the_threshold_rule_follows_the_scenario():
    sc = hfv.load_scenario('paper')
    bounds = threshold_equations(SimpleNamespace(scenario=sc))
    assert 'departure D30' in bounds['lead']
    assert bounds['display'][0][0].startswith('\\bar r_j')
    paper = copy.deepcopy(sc)
    paper['diagnosis'].update(thresholds='paper', epsilon=0.25,
                              evaluation='lowpass', tau=2.0)
    block = threshold_equations(SimpleNamespace(scenario=paper))
    assert block['display'][0][0].startswith('J(t)')
    assert 'J = \\varepsilon = 0.25' in block['lead']
    assert 'low-pass filtered, \\(\\tau = 2\\) s' in block['lead']
