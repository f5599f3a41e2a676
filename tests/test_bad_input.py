"""Bad input at the public boundaries (issue 15): every refusal early,
with a `ValueError`/`TypeError` (or a project subclass) whose message
names the offending argument, rule, sensor or key.

One case per kind of bad input; the library cases use the small teaching
models, the scenario cases `check` (never a full run).
"""

import numpy as np
import pytest

import design
import fuzzyt2
from fuzzyt2 import GaussianUncertainStd, Rule, Trapezoidal, it2ts
from fuzzyt2.examples import paper_sets, paper_two_rule_system


@pytest.fixture(scope='module')
def paper():
    return paper_two_rule_system()


def _rules(names=('R1', 'R2')):
    near, far = paper_sets()
    A, B, C = -np.eye(5), np.ones((5, 2)), np.eye(5)
    return [Rule({'gamma': near}, A, B, C, name=names[0]),
            Rule({'gamma': far}, 2 * A, B, C, name=names[1])]


STATES = ['V', 'gamma', 'h', 'alpha', 'q']


# -- fuzzyt2: shapes and values of the system's public methods ------------
@pytest.mark.parametrize("call, exc, match", [
    (lambda s: s.grades([0.0, 0.0]), ValueError, "'x' must have 5 entries"),
    (lambda s: s.grades(np.zeros((3, 4))), ValueError,
     "'x' must have 5 entries"),
    (lambda s: s.grades([0, np.nan, 0, 0, 0]), ValueError,
     "NaN or None"),
    (lambda s: s.grades([0, None, 0, 0, 0]), ValueError, "NaN or None"),
    (lambda s: s.grades([[0, np.nan, 0, 0, 0]] * 3), ValueError,
     "NaN or None"),
    (lambda s: s.grades(['a'] * 5), TypeError, "'x' must be a numeric"),
    (lambda s: s.dynamics(0.0, [0.0] * 3, [0.0, 0.0]), ValueError,
     "'x' must have 5 entries"),
    (lambda s: s.dynamics(0.0, [0.0] * 5, [0.0] * 3), ValueError,
     "'u' must have 2 entries"),
    (lambda s: s.dynamics(0.0, [0.0] * 5, [0.0]), ValueError,
     "'u' must have 2 entries"),
    (lambda s: s.output(0.0, [0.0] * 4, [0.0, 0.0]), ValueError,
     "'x' must have 5 entries"),
    (lambda s: s.firing([0.0]), ValueError, "'x' must have 5 entries"),
    (lambda s: s.blended([0.0] * 6), ValueError, "'x' must have 5"),
    (lambda s: s.output_bounds([0.0] * 5, [0.0]), ValueError,
     "'u' must have 2 entries"),
    (lambda s: s.batch_dynamics(0.0, np.zeros((2, 4)), [0, 0]), ValueError,
     "'X' must have 5 entries"),
])
def test_system_vectors_checked(paper, call, exc, match):
    with pytest.raises(exc, match=match):
        call(paper)


def test_system_good_vectors_still_work(paper):
    x = [0.0, -0.5, 0.0, 0.0, 0.0]
    assert paper.grades(x).shape == (2,)
    assert paper.dynamics(0.0, x, [0.0, 0.0]).shape == (5,)
    assert paper.output(0.0, np.array(x)[:, None], [0.0, 0.0]).shape == (5,)


