"""Rerun recordings of episodes (``.rrd`` files, rerun-sdk 0.41).

:func:`record_episode` runs one episode of a policy on the scalar env and writes what happened as
a rerun recording, to open with ``rerun episode.rrd``.  Everything is in SI units (days, m, N,
deg, km, m/s) on two timelines:

- ``step``: the control step, 0 for the state after ``reset`` and k after the k-th action;
- ``mission_time_days``: the mission time, a rerun *duration* timeline (the viewer shows it as
  days and hours), from ``info["time_days"]``.

==========================================  ================================================
entity path                                 what
==========================================  ================================================
``/series/tether_length_m/<i>``             length of tether i [m]
``/series/tension_n/<i>``                   tension of tether i [N]
``/series/spin_n``                          mean in-plane spin [n]
``/series/phi_deviation_deg/<i>``           out-of-plane angle of tether i, phi_i - 90 [deg]
``/series/halo_deviation_km``               parent's distance from the reference halo [km]
``/series/reward/<term>``                   each ``info["reward_<term>"]`` (steps 1...T only)
``/series/delta_v_m_s``                     Delta-v spent so far [m/s]
``/events/termination``                     a text log: why and when the episode ended
``/orbit/reference``                        the reference halo [1000 km] (static)
``/orbit/parent``                           the parent's position at each step [1000 km]
==========================================  ================================================

The series are logged in bulk with ``send_columns`` after the episode; the file is written to a
temporary name in the target's directory and renamed over it only when complete.
"""

from __future__ import annotations

import os
import uuid
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from tether_gym.envs import SCENARIOS, core
from tether_gym.io import atomic_path

__all__ = ["APP_ID", "Predictor", "record_episode", "resolve_env_id", "short_name"]

#: rerun application id of every recording written here
APP_ID = "tether_gym"
#: position unit of the ``/orbit`` entities [km]
ORBIT_UNIT_KM = 1000.0
_SECONDS_PER_DAY = 86_400.0


class Predictor(Protocol):
    """Anything with Stable-Baselines3's ``predict`` (an SB3 model, an ``agents`` policy)."""

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = False) -> tuple[np.ndarray, Any]: ...


def short_name(env_id: str) -> str:
    """``"TetherGym/HaloDeployment-v0"`` -> ``"HaloDeployment"``."""
    return env_id.removeprefix("TetherGym/").rsplit("-v", 1)[0]


def resolve_env_id(scenario: str) -> str:
    """A registered id from an id, a short name (``"HaloDeployment"``) or a scenario name
    (``"halo_deployment"``); a ``ValueError`` lists the allowed names otherwise."""
    if scenario in SCENARIOS:
        return scenario
    for env_id, name in SCENARIOS.items():
        if scenario in (short_name(env_id), name):
            return env_id
    allowed = ", ".join(short_name(i) for i in SCENARIOS)
    raise ValueError(f"unknown scenario {scenario!r}: allowed {allowed} (short names), their ids "
                     f"({', '.join(SCENARIOS)}) or scenario names "
                     f"({', '.join(SCENARIOS.values())})")


def _termination_text(terminated: bool, truncated: bool, reason: str, steps: int,
                      time_days: float) -> tuple[str, str]:
    """(summary reason, log line)."""
    if terminated:
        return reason, f"terminated: {reason} at step {steps} (day {time_days:.2f})"
    if truncated:
        return "truncated", f"truncated at the horizon: step {steps} (day {time_days:.2f})"
    return "max_steps", f"stopped after max_steps = {steps} steps (day {time_days:.2f})"


