"""Reel actions as rate *changes*: exploration that cannot ratchet the tethers inward.

The env's reel action is a rate command, and its actuator bounds the acceleration
asymmetrically: a payout (l'' > 0 unloads the tether) is limited by the tension, about
3.6e-9 m/s^2 at L2StaticReconfiguration's 10 km, a reel-in or a braked payout only by the
reel's hardware, 1e-6 m/s^2, 300 x more.  Zero-mean exploration noise on the rate command is
then followed inward within one interval and outward hardly at all, so a policy's noise
alone reels the tethers in: the from-scratch PPO runs on that task went from 10 km to 4 km by
day 50 while the schedule asked for 49 km (``results/scouting/README.md``, s11).

With ``reel_action: delta`` (a training key) the policy's reel component a_i in [-1, 1]
commands the *change* of the reel rate over the interval, relative to the rate it observes:

    command_i = l_i' + a_i x delta,    delta = reel_delta_scale x a_max x dt,

where a_max is the scenario's outward bound ``max_reel_accel_m_s2`` and dt the control
interval, so a_i = 0 holds the rate, +-1 changes it by at most what a payout may, and the
inward and outward reach per interval are the same: the noise's effect on the rate is a
zero-mean random walk (the governor may still lower a payout below its command where the
tension is short of a_max).  The env receives ``command / max_reel_rate`` (clipped to
[-1, 1]) as its own reel action, so the env, its limits and its reward are unchanged; this
is an action parameterisation of the agent, like :mod:`agents.line_frame`, with no feedback
law in it.  A model trained with it acts in the standard env through
:class:`agents.sb3_policy.SB3Policy`, which applies the same map (its sidecar says
``"reel_action": "delta"``).
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvWrapper

from tether_gym.envs.config import ScenarioConfig
from tether_gym.envs.observation import OBS_PER_TETHER, T_RATE, TETHER_BASE

__all__ = ["REEL_ACTIONS", "ReelDeltaActions", "ReelDeltaVecEnv"]

#: ``reel_action`` values: the env's rate command; a change of the observed rate
REEL_ACTIONS = ("rate", "delta")


class ReelDeltaActions:
    """The map from rate-change reel actions to the env's rate commands.

    Args:
        cfg: the scenario (its actuator bounds and control interval).
        scale: ``reel_delta_scale``, delta in units of the outward bound x the interval
            (> 0).
    """

    def __init__(self, cfg: ScenarioConfig, scale: float = 1.0):
        scale = float(scale)
        if not (np.isfinite(scale) and scale > 0.0):
            raise ValueError(f"reel_delta_scale = {scale!r}: allowed > 0")
        act = cfg.actuators
        self.cfg = cfg
        self.n = cfg.n_tethers
        self.scale = scale
        dt_s = cfg.task.control_interval_days * 86400.0
        #: the largest rate change per interval [m/s]
        self.delta_m_s = scale * act.max_reel_accel_m_s2 * dt_s
        #: the same in env action units (rate / max_reel_rate_m_s)
        self.delta = self.delta_m_s / act.max_reel_rate_m_s
        self.rate_index = TETHER_BASE + OBS_PER_TETHER * np.arange(self.n) + T_RATE

    def to_env(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Env actions for raw env observations (B, D) (or (D,)) and agent actions whose
        first N components are rate changes; the other components pass unchanged.  float32
        in [-1, 1]."""
        a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
        squeeze = a.ndim == 1
        a = np.atleast_2d(a).copy()
        x = np.atleast_2d(np.asarray(obs, dtype=np.float64))
        rate = x[:, self.rate_index]  # l_i' / max_reel_rate (observation.py, +8)
        a[:, :self.n] = np.clip(rate + a[:, :self.n] * self.delta, -1.0, 1.0)
        out = a.astype(np.float32)
        return out[0] if squeeze else out


class ReelDeltaVecEnv(VecEnvWrapper):
    """SB3 VecEnv wrapper whose reel actions are rate changes (:class:`ReelDeltaActions`).

    Put it on the SB3VecEnv (or on a :class:`agents.line_frame.LineFrameVecEnv`, whose
    observations begin with the env's), under any observation normalisation.
    """

    def __init__(self, venv: VecEnv, reel: ReelDeltaActions):
        super().__init__(venv)
        self.reel = reel
        self._obs: np.ndarray | None = None

    def reset(self):
        self._obs = self.venv.reset()
        return self._obs

    def step_async(self, actions: np.ndarray) -> None:
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        self.venv.step_async(self.reel.to_env(self._obs, actions))

    def step_wait(self):
        obs, rewards, dones, infos = self.venv.step_wait()
        self._obs = obs  # after autoreset: the next episode's first observation
        return obs, rewards, dones, infos
