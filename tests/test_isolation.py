"""The bank's structure decision and its block: the decided set follows the
firing pattern for the right reason, and bad thresholds are refused."""

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import design
import ftc
from ftc.examples import four_sensor_example, four_sensor_model


def _bank(p, m):
    sets = list(itertools.combinations(range(p), m))
    kept = np.ones((len(sets), p), dtype=bool)
    for row, s in enumerate(sets):
        kept[row, list(s)] = False
    return sets, kept


@given(p=st.integers(3, 6), m=st.integers(1, 2), data=st.data())
def test_an_ideal_signature_decides_exactly_the_faulty_set(p, m, data):
    if m >= p - 1:
        m = 1
    sets, kept = _bank(p, m)
    size = data.draw(st.integers(1, m))
    faulty = data.draw(st.lists(st.integers(0, p - 1), min_size=size,
                                max_size=size, unique=True))
    # An observer fires exactly when it keeps a faulty sensor.
    fired = kept[:, faulty].any(axis=1)[:, None]
    mask, status = ftc.structure_decision(fired, kept, [True], m)
    assert status[0] == 1
    assert ftc.mask_set(mask[0]) == tuple(sorted(faulty))


def test_a_sensor_is_named_only_once_its_observers_fire():
    # Bank of pairs over 5 sensors; V (0) fails first, h (2) later.
    sets, kept = _bank(5, 2)
    v_only = kept[:, [0]].any(axis=1)
    both = kept[:, [0, 2]].any(axis=1)
    fired = np.stack([np.zeros(len(sets), bool), v_only, both], axis=1)
    mask, status = ftc.structure_decision(fired, kept,
                                          [True, True, True], 2)
    assert status.tolist() == [0, 1, 1]
    assert [ftc.mask_set(k) for k in mask] == [(), (0,), (0, 2)]


def test_no_decision_before_ready_and_too_many_faults_are_said():
    sets, kept = _bank(5, 2)
    fired = kept[:, [0, 2, 4]].any(axis=1)[:, None]
    assert fired.all()            # three faults: every observer fires
    mask, status = ftc.structure_decision(fired, kept, [True], 2)
    assert status[0] == 2 and mask[0] == 0
    mask, status = ftc.structure_decision(fired, kept, [False], 2)
    assert status[0] == 0 and mask[0] == 0


def test_quiet_observers_weigh_by_how_surely_they_would_fire():
    # Three sensors, one fault, observers ignoring {0}, {1}, {2}.  Only the
    # observer ignoring sensor 2 fires: sensor 0 or 1.  The observer
    # ignoring 1 keeps sensor 0 and would surely fire on it (1.0); the one
    # ignoring 0 would hardly fire on sensor 1 (0.1): so sensor 1.
    kept = ~np.eye(3, dtype=bool)
    fired = np.array([[False], [False], [True]])
    mask, status = ftc.structure_decision(fired, kept, [True], 1)
    assert status[0] == 3 and mask[0] == 0          # ambiguous, nothing
    expected = np.array([[0, 0.1, 1], [1.0, 0, 1], [1, 1, 0]])
    mask, status = ftc.structure_decision(fired, kept, [True], 1, expected)
    assert status[0] == 1 and ftc.mask_set(mask[0]) == (1,)


def test_only_a_sure_contradiction_rules_a_set_out():
    # Only the observer ignoring sensor 2 fired: sensor 0 or 1.
    kept = ~np.eye(3, dtype=bool)
    fired = np.array([[False], [False], [True]])
    # Two unsure contradictions of 0.6 each, one against each candidate:
    # within the margin of each other, so nothing is named.
    unsure = np.array([[0, 0.6, 1], [0.6, 0, 1], [1, 1, 0]])
    mask, status = ftc.structure_decision(fired, kept, [True], 1, unsure)
    assert ftc.STATUS[status[0]] == 'ambiguous' and mask[0] == 0
    # The observer ignoring 1 would surely have fired on sensor 0 (1.0)
    # and stayed quiet: sensor 0 is ruled out, whatever the sums.
    sure = np.array([[0, 0.9, 1], [1.0, 0, 1], [1, 1, 0]])
    mask, status = ftc.structure_decision(fired, kept, [True], 1, sure)
    assert status[0] == 1 and ftc.mask_set(mask[0]) == (1,)


def test_quiet_observers_count_only_once_the_fired_ones_settle():
    # Pairs of 5 sensors, a fault on sensor 3: every observer that keeps
    # it fired, one of them only just.  Until it settles the quiet ones
    # are not evidence, and only what every smallest explanation shares
    # (here sensor 3) is named.
    sets, kept = _bank(5, 2)
    fired = kept[:, 3][:, None].copy()
    settled = fired.copy()
    settled[np.flatnonzero(fired[:, 0])[0], 0] = False
    mask, status = ftc.structure_decision(fired, kept, [True], 2,
                                          settled=settled)
    assert ftc.STATUS[status[0]] == 'confirming'
    assert ftc.mask_set(mask[0]) == (3,)
    # Before anything settles, one fired observer alone names nothing.
    first = np.zeros_like(fired)
    first[np.flatnonzero(fired[:, 0])[0], 0] = True
    mask, status = ftc.structure_decision(first, kept, [True], 2,
                                          settled=np.zeros_like(first))
    assert ftc.STATUS[status[0]] == 'confirming' and mask[0] == 0


