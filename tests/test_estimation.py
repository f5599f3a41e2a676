"""The augmented and PI observer blocks (`ftc.estimation`): the standby
gains until the gate rises, the decided set's design in the outputs, one
output law for one time and for all, and the set codes."""

import numpy as np
import pytest

import design
import ftc
import fuzzyt2


def test_estimator_runs_its_standby_gains_until_the_gate_rises():
    model = fuzzyt2.examples.paper_two_rule_system()
    D = [0, 0, 0, 0, np.pi / 60]
    F = np.zeros((5, 2))
    F[0, 0] = F[2, 1] = 1
    res = design.augmented_observer(model, D, F=F, decay=0.02,
                                    lipschitz=0.01, standby=True)
    gated = ftc.create_augmented_observer_iosystem(model, res,
                                                   standby='det_latch')
    plain = ftc.create_augmented_observer_iosystem(model, res)
    # A design whose own gains are the standby ones: what gate 0 must run.
    swapped = design.DesignResult(res.design, dict(res.gains), {}, 'ok',
                                  'none', 0.0, info=dict(res.info))
    swapped.gains.update(M=res.gains['standby']['M'],
                         N=res.gains['standby']['N'],
                         Gamma2=res.gains['standby']['Gamma2'])
    standby = ftc.create_augmented_observer_iosystem(model, swapped)
    assert gated.input_labels[-1] == 'det_latch'
    rng = np.random.default_rng(1)
    x = rng.normal(size=gated.nstates)
    u = rng.normal(size=plain.ninputs)
    for gate, ref in ((1.0, plain), (0.0, standby)):
        np.testing.assert_allclose(
            gated.updfcn(25.0, x, np.append(u, gate), gated.params),
            ref.updfcn(25.0, x, u, ref.params), rtol=1e-12, atol=1e-12)
    bare = design.augmented_observer(model, D, F=F, decay=0.02,
                                     lipschitz=0.01)
    with pytest.raises(ValueError, match="no standby gains"):
        ftc.create_augmented_observer_iosystem(model, bare, standby='g')
    with pytest.raises(TypeError, match="'standby' must be a signal name"):
        ftc.create_pi_observer_iosystem(model, design.pi_observer(
            model, D, F=F, decay=0.02, lipschitz=0.01), standby=1)


def test_set_codes():
    assert ftc.set_mask([2, 0, 2]) == 5 and ftc.set_mask(()) == 0
    assert ftc.mask_set(6) == (1, 2) and ftc.mask_set(0) == ()
    assert ftc.mask_set(ftc.set_mask((0, 3))) == (0, 3)


@pytest.fixture(scope='module')
def example():
    return ftc.examples.four_sensor_example()


def _expected(est, x, y, key):
    """The outputs of the design of set `key`, from its gains alone."""
    res = est.designs[est.faulty_sets.index(key)]
    V, Cau = res.gains['V'], res.gains['C_au']
    n, q = 4, 1
    N = max(d.gains['M'][0].shape[0] for d in est.designs)
    per = N + q + 4 + q
    k = est.faulty_sets.index(key)
    X = x[k * per:(k + 1) * per]
    xau = X[:V.shape[0]] + V @ y
    return np.concatenate([xau[:n], Cau[:, n:] @ xau[n:], X[N:N + q]])


@pytest.mark.parametrize('role', ['estimator', 'pi_observer'])
def test_the_outputs_are_the_decided_sets_design(example, role):
    est = example.loop.blocks[role]
    rng = np.random.default_rng(8)
    x, y = rng.normal(size=est.nstates), rng.normal(size=4)
    nu = 2
    for key in est.faulty_sets:
        u = np.concatenate([np.zeros(nu), y, [ftc.set_mask(key)]])
        np.testing.assert_allclose(est.outfcn(0.0, x, u, est.params),
                                   _expected(est, x, y, key), rtol=1e-12,
                                   atol=1e-14)
    # Nothing decided, a set without a design (three sensors, beyond the
    # bank's two) or a code outside the table: no estimates.
    assert (0, 1, 2) not in est.faulty_sets
    for code in (0, ftc.set_mask((0, 1, 2)), 99):
        u = np.concatenate([np.zeros(nu), y, [code]])
        assert not np.any(est.outfcn(0.0, x, u, est.params))


@pytest.mark.parametrize('role', ['estimator', 'pi_observer'])
def test_the_output_law_is_one_for_one_time_and_for_all(example, role):
    est = example.loop.blocks[role]
    rng = np.random.default_rng(9)
    codes = [0] + [ftc.set_mask(k) for k in est.faulty_sets] + [9, 99]
    T = np.linspace(0.0, 1.0, len(codes))
    X = rng.normal(size=(est.nstates, T.size))
    U = np.vstack([rng.normal(size=(6, T.size)), [codes]])
    point = np.stack([est.outfcn(t, X[:, j], U[:, j], est.params)
                      for j, t in enumerate(T)], axis=1)
    assert np.array_equal(est.ftc.bulk_output(T, X, U, est.params), point)


