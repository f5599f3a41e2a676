"""The compensated residual of a fault estimator (`design.innovation`) and
the estimator block's withdrawal of a set it disagrees with
(`ftc.create_augmented_observer_iosystem`'s ``consistency``)."""

import control as ct
import numpy as np
import pytest
import scipy.linalg as la

import design
import ftc
from design.innovation import _modal_l1, _modal_std


@pytest.fixture(scope='module')
def example():
    return ftc.examples.four_sensor_example()


def test_the_modal_norms_agree_with_the_uniform_grid_and_lyapunov(example):
    # Independent of the modal code: the uniform-grid L1 norm of
    # design.peak_gain and scipy's Lyapunov solver, on every set's error
    # system of the 4-sensor example.
    for key, est in example.designs.estimators.items():
        if est is None:
            continue
        A, B, C, coupling = design.innovation_error_system(
            est, example.model, rule=1)
        assert coupling < 1e-9
        for part in ('rate', 'model_error'):
            for k in range(B[part].shape[1]):
                np.testing.assert_allclose(
                    _modal_l1(A, B[part][:, k:k + 1], C),
                    design.peak_gain(A, B[part][:, k:k + 1], C),
                    rtol=2e-3, atol=1e-9)
        Bn = B['noise']
        X = la.solve_continuous_lyapunov(A, -(Bn @ Bn.T))
        np.testing.assert_allclose(_modal_std(A, Bn, C),
                                   np.sqrt(np.diag(C @ X @ C.T)),
                                   rtol=1e-6, atol=1e-12)


def test_an_unseen_mode_at_the_origin_does_not_count():
    # A mode at 0 that the output does not see: the uniform grid cannot
    # integrate it, the modal norm leaves it out.
    A = np.diag([0.0, -2.0])
    B = np.array([[1.0], [1.0]])
    C = np.array([[0.0, 1.0]])
    assert abs(_modal_l1(A, B, C)[0] - 0.5) < 1e-3
    with pytest.raises(ValueError, match="mode at 0"):
        _modal_l1(A, B, np.array([[1.0, 1.0]]), label='here')



def test_estimator_modes_are_the_blocks_own(example):
    # Independent of the error system's algebra: the estimator block's
    # Jacobian (finite differences of its update), at a measurement where
    # both rules fire.  Its modes are those of the grade-mixed error
    # system plus the q poles -1/tau of the ddhat filter, which nothing
    # reads back.
    y = np.array([0.3, -0.2, 0.1, 0.05])
    h = np.ravel(example.model.grades(y))
    assert h.min() > 0.01
    checked = 0
    for key, est in example.designs.estimators.items():
        if est is None or 'Gamma2' not in est.gains:
            continue
        blk = ftc.create_augmented_observer_iosystem(
            example.model, {key: est}, premise='measurement')
        u = np.concatenate([np.zeros(blk.ninputs - y.size), y])
        x0 = np.zeros(blk.nstates)
        f0 = blk.updfcn(0.0, x0, u, {})
        J = np.column_stack([(blk.updfcn(0.0, x0 + 1e-6 * e, u, {}) - f0)
                             / 1e-6 for e in np.eye(blk.nstates)])
        A = sum(hi * design.innovation_error_system(est, example.model,
                                                    rule=i)[0]
                for i, hi in enumerate(h))
        q = est.gains['Gamma2'].shape[0]
        want = np.sort_complex(np.concatenate([np.linalg.eigvals(A),
                                               [-20.0] * q]))
        np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(J)),
                                   want, atol=1e-4)
        modes = design.estimator_modes(est, example.model)
        assert sorted(modes) == ['R1@0', 'R2@0']
        for i, name in enumerate(('R1@0', 'R2@0')):
            np.testing.assert_allclose(
                np.sort_complex(modes[name]), np.sort_complex(
                    np.linalg.eigvals(design.innovation_error_system(
                        est, example.model, rule=i)[0])))
        checked += 1
    assert checked >= 4