def _absorbing_bank():
    # Bank of pairs over 5 sensors whose observers that ignore q (4)
    # track V: a slow V fault may leave them quiet (score 0.5).
    sets, kept = _bank(5, 2)
    expected = kept.astype(float)
    for row, s in enumerate(sets):
        if 4 in s:
            expected[row, 0] = 0.5
    return sets, kept, expected


def test_a_decided_sensor_stays_named_while_a_set_with_it_explains():
    sets, kept, expected = _absorbing_bank()
    # Only the observers that keep q have fired: {q} alone explains that,
    # but V was decided before (its fault has not gone away) and {V, q}
    # explains it too, unrefuted (the quiet observers only may have
    # fired on V).
    fired = kept[:, [4]].any(axis=1)[:, None]
    alone = ftc.structure_decision(fired, kept, [True], 2, expected)
    after_v = ftc.structure_decision(fired, kept, [True], 2, expected,
                                     decided=[ftc.set_mask((0,))])
    assert ftc.mask_set(alone[0][0]) == (4,)
    assert ftc.mask_set(after_v[0][0]) == (0, 4) and after_v[1][0] == 1
    # An observer that ignores V and q fires: no set with V is left
    # within two faults that explains it, and V is reconsidered.
    fired2 = fired.copy()
    fired2[sets.index((0, 4)), 0] = True
    mask, status = ftc.structure_decision(fired2, kept, [True], 2, expected,
                                          decided=[ftc.set_mask((0,))])
    assert 0 not in ftc.mask_set(mask[0])
    # A quiet observer that surely fires on V refutes it as well.
    sure = kept.astype(float)
    mask, status = ftc.structure_decision(fired, kept, [True], 2, sure,
                                          decided=[ftc.set_mask((0,))])
    assert ftc.mask_set(mask[0]) == (4,)


def _replay(evidence, age, enabled, hold, settle, refine, kept, expected,
            margin=0.25, times=None):
    from ftc import _kernel
    from ftc.isolation import candidate_sets
    cand = candidate_sets(kept, 2, expected, times)
    return _kernel.refined_decision(
        np.asarray(evidence, float), np.asarray(age, float), float(enabled),
        hold, settle, refine, *cand, _kernel.response_delays(cand[3], cand[4]),
        kept, (1 << kept.shape[1]) - 1, margin)


def test_the_block_replays_its_firing_history_from_its_clocks():
    sets, kept, expected = _absorbing_bank()
    hold, settle = 1.0, 2.0
    # The alarm rose 10 s ago.  8 s ago the observers that keep both V and
    # q fired (a V fault: the quiet ones that keep q would surely have
    # fired on q, so {V} was decided); 3 s ago the other observers that
    # keep q fired.  Those that keep V but not q absorb the slow V fault.
    v_obs, q_obs = kept[:, 0], kept[:, 4]
    age = np.where(v_obs & q_obs, 8.0, np.where(q_obs, 3.0, 0.0))
    evidence = np.where(q_obs, hold + age, 0.0)
    # From the present pattern alone, {q} is the smallest explanation.
    assert _replay(evidence, age, 10.0, hold, settle, False, kept,
                   expected) == (ftc.set_mask((4,)), 1)
    # The history decided {V} first; {V, q} refines it.
    code, status = _replay(evidence, age, 10.0, hold, settle, True, kept,
                           expected)
    assert (ftc.mask_set(code), status) == ((0, 4), 1)
    # 1 s after the q observers fired they have not settled: V stays
    # named, and q too, since the only set with V that explains the new
    # firing has q (without the history: q alone).
    code, status = _replay(evidence - 2.0, age - 2.0, 8.0, hold, settle,
                           True, kept, expected)
    assert (ftc.mask_set(code), ftc.STATUS[status]) == ((0, 4), 'confirming')
    assert ftc.mask_set(_replay(evidence - 2.0, age - 2.0, 8.0, hold, settle,
                                False, kept, expected)[0]) == (4,)


