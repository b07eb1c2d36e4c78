"""The compiled right-hand side against the independent plain-numpy transcription."""

import numpy as np
import pytest

from tether_gym.physics import eom

from .numpy_reference import kernel_batch, match_errors, random_formations, rhs_numpy


@pytest.mark.parametrize("n_sub", [1, 2, 3, 4])
def test_numpy_rhs_equals_compiled_kernel(n_sub):
    rng = np.random.default_rng(100 + n_sub)
    ys, ls, lds, ldds, mus, fps, fsubs = random_formations(rng, 200, n_sub)
    dy_np, tens_np = rhs_numpy(ys, ls, lds, ldds, mus, fps, fsubs)
    # the compiled kernel, one formation at a time through the public entry point
    dy_k = np.empty_like(ys)
    tens_k = np.empty_like(ls)
    for b in range(ys.shape[0]):
        status = eom.formation_rhs(ys[b], ls[b], lds[b], ldds[b], mus[b], fps[b], fsubs[b],
                                   eom.MODEL_CORRECTED, dy_k[b], tens_k[b])
        assert status == eom.STATUS_OK
    assert np.all(np.isfinite(dy_np)) and np.all(np.isfinite(tens_np))
    err = match_errors(dy_np, tens_np, dy_k, tens_k)
    assert err["rel_dy"] <= 1e-12, err
    assert err["rel_tension"] <= 1e-12, err
    # the batched kernel agrees with the single one exactly
    dy_b, tens_b, status_b = kernel_batch(ys, ls, lds, ldds, mus, fps, fsubs)
    assert np.all(status_b == eom.STATUS_OK)
    np.testing.assert_array_equal(dy_b, dy_k)
    np.testing.assert_array_equal(tens_b, tens_k)
