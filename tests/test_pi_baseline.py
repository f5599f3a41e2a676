"""The PI observer baseline (`design.pi_observer`): with the bounded-real
block it follows a moving disturbance, within the L2 bound it reports."""

import numpy as np
import pytest

import design
from fuzzyt2.examples import paper_two_rule_system


def test_pi_baseline_with_attenuation_follows_a_moving_disturbance():
    # With the bounded-real block from d-dot to the disturbance error the
    # baseline's gains grow and its L2 bound is reported; without it the
    # smallest gains that meet the decay are returned.
    sys = paper_two_rule_system()
    F = np.zeros((5, 2))
    F[0, 0] = F[2, 1] = 1
    D = [0, 0, 0, 0, np.pi / 60]
    plain = design.pi_observer(sys, D, F=F, decay=0.02, lipschitz=0.01)
    fast = design.pi_observer(sys, D, F=F, decay=0.02, lipschitz=0.01,
                              attenuation=1.0)
    assert 'attenuation' not in plain.info and fast.info['attenuation'] > 0
    assert all(c.ok for c in fast.checks)
    norm = lambda r: max(np.linalg.norm(g) for g in r.gains['GammaI'])
    assert norm(fast) > 5 * norm(plain)
    # The bound holds: the frozen error system's H-infinity norm from
    # d-dot to the disturbance error, on a frequency grid.
    g = fast.gains
    for i in range(2):
        A = np.block([[g['M'][i], g['U'] @ g['D']],
                      [-g['GammaI'][i] @ g['C_au'], np.zeros((1, 1))]])
        B = np.vstack([np.zeros((len(g['M'][i]), 1)), np.ones((1, 1))])
        C = np.hstack([np.zeros((1, len(g['M'][i]))), np.ones((1, 1))])
        peak = max(abs((C @ np.linalg.solve(1j * w * np.eye(len(A)) - A,
                                            B))[0, 0])
                   for w in np.logspace(-3, 3, 400))
        assert peak <= fast.info['attenuation'] * (1 + 1e-3)
    with pytest.raises(ValueError, match="'attenuation' must be positive"):
        design.pi_observer(sys, D, F=F, attenuation=-1.0)


def _two_rule():
    sys = paper_two_rule_system()
    F = np.zeros((5, 2))
    F[0, 0] = F[2, 1] = 1
    return sys, F, [0, 0, 0, 0, np.pi / 60]


def _frozen(res, i):
    """Error matrix of ``[e_au; e_d]`` at rule i and d-dot's input."""
    g = res.gains
    N = len(g['M'][i])
    A = np.block([[g['M'][i], g['U'] @ g['D']],
                  [-g['GammaI'][i] @ g['C_au'], np.zeros((1, 1))]])
    return A, np.vstack([np.zeros((N, 1)), np.ones((1, 1))])


def test_disturbance_objective_follows_a_1_rad_s_disturbance():
    # The smallest L2 gain gamma from d-dot to e_d, every mode in the disk
    # |s| <= r: e_d = T(s) d with |T(j w)| <= w gamma.  A first-order loop
    # with its pole on the disk's edge would give w / sqrt(w^2 + r^2) =
    # 0.104 at w = 1.05 rad/s, r = 10 1/s; the baseline must come within
    # a factor 2 of it.  The smallest-gains design at decay 0.02 keeps its
    # disturbance mode near -0.02, |T| ~ w / sqrt(w^2 + 0.02^2) ~ 1.
    sys, F, D = _two_rule()
    w, r = 1.05, 10.0
    slow = design.pi_observer(sys, D, F=F, decay=0.02, lipschitz=0.01)
    fast = design.pi_observer(sys, D, F=F, decay=0.02, lipschitz=0.01,
                              objective='disturbance', max_modulus=r)
    assert all(c.ok for c in fast.checks)
    assert any('disk' in c.condition for c in fast.checks)
    gamma = fast.info['attenuation']
    hand = w / np.hypot(w, r)
    gain = design.disturbance_error_gain(fast, w)
    assert gain.max() < 2 * hand
    assert gain.max() <= w * gamma
    assert design.disturbance_error_gain(slow, w).min() > 0.9
    for i in range(2):
        A, Bz = _frozen(fast, i)
        # Every mode in the disk, and the certificate on a grid: the
        # frozen |T(j v)| / v never exceeds gamma.
        assert np.abs(np.linalg.eigvals(A)).max() <= r * (1 + 1e-6)
        for v in np.logspace(-3, 3, 200):
            T = v * abs((Bz.T @ np.linalg.solve(1j * v * np.eye(len(A)) - A,
                                                Bz))[0, 0])
            assert T <= v * gamma * (1 + 1e-6)
    # The gain is the block's own law: the same figure from the matrices
    # the simulation runs.
    A, Bz = _frozen(fast, 0)
    T = w * abs((Bz.T @ np.linalg.solve(1j * w * np.eye(len(A)) - A,
                                        Bz))[0, 0])
    assert T == pytest.approx(gain[0, 0], rel=1e-9)


