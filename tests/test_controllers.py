"""The fuzzy controller block (`ftc.create_fuzzy_controller_iosystem`): the
nominal and FTC laws by hand on a one-rule model, one output law for one
time and for all, and designs of another kind refused."""

import numpy as np
import pytest

import design
import ftc
import fuzzyt2
from ftc.examples import four_sensor_example
from fuzzyt2.examples import paper_two_rule_system


@pytest.fixture(scope='module')
def example():
    return four_sensor_example(ftc=True)


def test_a_failed_or_foreign_design_is_rejected(example):
    with pytest.raises(TypeError, match="must be a lipschitz_observer"):
        ftc.create_detection_iosystem(example.model, {'H': []}, 0.5)
    with pytest.raises(TypeError, match="must be a nominal_controller"):
        ftc.create_fuzzy_controller_iosystem(example.model,
                                             example.designs.detection)


def _one_rule():
    A = np.array([[-1.0, 1.0], [0.0, -2.0]])
    B = np.array([[1.0, 0.0], [0.0, 2.0]])
    rule = fuzzyt2.Rule({}, A, B, np.eye(2), name='R1')
    model = fuzzyt2.it2ts([rule], states=['x1', 'x2'], inputs=['u1', 'u2'],
                          outputs=['y_x1', 'y_x2'])
    return model, A, B, design.nominal_controller(model, active=0.0)


def test_nominal_law_by_hand():
    # u = -(K e + B^+ (nu + A y_d)), e = y_f - y_d (eq. 13), one rule.
    model, A, B, nom = _one_rule()
    ctrl = ftc.create_fuzzy_controller_iosystem(model, nom)
    K = nom.gains['K'][0]
    nu, w = np.array([0.1, -0.2]), np.array([0.3, 0.0])
    yf, yd = np.array([1.0, 2.0]), np.array([0.5, -1.0])
    got = ctrl.outfcn(0.0, np.concatenate([nu, w]), np.concatenate([yf, yd]),
                      ctrl.params)
    want = -(K @ (yf - yd) + np.linalg.pinv(B) @ (nu + A @ yd))
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_ftc_law_by_hand():
    # y_c = y_f - xhat_fw (eq. 91) and u = -((K + G3 dhat G4) e +
    # B^+ (nu + A y_d + D dhat)) (eq. 92).
    model, A, B, nom = _one_rule()
    D = np.array([0.0, 1.0])
    G3, G4 = np.array([[0.1], [0.2]]), np.array([[0.5, -0.5]])
    ctrl = ftc.create_fuzzy_controller_iosystem(model, nom, ftc=True, D=D,
                                                Gamma3=G3, Gamma4=G4)
    K = nom.gains['K'][0]
    nu = np.array([0.1, -0.2])
    yf, yd = np.array([1.0, 2.0]), np.array([0.5, -1.0])
    xfw, dhat = np.array([0.25, 0.0]), 0.4
    u = np.concatenate([yf, yd, xfw, [dhat]])
    got = ctrl.outfcn(0.0, np.concatenate([nu, np.zeros(2)]), u, ctrl.params)
    e = yf - xfw - yd
    want = -((K + dhat * G3 @ G4) @ e +
             np.linalg.pinv(B) @ (nu + A @ yd + D * dhat))
    np.testing.assert_allclose(got, want, rtol=1e-12)
    assert ctrl.input_labels[-1] == 'est_dhat'


def _structured_controller():
    # The teaching model with the paper's structure, switched on at 20 s.
    model = paper_two_rule_system(structure='paper')
    nom = design.nominal_controller(model, g1=0.05)
    return ftc.create_fuzzy_controller_iosystem(model, nom, ftc=True,
                                                D=[0, 0, 0, 0, 1.0])


@pytest.mark.parametrize('which', ['nominal', 'ftc', 'structured'])
@pytest.mark.parametrize('times', [1, 9])
def test_the_output_functions_fast_path_agrees_with_the_law(which, times):
    # The output function keeps a one-time form of the law for speed; the
    # law over a time axis (the bulk pass) gives its values at each time
    # (the grades of many rows may differ from those of one in the last
    # bit), before and after the structure's switch.
    ctrl = _structured_controller() if which == 'structured' else \
        four_sensor_example(ftc=which == 'ftc').controller
    rng = np.random.default_rng(6)
    T = np.linspace(30.0, 10.0, times)
    X = rng.normal(size=(ctrl.nstates, T.size))
    U = rng.normal(size=(ctrl.ninputs, T.size))
    point = np.stack([ctrl.outfcn(t, X[:, j], U[:, j], ctrl.params)
                      for j, t in enumerate(T)], axis=1)
    np.testing.assert_allclose(ctrl.ftc.bulk_output(T, X, U, ctrl.params),
                               point, rtol=1e-12, atol=1e-14)