@given(data=st.data())
def test_the_replay_equals_deciding_sample_by_sample(data):
    # Random firing histories and response times on a time grid: the
    # decision that each sample takes from the set last decided
    # (structure_decision's `decided`) and the time since the latest
    # firing equals the block's replay of its clocks at the end.
    sets, kept, expected = _absorbing_bank()
    M, dt, hold, settle = len(sets), 0.5, 1.0, 1.0
    steps = 24
    on = data.draw(st.integers(0, 4))
    fire = [data.draw(st.one_of(st.none(), st.integers(on + 2, steps - 1)))
            for _ in range(M)]
    times = None
    if data.draw(st.booleans()):
        times = dt * np.array(data.draw(st.lists(
            st.sampled_from([0, 1, 3, 7]), min_size=M * 5,
            max_size=M * 5))).reshape(M, 5)
    last, decided = 0, []
    for k in range(steps):
        fired = np.array([f is not None and f <= k for f in fire])
        settled = np.array([f is not None and (k - f) * dt >= settle
                            for f in fire])
        ages = np.array([(k - f) * dt if f is not None and f <= k else 0.0
                         for f in fire])
        ready = k >= on and (k - on) * dt >= hold
        mask, status = ftc.structure_decision(
            fired[:, None], kept, [ready], 2, expected,
            settled=settled[:, None], decided=[last], times=times,
            ages=ages[:, None])
        if status[0] == 1 or (status[0] == 3 and mask[0]):
            last = int(mask[0])
        decided.append((int(mask[0]), int(status[0])))
    k = steps - 1
    age = np.array([(k - f) * dt if f is not None and f <= k else 0.0
                    for f in fire])
    evidence = np.array([hold if f is not None and f <= k else 0.0
                         for f in fire])
    enabled = (k - on) * dt
    assert _replay(evidence, age, enabled, hold, settle, True, kept,
                   expected, times=times) == decided[-1]


def test_a_set_is_not_named_before_its_slow_observers_could_react():
    # Sensors V, gamma, h, alpha, q; observers ignore pairs.  A V and h
    # ramp has fired the three observers that keep h and q, or V and q:
    # {q} is the only single sensor they all keep.  The one quiet observer
    # that surely fires on q (it ignores V and h) takes 5 s to react to a
    # q ramp, so until then its silence is no evidence and q is not named
    # on its own; afterwards it rules q out.
    sets, kept = _bank(5, 2)
    fired = np.zeros(len(sets), dtype=bool)
    for s in [(0, 1), (1, 3), (2, 3)]:
        fired[sets.index(s)] = True
    # No other quiet observer would surely fire on anything.
    expected = 0.5 * kept
    expected[sets.index((0, 2)), 4] = 1.0
    times = np.ones(kept.shape)
    times[sets.index((0, 2)), 4] = 5.0

    def decide(age, times, settled=True):
        # All three fired `age` seconds ago.
        mask, status = ftc.structure_decision(
            fired[:, None], kept, [True], 2, expected,
            settled=np.full((len(sets), 1), settled) & fired[:, None],
            times=times, ages=np.full((len(sets), 1), age))
        return ftc.mask_set(mask[0]), ftc.STATUS[status[0]]
    # Without response times, q is named while the fired ones settle.
    assert decide(0.5, None, settled=False) == ((4,), 'confirming')
    # With them, nothing is named alone, settled or not, for 5 s ...
    assert decide(0.5, times, settled=False) == ((), 'confirming')
    assert decide(2.0, times) == ((), 'confirming')
    # ... and then q is ruled out: a pair is decided without it.
    named, status = decide(5.0, times)
    assert 4 not in named and status in ('decided', 'ambiguous')
    assert decide(5.0, times) == decide(50.0, times)


def test_response_times_must_be_finite_and_nonnegative():
    from ftc.isolation import candidate_sets
    kept = ~np.eye(3, dtype=bool)
    for bad in (-np.ones((3, 3)), np.full((3, 3), np.nan)):
        with pytest.raises(ValueError, match="'times' must be finite"):
            candidate_sets(kept, 1, times=bad)


@pytest.fixture(scope='module')
def bank():
    model = four_sensor_model()
    return model, design.isolation_bank(model, faults=2, decay=0.3,
                                        active=0.0)


def test_thresholds_must_cover_every_observer(bank):
    model, b = bank
    full = {o.faulty: np.ones(len(o.kept)) for o in b if o.isolable}
    iso = ftc.create_isolation_iosystem(model, b, full)
    assert iso.thresholds.shape == (6, 4)
    assert np.all(np.isinf(iso.thresholds[0, [0, 1]]))     # ignored
    missing = dict(full)
    missing.pop((0, 1))
    with pytest.raises(ValueError, match="no entry for the observer"):
        ftc.create_isolation_iosystem(model, b, missing)
    wrong = {**full, (0, 1): [1.0]}
    with pytest.raises(ValueError, match=r"must be 2 positive numbers"):
        ftc.create_isolation_iosystem(model, b, wrong)
    with pytest.raises(ValueError, match="'thresholds' must be positive"):
        ftc.create_isolation_iosystem(model, b, -1.0)
    with pytest.raises(TypeError, match="'thresholds' must be a number"):
        ftc.create_isolation_iosystem(model, b, [1.0, 2.0])
    with pytest.raises(ValueError, match="'signatures' must give 4"):
        ftc.create_isolation_iosystem(model, b, full, signatures={
            o.faulty: [1.0] for o in b})