def _loop(example, code, faults, fallback='zero', decided=0.0):
    """The example's plant under nominal control, its estimator told that
    the set `code` is decided (from time `decided` on), noise-free, the
    example's disturbance."""
    md = example.designs
    bounds = {k: design.innovation_bound(e, example.model, d_rate=0.1,
                                         active=[0.0], margin=1.25)
              for k, e in md.estimators.items() if e is not None}
    est = ftc.create_augmented_observer_iosystem(
        example.model, md.estimators, select='iso_set',
        consistency=bounds, consistency_hold=0.5,
        consistency_fallback=fallback)
    sens = ftc.create_sensor_iosystem(example.states, faults)
    ctrl = ftc.create_fuzzy_controller_iosystem(example.model, md.nominal)
    const = ct.nlsys(None, lambda t, x, u, p: [
        float(code) if t >= decided else 0.0], inputs=0,
                     outputs='iso_set', name='decided')
    loop = ftc.create_ftc_loop(example.plant, sens, ctrl,
                               disturbance=example.disturbance_block,
                               reference=example.reference, estimator=est,
                               extra=[const])
    T = np.linspace(0.0, 30.0, 601)
    X0 = ftc.initial_state(loop, np.zeros(4), example.yd)
    resp = ftc.simulate(loop, T, X0, U=np.zeros((loop.ninputs, T.size)))
    k = est.faulty_sets.index(ftc.mask_set(code))
    rows = [loop.state_labels.index(f"estimator_est{k}_w[{j}]")
            for j in range(4)]
    ratio = np.max(np.abs(resp.states[rows]) / bounds[
        ftc.mask_set(code)].threshold[:, None], axis=0)
    return resp, ratio, loop


@pytest.mark.parametrize('kind', ['bias', 'ramp', 'sinusoid'])
def test_the_right_sets_compensated_residual_stays_under_its_bound(
        example, kind):
    # Faults of the set itself, of any shape, do not enter its
    # compensated residual: the set is never withdrawn.
    shape = dict(omega=1.0) if kind == 'sinusoid' else {}
    faults = {'x1': ftc.SensorFault(kind, 5.0, 0.5, **shape),
              'x3': ftc.SensorFault('bias', 8.0, -0.3)}
    resp, ratio, _ = _loop(example, ftc.set_mask((0, 2)), faults)
    # Under the threshold, and not by a wide margin: the bound is tight
    # (0.74 of the threshold, 0.93 of the bound, whatever the shape).
    assert 0.6 < ratio.max() < 1.0
    assert np.all(resp.outputs[resp.output_labels.index('est_trust')] == 1)


def test_a_fault_outside_the_set_withdraws_its_compensation(example):
    faults = {'x1': ftc.SensorFault('bias', 5.0, 0.5),
              'x3': ftc.SensorFault('bias', 12.0, -0.3)}
    resp, ratio, _ = _loop(example, ftc.set_mask((0,)), faults)
    t = resp.time
    trust = resp.outputs[resp.output_labels.index('est_trust')]
    xfw = resp.outputs[resp.output_labels.index('est_xfw_x1')]
    # Consistent with x1 alone until x3's fault; then, after the hold,
    # withdrawn for good (the x1 estimate itself keeps running).
    assert ratio[t < 12.0].max() < 1.0
    first = t[np.argmax(ratio > 1.0)]
    assert 12.0 <= first < 14.0
    gone = t[np.argmax(trust == 0.0)]
    assert first + 0.9 <= gone <= first + 1.1 + 0.05
    assert np.all(trust[t >= gone] == 0.0) and np.all(xfw[t >= gone] == 0.0)
    assert np.all(trust[t < first + 0.5] == 1.0)


def test_the_hold_fallback_keeps_what_the_set_had_right(example):
    # {x1} decided, right until x3's fault at 12 s: withdrawn, its x1
    # estimate falls back to its value when the disagreement began (the
    # true 0.5), not to zero.  The disturbance estimate still goes.
    faults = {'x1': ftc.SensorFault('bias', 5.0, 0.5),
              'x3': ftc.SensorFault('bias', 12.0, -0.3)}
    resp, ratio, loop = _loop(example, ftc.set_mask((0,)), faults,
                              fallback='hold')
    t = resp.time
    trust = resp.outputs[resp.output_labels.index('est_trust')]
    xfw = resp.outputs[resp.output_labels.index('est_xfw_x1')]
    dhat = resp.outputs[resp.output_labels.index('est_dhat')]
    first = t[np.argmax(ratio > 1.0)]
    gone = t[np.argmax(trust == 0.0)]
    assert 12.0 <= first < 14.0 and gone < 15.0
    k = loop.blocks['estimator'].faulty_sets.index((0,))
    held = resp.states[loop.state_labels.index(f"estimator_est{k}_held[0]")]
    # The held copy followed the estimate until the crossing, then stayed.
    before = (t > 8.0) & (t < first - 0.3)
    np.testing.assert_allclose(held[before], xfw[before], atol=2e-3)
    assert np.ptp(held[t >= first]) < 1e-9
    assert abs(held[-1] - 0.5) < 0.02
    np.testing.assert_allclose(xfw[t >= gone], held[t >= gone], atol=1e-12)
    assert np.all(dhat[t >= gone] == 0.0)
    # Without the disagreement, the fallback changes nothing (up to the
    # integrator's steps, which the held states change).
    quiet, _, _ = _loop(example, ftc.set_mask((0,)),
                        {'x1': ftc.SensorFault('bias', 5.0, 0.5)},
                        fallback='hold')
    plain, _, _ = _loop(example, ftc.set_mask((0,)),
                        {'x1': ftc.SensorFault('bias', 5.0, 0.5)})
    np.testing.assert_allclose(quiet.outputs, plain.outputs, atol=1e-5)