@pytest.mark.parametrize('role', ['estimator', 'pi_observer'])
def test_implausible_estimates_fade_the_compensation(example, role):
    est = example.loop.blocks[role]
    factory = ftc.create_augmented_observer_iosystem if role == \
        'estimator' else ftc.create_pi_observer_iosystem
    designs = dict(zip(est.faulty_sets, est.designs))
    rng = np.random.default_rng(10)
    x, y = rng.normal(size=est.nstates), rng.normal(size=4)
    key = est.faulty_sets[-1]
    u = np.concatenate([np.zeros(2), y, [ftc.set_mask(key)]])
    raw = est.outfcn(0.0, x, u, est.params)
    n, p = 4, 4
    j = int(np.argmax(np.abs(raw[n:n + p])))
    i = int(np.argmax(np.abs(raw[:n])))
    for ratio, weight in ((0.9, 1.0), (1.5, 0.5), (2.5, 0.0)):
        # Only fault j limited, at |its estimate| / ratio; then only
        # state i; then only the disturbance estimate.
        fault_limit, state_limit = np.full(p, np.inf), np.full(n, np.inf)
        fault_limit[j] = abs(raw[n + j]) / ratio
        state_limit[i] = abs(raw[i]) / ratio
        for limits in (dict(fault_limit=fault_limit),
                       dict(state_limit=state_limit),
                       dict(disturbance_limit=abs(raw[n + p]) / ratio)):
            blk = factory(example.model, designs, select='iso_set',
                          **limits)
            out = blk.outfcn(0.0, x, u, blk.params)
            # The state estimate stays; the fault and disturbance
            # estimates, which the controller compensates, fade.
            np.testing.assert_allclose(out[:n], raw[:n], rtol=1e-12)
            np.testing.assert_allclose(out[n:], weight * raw[n:],
                                       rtol=1e-12, atol=1e-15)
            T = np.array([0.0, 1.0])
            X, U = np.stack([x, x], axis=1), np.stack([u, 0 * u], axis=1)
            bulk = blk.ftc.bulk_output(T, X, U, blk.params)
            assert np.array_equal(bulk[:, 0], out)
            assert not np.any(bulk[:, 1])          # nothing decided
    for bad, match in (([1.0, 2.0], "must have one entry per output"),
                       ([1.0, -1.0, 1.0, 1.0], "must be positive"),
                       ([1.0, np.nan, 1.0, 1.0], "must be positive")):
        with pytest.raises(ValueError, match=f"'fault_limit' {match}"):
            factory(example.model, designs, select='iso_set',
                    fault_limit=bad)
    with pytest.raises(ValueError, match="'state_limit' must have one "
                       "entry per state"):
        factory(example.model, designs, select='iso_set',
                state_limit=[1.0])
    for bad, match in (([1.0, 2.0], "must have one entry per disturbance"),
                       (0.0, "must be positive"), (np.nan, "must be positive")):
        with pytest.raises(ValueError, match=f"'disturbance_limit' {match}"):
            factory(example.model, designs, select='iso_set',
                    disturbance_limit=bad)


