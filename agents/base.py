"""The policy interface of the baselines and the inverse of the env's observation scaling.

Every agent of :mod:`agents` answers SB3's call, ``predict(obs, state, episode_start,
deterministic) -> (actions, state)``, for one observation (D,) or a batch (B, D), and returns
float32 actions in [-1, 1] of leading shape matching the observation's.  :class:`Policy` does
the shape handling; a subclass implements :meth:`Policy.act` on a batch.

:func:`decode_observation` turns observations back into SI quantities (days, km, m/s, rad, n,
m); the layout, the encoder and the decoder are defined once, in
:mod:`tether_gym.envs.observation`, and the scales are the env's own.
"""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, Protocol, runtime_checkable

import numpy as np

from tether_gym.envs import core
from tether_gym.envs.config import ScenarioConfig
from tether_gym.envs.observation import DecodedObservation, ObservationDecoder
from tether_gym.physics import units
from tether_gym.registration import resolve_scenario

__all__ = ["DecodedObservation", "ObservationDecoder", "Policy", "SupportsPredict",
           "decode_observation", "flatten_goal_observation", "observation_decoder", "policy_sizes",
           "resolve_scenario"]


def policy_sizes(cfg: ScenarioConfig) -> tuple[int, int]:
    """(D, A): the sizes of the observation a :class:`Policy` acts on and of its action:
    D = 10 + 10 N, plus the goal's 3 N + 3 on goal-conditioned scenarios (the flat variant's
    layout; :meth:`Policy.predict` flattens a goal dict, :func:`flatten_goal_observation`);
    A = N + 3, plus the pump's component with spin_pump_command 'action'."""
    from tether_gym.envs import goal as goal_mod

    ep = core.env_params(cfg)
    d = ep.obs_size
    if cfg.goal.goal_enabled:
        d += goal_mod.flat_size(cfg.n_tethers)
    return d, ep.action_size


def flatten_goal_observation(obs, cfg: ScenarioConfig) -> np.ndarray:
    """A goal dict observation (one, or a batch of (B, ...) arrays) in the flat variant's
    layout: the observation, then :func:`tether_gym.envs.goal.encode_flat`."""
    from tether_gym.envs import goal as goal_mod
    from tether_gym.envs import observation as ob

    o = np.asarray(obs["observation"], dtype=np.float64)
    ag = np.asarray(obs["achieved_goal"], dtype=np.float64)
    n = cfg.n_tethers
    # the start: the length less its error against the episode's schedule (the start)
    lscale_m = units.nd_to_m(np.asarray(core.env_params(cfg).obs_scales.lscale))
    cols = [ob.TETHER_BASE + ob.OBS_PER_TETHER * i + ob.T_ERR_SCHED for i in range(n)]
    small = ob.OBS_LENGTH_SMALL_M
    err = small * np.sinh(o[..., cols] * np.arcsinh(lscale_m / small))
    start = ag[..., :n] - err
    return np.concatenate([o, goal_mod.encode_flat(ag, obs["desired_goal"], start,
                                                   cfg).astype(np.float64)], axis=-1)


@runtime_checkable
class SupportsPredict(Protocol):
    """Anything with SB3's ``predict`` (an SB3 model, a :class:`Policy`)."""

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]: ...


class Policy(ABC):
    """Base class of the agents: SB3's ``predict`` on top of a batched :meth:`act`.

    Args:
        cfg: the scenario the policy acts in (sets the observation and action sizes).
    """

    def __init__(self, cfg: ScenarioConfig):
        self.cfg = cfg
        self.n_tethers = cfg.n_tethers
        self.obs_size, self.action_size = policy_sizes(cfg)

    @abstractmethod
    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """Actions (B, N+3) for observations (B, D) float64; clipped to [-1, 1] by predict."""

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """SB3's signature: ``(actions, state)`` for obs (D,) -> (N+3,) or (B, D) -> (B, N+3).

        ``state`` and ``episode_start`` are passed through unchanged (the laws are stateless);
        actions are float32 in [-1, 1].
        """
        if isinstance(obs, Mapping):  # a goal dict: the flat variant's layout
            obs = flatten_goal_observation(obs, self.cfg)
        x = np.asarray(obs, dtype=np.float64)
        single = x.ndim == 1
        if single:
            x = x[None, :]
        if x.ndim != 2 or x.shape[1] != self.obs_size:
            raise ValueError(f"observation has shape {np.shape(obs)}, expected ({self.obs_size},) "
                             f"or (B, {self.obs_size}) for the {self.cfg.name!r} scenario with "
                             f"N = {self.n_tethers} tethers")
        a = np.asarray(self.act(x, deterministic), dtype=np.float64)
        a = np.clip(a, -1.0, 1.0).astype(np.float32)
        return (a[0] if single else a), state

    def __repr__(self) -> str:
        return f"{type(self).__name__}(scenario={self.cfg.name!r})"


# ------------------------------------------------------------------------------------------
# observation decoding
# ------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=32)
def observation_decoder(cfg: ScenarioConfig) -> ObservationDecoder:
    """The (cached) :class:`~tether_gym.envs.observation.ObservationDecoder` of a scenario,
    built from the env's own scales (``core.env_params(cfg).observation_decoder()``); not
    for goal-conditioned scenarios (ValueError: their schedule is each episode's start)."""
    core._refuse_goal_decoding(cfg)
    return core.env_params(cfg).observation_decoder()


def decode_observation(obs: np.ndarray, cfg: ScenarioConfig) -> DecodedObservation:
    """Observations (D,) or (..., D) of scenario ``cfg`` in SI units.

    Time is t_days = (1 - obs[..., -1]) x ``horizon_days`` (rounded to the control step);
    the halo deviation is sinh(obs x den) km with den = max(1, asinh(max_halo_deviation_km/1
    km)), the velocity sinh(obs asinh(1e4)) x 1e-4 m/s; rates S sinh(obs) [n]; length errors
    sinh(obs asinh(L_i/1 m)) x 1 m; reel rates obs x ``max_reel_rate_m_s``; tensions T_ref
    sinh(obs).  float32 observations carry about 7 significant digits.
    """
    return observation_decoder(cfg).decode(obs)
