"""Simple policies and noise wrappers: the reference rows of the evaluation tables.

- :class:`ZeroPolicy`: every action 0 (reels at rest, no thrust), what the env does on its own.
- :class:`RandomPolicy`: actions uniform in [-1, 1].
- :class:`NoisyPolicy`: any policy's actions plus Gaussian noise, clipped to [-1, 1]
  (``noise=STD`` in a :func:`~tether_gym.agents.policies.make_policy` spec).
- :class:`ObservationNoisePolicy`: any policy acting on a noisy observation (the sensor-noise
  shift of :mod:`tether_gym.agents.robustness`).

**Noise is seeded per episode**, from (the policy's noise seed, the episode's reset seed): the
runners (:mod:`tether_gym.agents.runner`) call :func:`seed_policy_episodes` with the reset
seeds of the rows before the first step, so an evaluation regenerates bit for bit, and a batch
row draws what the scalar episode of the same seed draws.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from tether_gym.agents.base import Policy, SupportsPredict
from tether_gym.envs.config import ScenarioConfig
from tether_gym.envs.observation import OBS_PHASE_COS, OBS_PHASE_SIN

__all__ = ["NoisyPolicy", "ObservationNoisePolicy", "RandomPolicy", "ZeroPolicy",
           "seed_policy_episodes"]


def seed_policy_episodes(policy: SupportsPredict, seeds: Sequence[int]) -> None:
    """Give ``policy`` the reset seeds of its rows, if it draws per-episode noise (its
    ``seed_episodes`` method); any other policy is left alone."""
    hook = getattr(policy, "seed_episodes", None)
    if callable(hook):
        hook(list(seeds))


class _EpisodeSeeded:
    """Per-row noise generators, one per episode, seeded from (``noise_seed``, episode seed).

    The runners call :meth:`seed_episodes` with the reset seeds of the rows before the first
    step; without that call row i uses episode seed i.
    """

    noise_seed: int = 0
    _rngs: list[np.random.Generator] | None = None

    def seed_episodes(self, seeds: Sequence[int]) -> None:
        """One generator per row, for the episodes reset with ``seeds``."""
        self._rngs = [np.random.default_rng([int(self.noise_seed), int(s)]) for s in seeds]

    def _draw(self, rows: int, size: int, fn: Callable[[np.random.Generator, int], np.ndarray]
              ) -> np.ndarray:
        if self._rngs is None or len(self._rngs) < rows:
            self.seed_episodes(range(rows))
        return np.stack([fn(self._rngs[i], size) for i in range(rows)])


class ZeroPolicy(Policy):
    """Every action 0 (reels at rest, no thrust): what the env does on its own."""

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        return np.zeros((obs.shape[0], self.action_size))


class RandomPolicy(_EpisodeSeeded, Policy):
    """Actions uniform in [-1, 1], per episode from (``seed``, the episode's reset seed)."""

    def __init__(self, cfg: ScenarioConfig, seed: int = 0):
        super().__init__(cfg)
        self.noise_seed = int(seed)

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        return self._draw(obs.shape[0], self.action_size,
                          lambda g, n: g.uniform(-1.0, 1.0, n))


class NoisyPolicy(_EpisodeSeeded):
    """``base``'s actions plus Gaussian noise of std ``std`` on every component, clipped to
    [-1, 1]; per episode from (``seed``, the episode's reset seed).

    Args:
        base: any policy with SB3's ``predict``.
        std: the noise's standard deviation, in action units (1 is full scale).
        seed: the noise stream (``noise_seed=`` in a
            :func:`~tether_gym.agents.policies.make_policy` spec).
    """

    def __init__(self, base: SupportsPredict, std: float, seed: int = 0):
        std = float(std)
        if not (np.isfinite(std) and std >= 0.0):
            raise ValueError(f"noise = {std!r} must be a finite std >= 0 (action units)")
        self.base = base
        self.std = std
        self.noise_seed = int(seed)

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        actions, state = self.base.predict(obs, state=state, episode_start=episode_start,
                                           deterministic=deterministic)
        a = np.asarray(actions, dtype=np.float64)
        flat = a.reshape(-1, a.shape[-1])
        noise = self._draw(flat.shape[0], flat.shape[1], lambda g, n: g.normal(0.0, self.std, n))
        out = np.clip(flat + noise, -1.0, 1.0).astype(np.float32).reshape(a.shape)
        return out, state

    def __repr__(self) -> str:
        return f"NoisyPolicy({self.base!r}, std={self.std:g}, seed={self.noise_seed})"


class ObservationNoisePolicy(_EpisodeSeeded):
    """``base`` acting on the observation plus Gaussian noise of std ``std`` on every measured
    component (the observation's own units, each of order one), kept inside the observation
    bounds; the clock (the halo phase's sin and cos, the horizon fraction) is left exact.  Per
    episode from (``seed``, the episode's reset seed).  A sensor-noise shift for the
    robustness table (``agents.robustness``)."""

    def __init__(self, base: SupportsPredict, std: float, seed: int = 0,
                 low: np.ndarray | None = None, high: np.ndarray | None = None):
        std = float(std)
        if not (np.isfinite(std) and std >= 0.0):
            raise ValueError(f"obs_noise = {std!r} must be a finite std >= 0 (observation "
                             "units)")
        self.base = base
        self.std = std
        self.noise_seed = int(seed)
        self.low, self.high = low, high

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        o = np.asarray(obs, dtype=np.float64)
        flat = o.reshape(-1, o.shape[-1])
        noise = self._draw(flat.shape[0], flat.shape[1], lambda g, n: g.normal(0.0, self.std, n))
        noise[:, [OBS_PHASE_SIN, OBS_PHASE_COS, flat.shape[1] - 1]] = 0.0  # the clock
        noisy = flat + noise
        if self.low is not None:
            noisy = np.clip(noisy, self.low, self.high)
        return self.base.predict(noisy.astype(np.float32).reshape(o.shape), state=state,
                                 episode_start=episode_start, deterministic=deterministic)

    def seed_episodes(self, seeds: Sequence[int]) -> None:
        super().seed_episodes(seeds)
        seed_policy_episodes(self.base, seeds)

    def __repr__(self) -> str:
        return f"ObservationNoisePolicy({self.base!r}, std={self.std:g})"