def test_a_handover_weighs_every_design_by_its_weight_state(example):
    # With a handover, the compensation outputs are sum_k W_k C_k: design
    # k's weight W_k follows the decided set's worth (1 within its
    # limits, 0 for the others) with the handover's time constant, and
    # its copy C_k follows its estimates (clipped at twice their limits)
    # with the block's tau times that worth, so a withdrawn set's copy
    # stays.  The estimate outputs stay the decided set's.
    est = example.loop.blocks['estimator']
    designs = dict(zip(est.faulty_sets, est.designs))
    K, n, p, q = len(est.faulty_sets), 4, 4, 1
    blk = ftc.create_augmented_observer_iosystem(
        example.model, designs, select='iso_set', handover=2.0,
        disturbance_limit=1e6)
    nx = est.nstates
    assert blk.nstates == nx + K + K * (p + q)
    assert blk.state_labels[nx:nx + K] == [f"est{k}_weight"
                                           for k in range(K)]
    assert blk.state_labels[-1] == f"est{K - 1}_comp[{p + q - 1}]"
    assert blk.output_labels == est.output_labels + [
        f"est_comp_{s}" for s in example.states] + ['est_comp_dhat']
    m = n + p + q                               # the compensation's rows
    rng = np.random.default_rng(11)
    x = np.concatenate([rng.normal(size=nx), np.zeros(K),
                        rng.normal(size=K * (p + q))])
    C = x[nx + K:].reshape(K, p + q)
    y = rng.normal(size=4)
    b = est.faulty_sets[-1]
    ka, kb = 0, K - 1
    x[nx + ka], x[nx + kb] = 0.3, 0.5
    u = np.concatenate([np.zeros(2), y, [ftc.set_mask(b)]])
    out = blk.outfcn(0.0, x, u, blk.params)
    eb = _expected(est, x, y, b)
    np.testing.assert_allclose(out[:m], eb, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(out[m:], 0.3 * C[ka] + 0.5 * C[kb],
                               rtol=1e-12)
    tau = 0.05                                  # the block's default
    dx = blk.updfcn(0.0, x, u, blk.params)
    want = -x[nx:nx + K] / 2.0
    want[kb] = (1.0 - 0.5) / 2.0
    np.testing.assert_allclose(dx[nx:nx + K], want, rtol=1e-12)
    dC = dx[nx + K:].reshape(K, p + q)
    np.testing.assert_allclose(dC[kb], (eb[n:] - C[kb]) / tau, rtol=1e-9)
    assert not np.any(np.delete(dC, kb, axis=0))
    # An estimate beyond twice its limit: its set is worth 0, its weight
    # heads for 0 and its copy stays.
    j = int(np.argmax(np.abs(eb[n:n + p])))
    limit = np.full(p, np.inf)
    limit[j] = abs(eb[n + j]) / 3.0
    tight = ftc.create_augmented_observer_iosystem(
        example.model, designs, select='iso_set', handover=2.0,
        fault_limit=limit)
    out = tight.outfcn(0.0, x, u, tight.params)
    assert not np.any(out[n:m])             # the decided set's, faded
    dx = tight.updfcn(0.0, x, u, tight.params)
    assert dx[nx + kb] == pytest.approx(-0.5 / 2.0)
    assert not np.any(dx[nx + K:])
    # One law for one time and for all.
    T = np.array([0.0, 1.0])
    X, U = np.stack([x, 0.5 * x], axis=1), np.stack([u, u], axis=1)
    bulk = blk.ftc.bulk_output(T, X, U, blk.params)
    np.testing.assert_array_equal(bulk[:, 0], blk.outfcn(0.0, x, u,
                                                         blk.params))
    for bad, match in ((0.0, "'handover' must be a positive time"),
                       (np.inf, "'handover' must be a positive time")):
        with pytest.raises(ValueError, match=match):
            ftc.create_augmented_observer_iosystem(
                example.model, designs, select='iso_set', handover=bad)
    with pytest.raises(NotImplementedError, match="hands its compensation"):
        loop = ftc.create_ftc_loop(
            example.plant, example.sensors, example.controller,
            disturbance=example.disturbance_block,
            reference=example.reference, detector=example.detector,
            isolation=example.isolation, estimator=blk,
            pi_observer=example.pi_observer)
        ftc.sample_stack(loop, 0.01)


def test_a_decided_sets_compensation_is_handed_over_in_the_loop(example):
    # The example's x1 bias from 10 s and x3 sinusoid from 15 s, with a
    # 1 s handover: each decided set's weight rises as 1 - exp(-t / 1 s)
    # from its decision, a set left behind decays from where it was, and
    # the weights never exceed 1 in sum.
    est = example.loop.blocks['estimator']
    blk = ftc.create_augmented_observer_iosystem(
        example.model, dict(zip(est.faulty_sets, est.designs)),
        select='iso_set', handover=1.0)
    ctrl = ftc.create_fuzzy_controller_iosystem(
        example.model, example.designs.nominal, ftc=True, D=example.D,
        compensation=[f"est_comp_{s}" for s in example.states],
        disturbance='est_comp_dhat')
    loop = ftc.create_ftc_loop(
        example.plant, example.sensors, ctrl,
        disturbance=example.disturbance_block, reference=example.reference,
        detector=example.detector, isolation=example.isolation,
        estimator=blk, pi_observer=example.pi_observer)
    T = np.linspace(0.0, 25.0, 2501)
    resp = ftc.simulate(loop, T, ftc.initial_state(loop, np.zeros(4),
                                                   example.yd),
                        method='fused')
    labels = list(loop.state_labels)
    W = np.stack([resp.states[labels.index(f'estimator_est{k}_weight')]
                  for k in range(len(est.faulty_sets))])
    code = ftc.signal(resp, 'iso_set')
    first = np.flatnonzero(code > 0)[0]
    k = est.faulty_sets.index(ftc.mask_set(int(round(code[first]))))
    assert not np.any(W[:, :first])
    span = (T > T[first] + 0.1) & (T < T[first] + 2.0) & \
        (code == code[first])
    np.testing.assert_allclose(W[k, span],
                               1.0 - np.exp(-(T[span] - T[first])),
                               atol=0.02)
    assert W.sum(axis=0).max() <= 1.0 + 1e-9
    assert ftc.isolation_decision(resp, example.states)[0] == ['x1', 'x3']
    final = est.faulty_sets.index((0, 2))
    assert W[final, -1] > 0.95
    # The controller compensates the handed-over estimates.
    comp = ftc.signal(resp, 'est_comp_x1')
    assert abs(comp[-1] - ftc.signal(resp, 'est_xfw_x1')[-1]) < \
        0.05 * abs(comp[-1])
    assert not np.any(comp[:first])
