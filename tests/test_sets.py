"""IT2 sets: agreement with PyIT2FLS, ordering of the bounds, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import fuzzyt2
from fuzzyt2 import (Complement, FunctionSet, GaussianUncertainMean,
                     GaussianUncertainStd, Trapezoidal, Triangular,
                     UncertainParameterSet)

pyit2fls = pytest.importorskip("pyit2fls")

RNG = np.random.default_rng(20261213)
Z = np.sort(RNG.uniform(-4, 4, 500))


def pyit2(umf, uparams, lmf, lparams, z=Z):
    """Lower and upper grades of a PyIT2FLS set on the points z."""
    fs = pyit2fls.IT2FS(z, umf, uparams, lmf, lparams)
    return fs.lower, fs.upper


@pytest.mark.parametrize("mean, s_lo, s_up, height", [
    (0.0, 0.5, 1.0, 1.0), (-0.5, 0.36 / np.sqrt(2), 0.44 / np.sqrt(2), 1.0),
    (1.3, 0.2, 0.2, 0.7), (-2.0, 0.9, 1.7, 0.35)])
def test_gaussian_uncertain_std_matches_pyit2fls(mean, s_lo, s_up, height):
    lower, upper = GaussianUncertainStd(mean, s_lo, s_up, height)(Z)
    ref_lo, ref_up = pyit2(pyit2fls.gauss_uncert_std_umf,
                           [mean, s_lo, s_up, 1.0],
                           pyit2fls.gauss_uncert_std_lmf,
                           [mean, s_lo, s_up, height])
    np.testing.assert_allclose(lower, ref_lo, rtol=0, atol=1e-9)
    np.testing.assert_allclose(upper, ref_up, rtol=0, atol=1e-9)


@pytest.mark.parametrize("m1, m2, sigma, height", [
    (-1.0, 1.0, 1.0, 1.0), (0.2, 0.3, 0.4, 0.8), (-3.0, 2.5, 0.6, 1.0)])
def test_gaussian_uncertain_mean_matches_pyit2fls(m1, m2, sigma, height):
    lower, upper = GaussianUncertainMean(m1, m2, sigma, height)(Z)
    ref_lo, ref_up = pyit2(pyit2fls.gauss_uncert_mean_umf, [m1, m2, sigma, 1],
                           pyit2fls.gauss_uncert_mean_lmf,
                           [m1, m2, sigma, height])
    np.testing.assert_allclose(lower, ref_lo, rtol=0, atol=1e-9)
    np.testing.assert_allclose(upper, ref_up, rtol=0, atol=1e-9)


@pytest.mark.parametrize("lo, up, h_lo, h_up", [
    ((-1, 0, 1), (-2, 0, 2), 1.0, 1.0),
    ((-0.5, 0.2, 0.6), (-1, 0.1, 1.5), 0.6, 0.9),
    ((0, 0, 1), (-0.5, 0, 1.5), 1.0, 1.0)])
def test_triangular_matches_pyit2fls(lo, up, h_lo, h_up):
    lower, upper = Triangular(lo, up, h_lo, h_up)(Z)
    ref_lo, ref_up = pyit2(pyit2fls.tri_mf, [*up, h_up],
                           pyit2fls.tri_mf, [*lo, h_lo])
    np.testing.assert_allclose(lower, ref_lo, rtol=0, atol=1e-9)
    np.testing.assert_allclose(upper, ref_up, rtol=0, atol=1e-9)


@pytest.mark.parametrize("lo, up, h_lo, h_up", [
    ((-1, -0.5, 0.5, 1), (-2, -1, 1, 2), 1.0, 1.0),
    ((-0.5, 0.0, 0.2, 0.6), (-1, -0.2, 0.5, 1.5), 0.6, 0.9)])
def test_trapezoidal_matches_pyit2fls(lo, up, h_lo, h_up):
    lower, upper = Trapezoidal(lo, up, h_lo, h_up)(Z)
    ref_lo, ref_up = pyit2(pyit2fls.trapezoid_mf, [*up, h_up],
                           pyit2fls.trapezoid_mf, [*lo, h_lo])
    np.testing.assert_allclose(lower, ref_lo, rtol=0, atol=1e-9)
    np.testing.assert_allclose(upper, ref_up, rtol=0, atol=1e-9)


def test_complement_matches_pyit2fls_negation():
    params = [-0.5, 0.36 / np.sqrt(2), 0.44 / np.sqrt(2), 1.0]
    ref = -pyit2fls.IT2FS(Z, pyit2fls.gauss_uncert_std_umf, params,
                          pyit2fls.gauss_uncert_std_lmf, params)
    lower, upper = Complement(GaussianUncertainStd(*params[:3]))(Z)
    np.testing.assert_allclose(lower, ref.lower, rtol=0, atol=1e-9)
    np.testing.assert_allclose(upper, ref.upper, rtol=0, atol=1e-9)


def test_open_shoulders_reach_height_beyond_the_domain():
    left = Trapezoidal((-np.inf, -np.inf, -1, 0), (-np.inf, -np.inf, -0.5, 1))
    lower, upper = left(np.array([-1e9, -1.0, -0.5, 0.5, 2.0]))
    np.testing.assert_allclose(lower, [1, 1, 0.5, 0, 0])
    np.testing.assert_allclose(upper, [1, 1, 1, 0.5 / 1.5, 0])


def test_paper_sets_in_printed_order_are_rejected_as_swapped():
    with pytest.raises(ValueError, match="lower and upper look swapped"):
        GaussianUncertainStd.from_widths(-0.5, 0.44, 0.36, name='xi_11')
    with pytest.raises(ValueError, match="set 'xi_11'.*'lower_width' "
                                         r"\(0.44\) > 'upper_width' \(0.36\)"):
        GaussianUncertainStd.from_widths(-0.5, 0.44, 0.36, name='xi_11')


def test_paper_sets_in_valid_order_are_a_partition_of_unity_in_nie_tan():
    near, far = fuzzyt2.examples.paper_sets()
    lo_n, up_n = near(Z)
    lo_f, up_f = far(Z)
    # The complement's bounds mirror the base set's.
    np.testing.assert_allclose(lo_f, 1 - up_n)
    np.testing.assert_allclose(up_f, 1 - lo_n)
    np.testing.assert_allclose(lo_n + lo_f + up_n + up_f, 2.0)


@settings(max_examples=60, deadline=None)
@given(mean=st.floats(-5, 5), s1=st.floats(0.05, 3), s2=st.floats(0.05, 3),
       h=st.floats(0.05, 1.0))
def test_gaussian_bounds_are_ordered(mean, s1, s2, h):
    fset = GaussianUncertainStd(mean, min(s1, s2), max(s1, s2), h)
    lower, upper = fset(np.linspace(-10, 10, 301))
    assert np.all(lower >= 0) and np.all(upper <= 1)
    assert np.all(lower <= upper)


@settings(max_examples=60, deadline=None)
@given(pts=st.lists(st.floats(-5, 5), min_size=4, max_size=4),
       grow=st.floats(0, 2), h=st.floats(0.05, 1.0))
def test_trapezoid_bounds_are_ordered(pts, grow, h):
    a, b, c, d = np.sort(pts)
    if a - grow == d + grow:
        # A zero-support upper shape fires nowhere: refused.
        with pytest.raises(ValueError, match="'upper' has zero support"):
            Trapezoidal((a, b, c, d), (a - grow, b, c, d + grow), h, 1.0)
        return
    fset = Trapezoidal((a, b, c, d), (a - grow, b, c, d + grow), h, 1.0)
    lower, upper = fset(np.linspace(-8, 8, 401))
    assert np.all(lower >= 0) and np.all(upper <= 1)
    assert np.all(lower <= upper + 1e-15)


@pytest.mark.parametrize("make, message", [
    (lambda: GaussianUncertainStd(0, 1.0, 0.5, name='g'),
     "set 'g'.*look swapped"),
    (lambda: GaussianUncertainStd(0, -1.0, 0.5, name='g'),
     "'sigma_lower' must be positive"),
    (lambda: GaussianUncertainStd(np.nan, 0.5, 1.0, name='g'),
     "'mean' must be finite"),
    (lambda: GaussianUncertainStd(0, 0.5, 1.0, lower_height=1.5, name='g'),
     r"'lower_height' must lie in \(0, 1\]"),
    (lambda: GaussianUncertainMean(1, -1, 0.5, name='m'),
     "'mean_lower' .* > 'mean_upper'.*swapped"),
    (lambda: Trapezoidal((-1, 0, 0, 1), (-0.5, 0, 0, 0.5), name='t'),
     "set 't': bound 'lower grade <= upper grade' is violated"),
    (lambda: Trapezoidal((-1, 0, 0, 1), (-2, 0, 0, 2), 1.0, 0.5, name='t'),
     "set 't': bound 'lower grade <= upper grade'"),
    (lambda: Trapezoidal((1, 0, 0, 1), (-2, 0, 0, 2), name='t'),
     "'lower' breakpoints must be ordered"),
    (lambda: Trapezoidal((0, 0, 1), (-2, 0, 0, 2), name='t'),
     "'lower' must have 4 breakpoints"),
    (lambda: Triangular((0, 1), (-1, 0, 1), name='tri'),
     "'lower' must have 3 breakpoints"),
    (lambda: FunctionSet(lambda z: 0 * z - 0.1, lambda z: 0 * z + 1, (0, 1),
                         name='f'), "bound 'lower grade >= 0'"),
    (lambda: FunctionSet(lambda z: 0 * z, lambda z: 0 * z + 1.2, (0, 1),
                         name='f'), "bound 'upper grade <= 1'"),
    (lambda: FunctionSet(lambda z: 0 * z, lambda z: 1 + 0 * z, (1, 0),
                         name='f'), "'domain' must be finite with zmin < zmax"),
    (lambda: FunctionSet(0.5, lambda z: z, (0, 1), name='f'),
     "'lower' must be callable"),
    (lambda: UncertainParameterSet(lambda z, k: k * np.exp(-z ** 2),
                                   {'k': (0.5, 1.5)}, (-1, 1), name='u'),
     "set 'u': type-1 grades leave"),
    (lambda: UncertainParameterSet(lambda z, k: np.exp(-z ** 2),
                                   {'k': (1.5, 0.5)}, (-1, 1), name='u'),
     "box entry 'k' must be finite with low <= high"),
    (lambda: Complement(0.5), "'base' must be an IT2Set"),
])
def test_bad_sets_are_rejected_with_a_message(make, message):
    with pytest.raises((ValueError, TypeError), match=message):
        make()


def test_uncertain_parameter_set_bounds_the_family():
    def bell(z, width):
        return np.exp(-(z / width) ** 2)
    fset = UncertainParameterSet(bell, {'width': (0.36, 0.44)}, (-3, 3),
                                 num=5)
    # Monotone family: the bounds are the extreme members.
    ref = GaussianUncertainStd.from_widths(0.0, 0.36, 0.44)
    for got, want in zip(fset(Z), ref(Z)):
        np.testing.assert_allclose(got, want, atol=1e-12)
    # And every member in between lies inside.
    for width in np.linspace(0.36, 0.44, 7):
        grade = bell(Z, width)
        assert np.all(fset.lower(Z) <= grade + 1e-15)
        assert np.all(grade <= fset.upper(Z) + 1e-15)


@given(mean=st.floats(-5, 5), s1=st.floats(0.05, 3), s2=st.floats(0.05, 3),
       height=st.floats(0.1, 1), z=st.floats(-20, 20))
def test_scalar_gaussian_path_matches_the_vectorised_one(mean, s1, s2,
                                                        height, z):
    lo_s, up_s = sorted((s1, s2))
    fset = fuzzyt2.GaussianUncertainStd(mean, lo_s, up_s,
                                        lower_height=height)
    a, b = fset._scalar_grades(z)
    lo, up = fset(np.array([z]))
    assert a == pytest.approx(float(lo[0]), rel=1e-12, abs=1e-300)
    assert b == pytest.approx(float(up[0]), rel=1e-12, abs=1e-300)