def test_a_wrong_set_holds_nothing(example):
    # {x1} decided at 6 s while only x3 is faulty (from 5 s): it
    # disagrees from its decision on, so it never held anything and its
    # fault estimate goes to zero.
    faults = {'x3': ftc.SensorFault('bias', 5.0, -0.3)}
    resp, ratio, loop = _loop(example, ftc.set_mask((0,)), faults,
                              fallback='hold', decided=6.0)
    t = resp.time
    trust = resp.outputs[resp.output_labels.index('est_trust')]
    xfw = resp.outputs[resp.output_labels.index('est_xfw_x1')]
    gone = t[np.argmax(trust == 0.0)]
    assert 6.9 < gone < 8.0          # 2 x hold after the decision
    # (What it held is the estimate of the integrator's first instant
    # after the decision, before the clock ran: a thousandth at most.)
    live = np.abs(xfw[(t > 6.0) & (t < gone)]).max()
    assert live > 0.01
    assert np.abs(xfw[t >= gone]).max() < 1e-3 * live


def test_consistency_is_refused_where_it_cannot_run(example):
    md = example.designs
    key = next(k for k, e in md.estimators.items() if e is not None)
    good = {key: np.ones(4)}
    make = ftc.create_augmented_observer_iosystem
    with pytest.raises(ValueError, match="needs 'select'"):
        make(example.model, md.estimators, consistency=good)
    for bad, match in (({(3, 1, 2): np.ones(4)}, "has no design"),
                       ({key: np.ones(3)}, "must be 4 positive"),
                       ({key: [1.0, 0.0, 1.0, 1.0]}, "must be 4 positive")):
        with pytest.raises(ValueError, match=match):
            make(example.model, md.estimators, select='iso_set',
                 consistency=bad)
    with pytest.raises(TypeError, match="must map faulty sets"):
        make(example.model, md.estimators, select='iso_set',
             consistency=[1.0])
    with pytest.raises(ValueError, match="'consistency_hold' must be"):
        make(example.model, md.estimators, select='iso_set',
             consistency=good, consistency_hold=0.0)
    est = make(example.model, md.estimators, select='iso_set',
               consistency=good)
    loop = ftc.create_ftc_loop(
        example.plant, example.sensors, example.controller,
        disturbance=example.disturbance_block, reference=example.reference,
        detector=example.detector, isolation=example.isolation,
        estimator=est, pi_observer=example.pi_observer)
    with pytest.raises(NotImplementedError, match="compensated residual"):
        ftc.sample_stack(loop, 0.01)


def test_innovation_bound_names_bad_input(example):
    est = next(e for e in example.designs.estimators.values()
               if e is not None)
    model = example.model
    for kw, match in ((dict(noise_std=[1.0]), "'noise_std' must be 4"),
                      (dict(model_error=[-1.0] * 4), "'model_error' must"),
                      (dict(d_rate=-1.0), "'d_rate' must be >= 0"),
                      (dict(tau=0.0), "'tau' must be positive"),
                      (dict(margin=0.5), "'margin' must be >= 1"),
                      (dict(false_alarm=0.7), "'false_alarm' must be in")):
        with pytest.raises(ValueError, match=match):
            design.innovation_bound(est, model, **kw)
    with pytest.raises(TypeError, match="augmented_observer"):
        design.innovation_bound(example.designs.detection, model)
    with pytest.raises(TypeError, match="augmented_observer"):
        design.estimator_modes(example.designs.detection, model)
    with pytest.raises(ValueError, match="'tau' must be positive"):
        design.estimator_modes(est, model, tau=-0.05)
    with pytest.raises(ValueError, match="designed for 2 rules, 'model' "
                                         "has 1"):
        design.estimator_modes(est, [model.local_models()[0]])