def test_decoupled_observers_do_not_see_the_disturbance():
    # The 4-sensor plant's disturbance enters x4: observers keeping x4
    # remove it exactly; the others attenuate it.
    model = four_sensor_model()
    D = np.array([0.0, 0.0, 0.0, 1.0])
    b = design.isolation_bank(model, faults=2, decay=0.3, active=0.0,
                              disturbance=D)
    iso = ftc.create_isolation_iosystem(model, b, 1.0, evaluation='raw')
    x = np.array([0.3, -0.2, 0.1, 0.4])
    X = iso.ftc.initial_state(x)
    # One Euler step of plant and bank under a large disturbance, from
    # matched states: the decoupled observers' errors do not move.
    dt, d = 1e-3, 5.0
    for _ in range(200):
        y = x.copy()
        u = np.concatenate([[0.0, 0.0], y])
        dX = iso.updfcn(0.0, X, u, iso.params)
        dx = model.fast_dynamics(0.0, x, np.zeros(2), {}) + D * d
        X, x = X + dt * dX, x + dt * dx
    out = iso.outfcn(0.0, X, np.concatenate([[0.0, 0.0], x]), iso.params)
    ratio = out[:len(iso.observers)]
    for m, obs in enumerate(iso.observers):
        if 3 in obs.kept:
            assert 'input_gain' in obs.result.info
            assert ratio[m] < 1e-9, obs.name
        else:
            assert 'input_gain' not in obs.result.info
            assert ratio[m] > 1e-3, obs.name


@pytest.fixture(scope='module')
def example():
    return four_sensor_example(ftc=True)


def test_bank_update_matches_its_equations_after_a_primed_memo(example):
    # The fused path evaluates the bank's outputs before the control input
    # is known; the state update must still use the actual input.
    # Observers that decouple the disturbance read xhat = z + H_u y and
    # update dz = T f(xhat) + H e.
    iso, model = example.isolation, example.model
    M, n, p, nu = len(iso.observers), 4, 4, 2
    rng = np.random.default_rng(0)
    x, u = rng.normal(size=iso.nstates), rng.normal(size=iso.ninputs)
    iso._out(1.0, x, np.concatenate([np.zeros(nu), u[nu:]]))
    got = iso._rhs(1.0, x, u)[:M * n].reshape(M, n)
    Z = x[:M * n].reshape(M, n)
    y = u[nu:nu + p]
    X, T = Z.copy(), np.stack([np.eye(n)] * M)
    for m, obs in enumerate(iso.observers):
        if 'input_gain' in obs.result.info:
            X[m] += obs.result.info['input_gain'] @ y[list(obs.kept)]
            T[m] = obs.result.info['input_transform']
    assert any('input_gain' in o.result.info for o in iso.observers)
    h = model.grades(X)
    f = model.batch_dynamics(1.0, X, u[:nu], {}, h=h)
    want = np.einsum('mab,mb->ma', T, f)
    E = model.batch_output(X, u[:nu], h=h) - y
    for m, obs in enumerate(iso.observers):
        gain = np.zeros((n, p))
        gain[:, list(obs.kept)] = sum(h[m, i] * obs.result.gains['H'][i]
                                      for i in range(model.nrules))
        want[m] += gain @ E[m]
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_isolation_evidence_waits_for_the_enable_input():
    ex = four_sensor_example()
    model, bank = ex.model, ex.designs.bank
    iso = ftc.create_isolation_iosystem(model, bank, thresholds=0.3,
                                        evaluation='raw', enable='det_latch')
    assert iso.input_labels[-1] == 'det_latch'
    x0 = np.array([0.2, -0.1, 0.3, 0.0])
    # Sensors x1 and x3 off by 2: only the observer ignoring them matches.
    y = x0 + np.array([2.0, 0.0, 2.0, 0.0])
    X = iso.ftc.initial_state(x0)
    k = iso.faulty_sets.index((0, 2))
    M = len(iso.faulty_sets)
    for gate, expect in ((0.0, 0.0), (1.0, 1.0)):
        u = np.concatenate([[0.0, 0.0], y, [gate]])
        dX = iso.updfcn(0.0, X, u, iso.params)
        evidence, age, enabled = dX[-2 * M - 1:-M - 1], dX[-M - 1:-1], dX[-1]
        assert not age.any()            # nothing has fired yet
        assert enabled == expect
        # Only the observer ignoring both faulty sensors stays under its
        # threshold; every other one gathers evidence once enabled.
        assert evidence[k] == 0.0
        assert evidence.sum() == expect * (M - 1)


@pytest.fixture(scope='module')
def envelopes(bank):
    model, b = bank
    return {o.faulty: design.error_envelope(o.result, model, active=[0.0])
            for o in b if o.isolable}


