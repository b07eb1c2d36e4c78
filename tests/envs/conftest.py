"""Shared helpers of the environment tests."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import tether_gym  # noqa: F401  (registers the ids)
from tether_gym.envs import SCENARIOS
from tether_gym.registration import PREVIEW_SCENARIOS

ENV_IDS = tuple(SCENARIOS)
#: the v2 tasks in progress, registered as TetherGymPreview/<Task>-v2
PREVIEW_IDS = tuple(PREVIEW_SCENARIOS)

#: Warnings the checkers may raise that are not defects of these envs (empty so far: every
#: warning of gymnasium's and SB3's checkers fails the test).
WARNING_WHITELIST: tuple[str, ...] = ()

#: Randomisation switched off: the episode starts exactly at the scenario's nominal state.
NO_NOISE = dict(injection_position_km=0.0, injection_velocity_m_s=0.0, theta_noise_deg=0.0,
                phi_noise_deg=0.0, theta_rate_noise_nmean=0.0, phi_rate_noise_nmean=0.0)


def unexpected_warnings(caught) -> list[str]:
    msgs = [str(w.message) for w in caught]
    return [m for m in msgs if not any(ok in m for ok in WARNING_WHITELIST)]


class WarningsAsFailures:
    """Context manager recording every warning; ``.check()`` fails on non-whitelisted ones."""

    def __enter__(self):
        self._cm = warnings.catch_warnings(record=True)
        self.caught = self._cm.__enter__()
        warnings.simplefilter("always")
        return self

    def __exit__(self, *exc):
        self._cm.__exit__(*exc)
        bad = unexpected_warnings(self.caught)
        if exc[0] is None and bad:
            pytest.fail(f"unexpected warnings: {bad}")
        return False


def random_actions(rng: np.random.Generator, n: int, size: int, scale: float = 1.2):
    """Actions slightly beyond [-1, 1] (the env clips them)."""
    return rng.uniform(-scale, scale, (n, size)).astype(np.float32)