def test_disturbance_objective_with_standby_bounds_both_gain_sets():
    sys, F, D = _two_rule()
    res = design.pi_observer(sys, D, F=F, decay=0.02, lipschitz=0.01,
                             objective='disturbance', max_modulus=10.0,
                             standby=True)
    assert all(c.ok for c in res.checks)
    assert any(c.condition.startswith('standby: PI error modes in the disk')
               for c in res.checks)
    assert res.info['standby']['attenuation'] > 0


def test_an_unobservable_disturbance_is_refused_by_name():
    # d enters a state that only its own faulty sensor sees: no gain moves
    # d-hat, so no bound on e_d can be claimed.  The smallest-gains design
    # still exists and estimates nothing (error gain 1).
    A = np.diag([-1.0, -2.0, -3.0, -4.0, -5.0])
    sys = paper_two_rule_system(A=(A, A))
    F = np.zeros((5, 1))
    F[4, 0] = 1
    D = [0, 0, 0, 0, 1.0]
    plain = design.pi_observer(sys, D, F=F, decay=0.02)
    assert np.allclose(design.disturbance_error_gain(plain, 1.05), 1.0)
    with pytest.raises(design.StructuralInfeasibilityError,
                       match="the disturbance is unobservable"):
        design.pi_observer(sys, D, F=F, decay=0.02,
                           objective='disturbance', max_modulus=10.0)


@pytest.mark.parametrize("options, error, message", [
    (dict(objective='fast'), ValueError, "'objective' must be one of"),
    (dict(objective='disturbance'), ValueError,
     "objective 'disturbance' needs 'max_modulus'"),
    (dict(objective='disturbance', max_modulus=10.0, attenuation=1.0),
     ValueError, "'attenuation' weighs the bound against the gains"),
    (dict(objective='disturbance', max_modulus=0.01), ValueError,
     "'max_modulus' must exceed the decay rate"),
    (dict(max_modulus='ten'), TypeError, "'max_modulus'"),
])
def test_bad_pi_options_name_the_argument(options, error, message):
    sys, F, D = _two_rule()
    with pytest.raises(error, match=message):
        design.pi_observer(sys, D, F=F, decay=0.02, **options)


def test_disturbance_error_gain_refuses_bad_input():
    sys, F, D = _two_rule()
    res = design.pi_observer(sys, D, F=F, decay=0.02)
    with pytest.raises(ValueError, match="'omega' must be positive"):
        design.disturbance_error_gain(res, 0.0)
    est = design.augmented_observer(sys, D, F=F, decay=0.02)
    with pytest.raises(TypeError, match="must be a pi_observer design"):
        design.disturbance_error_gain(est, 1.0)
    # Activations given explicitly: one column each.
    assert design.disturbance_error_gain(res, 1.0, [0.0, 1.0]).shape == \
        (2, 2)


def test_structural_refusals_name_the_pi_observer():
    # A state that only its own faulty sensor sees, and that grows: no
    # observer can estimate it, and the error names the design refused
    # (not Theorem 3, whose reduction it shares).
    A = np.diag([-1.0, -2.0, -3.0, -4.0, 0.5])
    sys = paper_two_rule_system(A=(A, A))
    F = np.zeros((5, 1))
    F[4, 0] = 1
    with pytest.raises(design.StructuralInfeasibilityError,
                       match=r"^PI observer: unobservable modes \[0\.5"):
        design.pi_observer(sys, [0, 0, 0, 1.0, 0], F=F, decay=0.02)