def _adaptive_bank(bank, envs, size, margin=1.5):
    model, b = bank
    J = {o.faulty: np.full(len(o.kept), 0.5) for o in b if o.isolable}
    plain = ftc.create_isolation_iosystem(model, b, J, evaluation='raw')
    adaptive = ftc.create_isolation_iosystem(
        model, b, J, evaluation='raw',
        adaptive=ftc.AdaptiveThreshold(envs, size, margin))
    return plain, adaptive, J, envs


def test_adaptive_thresholds_add_the_online_bound_of_the_model_error(
        bank, envelopes):
    # The thresholds become J + margin * sum_kl c_jkl z_kl, with the
    # envelope's filters dz = -lambda z + W(t) as the block's last states;
    # with no model error (W = 0, z = 0) the block is the plain one.
    model, b = bank
    M, n = 6, 4
    W = np.tile([0.1, 0.0, 0.2, 0.05], (M, 1))
    plain, iso, J, envs = _adaptive_bank(bank, envelopes, lambda t, y, u: W)
    L = max(e.rates.size for e in envs.values())
    assert iso.nstates == plain.nstates + M * n * L
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.normal(size=plain.nstates) * 0.1,
                        np.zeros(M * n * L)])
    u = rng.normal(size=iso.ninputs)
    np.testing.assert_allclose(iso.output(0.0, x, u),
                               plain.output(0.0, x[:plain.nstates], u))
    dx = iso.updfcn(0.0, x, u, iso.params)
    np.testing.assert_allclose(dx[:plain.nstates],
                               plain.updfcn(0.0, x[:plain.nstates], u,
                                            plain.params))
    np.testing.assert_allclose(dx[plain.nstates:].reshape(M, n, L),
                               np.repeat(W[:, :, None], L, axis=2))
    # At filter states z the block is the plain one with its thresholds
    # raised to J + margin * bound, channel by channel.
    z = rng.uniform(0.0, 2.0, size=(M, n, L))
    x[plain.nstates:] = z.reshape(-1)
    raised = {}
    for m, o in enumerate(iso.faulty_sets):
        env = envs[o]
        bound = np.einsum('jkl,kl->j', env.gain, z[m, :, :env.rates.size])
        raised[o] = J[o] + 1.5 * bound
    same = ftc.create_isolation_iosystem(model, b, raised, evaluation='raw')
    np.testing.assert_allclose(iso.output(0.0, x, u),
                               same.output(0.0, x[:plain.nstates], u),
                               rtol=1e-12)
    assert np.all(iso.output(0.0, x, u)[:M] < plain.output(
        0.0, x[:plain.nstates], u)[:M])


def test_adaptive_thresholds_refuse_what_they_cannot_run(bank, envelopes):
    model, b = bank
    envs = envelopes
    zero = ftc.AdaptiveThreshold(envs, lambda t, y, u: np.zeros((6, 4)))
    with pytest.raises(ValueError, match="needs thresholds per channel"):
        ftc.create_isolation_iosystem(model, b, 0.5, adaptive=zero)
    J = {o.faulty: np.full(len(o.kept), 0.5) for o in b if o.isolable}
    missing = dict(envs)
    missing.pop((0, 1))
    with pytest.raises(ValueError, match="no envelope for the observer"):
        ftc.create_isolation_iosystem(model, b, J, adaptive=ftc.
                                      AdaptiveThreshold(missing, zero.size))
    with pytest.raises(ValueError, match="margin must be >= 1"):
        ftc.create_isolation_iosystem(model, b, J, adaptive=ftc.
                                      AdaptiveThreshold(envs, zero.size, 0.5))
    with pytest.raises(TypeError, match="must be an ftc.AdaptiveThreshold"):
        ftc.create_isolation_iosystem(model, b, J, adaptive=envs)
    bad = ftc.create_isolation_iosystem(model, b, J, adaptive=ftc.
                                        AdaptiveThreshold(
                                            envs, lambda t, y, u: np.zeros(4)))
    x = np.zeros(bad.nstates)
    with pytest.raises(ValueError, match=r"gave shape \(4,\), not \(6, 4\)"):
        bad.updfcn(0.0, x, np.zeros(bad.ninputs), bad.params)


