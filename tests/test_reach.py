"""What a stationary linear estimator reaches on faults of unknown shape
(`design.estimation_reach`): against hand-derived Kalman filters, the
search over the disturbance's intensity, and the refusals."""

import numpy as np
import pytest

import design

#: dx = d, seen by a healthy sensor and a faulty one.
TWIN = [(np.zeros((1, 1)), np.zeros((1, 1)), np.ones((2, 1)))]


def _twin(**kw):
    opts = dict(omega=1.0, amplitude=1.0, noise_std=[0.1, 0.0],
                noise_sample=0.01)
    opts.update(kw)
    return design.estimation_reach(TWIN, [1], [1.0], **opts)


def test_the_double_integrators_filter_by_hand():
    # [x; d] from y0 = x + n: with d-dot white of intensity q and the
    # noise of intensity r = sigma^2 T_s, the stationary filter has
    # L1 = sqrt(2) (q / r)^(1/4) and L2 = sqrt(q / r).  The position
    # error is e = (s d - (L1 s + L2) n) / (s^2 + L1 s + L2): a sinusoid
    # d of frequency w leaves w / |L2 - w^2 + j L1 w| of its amplitude,
    # and the noise a variance r (L1^2 + L2) / (2 L1).  The fault
    # estimate of the noise-free sensor y1 is y1 - x_hat: its error is
    # x's.
    q, r, w = 1.0, 0.1 ** 2 * 0.01, 2.0
    res = _twin(intensities=[q], omega=w)
    L1, L2 = np.sqrt(2) * (q / r) ** 0.25, np.sqrt(q / r)
    assert res.estimable and res.intensity == q
    assert res.from_disturbance['y1'] == pytest.approx(
        w / abs(L2 - w * w + 1j * L1 * w) / np.sqrt(2), rel=1e-9)
    assert res.from_noise['y1'] == pytest.approx(
        np.sqrt(r * (L1 ** 2 + L2) / (2 * L1)), rel=1e-9)
    assert res.error['y1'] == pytest.approx(np.hypot(
        res.from_disturbance['y1'], res.from_noise['y1']))
    # The faulty sensor's own noise enters its fault estimate directly.
    noisy = _twin(intensities=[q], omega=w, noise_std=[0.1, 0.05])
    assert noisy.from_noise['y1'] == pytest.approx(np.hypot(
        res.from_noise['y1'], 0.05), rel=1e-9)


def test_the_intensity_kept_is_the_grids_best():
    # A slow filter lags the disturbance, a fast one lets in noise: the
    # result is the grid point with the smallest fault error.
    grid = [1e-4, 1e-2, 1.0, 1e2, 1e4]
    errs = [_twin(intensities=[g]).error['y1'] for g in grid]
    best = _twin(intensities=grid)
    assert best.intensity == grid[int(np.argmin(errs))]
    assert best.error['y1'] == pytest.approx(min(errs))
    assert 0 < np.argmin(errs) < len(grid) - 1      # an inner optimum
    # The default grid spans the disturbance's rate power.
    assert _twin().error['y1'] <= min(errs) * 1.01
    assert _twin(scale=[1.0, 0.5]).relative['y1'] == pytest.approx(
        _twin().error['y1'] / 0.5)


def test_a_state_the_healthy_sensors_do_not_see_is_not_estimable():
    # Two integrators, each seen by its own sensor: with y1 faulty, x1 is
    # seen by nothing, and no stationary filter exists.
    two = [(np.zeros((2, 2)), np.zeros((2, 1)), np.eye(2))]
    res = design.estimation_reach(two, ['y1'], [1.0, 0.0], 1.0, 1.0,
                                  [0.1, 0.1], 0.01)
    assert not res.estimable and res.error == {'y1': np.inf}
    assert res.to_dict()['error'] == {'y1': None}


@pytest.mark.parametrize('kw, match', [
    (dict(faulty=['y9']), "names 'y9'"),
    (dict(faulty=[0, 1]), 'at least one healthy'),
    (dict(faulty=[1, 1]), 'distinct'),
    (dict(noise_std=[0.0, 0.0]), "'y0' has neither noise"),
    (dict(omega=0.0), "'omega' must be positive"),
    (dict(amplitude=float('nan')), "'amplitude'"),
    (dict(intensities=[0.0]), "'intensities' must be positive"),
    (dict(disturbance=[1.0, 2.0]), "'disturbance' must be finite with 1"),
    (dict(scale=[1.0, -1.0]), "'scale' must be positive"),
    (dict(noise_floor=[float('nan'), 0.0]), "'noise_floor' must be finite"),
    (dict(state_scale=[np.inf]), "'state_scale' must be 1 positive finite"),
    (dict(intensities=['fast']), "'intensities' must be positive"),
])
def test_bad_arguments_are_named(kw, match):
    opts = dict(faulty=[1], disturbance=[1.0], omega=1.0, amplitude=1.0,
                noise_std=[0.1, 0.0], noise_sample=0.01)
    opts.update(kw)
    with pytest.raises(ValueError, match=match):
        design.estimation_reach(TWIN, **opts)