def record_episode(policy: Predictor, scenario: str, path: str | os.PathLike, seed: int = 0,
                   max_steps: int | None = None, **overrides: Any) -> dict[str, Any]:
    """Run one episode of ``policy`` and write it as a rerun recording to ``path``.

    Args:
        policy: an object with SB3's ``predict(obs, deterministic=True) -> (action, state)``,
            called on the scalar env's observation.
        scenario: a registered id, a short name (``"HaloDeployment"``) or a scenario name
            (``"halo_deployment"``).
        path: the ``.rrd`` file to write (its directory is created).
        seed: seed of ``env.reset``.
        max_steps: stop after this many steps at most (``None``: until the episode ends).
        **overrides: scenario settings for ``gymnasium.make`` (``horizon_days=5.0``).

    Returns:
        ``{"steps", "return", "termination_reason", "path"}``; the reason is the env's
        ``info["termination_reason"]`` if the episode terminated, ``"truncated"`` at the
        horizon, ``"max_steps"`` if ``max_steps`` stopped it.
    """
    import rerun as rr  # the recording dependency stays out of the env import path

    env_id = resolve_env_id(scenario)
    env = gym.make(env_id, **overrides)
    try:
        obs, info = env.reset(seed=seed)
        infos = [info]
        parent_km = [env.unwrapped.parent_position_km.copy()]
        rewards: list[float] = []
        terminated = truncated = False
        while not (terminated or truncated) and (max_steps is None or len(rewards) < max_steps):
            action, _ = policy.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, info = env.step(action)
            rewards.append(float(reward))
            infos.append(info)
            parent_km.append(env.unwrapped.parent_position_km.copy())
        track_km = env.unwrapped._batch.reference.track_km()
    finally:
        env.close()

    steps = len(rewards)
    time_days = np.array([i["time_days"] for i in infos])
    reason, text = _termination_text(terminated, truncated, info["termination_reason"], steps,
                                     float(time_days[-1]))

    def timelines(first: int = 0) -> list[rr.TimeColumn]:
        return [rr.TimeColumn("step", sequence=np.arange(first, steps + 1)),
                rr.TimeColumn("mission_time_days", duration=time_days[first:] * _SECONDS_PER_DAY)]

    def per_tether(key: str) -> np.ndarray:  # (steps + 1, N)
        return np.stack([np.asarray(i[key], dtype=float) for i in infos])

    target = Path(path)
    with atomic_path(target) as tmp:
        rec = rr.RecordingStream(APP_ID, recording_id=uuid.uuid4())
        rec.save(tmp)
        for key in ("tether_length_m", "tension_n", "phi_deviation_deg"):
            values = per_tether(key)
            for i in range(values.shape[1]):
                rec.send_columns(f"/series/{key}/{i}", indexes=timelines(),
                                 columns=rr.Scalars.columns(scalars=values[:, i]))
        for key in ("spin_n", "halo_deviation_km", "delta_v_m_s"):
            rec.send_columns(f"/series/{key}", indexes=timelines(),
                             columns=rr.Scalars.columns(scalars=[i[key] for i in infos]))
        if steps:
            for key in core.REWARD_KEYS:
                term = key.removeprefix("reward_")
                rec.send_columns(f"/series/reward/{term}", indexes=timelines(first=1),
                                 columns=rr.Scalars.columns(scalars=[i[key] for i in infos[1:]]))
        rec.log("/orbit/reference", rr.LineStrips3D([track_km / ORBIT_UNIT_KM]), static=True)
        rec.send_columns("/orbit/parent", indexes=timelines(),
                         columns=rr.Points3D.columns(positions=np.stack(parent_km)
                                                     / ORBIT_UNIT_KM))
        level = rr.TextLogLevel.WARN if terminated else rr.TextLogLevel.INFO
        rec.send_columns("/events/termination",
                         indexes=[rr.TimeColumn("step", sequence=[steps]),
                                  rr.TimeColumn("mission_time_days",
                                                duration=[time_days[-1] * _SECONDS_PER_DAY])],
                         columns=rr.TextLog.columns(text=[text], level=[level]))
        rec.flush()
        rec.disconnect()
    return {"steps": steps, "return": float(np.sum(rewards)), "termination_reason": reason,
            "path": str(target)}
