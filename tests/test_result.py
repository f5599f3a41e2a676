"""Design results (`design.DesignResult`): what a run exports loads back
(`DesignResult.save` / `load` round trips every matrix, the status and the
checks of each kind of design), and the dictionary and summary of the
reports."""

import numpy as np
import pytest

import design
import ftc


@pytest.fixture(scope='module')
def example():
    return ftc.examples.four_sensor_example()


def _results(md):
    out = {'nominal': md.nominal, 'detection': md.detection}
    out.update({f"bank {o.name}": o.result for o in md.bank.observers
                if o.result is not None})
    for group in ('estimators', 'pi_observers', 'ftc'):
        out.update({f"{group} {k}": r for k, r in getattr(md, group).items()
                    if r is not None})
    return out


def test_every_design_round_trips(example, tmp_path):
    results = _results(example.designs)
    assert len(results) > 10
    for k, (name, res) in enumerate(results.items()):
        back = design.DesignResult.load(res.save(tmp_path / f"r{k}"))
        assert back.design == res.design and back.status == res.status
        assert back.solver == res.solver
        assert back.solve_time == pytest.approx(res.solve_time)
        assert back.feasible == res.feasible
        assert back.margin == pytest.approx(res.margin)
        assert [(c.condition, c.ok, c.strict) for c in back.checks] == \
            [(c.condition, c.ok, c.strict) for c in res.checks]
        arrays, again = res.arrays(), back.arrays()
        assert arrays.keys() == again.keys(), name
        for key, value in arrays.items():
            np.testing.assert_array_equal(again[key], value, err_msg=key)
        for key, value in res.gains.items():
            if isinstance(value, list) and value and \
                    isinstance(value[0], np.ndarray):
                assert isinstance(back.gains[key], list)
                assert len(back.gains[key]) == len(value)


def test_a_loaded_gain_drives_the_same_controller(example, tmp_path):
    nom = example.designs.nominal
    back = design.DesignResult.load(nom.save(tmp_path / 'nominal.npz'))
    for K, K2 in zip(nom.gains['K'], back.gains['K']):
        np.testing.assert_array_equal(K, K2)
    for rule, K in zip(example.model.rules, back.gains['K']):
        assert np.all(np.linalg.eigvals(rule.A - rule.B @ K).real < 0)


def textbook(a, b):
    """Tanaka and Wang's two-rule example (section 3.2)."""
    return [(np.array([[2.0, -10.0], [1.0, 0.0]]), np.array([[1.0], [0.0]])),
            (np.array([[a, -10.0], [1.0, 0.0]]), np.array([[b], [0.0]]))]


def test_result_serialises_for_reports():
    res = design.pdc(textbook(2.5, 25.0))
    d = res.to_dict()
    assert d['feasible'] and d['margin'] < 0 and d['solve_time_s'] >= 0
    assert {c['condition'] for c in d['checks']} >= {'G_ii < 0'}
    assert 'PDC (basic conditions)' in res.summary()
