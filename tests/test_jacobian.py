"""The sparse finite-difference Jacobian of the implicit integrators
(`ftc._jacobian`): grouped columns never share a row, the grouped
differences give the dense Jacobian, and the pattern is probed where a
term vanishes at the start."""

import numpy as np
from hypothesis import given, settings, strategies as st
from hypothesis.extra.numpy import arrays

from ftc._jacobian import SparseJacobian, group_columns


@settings(max_examples=60, deadline=None)
@given(arrays(bool, st.tuples(st.integers(1, 12), st.integers(1, 12))))
def test_columns_of_one_group_never_share_a_row(pattern):
    groups = group_columns(pattern)
    assert groups.shape == (pattern.shape[1],)
    for g in np.unique(groups):
        assert np.all(pattern[:, groups == g].sum(axis=1) <= 1)
    # Groups are numbered from 0 without gaps, at most one per column.
    assert sorted(set(groups.tolist())) == list(range(groups.max() + 1))


def test_a_sparse_pattern_costs_few_evaluations_and_gives_the_jacobian():
    rng = np.random.default_rng(5)
    n = 40
    A = rng.standard_normal((n, n)) * (rng.random((n, n)) < 0.08)
    A[np.arange(n), np.arange(n)] = -1.0 - rng.random(n)
    A[:, 0] = 1.0                                   # one dense column
    jac = SparseJacobian(lambda t, x: A @ x + 0.1 * x ** 3, n)
    x = rng.standard_normal(n)
    jac.probe(0.0, x)
    np.testing.assert_array_equal(jac.pattern, A != 0)
    assert jac.groups.max() + 1 < n / 2
    before = jac.evaluations
    J = jac(0.0, x).toarray()
    np.testing.assert_allclose(J, A + np.diag(0.3 * x ** 2), atol=1e-5)
    assert jac.evaluations - before == jac.groups.max() + 2


def test_a_term_that_vanishes_at_the_start_is_still_in_the_pattern():
    # d x0 / dt = x1 * x2: at x = 0 neither column shows; the second
    # probing point moves every state.
    jac = SparseJacobian(lambda t, x: np.array([x[1] * x[2], -x[1],
                                                -x[2]]), 3)
    jac.probe(0.0, np.zeros(3))
    assert jac.pattern[0, 1] and jac.pattern[0, 2]


def test_the_last_jacobian_is_reused_once():
    jac = SparseJacobian(lambda t, x: -x, 2)
    jac.reuse_once()                               # nothing to reuse yet
    first = jac(0.0, np.ones(2))
    jac.reuse_once()
    assert jac(0.0, 5 * np.ones(2)) is first
    assert jac(0.0, np.ones(2)) is not first