@pytest.mark.parametrize("kwargs, exc, match", [
    (dict(states=['V', 'V', 'h', 'alpha', 'q']), ValueError,
     "'states': signal name 'V' is given twice"),
    (dict(states=STATES, outputs=['y', 'y', 'a', 'b', 'c']), ValueError,
     "'outputs': signal name 'y' is given twice"),
    (dict(states=STATES, inputs=['u', 'u']), ValueError,
     "'inputs': signal name 'u' is given twice"),
    (dict(states=STATES, bmm_weight='a'), TypeError, "'bmm_weight'"),
    (dict(states=STATES, bmm_weight=1.5), ValueError, "'bmm_weight'"),
    (dict(states=STATES, bmm_weight=np.nan), ValueError, "'bmm_weight'"),
    (dict(states=STATES, reduction='fast'), ValueError, "'reduction'"),
    (dict(states=STATES, weights='x'), TypeError, "'weights'"),
])
def test_system_options_checked(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        it2ts(_rules(), **kwargs)


def test_duplicate_rule_names_refused():
    with pytest.raises(ValueError, match="rule name 'R' is given to rules "
                       "0 and 1"):
        it2ts(_rules(('R', 'R')), states=STATES)


def test_unnamed_rules_not_renamed_in_place():
    near, far = paper_sets()
    A, B, C = -np.eye(5), np.ones((5, 2)), np.eye(5)
    rules = [Rule({'gamma': near}, A, B, C), Rule({'gamma': far}, A, B, C)]
    sys = it2ts(rules, states=STATES)
    assert [r.name for r in rules] == ['rule', 'rule']
    assert [r.name for r in sys.rules] == ['rule1', 'rule2']


@pytest.mark.parametrize("premise, match", [
    (lambda x: np.stack([x[..., 1], x[..., 1]], axis=-1),
     r"premise function .* returns shape \(5, 2\)|returns shape \(2,\)"),
    (lambda x: np.zeros(3), r"returns shape \(3,\)"),
])
def test_premise_function_shape_checked(premise, match):
    near = paper_sets()[0]
    rule = Rule([(premise, near)], -np.eye(5), np.ones((5, 2)), np.eye(5),
                name='Rz')
    with pytest.raises(ValueError, match="rule 'Rz'.*" + match):
        it2ts([rule], states=STATES)


def test_premise_function_checked_at_grades():
    """A premise function that fails on zero states is judged where it is
    evaluated: its wrong shape is still named there."""
    near = paper_sets()[0]

    def z(x):
        x = np.asarray(x)
        if not np.any(x):
            raise ZeroDivisionError
        return np.zeros(x.shape[:-1] + (2,))
    rule = Rule([(z, near)], -np.eye(5), np.ones((5, 2)), np.eye(5),
                name='Rz')
    sys = it2ts([rule], states=STATES)
    with pytest.raises(ValueError, match="rule 'Rz': premise function z"):
        sys.firing(np.ones(5))


@pytest.mark.parametrize("build, exc, match", [
    (lambda: Trapezoidal((0, 0, 0, 0), (0, 0, 0, 0), name='t'), ValueError,
     "set 't': 'upper' has zero support"),
    (lambda: fuzzyt2.Triangular((1, 1, 1), (1, 1, 1), name='tri'),
     ValueError, "set 'tri': 'upper' has zero support"),
    (lambda: GaussianUncertainStd('x', 0.1, 0.2, name='g'), TypeError,
     "set 'g': 'mean'"),
])
def test_sets_checked(build, exc, match):
    with pytest.raises(exc, match=match):
        build()


def test_degenerate_lower_shape_still_allowed():
    s = Trapezoidal((0, 0, 0, 0), (-1, 0, 0, 1))
    assert float(s.upper(0.5)) == 0.5


# -- design: option types and ranges, solver limits and settings -----------
@pytest.mark.parametrize("call, exc, match", [
    (lambda s: design.pdc(s, decay_rate='fast'), TypeError, "'decay_rate'"),
    (lambda s: design.pdc(s, decay_rate=-1.0), ValueError, "'decay_rate'"),
    (lambda s: design.pdc(s, timelimit=-1.0), ValueError, "'timelimit'"),
    (lambda s: design.pdc(s, timelimit='x'), TypeError, "'timelimit'"),
    (lambda s: design.pdc(s, max_iterations=0), ValueError,
     "'max_iterations'"),
    (lambda s: design.pdc(s, max_iterations=2.5), ValueError,
     "'max_iterations'"),
    (lambda s: design.pdc(s, strict_margin='x'), TypeError,
     "'strict_margin'"),
    (lambda s: design.mfd_pdc(s, {1: (-1, 1)}, decay_rate='fast'),
     TypeError, "'decay_rate'"),
    (lambda s: design.lipschitz_observer(s, decay='fast'), TypeError,
     "'decay'"),
    (lambda s: design.isolation_bank(s, faults=2.5), ValueError,
     "'faults' must be an integer, got 2.5"),
    (lambda s: design.isolation_bank(s, faults=True), TypeError,
     "'faults' must be an integer"),
    (lambda s: design.method_designs(s, np.zeros(5), faults=2.5),
     ValueError, "'faults'"),
])
def test_design_options_checked(paper, call, exc, match):
    with pytest.raises(exc, match=match):
        call(paper)


@pytest.mark.parametrize("epsilon, exc", [('x', TypeError),
                                          (0.0, ValueError),
                                          (np.nan, ValueError)])
def test_threshold_epsilon_checked(paper, epsilon, exc):
    obs = design.lipschitz_observer(paper, decay=0.2, active=0.0)
    with pytest.raises(exc, match="'epsilon'"):
        design.threshold(obs, epsilon=epsilon)


@pytest.mark.parametrize("option, status", [
    (dict(max_iterations=1), 'MaxIterations'),
    (dict(timelimit=1e-9), 'MaxTime')])
def test_solver_limit_is_not_infeasibility(paper, option, status):
    with pytest.raises(design.SolverLimitError) as info:
        design.pdc(paper, **option)
    msg = str(info.value)
    assert 'infeasible' not in msg and status in msg
    assert f"'{next(iter(option))}'" in msg


@pytest.mark.parametrize("settings, exc, match", [
    (dict(max_iter='x'), TypeError, "'max_iter'"),
    (dict(max_iter=2.5), TypeError, "'max_iter'"),
    (dict(max_iter=0), ValueError, "'max_iter'"),
    (dict(tol_gap_abs=-1.0), ValueError, "'tol_gap_abs'"),
    (dict(tol_feas=np.nan), ValueError, "'tol_feas'"),
    (dict(verbose=1), TypeError, "'verbose'"),
    (dict(max_step_fraction=2.0), ValueError, "'max_step_fraction'"),
    (dict(direct_solve_method='foo'), ValueError, "direct_solve_method"),
    (dict(no_such=1), ValueError, "'no_such'"),
])
def test_clarabel_settings_checked(settings, exc, match):
    with pytest.raises(exc, match=match):
        design.ClarabelSolver.configured(**settings)


# -- ftc: blocks and simulate ------------------------------------------------
import control as ct  # noqa: E402

import ftc  # noqa: E402


@pytest.mark.parametrize("call, match", [
    (lambda: ftc.create_sensor_iosystem(['a', 'a', 'b']),
     "'sensors': sensor 'a' is given twice"),
    (lambda: ftc.create_sensor_iosystem(['a', 'b'], outputs=['m', 'm']),
     "'outputs': signal name 'm' is given twice"),
    (lambda: ftc.create_plant_iosystem(ftc.examples.four_sensor_model(),
                                       sensors=['a', 'a', 'b', 'c']),
     "'sensors': sensor 'a' is given twice"),
    (lambda: ftc.create_sensor_iosystem(
        ['a', 'b'], {'c': ftc.SensorFault('bias', 1.0, 1.0)}),
     "unknown sensor 'c'"),
])
def test_sensor_names_checked(call, match):
    with pytest.raises(ValueError, match=match):
        call()


@pytest.mark.parametrize("kwargs, exc, match", [
    (dict(kind='bias', onset='x', magnitude=1.0), TypeError, "'onset'"),
    (dict(kind='intermittent', onset=1.0, magnitude=1.0, duty=0.0),
     ValueError, "'duty'"),
    (dict(kind='bias', onset=1.0, magnitude=1.0, end=1.0), ValueError,
     "'end'"),
    (dict(kind='nope', onset=1.0, magnitude=1.0), ValueError, "kind"),
])
def test_sensor_fault_checked(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        ftc.SensorFault(**kwargs)


def test_detector_from_another_models_design(paper):
    obs = design.lipschitz_observer(paper, decay=0.2, active=0.0)
    with pytest.raises(ValueError, match="'observer' must use all outputs "
                       "of 'model'"):
        ftc.create_detection_iosystem(ftc.examples.four_sensor_model(), obs,
                                      0.5)


def test_controller_from_another_models_design(paper):
    nom = design.nominal_controller(paper, active=0.0)
    with pytest.raises(ValueError, match="'nominal' gains have shape"):
        ftc.create_fuzzy_controller_iosystem(
            ftc.examples.four_sensor_model(), nom)


def _loop(a=-1.0):
    P = ct.ss([[a]], [[1.0]], [[1.0]], 0, inputs='u', outputs='y',
              name='P')
    K = ct.nlsys(None, lambda t, x, u, p: [0.0], inputs=0, outputs='u',
                 name='K')
    return ct.interconnect([P, K], inplist=[], outlist='y')


T = np.linspace(0.0, 1.0, 11)


@pytest.mark.parametrize("kwargs, exc, match", [
    (dict(T=[0.0, np.nan, 1.0]), ValueError, "'T' contains NaN"),
    (dict(T=[0.0, 2.0, 1.0]), ValueError, "'T' must be strictly"),
    (dict(T=[0.0]), ValueError, "'T' must be a 1-D time grid"),
    (dict(T=['a', 'b']), TypeError, "'T'"),
    (dict(X0=[np.nan]), ValueError, "'X0' contains NaN"),
    (dict(X0=[None]), ValueError, "'X0' contains NaN"),
    (dict(X0=[0.0, 1.0]), ValueError, "'X0' has 2 entries"),
    (dict(U=np.zeros((2, 11))), ValueError, "'U' has shape"),
    (dict(rtol='x'), TypeError, "'rtol'"),
    (dict(atol=-1.0), ValueError, "'atol'"),
    (dict(max_step=0.0), ValueError, "'max_step'"),
    (dict(events=[np.nan]), ValueError, "'events' contains NaN"),
    (dict(method='euler'), ValueError, "'method'"),
    (dict(params=3), TypeError, "'params'"),
])
def test_simulate_arguments_checked(kwargs, exc, match):
    args = dict(T=T, X0=[0.0])
    args.update(kwargs)
    with pytest.raises(exc, match=match):
        ftc.simulate(_loop(), args.pop('T'), args.pop('X0'), **args)


@pytest.mark.parametrize("method", ['fused', 'interconnect'])
def test_diverging_simulation_stopped(method):
    loop = _loop(a=2.0)
    with pytest.raises(ftc.SimulationError) as info:
        ftc.simulate(loop, np.linspace(0, 30, 31), [1.0], method=method)
    msg = str(info.value)
    assert "\n" not in msg and "Likely cause: the loop diverges" in msg
    assert "'P_x[0]'" in msg or "P" in msg


@pytest.fixture(scope='module')
def other_designs():
    """Quick designs for the 4-sensor model, and a 3-rule model of the
    same sizes to misuse them with."""
    four = ftc.examples.four_sensor_model()
    F = np.eye(4)[:, [0]]
    D = np.array([0.0, 0.0, 0.0, 1.0])
    near = GaussianUncertainStd(0.0, 0.8, 1.2, name='near')
    three = it2ts([Rule({'x1': near}, -np.eye(4), np.ones((4, 2)),
                        np.eye(4), name=f"R{k}") for k in range(3)],
                  states=['x1', 'x2', 'x3', 'x4'], name='three')
    return dict(
        three=three,
        est=design.augmented_observer(four, D, F=F, decay=0.2, active=0.0),
        pi=design.pi_observer(four, D, F=F, decay=0.2),
        obs=design.lipschitz_observer(four, decay=0.2, active=0.0),
        bank=design.isolation_bank(four, faults=1, decay=0.2, active=0.0),
        nom=design.nominal_controller(four, active=0.0))


@pytest.mark.parametrize("build, match", [
    (lambda d, m: ftc.create_augmented_observer_iosystem(m, {(0,): d['est']}),
     r"'designs'\[\(0,\)\] (has 2 rules, 'model' has 3|is for 4 outputs, "
     r"'model' has 5)"),
    (lambda d, m: ftc.create_pi_observer_iosystem(m, {(0,): d['pi']}),
     r"'designs'\[\(0,\)\] (has 2 rules, 'model' has 3|is for 4 outputs, "
     r"'model' has 5)"),
    (lambda d, m: ftc.create_detection_iosystem(m, d['obs'], 0.5),
     r"'observer' (has 2 gains, 'model' has 3 rules|must use all outputs)"),
    (lambda d, m: ftc.create_isolation_iosystem(m, d['bank'], 0.5),
     r"(has 2 gains, 'model' has 3 rules|'bank' was designed for 4 "
     r"outputs, 'model' has 5)"),
    (lambda d, m: ftc.create_fuzzy_controller_iosystem(m, d['nom']),
     r"'nominal' (has 2 gains, 'model' has 3 rules|gains have shape)"),
])
@pytest.mark.parametrize("which", ['three', 'paper'])
def test_blocks_from_another_models_design(other_designs, paper, build,
                                           match, which):
    model = other_designs['three'] if which == 'three' else paper
    with pytest.raises(ValueError, match=match):
        build(other_designs, model)


# -- design: the design routines, before any solve ----------------------------

def textbook(a, b):
    """Tanaka and Wang's two-rule example (section 3.2)."""
    return [(np.array([[2.0, -10.0], [1.0, 0.0]]), np.array([[1.0], [0.0]])),
            (np.array([[a, -10.0], [1.0, 0.0]]), np.array([[b], [0.0]]))]


@pytest.mark.parametrize("call, error, message", [
    (lambda: design.pdc(textbook(2, 1), method='fancy'), ValueError,
     "'method' must be one of"),
    (lambda: design.pdc(textbook(2, 1), decay_rate=-1), ValueError,
     "'decay_rate' must be a nonnegative number"),
    (lambda: design.pdc(textbook(2, 1), method='relaxed', overlap=5),
     ValueError, r"'overlap' must lie in \[1, 2\]"),
    (lambda: design.pdc(textbook(2, 1), solver='nosuch'), ValueError,
     "unknown solver 'nosuch'"),
    (lambda: design.pdc(textbook(2, 1), strict_margin=0), ValueError,
     "'strict_margin' must be positive"),
    (lambda: design.pdc([(np.eye(2), np.ones((2, 1))),
                         (np.eye(3), np.ones((3, 1)))]),
     ct.ControlDimension, "rule 'R2': 'A' has shape"),
    (lambda: design.pdc([(np.eye(2), [[np.nan], [0]])]), ValueError,
     "rule 1: 'B' contains NaN"),
    (lambda: design.pdc([]), ValueError, "'model' has no rules"),
    (lambda: design.quadratic_stability(textbook(2, 1),
                                        gains=[np.ones((1, 3))] * 2),
     ValueError, "gain of rule 'R1' has shape"),
    (lambda: design.lipschitz_observer(paper_two_rule_system(), decay=0),
     ValueError, "'decay' must be positive"),
    (lambda: design.lipschitz_observer(paper_two_rule_system(),
                                       outputs=[0, 7]),
     ValueError, "'outputs' must be distinct indices of the 5 outputs"),
    (lambda: design.lipschitz_observer(textbook(2, 1)), ValueError,
     "'model' has no output matrices"),
    (lambda: design.isolation_bank(paper_two_rule_system(), faults=5),
     ValueError, r"'faults' must satisfy 1 <= m < p = 5"),
    (lambda: design.pdc_hinf(textbook(2, 1), Bw=np.ones((3, 1)),
                             Cz=np.ones((1, 2))),
     ValueError, "'Bw' has 3 rows, the model has 2 states"),
    (lambda: design.augmented_observer(paper_two_rule_system(), np.ones(4)),
     ValueError, "'D' must be finite with 5 rows"),
    (lambda: design.augmented_observer(paper_two_rule_system(), np.ones(5),
                                       rate_range=(-2, 0)),
     ValueError, "'rate_range' must satisfy"),
    (lambda: design.augmented_observer(paper_two_rule_system(), np.ones(5),
                                       output_scale=[1, 1, 0, 1, 1]),
     ValueError, "'output_scale' must be 5 positive numbers"),
    (lambda: design.threshold(design.lipschitz_observer(
        paper_two_rule_system(), active=0.0), epsilon=0.0),
     ValueError, "'epsilon' must be positive"),
    (lambda: design.threshold(design.lipschitz_observer(
        paper_two_rule_system(), active=0.0), epsilon=0.5, beta=0.5),
     ValueError, "'beta' must be >= 1"),
    (lambda: design.mfd_pdc(paper_two_rule_system(), {'h': (0, 1)}),
     ValueError, "'region' must give a range for the premise variables"),
])
def test_bad_input_fails_before_solving(call, error, message):
    with pytest.raises(error, match=message):
        call()