def test_the_scale_of_the_adaptive_state_does_not_change_the_threshold(
        bank, envelopes):
    # The block holds the RMS of bound / scale: the same bound, held at
    # another scale (state times the ratio squared), gives the same
    # thresholds and outputs.
    model, b = bank
    J = {o.faulty: np.full(len(o.kept), 0.5) for o in b if o.isolable}
    size = lambda t, y, u: np.full((6, 4), 0.1)        # noqa: E731
    blocks = [ftc.create_isolation_iosystem(
        model, b, J, evaluation='rms', tau=0.5,
        adaptive=ftc.AdaptiveThreshold(envelopes, size, 1.25, scales={
            k: np.full(len(v), c) for k, v in J.items()}))
        for c in (1.0, 100.0)]
    rng = np.random.default_rng(4)
    x = rng.uniform(0.0, 1.0, blocks[0].nstates)
    u = rng.normal(size=blocks[0].ninputs)
    tail = 6 * 4                         # the bound's RMS states, last
    x2 = x.copy()
    x2[-tail:] /= 100.0 ** 2
    np.testing.assert_allclose(blocks[0].output(0.0, x, u),
                               blocks[1].output(0.0, x2, u), rtol=1e-10)
    with pytest.raises(ValueError, match="scales must give 2 positive"):
        ftc.create_isolation_iosystem(
            model, b, J, adaptive=ftc.AdaptiveThreshold(
                envelopes, size, scales={k: [1.0] for k in J}))


def test_a_firing_older_than_a_sensor_s_fault_allows_is_not_its():
    # Three sensors, observers ignoring one each, at most two faults.  A
    # fault on sensor 0 that no observer surely sees fired observer 2
    # (keeps 0 and 1); later observer 0 (keeps 1 and 2), sure to fire on
    # sensor 1 within 1.5 s, fired 1 s ago.  So a fault on sensor 1 is at
    # most 2.5 s old.  Observer 1, quiet, would surely have fired on a
    # fault of sensor 2 after 1 s: sensor 2 is ruled out.
    kept = ~np.eye(3, dtype=bool)
    expected = np.array([[0, 1, .5], [.05, 0, 1], [.05, .5, 0]])
    times = np.array([[0, 1.5, 1], [2, 0, 1], [2, 2, 0]])
    fired = np.array([[True], [False], [True]])

    def decide(first):
        ages = np.array([[1.0], [0.0], [first]])
        mask, status = ftc.structure_decision(fired, kept, [True], 2,
                                              expected, times=times,
                                              ages=ages)
        return ftc.mask_set(mask[0]), ftc.STATUS[status[0]]
    # Observer 2 fired 2 s ago: sensor 1's fault explains both firings.
    assert decide(2.0) == ((1,), 'decided')
    # 3 s ago: before any fault of sensor 1 could have begun, so sensor 0
    # fired it, and both are named.
    assert decide(3.0) == ((0, 1), 'decided')
    # Without response times the order is not known, and {1} is decided.
    mask, _ = ftc.structure_decision(fired, kept, [True], 2, expected,
                                     ages=np.array([[1.0], [0.0], [3.0]]))
    assert ftc.mask_set(mask[0]) == (1,)


# What the signature predicts (ftc.bank_isolability, ftc.signature_decision).

@given(p=st.integers(3, 6), m=st.integers(1, 2), data=st.data())
def test_an_ideal_signature_predicts_every_set_in_any_order(p, m, data):
    # With the bare structure every observer surely fires on every sensor
    # it keeps: each set of at most m sensors is isolable at once, and in
    # any order of onsets and response times the final set is the truth.
    if m >= p - 1:
        m = 1
    sets, kept = _bank(p, m)
    iso = ftc.bank_isolability(kept, m)
    assert all(v['isolable'] and v['status'] == 'decided' and
               v['rival'] is None and v['gap'] == np.inf
               for v in iso.values())
    size = data.draw(st.integers(1, m))
    faulty = data.draw(st.lists(st.integers(0, p - 1), min_size=size,
                                max_size=size, unique=True))
    onsets = data.draw(st.lists(st.floats(0.0, 30.0), min_size=size,
                                max_size=size))
    times = data.draw(st.lists(st.floats(0.5, 8.0), min_size=kept.size,
                               max_size=kept.size))
    named, status, timeline = ftc.signature_decision(
        kept, m, {j: (t, 1.0) for j, t in zip(faulty, onsets)},
        times=np.reshape(times, kept.shape), hold=1.0, settle=2.0)
    assert named == tuple(sorted(faulty)) and status == 'decided'
    # Nothing is named before its own onset, and the set only grows.
    onset = dict(zip(faulty, onsets))
    for t, got in timeline:
        assert all(t >= onset.get(j, np.inf) for j in got)
    assert timeline[-1][1] == named


def _weak_bank():
    # Five sensors, observers ignoring pairs; the observer ignoring (3, 4)
    # barely sees 0 and the one ignoring (0, 3) barely sees 4, as on the
    # paper's bank (V&alpha against alpha&q); every other score is sure.
    sets, kept = _bank(5, 2)
    expected = kept.astype(float)
    expected[sets.index((3, 4)), 0] = 0.03
    expected[sets.index((0, 3)), 4] = 0.18
    return sets, kept, expected


