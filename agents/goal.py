"""Policies for the goal-conditioned scenarios (``goal.goal_enabled``): the classical
controller generalised to any goal, and the paper's exponential law from the start to the goal.

Both read only the observation, in either form (Gymnasium's goal dict, or the flat variant):
the lengths and the spin (the achieved goal), the goal, each tether's start length (the
observation's length error against the episode's schedule, which is the start) and the share
of the budget left.  Actions follow the task's semantics: reel action a_i asks for the start
length x span^a_i (``actuators.reel_target_span``, log scale), the last component sets the
spin pump's depth.
"""

from __future__ import annotations

import math

import numpy as np

from tether_gym.agents.base import Policy
from tether_gym.envs import goal as goal_mod
from tether_gym.envs.config import ScenarioConfig
from tether_gym.envs.core import env_params

__all__ = ["GoalController", "GoalExponentialLaw", "GoalPolicy", "GoalView"]


class GoalView:
    """The quantities the goal policies read, decoded from a batch of observations (SI)."""

    def __init__(self, length_m, spin_nmean, goal_m, goal_spin_nmean, start_m, left):
        self.length_m = length_m  # (B, N)
        self.spin_nmean = spin_nmean  # (B,)
        self.goal_m = goal_m  # (B, N)
        self.goal_spin_nmean = goal_spin_nmean  # (B,)
        self.start_m = start_m  # (B, N)
        self.left = left  # (B,) share of the budget left, 1 -> 0


class GoalPolicy(Policy):
    """Base of the goal policies: decodes observations into a :class:`GoalView`; SB3's
    ``predict`` takes either form (:class:`Policy`)."""

    def __init__(self, cfg: ScenarioConfig):
        if not cfg.goal.goal_enabled:
            raise ValueError(f"{type(self).__name__} needs a goal-conditioned scenario "
                             f"(goal.goal_enabled), not {cfg.name!r}")
        super().__init__(cfg)
        self._base_size = env_params(cfg).obs_size
        self._span = math.log(cfg.actuators.reel_target_span)

    def view(self, obs: np.ndarray) -> GoalView:
        """The quantities of observations (B, D) in the flat layout (a goal dict is
        flattened by :meth:`Policy.predict` first; :func:`tether_gym.envs.goal.encode_flat`)."""
        n = self.n_tethers
        x = np.asarray(obs, dtype=np.float64).reshape(-1, self.obs_size)
        o = x[:, :self._base_size]
        g = x[:, self._base_size:]
        span = math.log(self.cfg.goal.goal_max_length_factor)
        goal = goal_mod.FLAT_LENGTH_REF_M * np.exp(g[:, 2 * n:3 * n])
        length = goal / np.exp(g[:, :n] * span)
        start = goal / np.exp(g[:, n:2 * n] * self._span)
        goal_spin = 10.0 * np.sinh(g[:, 3 * n + 2])
        spin = (goal_spin + 1.0) / np.exp(g[:, 3 * n + 1] * math.log(2.0)) - 1.0
        return GoalView(length, spin, goal, goal_spin, start, o[:, -1])

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        return self.act_view(self.view(obs))

    def act_view(self, v: GoalView) -> np.ndarray:
        raise NotImplementedError

    def _reel(self, target_m: np.ndarray, start_m: np.ndarray) -> np.ndarray:
        return np.log(np.maximum(target_m, 1e-9) / np.maximum(start_m, 1e-9)) / self._span


class GoalController(GoalPolicy):
    """The classical controller for any goal: each reel asks for its goal length at once (the
    servo and the governor pace the reeling), and the pump adds or removes the angular
    momentum the goal's spin needs at the goal's lengths, h* = mean(l*^2) (theta'* + 1),
    against h = mean(l^2) (theta' + 1), which reeling keeps: its depth is
    clip(pump_gain x ln(h*/h) / ln(1 + tol), -1, 1), zero within a third of the spin
    tolerance and over the last ``closeout`` share of the budget (the modulation moves the
    lengths by up to spin_pump_depth, so it must stop for them to settle)."""

    def __init__(self, cfg: ScenarioConfig, pump_gain: float = 2.0, closeout: float = 0.15):
        super().__init__(cfg)
        self.pump_gain = float(pump_gain)
        self.closeout = float(closeout)

    def act_view(self, v: GoalView) -> np.ndarray:
        n = self.n_tethers
        a = np.zeros((len(v.left), self.action_size))
        a[:, :n] = self._reel(v.goal_m, v.start_m)
        h = np.mean(v.length_m ** 2, axis=1) * (v.spin_nmean + 1.0)
        hs = np.mean(v.goal_m ** 2, axis=1) * (v.goal_spin_nmean + 1.0)
        err = np.log(np.maximum(hs, 1e-12) / np.maximum(h, 1e-12))
        tol = math.log1p(self.cfg.goal.goal_spin_tolerance)
        pump = np.clip(self.pump_gain * err / tol, -1.0, 1.0)
        pump[(np.abs(err) < tol / 3.0) | (v.left < self.closeout)] = 0.0
        a[:, -1] = pump
        return a


class GoalExponentialLaw(GoalPolicy):
    """The paper's exponential law (Eq. 27) from the start to the goal, open loop: the
    lengths l_i = l_0,i (l*_i / l_0,i)^(t/T) over the first ``fraction`` of the budget, then
    held; no pumping (the spin is what reeling leaves)."""

    def __init__(self, cfg: ScenarioConfig, fraction: float = 0.7):
        super().__init__(cfg)
        if not 0.0 < fraction <= 1.0:
            raise ValueError(f"fraction = {fraction!r} is out of range: allowed (0, 1]")
        self.fraction = float(fraction)

    def act_view(self, v: GoalView) -> np.ndarray:
        n = self.n_tethers
        a = np.zeros((len(v.left), self.action_size))
        s = np.clip((1.0 - v.left) / self.fraction, 0.0, 1.0)[:, None]
        a[:, :n] = self._reel(v.start_m * (v.goal_m / v.start_m) ** s, v.start_m)
        return a
