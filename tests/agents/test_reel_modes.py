"""The reel-mode action map (agents/reel_modes.py): its basis, its N = 2 closed form, and what
it does to exploration noise on the spacing-relevant reel difference."""

from __future__ import annotations

import numpy as np
import pytest

from tether_gym.agents.reel_modes import ReelModeActions, helmert_basis


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_helmert_basis_is_orthonormal_and_zero_sum(n):
    h = helmert_basis(n)
    assert h.shape == (n, n - 1)
    np.testing.assert_allclose(h.T @ h, np.eye(n - 1), atol=1e-14)
    np.testing.assert_allclose(h.sum(axis=0), 0.0, atol=1e-14)


def test_pair_map_is_common_minus_plus_scaled_difference():
    """N = 2: r_1 = c - s d, r_2 = c + s d; the thrust components pass unchanged; the reels
    are clipped to [-1, 1]; from_env inverts the linear part."""
    modes = ReelModeActions(2, 0.2)
    a = np.array([[0.3, 0.5, 0.1, -0.2, 0.7], [1.0, -1.0, 0.0, 0.0, 0.0]])
    out = modes.to_env(a)
    np.testing.assert_allclose(out[0], [0.3 - 0.1, 0.3 + 0.1, 0.1, -0.2, 0.7], atol=1e-7)
    np.testing.assert_allclose(out[1, :2], [1.0, 0.8], atol=1e-7)  # 1.2 clipped
    assert out.dtype == np.float32
    np.testing.assert_allclose(modes.from_env(out[0, :2]), a[0, :2], atol=1e-6)
    # scale 1 reaches every corner of the per-tether square
    full = ReelModeActions(2, 1.0)
    np.testing.assert_allclose(full.to_env(np.array([0.0, 1.0]))[:2], [-1.0, 1.0])


def test_common_mode_moves_every_reel_alike():
    modes = ReelModeActions(3, 0.1)
    out = modes.to_env(np.array([0.4, 0.0, 0.0, 0.2, 0.2, 0.2]))
    np.testing.assert_allclose(out[:3], 0.4, atol=1e-7)


def test_noise_splits_the_reels_s_times_less():
    """Independent Gaussian noise of std sigma on every action component: the reels'
    difference r_2 - r_1 has std sqrt(2) sigma per tether and 2 s sigma through the modes,
    their mean std sigma/sqrt(2) and sigma (no clipping at this sigma, 1e5 samples)."""
    rng = np.random.default_rng(3)
    sigma = 0.1
    noise = rng.normal(0.0, sigma, size=(100_000, 2))
    modes = ReelModeActions(2, 0.25).to_env(noise)[:, :2].astype(np.float64)
    assert np.std(noise[:, 1] - noise[:, 0]) == pytest.approx(np.sqrt(2) * sigma, rel=0.01)
    assert np.std(modes[:, 1] - modes[:, 0]) == pytest.approx(2 * 0.25 * sigma, rel=0.01)
    assert np.std(modes.mean(axis=1)) == pytest.approx(sigma, rel=0.01)


def test_zero_scale_is_common_reels_only():
    """s = 0: every reel takes the common action whatever the differential components say;
    from_env gives the mean reel and zero differentials."""
    modes = ReelModeActions(3, 0.0)
    out = modes.to_env(np.array([[0.4, 0.9, -0.7, 0.2, 0.2, 0.2], [-1.0, 1.0, 1.0, 0, 0, 0]]))
    np.testing.assert_allclose(out[:, :3], [[0.4] * 3, [-1.0] * 3], atol=1e-7)
    np.testing.assert_allclose(out[0, 3:], 0.2, atol=1e-7)
    np.testing.assert_allclose(modes.from_env(np.array([0.1, 0.2, 0.6])), [0.3, 0.0, 0.0],
                               atol=1e-12)


@pytest.mark.parametrize("scale", [-0.5, 1.5, float("nan")])
def test_scale_out_of_range_is_named(scale):
    with pytest.raises(ValueError, match=r"reel_differential_scale.*\[0, 1\]"):
        ReelModeActions(2, scale)