def test_weak_witnesses_leave_a_pair_ambiguous_by_a_measured_gap():
    sets, kept, expected = _weak_bank()
    iso = ftc.bank_isolability(kept, 2, expected)
    # With 0 and 3 faulty, the fired observers are those keeping 0 or 3
    # surely; {3, 4} explains them as well, and the quiet observers
    # contradict {3, 4} by 0.18, {0, 3} by 0.03: 0.15 short of a decision.
    v = iso[(0, 3)]
    assert not v['isolable'] and v['status'] == 'ambiguous'
    assert v['decided'] == (3,) and v['rival'] == (3, 4)
    assert v['gap'] == pytest.approx(0.18 - 0.03)
    # Every set the weak scores do not touch stays isolable.
    assert sum(not v['isolable'] for v in iso.values()) == 2
    # Five times larger faults on sensor 0 fire the weak observer (5 x 0.03
    # is still under 1, so not yet), 40 times larger do.
    assert not ftc.bank_isolability(kept, 2, expected,
                                    sizes=[5, 1, 1, 1, 1])[(0, 3)]['isolable']
    assert ftc.bank_isolability(kept, 2, expected,
                                sizes=[40, 1, 1, 1, 1])[(0, 3)]['isolable']


def test_the_order_of_onsets_decides_what_a_weak_bank_can_isolate():
    sets, kept, expected = _weak_bank()
    times = np.ones(kept.shape)
    # 3 first, then 0: {3} is named and refined only as far as the firing
    # allows; 0 first, then 3: {0} is named and refined to {0, 3}.
    late, status, _ = ftc.signature_decision(
        kept, 2, {3: (10.0, 1.0), 0: (20.0, 1.0)}, expected, times)
    assert late == (3,) and status == 'ambiguous'
    early, status, timeline = ftc.signature_decision(
        kept, 2, {0: (10.0, 1.0), 3: (20.0, 1.0)}, expected, times)
    assert early == (0, 3) and status == 'decided'
    assert [named for _, named in timeline] == [(0,), (0, 3)]
    assert timeline[0][0] == pytest.approx(11.0)


def test_signature_predictions_refuse_bad_input():
    sets, kept = _bank(4, 1)
    with pytest.raises(ValueError, match="'kept' must be an"):
        ftc.bank_isolability(kept[0], 1)
    with pytest.raises(ValueError, match="'expected' must be"):
        ftc.bank_isolability(kept, 1, np.ones((2, 4)))
    with pytest.raises(ValueError, match="'expected' must be"):
        ftc.bank_isolability(kept, 1, np.full(kept.shape, np.nan))
    with pytest.raises(ValueError, match="'times' must be"):
        ftc.bank_isolability(kept, 1, times=-np.ones(kept.shape))
    with pytest.raises(ValueError, match="'sizes' must be"):
        ftc.bank_isolability(kept, 1, sizes=[1, 1, -1, 1])
    with pytest.raises(ValueError, match="names the sensor 7"):
        ftc.signature_decision(kept, 1, {7: (1.0, 1.0)})
    with pytest.raises(ValueError, match=r"'faults'\[0\] must be"):
        ftc.signature_decision(kept, 1, {0: 1.0})
    with pytest.raises(ValueError, match="'hold' must be positive"):
        ftc.signature_decision(kept, 1, {0: (1.0, 1.0)}, hold=0.0)
    with pytest.raises(ValueError, match=r"'faults'\[0\] must be"):
        ftc.signature_decision(kept, 1, {0: (np.nan, 1.0)})
    with pytest.raises(ValueError, match=r"'faults'\[0\] must be"):
        ftc.signature_decision(kept, 1, {0: (1.0, -2.0)})
    assert ftc.signature_decision(kept, 1, {}) == ((), 'waiting', [])


def _recorded_decision(expected, times, fired_at, alarm, hold, settle=2.0):
    """The decision at time t of a five-sensor bank of pairs replayed
    from a case's recorded signature and firing times."""
    sets, kept = _bank(5, 2)
    fire = np.array([fired_at.get(s, np.inf) for s in sets])

    def at(t):
        fired = fire <= t
        code, status = _replay(np.where(fired, hold + t - fire, 0.0),
                               np.where(fired, t - fire, 0.0), t - alarm,
                               hold, settle, True, kept,
                               np.asarray(expected, float),
                               times=np.asarray(times, float))
        return ftc.mask_set(code), ftc.STATUS[status]
    return at


