"""The envelope of an observer's residual response to a model error known
by its size (`design.error_envelope`): the hand-derived scalar case, the
bound against simulated responses to every sign pattern, and the
refusals."""

import numpy as np
import pytest
import scipy.linalg as la
from hypothesis import given, settings
from hypothesis import strategies as st

import design
import ftc


@pytest.fixture(scope='module')
def observer():
    model = ftc.examples.four_sensor_model()
    obs = design.lipschitz_observer(model, decay=0.3, active=0.0)
    return model, obs, design.error_envelope(obs, model, active=[0.0])


def _error_system(model, obs):
    # The frozen error dynamics of rule 0, as residual_bound writes them.
    r = model.rules[0]
    A_cl = r.A + obs.gains['H'][0] @ r.C
    return A_cl, r.C


def test_the_envelope_covers_the_impulse_response_of_every_channel(observer):
    # |g_jk(s)| <= sum_l c_jkl e^{-lambda_l s}, on a grid the fit never
    # saw (offset, and past its dense part), for both rules.
    model, obs, env = observer
    s = np.linspace(0.0, 60.0, 6007) + 0.0037
    cover = np.einsum('jkl,sl->sjk', env.gain, np.exp(-np.outer(s, env.rates)))
    for i, r in enumerate(model.rules):
        A_cl = r.A + obs.gains['H'][i] @ r.C
        G = np.abs(r.C @ la.expm(A_cl[None] * s[:, None, None]))
        assert np.all(G <= cover * (1 + 1e-9) + 1e-15)
    # The fit is tight where it matters: its steady gain is within 2x of
    # the L1 norm that residual_bound's constant term uses.
    l1 = np.array([design.residual_bound(
        obs, model, model_error=np.eye(4)[k], active=[0.0]).model_error
        for k in range(4)]).T
    assert np.all(env.steady_gain >= l1 * (1 - 1e-3))
    assert np.all(env.steady_gain <= 2.0 * l1 + 1e-12)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2 ** 32 - 1), level=st.floats(0.01, 10.0))
def test_no_signed_error_within_the_sizes_exceeds_the_bound(observer, seed,
                                                           level):
    # A model error that changes size and sign at random, inside W(t): the
    # simulated residual (exact for held samples) stays under the bound at
    # every sample, raw and through the moving RMS.
    model, obs, env = observer
    rng = np.random.default_rng(seed)
    dt, N = 0.01, 1500
    W = level * np.abs(np.sin(np.linspace(0, 3, N)))[None] * \
        rng.uniform(0.2, 1.0, (4, 1))
    w = W * rng.choice([-1.0, 1.0], size=W.shape) * \
        rng.uniform(0.0, 1.0, size=W.shape)
    A_cl, C = _error_system(model, obs)
    Phi = la.expm(A_cl * dt)
    Gam = np.linalg.solve(A_cl, (Phi - np.eye(4)))
    e = np.zeros(4)
    r = np.zeros((4, N))
    for i in range(1, N):
        e = Phi @ e + Gam @ w[:, i - 1]
        r[:, i] = C @ e
    raw = env.bound(W, dt)
    assert np.all(np.abs(r) <= raw * (1 + 1e-9) + 1e-15)
    a = np.exp(-dt / 0.5)
    s = np.zeros_like(r)
    for i in range(1, N):
        s[:, i] = a * s[:, i - 1] + (1 - a) * r[:, i - 1] ** 2
    rms = env.bound(W, dt, evaluation='rms', tau=0.5)
    assert np.all(np.sqrt(s) <= rms * (1 + 1e-9) + 1e-15)


def test_a_constant_size_gives_the_steady_gain_and_zero_gives_zero(observer):
    _, _, env = observer
    b = env.bound(np.full((4, 30001), 0.5), 0.01)
    np.testing.assert_allclose(b[:, -1], 0.5 * env.steady_gain.sum(axis=1),
                               rtol=1e-8)
    assert not env.bound(np.zeros((4, 10)), 0.01).any()
    # Nothing before the first sample has acted.
    assert not b[:, 0].any()


def test_bad_input_is_refused_by_name(observer):
    model, obs, env = observer
    with pytest.raises(ValueError, match=r"'W' must be finite and "
                                         r"nonnegative, of shape \(4, N\)"):
        env.bound(-np.ones((4, 5)), 0.01)
    with pytest.raises(ValueError, match="'W' must be finite"):
        env.bound(np.full((4, 5), np.nan), 0.01)
    with pytest.raises(ValueError, match="'W' must be"):
        env.bound(np.ones((3, 5)), 0.01)
    with pytest.raises(ValueError, match="'dt' must be positive"):
        env.bound(np.ones((4, 5)), 0.0)
    with pytest.raises(ValueError, match="'evaluation' must be"):
        env.bound(np.ones((4, 5)), 0.01, evaluation='peak')
    with pytest.raises(ValueError, match="'shrink' must be in"):
        design.error_envelope(obs, model, active=[0.0], shrink=1.0)
    with pytest.raises(ValueError, match="'ratio' must exceed 1"):
        design.error_envelope(obs, model, active=[0.0], ratio=1.0)
    with pytest.raises(TypeError, match="'observer' must be"):
        design.error_envelope('observer', model)
    # H = 5 I: the error matrices A_i + 5 I have eigenvalues in the right
    # half-plane.
    unstable = design.DesignResult(
        'observer', {'H': [5.0 * np.eye(4)] * 2}, {}, 'optimal', 'none', 0.0)
    with pytest.raises(ValueError, match="rule 0 at activation 0 is not "
                                         "Hurwitz"):
        design.error_envelope(unstable, model, active=[0.0])