def test_an_ambiguous_decisions_sensors_are_refined_like_a_decided_set():
    # `paper-mixed --seed 23`, case 5: an alpha ramp at 18.37 s, a gamma
    # ramp at 20.62 s, the bank's signature and firing times as recorded.
    # At 24.94 s the decision is ambiguous and names {gamma}, the sensor
    # every candidate left shares.  When the observer ignoring gamma and
    # q fires at 32.05 s, {alpha} alone is the core of the smallest
    # explanations; gamma, named already, must stay named.
    expected = [
        [0, 0, 75.9, 141.6, 868.357], [0, 0, 0, 0.418, 2.763],
        [0, 0.013, 0, 0, 0.176], [0, 23.838, 0, 2.981, 0],
        [30.912, 0, 0, 46.65, 76.252], [23.33, 0, 65.9, 0, 0.302],
        [0.111, 0, 0.111, 0.491, 0], [41.648, 139.075, 0, 0, 4.17],
        [0, 11.397, 0, 2.508, 0], [0.031, 0.474, 0.03, 0, 0]]
    times = [
        [0, 0, 1.4, 1, 1.2], [0, 1, 0, 1, 5.9], [0, 0, 0, 0, 0],
        [0, 1.95, 1, 5.85, 0], [1.8, 0, 0, 1.15, 1.8], [1.7, 0, 1.45, 0, 6],
        [1, 0, 1, 32.15, 0], [1.7, 1.2, 0, 0, 3.3], [1, 2.1, 0, 8.2, 0],
        [1.2, 1, 1, 0, 0]]
    at = _recorded_decision(expected, times, {
        (0, 1): 19.39, (1, 2): 19.45, (2, 4): 21.72, (0, 4): 21.76,
        (0, 2): 22.94, (1, 4): 32.05, (2, 3): 21.69, (3, 4): 22.49},
        alarm=18.38, hold=1.0)
    assert at(30.0) == ((1,), 'ambiguous')
    # Confirming the new firing, and then decided: gamma stays named.
    assert at(32.5) == ((1, 3), 'confirming')
    assert at(40.0) == ((1, 3), 'decided')


def test_a_confirming_decisions_sensors_are_refined_like_a_decided_set():
    # `paper-mixed --seed 11` with the mean test and a 0.5 s hold, case
    # 19: a gamma ramp at 26.18 s, an h ramp at 26.42 s, the bank's
    # signature and firing times as recorded.  From 29.32 s the decision
    # names {gamma, h}, confirming: the quiet observers rule out {V, h}
    # and {V, alpha}, which explain the firing too, and one of {gamma, h}'s
    # witnesses is yet to have its response time.  When the observer
    # ignoring alpha and q fires at 30.33 s the quiet ones do not count
    # for `settle`, and the core of the three explanations is empty: the
    # sensors named must stay named, as a decided set's do.
    expected = [
        [0, 0, 156.19, 283.2, 1098.362], [0, 0, 0, 0.42, 2.763],
        [0, 0.017, 0, 0, 0.883], [0, 23.838, 0, 2.981, 0],
        [44.394, 0, 0, 172.7, 96.616], [40.793, 0, 75.531, 0, 0.302],
        [1.684, 0, 1.677, 0.878, 0], [41.648, 139.075, 0, 0, 4.17],
        [15.25, 11.397, 0, 2.508, 0], [0.034, 3.781, 0.034, 0, 0]]
    times = [
        [0, 0, 0.9, 0.525, 0.675], [0, 0.5, 0, 0.525, 5.4],
        [0, 0, 0, 0, 17.5], [0, 1.45, 0.5, 5.325, 0],
        [1, 0, 0, 0.65, 0.925], [1, 0, 0.925, 0, 4.575],
        [31.675, 0, 0.85, 6.575, 0], [1.175, 0.725, 0, 0, 2.8],
        [0.95, 1.625, 0, 6.95, 0], [0.675, 12.8, 0.5, 0, 0]]
    at = _recorded_decision(expected, times, {
        (2, 3): 26.79, (0, 4): 27.08, (2, 4): 27.09, (1, 4): 27.21,
        (0, 1): 27.29, (1, 3): 27.32, (3, 4): 30.33}, alarm=26.2, hold=0.5)
    assert at(30.0) == ((1, 2), 'confirming')
    # Confirming the new firing, then decided: gamma and h stay named.
    assert at(31.0) == ((1, 2), 'confirming')
    assert at(33.0) == ((1, 2), 'decided')


def _teaching_bank():
    from fuzzyt2.examples import paper_two_rule_system
    model = paper_two_rule_system()
    return model, design.isolation_bank(model, faults=2, decay=0.02,
                                        lipschitz=0.01, active=0.0)


@pytest.mark.parametrize('kind, match', [
    ('epsilon', "single threshold"),
    ('raw', "raw residuals"),
    ('no states', "no states of block 'isolation'"),
])
def test_bank_channels_names_what_it_cannot_read(kind, match):
    import control as ct
    model, bank = _teaching_bank()
    J = {o.faulty: [1.0, 1.0, 1.0] for o in bank if o.isolable}
    iso = ftc.create_isolation_iosystem(
        model, bank, 0.5 if kind == 'epsilon' else J,
        evaluation='raw' if kind == 'raw' else 'rms')
    resp = ct.TimeResponseData([0.0], np.zeros((iso.noutputs, 1)),
                               states=np.zeros((3, 1)),
                               state_labels=['a', 'b', 'c'], issiso=False)
    with pytest.raises(ValueError, match=match):
        ftc.bank_channels(resp, iso)
